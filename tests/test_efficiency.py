"""Mesh friction power loss and efficiency: the ISO/TR 14179-2 loss factor under quasi-static
loads, and an independent SciPy integration of sum mu |N| v_s."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import two_dof_reference

import gearjax
from gearjax.dynamics import DTEModel, Operating, rpm
from gearjax.dynamics.efficiency import (
    loss_coefficients,
    mesh_power_loss,
    steady_state_and_loss,
)
from gearjax.dynamics.periodic import cycle_coefficients, steady_state
from gearjax.dynamics.substeps import make_grid
from gearjax.friction import make_law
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


@pytest.mark.parametrize("variant", ["coulomb", "law", "profile_error"])
def test_a_batched_solve_is_the_one_point_solve_at_every_point(variant):
    """``steady_state`` and ``steady_state_and_loss`` called on arrays of operating values (the
    sweep's path: the batch on the trailing axes inside) give, point by point, what the
    one-point call gives under ``jax.vmap`` and alone; checked for the Coulomb law, a law that
    depends on the operating point (per-point friction sums) and a profile error (the loss's
    per-slot normal loads)."""
    pf = gearjax.load_preset("nasa-art")
    kwargs = {"law": {"friction": make_law("xu-kahraman")},
              "profile_error": {"profile_error": lambda u: 2e-6 * jnp.sin(2 * jnp.pi * u)},
              }.get(variant, {})
    model = DTEModel(build_stiffness(pf, "ideal"), **kwargs)
    speeds = rpm(np.array([2500.0, 4000.0, 6100.0, 9000.0, 12000.0]))
    torques = np.array([150.0, 226.0, 300.0, 226.0, 400.0])
    mus = np.array([0.0, 0.05, 0.1, 0.07, 0.12])
    zetas = np.array([0.03, 0.05, 0.08, 0.02, 0.05])
    grid = make_grid(model, speeds, 64, None, mus, zetas)
    coef = cycle_coefficients(model, grid)
    loss = loss_coefficients(model, coef)
    op = Operating(speeds, torques, mus, zetas)
    batched = jax.jit(lambda op: steady_state(model, op, coef))(op)
    mapped = jax.jit(jax.vmap(lambda op: steady_state(model, op, coef)))(op)
    for field in ("xi", "dxi", "multipliers", "stable", "det_phi", "det_expected"):
        a, b = np.asarray(getattr(batched, field)), np.asarray(getattr(mapped, field))
        assert a.shape == b.shape, field
        np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-11 * np.abs(b).max(), err_msg=field)
    ss, power = jax.jit(lambda op: steady_state_and_loss(model, op, coef, loss))(op)
    np.testing.assert_allclose(np.asarray(ss.xi), np.asarray(mapped.xi), rtol=1e-11,
                               atol=1e-11 * np.abs(np.asarray(mapped.xi)).max())
    for k in range(speeds.size):
        one = Operating(speeds[k], torques[k], mus[k], zetas[k])
        alone = float(mesh_power_loss(model, one, 64, grid=grid)[0])
        assert abs(float(power[k]) / alone - 1) < 1e-11 if mus[k] else float(power[k]) == 0.0
    assert float(power[2]) > 0
    # a batch with no friction may skip the loss pass (the sweep's): zero loss, the same
    # steady states
    dry = Operating(speeds, torques, np.zeros_like(mus), zetas)
    ss0, power0 = jax.jit(lambda op: steady_state_and_loss(model, op, coef, loss,
                                                           skip_frictionless=True))(dry)
    ref0 = jax.jit(lambda op: steady_state(model, op, coef))(dry)
    assert np.all(np.asarray(power0) == 0.0)
    np.testing.assert_allclose(np.asarray(ss0.xi), np.asarray(ref0.xi), rtol=1e-12,
                               atol=1e-12 * np.abs(np.asarray(ref0.xi)).max())


def test_loss_derivative_in_mu_at_zero_friction():
    """By default the loss keeps its derivative at mu = 0 (the skip of frictionless batches is
    only for callers that do not differentiate): d loss / d mu there is the loss per unit mu
    of the frictionless steady state, checked against a small finite mu."""
    pf = gearjax.load_preset("nasa-art")
    model = DTEModel(build_stiffness(pf, "ideal"))
    speeds = rpm(np.array([4000.0, 9000.0]))
    torques, zetas = np.full(2, 226.0), np.full(2, 0.05)
    grid = make_grid(model, speeds, 64, None, np.array([0.0, 1e-6]), zetas)
    coef = cycle_coefficients(model, grid)
    loss = loss_coefficients(model, coef)

    def power(mu):
        return steady_state_and_loss(model, Operating(speeds, torques, mu, zetas), coef,
                                     loss)[1]

    _, slope = jax.jit(lambda mu: jax.jvp(power, (mu,), (jnp.ones_like(mu),)))(np.zeros(2))
    small = np.asarray(jax.jit(power)(np.full(2, 1e-6))) / 1e-6
    assert np.all(np.asarray(slope) > 0)
    np.testing.assert_allclose(np.asarray(slope), small, rtol=1e-4)
