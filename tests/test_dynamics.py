"""DTE dynamics: closed forms, quasi-static limit, 2-DOF reference, Floquet, gradients."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import Harmonic, two_dof_reference

import gearjax
from gearjax.dynamics import (
    DTEModel,
    Operating,
    UnstableError,
    march,
    order_amplitudes,
    periodic_response,
    rpm,
)
from gearjax.dynamics.periodic import cycle_coefficients, steady_state
from gearjax.dynamics.substeps import make_grid
from gearjax.stiffness import PairCurve, Scaled, evaluate

LBF, IN = 4.4482216152605, 0.0254
TORQUE = 2000 * LBF * IN


def test_constant_stiffness_closed_form(pair):
    k0 = 6e8
    model = DTEModel(Harmonic(pair, jnp.asarray(k0), jnp.asarray(0.0)))
    op = Operating(rpm(3000.0), TORQUE, 0.0, 0.05)
    res = periodic_response(model, op, 64)
    w = float(pair.transmitted_load(TORQUE))
    np.testing.assert_allclose(res.dte, w / k0, rtol=1e-12)
    # free decay from twice the static deflection: delta = W/k + A e^{-zeta wn t} cos(...)
    marched = march(model, op, cycles=20, samples_per_cycle=32, initial_state=(2 * w / k0, 0.0))
    wn = math.sqrt(k0 / float(pair.effective_mass))
    zeta = 0.05
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.asarray(marched.time)
    x0 = w / k0
    want = x0 + x0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    np.testing.assert_allclose(marched.dte, want, rtol=0, atol=1e-8 * x0)


def test_quasi_static_limit(pair, curve):
    model = DTEModel(PairCurve(pair, *curve))
    for mu in (0.0, 0.1):
        op = Operating(rpm(2.4), TORQUE, mu, 0.05)
        res = periodic_response(model, op, 256)
        tau = np.asarray(res.phase)
        k = np.asarray(evaluate(model.stiffness, tau))
        u = tau[:, None] + np.array(model.stiffness.slots)
        s = float(pair.s_A) + u * float(pair.base_pitch)
        sigma = np.sign(float(pair.pitch_point_roll) - u)
        beta = np.asarray(pair.beta(s))
        qs = float(pair.transmitted_load(TORQUE)) / (k * (1 - mu * sigma * beta)).sum(-1)
        jumps = np.array(model.jump_phases())
        far = np.min(np.abs(((tau[:, None] - jumps) + 0.5) % 1 - 0.5), -1) > 0.01
        ptp = np.ptp(res.dte)
        # away from the jumps, within a part in 1e5 (the dynamic correction is ~ (f_m/f_n)^2)
        assert np.max(np.abs(np.asarray(res.dte) - qs)[far]) < 1e-5 * ptp
    # friction raises the DTE before the pitch point and lowers it after (paper, Fig. 6)


def test_friction_raises_before_pitch_lowers_after(pair, curve):
    model = DTEModel(PairCurve(pair, *curve))
    d0 = periodic_response(model, Operating(rpm(2.4), TORQUE, 0.0, 0.05), 256)
    d1 = periodic_response(model, Operating(rpm(2.4), TORQUE, 0.1, 0.05), 256)
    tau = np.asarray(d0.phase)
    tp = float(pair.pitch_point_phase)
    diff = np.asarray(d1.dte) - np.asarray(d0.dte)
    assert np.all(diff[(tau > float(pair.lpstc_phase) + 0.01) & (tau < tp - 0.01)] > 0)
    assert np.all(diff[tau > tp + 0.01] < 0)
    assert np.ptp(d1.dte) > np.ptp(d0.dte)


@pytest.mark.parametrize("speed_rpm, mu", [(6000.0, 0.1), (12000.0, 0.05)])
def test_single_dof_against_independent_two_dof(pair, curve, speed_rpm, mu):
    model = DTEModel(PairCurve(pair, *curve))
    op = Operating(rpm(speed_rpm), TORQUE, mu, 0.06)
    res = periodic_response(model, op, 64)
    ref = two_dof_reference(pair, curve, float(op.speed), TORQUE, mu, 0.06, cycles=70,
                             samples=64)
    ptp = np.ptp(ref)
    assert np.max(np.abs(np.asarray(res.dte) - ref)) < 1e-5 * ptp


def test_periodic_equals_long_marching(pair, curve, monkeypatch):
    """... and the march's program holds no host callback (diffrax's run-time check of traced
    SaveAt(ts=...) times was one), so the compilation cache keeps it between runs."""
    import importlib

    import equinox as eqx

    march_module = importlib.import_module("gearjax.dynamics.march")  # (the package's
    # `march` is the function)
    calls, real = [], march_module._solve
    monkeypatch.setattr(march_module, "_solve", lambda *a: calls.append(a) or real(*a))
    model = DTEModel(PairCurve(pair, *curve))
    op = Operating(rpm(9000.0), TORQUE, 0.1, 0.05)
    res = periodic_response(model, op, 64)
    marched = march(model, op, cycles=80, samples_per_cycle=64)
    last = np.asarray(marched.dte[-65:-1])
    assert np.max(np.abs(last - np.asarray(res.dte))) < 1e-6 * np.ptp(res.dte)
    text = eqx.filter_jit(real.__wrapped__).lower(*calls[0]).as_text()
    assert "while" in text and "callback" not in text


def test_linear_in_torque(pair, curve):
    model = DTEModel(PairCurve(pair, *curve))
    a = periodic_response(model, Operating(rpm(5000.0), TORQUE, 0.1, 0.05), 64)
    b = periodic_response(model, Operating(rpm(5000.0), 2.5 * TORQUE, 0.1, 0.05), 64)
    np.testing.assert_allclose(b.dte, 2.5 * np.asarray(a.dte), rtol=1e-12)


def test_friction_on_elastic_only_variant_differs(pair, curve):
    full = DTEModel(PairCurve(pair, *curve))
    eq9 = DTEModel(PairCurve(pair, *curve), friction_on_elastic_only=True)
    op = Operating(rpm(7000.0), TORQUE, 0.1, 0.08)
    a, b = periodic_response(full, op, 64), periodic_response(eq9, op, 64)
    assert np.max(np.abs(np.asarray(a.dte) - np.asarray(b.dte))) > 1e-4 * np.ptp(a.dte)
    # with mu = 0 the two are the same equation
    op0 = Operating(rpm(7000.0), TORQUE, 0.0, 0.08)
    np.testing.assert_allclose(periodic_response(full, op0, 64).dte,
                               periodic_response(eq9, op0, 64).dte, rtol=1e-12)


def _mathieu(pair, delta, a, zeta=0.0):
    """Model whose normalised equation is xi'' + 2 zeta r xi' + r^2 (1 + a cos 2 pi tau) xi.

    In t' = 2 pi tau it is Mathieu's x'' + (d + e cos t') x = 0, d = (r / 2 pi)^2, e = a d;
    ``delta`` chooses d by the speed.
    """
    model = DTEModel(Harmonic(pair, jnp.asarray(6e8), jnp.asarray(a)))
    r = 2 * math.pi * math.sqrt(delta)
    speed = float(model.natural_frequency()) * 2 * math.pi / (pair.pinion.teeth * r)
    return model, Operating(speed, TORQUE, 0.0, zeta)


def test_mathieu_principal_instability(pair):
    a = 0.2  # e = a d; principal tongue d = 1/4 -+ e/2 (+ O(e^2))
    model, op = _mathieu(pair, 0.25, a)
    with pytest.raises(UnstableError):
        periodic_response(model, op, 64)
    res = periodic_response(model, op, 64, allow_unstable=True)
    assert not bool(res.stable) and np.isnan(np.asarray(res.dte)).all()
    for d in (0.20, 0.31):
        model, op = _mathieu(pair, d, a)
        res = periodic_response(model, op, 64)
        assert bool(res.stable)
        np.testing.assert_allclose(np.abs(res.multipliers), 1.0, atol=1e-9)  # undamped
    # the boundary sits between 1/4 + e/2 - e^2/8... : bracket it
    inside, outside = 0.25 * (1 + 0.8 * a / 2), 0.25 * (1 + 1.3 * a / 2)
    assert not bool(periodic_response(*_mathieu(pair, inside, a), 64,
                                      allow_unstable=True).stable)
    assert bool(periodic_response(*_mathieu(pair, outside, a), 64).stable)
    # enough damping stabilises the tongue's centre
    assert bool(periodic_response(*_mathieu(pair, 0.25, a, zeta=0.1), 64).stable)


def test_liouville_determinant(pair, curve):
    model = DTEModel(PairCurve(pair, *curve))
    res = periodic_response(model, Operating(rpm(4000.0), TORQUE, 0.1, 0.05), 64)
    assert float(res.det_phi) == pytest.approx(float(res.det_expected), rel=1e-10)
    # with constant coefficients the determinant is exactly exp(-2 zeta r)
    model = DTEModel(Harmonic(pair, jnp.asarray(6e8), jnp.asarray(0.0)))
    op = Operating(rpm(4000.0), TORQUE, 0.0, 0.05)
    res = periodic_response(model, op, 64)
    r = float(model.frequency_ratio(op.speed))
    assert float(res.det_phi) == pytest.approx(math.exp(-2 * 0.05 * r), rel=1e-10)


def test_gradients_against_finite_differences(pair, curve):
    base = PairCurve(pair, *curve)
    grid = make_grid(DTEModel(base), rpm(5000.0), 64)

    def outputs(p):
        mu, zeta, torque, speed, scale = p
        model = DTEModel(Scaled(base, scale))
        coef = cycle_coefficients(model, grid)
        ss = steady_state(model, Operating(speed, torque, mu, zeta), coef)
        dte = ss.xi * model.static_deflection(torque)
        amps = order_amplitudes(dte, 3)
        return jnp.stack([jnp.sqrt(jnp.mean((dte - dte.mean()) ** 2)), dte.mean(), amps[1]])

    p0 = jnp.array([0.1, 0.05, TORQUE, float(rpm(5000.0)), 1.0])
    jac = jax.jit(jax.jacfwd(outputs))(p0)
    jac_rev = jax.jit(jax.jacrev(outputs))(p0)
    np.testing.assert_allclose(jac, jac_rev, rtol=1e-8, atol=0)
    f = jax.jit(outputs)
    for i in range(5):
        h = 1e-6 * float(p0[i])
        e = jnp.zeros(5).at[i].set(h)
        fd = (f(p0 + e) - f(p0 - e)) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd, rtol=2e-5, atol=1e-12 * float(jnp.abs(fd).max()))


def test_bad_operating_values(pair, curve):
    model = DTEModel(PairCurve(pair, *curve))
    with pytest.raises(gearjax.GearInputError, match="mu"):
        periodic_response(model, Operating(rpm(1000.0), TORQUE, -0.1, 0.05))
    with pytest.raises(gearjax.GearInputError, match="speed"):
        periodic_response(model, Operating(0.0, TORQUE, 0.1, 0.05))
    with pytest.raises(gearjax.GearInputError, match="damping_ratio"):
        periodic_response(model, Operating(rpm(1000.0), TORQUE, 0.1, float("nan")))
    # a given mean stiffness (it was "math domain error" and a NaN-to-integer error)
    stiffness = PairCurve(pair, *curve)
    for mean in (-1.0, 0.0, float("nan"), float("inf"), [8e8, 9e8]):
        with pytest.raises(gearjax.GearInputError, match="mean = .*finite number > 0"):
            DTEModel(stiffness, mean=mean)
    traced = jax.jit(lambda k: DTEModel(stiffness, mean=k).mean_stiffness)(8e8)
    assert float(traced) == 8e8


def test_sweep_axes_must_be_flat(pair, curve):
    from gearjax.sweep import sweep

    model = DTEModel(PairCurve(pair, *curve))
    for kwargs, name in (({"speed_rpm": [[1000.0, 2000.0]]}, "speed_rpm"),
                         ({"speed_rpm": [1000.0], "mu": [[0.0], [0.1]]}, "mu")):
        with pytest.raises(gearjax.GearInputError, match=f"{name} = .*shape .*flat list"):
            sweep(model, **kwargs, torque=[TORQUE], progress=False)


def test_a_torque_that_deflects_the_mesh_past_its_range_is_refused(pair, curve):
    """x_s = W / k_bar above MAX_DEFLECTION of the module: refused by name with the deflection,
    in the single-point solvers and the sweeps; just below it, and traced, not refused."""
    from gearjax.dynamics.model import MAX_DEFLECTION, check_load
    from gearjax.sweep import sweep

    model = DTEModel(PairCurve(pair, *curve))
    module = float(pair.module)
    assert 5e-4 < float(model.static_deflection(TORQUE)) / module < 5e-3  # (nominal: 0.2 %)
    # the torque at the limit, from the definition (W = T / r_b1)
    limit = MAX_DEFLECTION * module * float(model.mean_stiffness) * float(pair.base_radii[0])
    check_load(model, 0.999 * limit)
    with pytest.raises(gearjax.GearInputError, match=r"torque = .*deflects the mesh .*module"):
        check_load(model, 1.001 * limit)
    with pytest.raises(gearjax.GearInputError, match="torque"):
        periodic_response(model, Operating(rpm(3000.0), 1.001 * limit, 0.1, 0.05), 64)
    with pytest.raises(gearjax.GearInputError, match="torque"):
        sweep(model, [3000.0], [0.0], [0.05], [TORQUE, 1.001 * limit], progress=False)
    jax.jit(lambda t: check_load(model, t) or t)(2 * limit)  # (traced: not checked)


def test_two_dof_diffrax_matches_single_dof(pair, curve):
    from gearjax.dynamics import march_two_dof

    model = DTEModel(PairCurve(pair, *curve))
    op = Operating(rpm(10000.0), TORQUE, 0.1, 0.08)
    res = periodic_response(model, op, 64)
    two = march_two_dof(model, op, cycles=40, samples_per_cycle=64)
    last = np.asarray(two.dte[-65:-1])
    assert np.max(np.abs(last - np.asarray(res.dte))) < 1e-6 * np.ptp(res.dte)


def test_constant_profile_error_shifts_the_dte(pair, curve):
    # N_j = k_j (delta - e): a constant profile error e on every pair shifts delta by e
    e = 2e-6
    plain = DTEModel(PairCurve(pair, *curve))
    shifted = DTEModel(PairCurve(pair, *curve), profile_error=lambda u: jnp.full_like(u, e))
    op = Operating(rpm(6000.0), TORQUE, 0.1, 0.05)
    a, b = periodic_response(plain, op, 64), periodic_response(shifted, op, 64)
    np.testing.assert_allclose(np.asarray(b.dte), np.asarray(a.dte) + e, rtol=0,
                               atol=1e-9 * float(np.ptp(a.dte)) + 1e-15)


def test_forces_balance_and_spectrum(pair, curve):
    from gearjax.dynamics import pair_forces, spectrum

    model = DTEModel(PairCurve(pair, *curve))
    # quasi-static: sum_j (1 - mu sigma_j beta_j) N_j = W
    op = Operating(rpm(5.0), TORQUE, 0.1, 0.05)
    res = periodic_response(model, op, 128)
    f = pair_forces(model, op, res.phase, res.dte, res.dte_rate)
    t = model.slot_terms(jnp.asarray(res.phase))
    lhs = np.asarray(((1 - 0.1 * t["sigma_beta"]) * f["normal"]).sum(-1))
    jumps = np.array(model.jump_phases())
    far = np.min(np.abs(((np.asarray(res.phase)[:, None] - jumps) + 0.5) % 1 - 0.5), -1) > 0.02
    w = float(pair.transmitted_load(TORQUE))
    np.testing.assert_allclose(lhs[far], w, rtol=1e-4)
    np.testing.assert_allclose(np.asarray(f["friction"]),
                               0.1 * np.asarray(t["sigma"]) * np.asarray(f["normal"]))
    # the spectrum of a marched steady trace shows the mesh-order amplitudes
    op = Operating(rpm(6000.0), TORQUE, 0.1, 0.05)
    periodic = periodic_response(model, op, 64)
    marched = march(model, op, cycles=72, samples_per_cycle=64)
    steady = np.asarray(marched.dte[-64 * 32 - 1:-1])  # 32 whole cycles
    freq, amp = spectrum(steady, float(marched.time[1] - marched.time[0]), window="none")
    fm = float(pair.mesh_frequency(op.speed))
    orders = np.asarray(order_amplitudes(periodic.dte, 4))
    for n in (1, 2, 3):
        i = int(np.argmin(np.abs(freq - n * fm)))
        assert amp[i] == pytest.approx(orders[n - 1], rel=1e-5)
