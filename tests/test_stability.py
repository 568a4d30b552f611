"""Stability verdicts against an independent Floquet computation (SciPy monodromy matrix).

The reference integrates the two fundamental solutions of the homogeneous normalised equation
``xi'' = -r^2 b(tau) xi - 2 zeta r b(tau) xi'`` over one mesh cycle with SciPy (Radau, stiff
enough for heavy damping) and takes the eigenvalues of the monodromy matrix.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import Harmonic
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import gearjax
from gearjax.dynamics import DTEModel, Operating, SolverError, periodic_response, rpm
from gearjax.stiffness import PairCurve, PotentialEnergy

TORQUE = 225.97


def _monodromy_max(r, zeta, b, pieces=(0.0, 1.0), method="Radau"):
    """max |lambda| of the monodromy matrix of xi'' = -r^2 b xi - 2 zeta r b xi' (``method``:
    Radau for heavy damping; a lightly damped equation is not stiff and DOP853 is 100 times
    quicker, the same multipliers to 1e-13)."""
    def rhs(tau, y):
        bt = b(tau)
        return [y[1], -(r**2) * bt * y[0] - 2 * zeta * r * bt * y[1]]

    cols = []
    for y0 in ([1.0, 0.0], [0.0, 1.0]):
        y = np.asarray(y0)
        for lo, hi in zip(pieces[:-1], pieces[1:], strict=True):
            y = solve_ivp(rhs, (lo, hi), y, method=method, rtol=1e-11, atol=1e-14).y[:, -1]
        cols.append(y)
    return float(np.max(np.abs(np.linalg.eigvals(np.column_stack(cols)))))


@pytest.fixture(scope="module")
def pair():
    return gearjax.load_preset("nasa-art").pair


def test_tongue_edge_against_independent_floquet(pair):
    a, zeta = 0.3, 0.01
    model = DTEModel(Harmonic(pair, 6e8, a))
    wn = float(model.natural_frequency())

    def speed_for(ratio):  # r = omega_n t_c
        return wn * 2 * math.pi / (pair.pinion.teeth * ratio)

    def ref(ratio):
        return _monodromy_max(ratio, zeta, lambda t: 1 + a * math.cos(2 * math.pi * t),
                              method="DOP853")

    # the principal tongue is at r ~ pi (mesh frequency twice the natural frequency); find
    # its upper edge with the reference alone (Brent's method on r, to 1e-10: far inside the
    # +-1e-5 bracket below)
    lo, hi = math.pi, 1.5 * math.pi
    assert ref(lo) > 1 > ref(hi)
    edge = brentq(lambda r: ref(r) - 1.0, lo, hi, xtol=1e-10, rtol=1e-14)
    for ratio in (edge * (1 - 1e-5), edge * (1 + 1e-5)):
        expected = ref(ratio)
        res = periodic_response(model, Operating(speed_for(ratio), TORQUE, 0.0, zeta), 64,
                                allow_unstable=True)
        got = float(np.max(np.abs(np.asarray(res.multipliers))))
        assert abs(got - expected) < 5e-8, (ratio, got, expected)
        assert bool(res.stable) == (expected <= 1.0)
        assert 0 < abs(expected - 1) < 1e-3  # near the edge, yet well beyond the errors


def test_overdamped_point_is_stable(pair):
    """zeta = 40 once read 'parametrically unstable, |lambda| = 4.7': the substeps ignored
    the damping rate."""
    u = np.linspace(0, float(pair.contact_ratio), 41)
    model = DTEModel(PairCurve(pair, u, np.asarray(PotentialEnergy(pair).curve(u))))
    op = Operating(rpm(3000.0), TORQUE, 0.1, 40.0)
    res = periodic_response(model, op, 64)
    got = float(np.max(np.abs(np.asarray(res.multipliers))))
    assert bool(res.stable) and np.isfinite(np.asarray(res.dte)).all()
    r = float(model.frequency_ratio(op.speed))
    kbar = float(model.mean_stiffness)
    terms = jax.jit(lambda tau: model.slot_terms(tau))

    def b(tau):
        t = terms(jnp.asarray(tau))
        return float(jnp.sum(t["kappa"] * (1 - 0.1 * t["sigma_beta"])))

    jumps = sorted({0.0, 1.0, *(float(p) for p in model.jump_phases())})
    expected = _monodromy_max(r, 40.0, b, jumps)
    assert abs(got - expected) < 1e-6 * expected, (got, expected)
    assert kbar > 0


def test_overflow_is_a_solver_failure_not_instability(pair):
    model = DTEModel(Harmonic(pair, 6e8, 0.3))
    op = Operating(rpm(3000.0), TORQUE, 0.0, 0.05)
    # far too few substeps for this speed: the cycle map overflows to inf / NaN
    with pytest.raises(SolverError, match="no verdict on stability"):
        periodic_response(model, Operating(rpm(1.0), TORQUE, 0.0, 0.05), 8, substeps=2)
    assert bool(periodic_response(model, op, 64).stable)
