"""Mesh friction power loss and efficiency: the ISO/TR 14179-2 loss factor under quasi-static
loads, and an independent SciPy integration of sum mu |N| v_s."""

import math

import numpy as np
from helpers import two_dof_reference

import gearjax
from gearjax.dynamics import DTEModel, Operating, rpm
from gearjax.dynamics.efficiency import mesh_power_loss
from gearjax.stiffness import PairCurve, PotentialEnergy
from gearjax.stiffness.factory import build_stiffness


def test_quasi_static_loss_is_the_iso_loss_factor():
    """Equal load sharing, 30 rpm (dynamic effects ~1e-6): mean loss = mu T_1 Omega_1 H_V with
    H_V = pi (u + 1) / (z_1 u) (1 - eps + eps_1^2 + eps_2^2) (ISO/TR 14179-2, spur)."""
    pf = gearjax.load_preset("nasa-art")
    g = gearjax.geometry_summary(pf.pair)
    z1, z2 = g["pinion_teeth"], g["gear_teeth"]
    u = z2 / z1
    eps1 = (g["s_D_m"] - g["s_P_m"]) / g["base_pitch_m"]  # pitch point to the pinion tip
    eps2 = (g["s_P_m"] - g["s_A_m"]) / g["base_pitch_m"]  # gear tip to the pitch point
    h_v = math.pi * (u + 1) / (z1 * u) * (1 - g["contact_ratio"] + eps1**2 + eps2**2)
    model = DTEModel(build_stiffness(pf, "ideal"))
    mu = 1e-6  # loads unchanged by friction to 1e-6; the loss is linear in mu at fixed loads
    op = Operating(rpm(30.0), pf.input_torque, mu, 0.05)
    loss, eff = mesh_power_loss(model, op, 128)
    p_in = pf.input_torque * float(op.speed)
    assert abs(loss / (mu * p_in * h_v) - 1) < 1e-5
    assert abs(eff - (1 - loss / p_in)) < 1e-15


def test_dynamic_loss_against_independent_integration():
    pair = gearjax.load_preset("nasa-art").pair
    u = np.linspace(0, float(pair.contact_ratio), 41)
    curve = (u, np.asarray(PotentialEnergy(pair).curve(u)))
    model = DTEModel(PairCurve(pair, *curve))
    torque, mu, zeta = 225.97, 0.08, 0.06
    op = Operating(rpm(9000.0), torque, mu, zeta)
    loss, _ = mesh_power_loss(model, op, 64)
    _, ref = two_dof_reference(pair, curve, float(op.speed), torque, mu, zeta, cycles=70,
                               samples=64, with_loss=True)
    assert abs(loss / ref - 1) < 1e-4, (loss, ref)
