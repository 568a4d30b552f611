"""The nonlinear mesh: linear limit, an independent SciPy event-located reference (contact loss
and back-side impacts), the back-side friction sign from explicit vectors, free flight,
diffrax event marching, gradients, bistable run-up/coast-down, bad input."""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from nonlinear_common import KBAR, PAIR, TORQUE, M, eqx_replace
from nonlinear_common import orbit as _orbit
from reference_impact import reference_cycles

from gearjax.dynamics import DTEModel, Operating, periodic_response, rpm
from gearjax.dynamics import shooting as sh
from gearjax.dynamics import switching as sw
from gearjax.stiffness import EqualSharing


@pytest.fixture(scope="module")
def ideal():
    return DTEModel(EqualSharing(PAIR, KBAR))


@pytest.mark.parametrize("backlash, speed, expect_back", [
    (60e-6, 13300.0, False),  # single-sided impacts: free flight, no back contact
    (8e-6, 13300.0, True),    # small backlash: double-sided (back-side) impacts
])
def test_orbit_matches_scipy_event_reference(ideal, backlash, speed, expect_back):
    mu, zeta = 0.1, 0.05
    nl, op, coef, p, found, samples, stats = _orbit(ideal, backlash, speed, mu, zeta)
    assert int(found.orbit.period) == 1 and bool(found.orbit.stable)
    assert float(stats.free_flight) > 0.01
    assert (float(stats.back_contact) > 0) == expect_back
    assert int(stats.unresolved) == 0
    xs = float(ideal.static_deflection(TORQUE))
    tc = float(ideal.pair.mesh_period(op.speed))
    x0 = np.asarray(found.orbit.x0)
    ref, end, _ = reference_cycles(PAIR, KBAR, TORQUE, backlash, speed, mu, zeta,
                                   (x0[0] * xs, x0[1] * xs / tc), samples_per_cycle=M)
    ours = np.asarray(samples[:, 0]) * xs
    ptp = np.ptp(ours)
    assert np.max(np.abs(ref[:, 0] - ours)) < 1e-6 * ptp  # waveform
    assert abs(end[0] - x0[0] * xs) < 1e-6 * ptp  # the reference closes the orbit
    assert abs(np.ptp(ref[:, 0]) - ptp) < 1e-6 * ptp


_SHOOT_SAMPLED = eqx.filter_jit(sh.shoot_sampled)


@pytest.mark.parametrize("backlash", [60e-6, 8e-6])  # free flight; and back-side impacts
def test_newtons_last_pass_is_the_orbits_pass(ideal, backlash):
    """What the sweeps report of a period-1 orbit without a further pass over the cycle: the
    samples and counts of Newton's last evaluation (``shoot_sampled``) are the orbit's own,
    from a start 1 % off it."""
    nl, _, coef, p, found, samples, stats = _orbit(ideal, backlash, 13300.0, 0.1, 0.05)
    orbit, (seen, seen_stats) = _SHOOT_SAMPLED(nl, coef, p, found.orbit.x0 * 1.01)
    assert bool(orbit.converged) and int(orbit.period) == 1
    scale = 1 + float(jnp.max(jnp.abs(found.orbit.x0)))
    assert float(jnp.max(jnp.abs(orbit.x0 - found.orbit.x0))) < 1e-10 * scale
    ptp = float(jnp.ptp(samples[:, 0]))
    assert float(jnp.max(jnp.abs(seen - samples))) < 1e-9 * ptp
    assert abs(float(seen_stats.free_flight) - float(stats.free_flight)) < 1e-9
    assert abs(float(seen_stats.back_contact) - float(stats.back_contact)) < 1e-9
    assert int(seen_stats.switches) == int(stats.switches) > 0


# the model and the pass are inputs (not constants of the program): both backlashes share
# the programs
_PASS = eqx.filter_jit(lambda nl, pre, x: sw.cycle(nl, pre, pre.p, x))
_PASS_JAC = eqx.filter_jit(lambda nl, pre, x: jax.jacfwd(
    lambda y: sw.cycle_map(nl, pre, pre.p, y))(x))


@pytest.mark.parametrize("backlash", [60e-6, 8e-6])  # free flight; and back-side impacts
def test_whole_intervals_equal_the_substep_pass(ideal, backlash):
    """Intervals and groups taken in one composed step where no switch can occur give the pass
    that visits every substep (``whole=False``), to round-off, with the Jacobian (shooting's
    monodromy) too; and most of the cycle is taken whole."""
    nl, op, coef, p, found, samples, stats = _orbit(ideal, backlash, 13300.0, 0.1, 0.05)
    x0 = found.orbit.x0

    def run(whole):
        pre = sw.prepare(nl, coef, p, whole=whole)
        return _PASS(nl, pre, x0), np.asarray(_PASS_JAC(nl, pre, x0))

    (x1, s1, st1), j1 = run(True)
    (x2, s2, st2), j2 = run(False)
    scale = float(np.ptp(np.asarray(s2[:, 0])))
    assert float(st2.switches) >= 2  # the orbit does switch
    assert np.max(np.abs(np.asarray(s1) - np.asarray(s2))) < 1e-12 * scale
    assert np.max(np.abs(np.asarray(x1) - np.asarray(x2))) < 1e-12 * scale
    assert np.max(np.abs(j1 - j2)) < 1e-10 * (1 + np.max(np.abs(j2)))
    for a, b in zip(st1.__dict__.values(), st2.__dict__.values(), strict=True):
        assert float(a) == pytest.approx(float(b), abs=1e-12)


def test_linear_limit_equals_magnus(ideal):
    op = Operating(rpm(6000.0), TORQUE, 0.1, 0.05)
    lin = periodic_response(ideal, op, M)
    assert float(np.min(np.asarray(lin.dte))) > 0  # no contact loss here
    nl, op, coef, p, found, samples, stats = _orbit(ideal, 100e-6, 6000.0, 0.1, 0.05)
    xs = float(ideal.static_deflection(TORQUE))
    err = np.max(np.abs(np.asarray(samples[:, 0]) * xs - np.asarray(lin.dte)))
    assert err < 1e-8 * np.ptp(np.asarray(lin.dte))
    assert float(stats.free_flight) == 0 and float(stats.switches) == 0
    lam = np.sort(np.abs(np.asarray(found.orbit.multipliers)))
    assert lam == pytest.approx(np.sort(np.abs(np.asarray(lin.multipliers))), rel=1e-6)


def test_free_flight_is_a_parabola(ideal):
    """No mesh force in free flight: xi'' = r^2 exactly (W / m_e over x_s, in cycles)."""
    nl, op, coef, p, found, samples, stats = _orbit(ideal, 60e-6, 13300.0, 0.1, 0.05)
    xi = np.asarray(samples[:, 0])
    free = (xi < -1e-3) & (xi > -float(p.b_hat) + 1e-3)
    inner = free[:-2] & free[1:-1] & free[2:]
    assert inner.sum() >= 3
    second = (xi[2:] - 2 * xi[1:-1] + xi[:-2])[inner] * M**2
    assert second == pytest.approx(float(p.r) ** 2, rel=1e-6)


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def test_back_side_friction_sign_from_vectors():
    """Back-side contact on the mirrored line of action, with explicit 2-D vectors: contact
    point, surface velocities, normal and friction forces, torques by cross products. The
    pinion torque must be -r_b1 N' - mu sigma' N' x_1 (N' < 0), as the model uses."""
    pair = PAIR
    rb1, rb2 = (float(r) for r in pair.base_radii)
    a = float(pair.center_distance)
    phi = float(pair.operating_pressure_angle)
    t12 = float(pair.line_of_action_length)
    s_p = float(pair.s_P)
    w1 = 1.0
    w2 = w1 * rb1 / rb2
    o2 = np.array([a, 0.0])
    n_b = np.array([math.sin(phi), -math.cos(phi)])  # mirrored line of action
    t1b = rb1 * np.array([math.cos(phi), math.sin(phi)])  # its tangent point on the pinion
    assert abs(t1b @ n_b) < 1e-12 and abs(np.linalg.norm(t1b) - rb1) < 1e-12
    mu, n_mag = 0.1, 1000.0
    for s in (0.3 * t12, 0.7 * t12):
        c = t1b + s * n_b
        v1 = w1 * np.array([-c[1], c[0]])  # pinion turns counter-clockwise
        v2 = -w2 * np.array([-(c - o2)[1], (c - o2)[0]])  # gear clockwise
        slide = v1 - v2
        slide -= (slide @ n_b) * n_b
        f_normal = -n_mag * n_b  # the gear pushes the pinion's back flank
        f_fric = -mu * n_mag * slide / np.linalg.norm(slide)
        torque = _cross(c, f_normal + f_fric)
        sigma = math.copysign(1.0, s_p - s)
        n_signed = -n_mag  # N' < 0 on the back side
        model = -rb1 * n_signed - mu * sigma * n_signed * s
        assert torque == pytest.approx(model, rel=1e-9)
        torque2 = _cross(c - o2, -(f_normal + f_fric))  # on the gear (its running sense: -z)
        model2 = rb2 * n_signed + mu * sigma * n_signed * (t12 - s)
        assert -torque2 == pytest.approx(model2, rel=1e-9)


def test_diffrax_event_march_follows_the_orbit(ideal):
    """The batched diffrax event march (two operating points in one vmapped, sharded solve):
    started on the shot orbit it stays on it, and the other point differs."""
    from gearjax.dynamics.impact_march import march_nonlinear_batch

    nl, op, coef, p, found, samples, stats = _orbit(ideal, 60e-6, 13300.0, 0.1, 0.05)
    xs = float(ideal.static_deflection(TORQUE))
    tc = float(ideal.pair.mesh_period(op.speed))
    x0 = np.asarray(found.orbit.x0)
    ops = Operating(rpm(jnp.array([13300.0, 12000.0])), TORQUE, 0.1, 0.05)
    _, dte, _, ok = march_nonlinear_batch(nl, ops, cycles=2, samples_per_cycle=M,
                                          initial_state=(x0[0] * xs, x0[1] * xs / tc))
    assert bool(ok.all())
    ours = np.asarray(samples[:, 0]) * xs
    d = np.asarray(dte)
    for c in range(2):
        assert np.max(np.abs(d[0, c * M:(c + 1) * M] - ours)) < 1e-6 * np.ptp(ours)
    assert np.max(np.abs(d[1, M:2 * M] - ours)) > 0.01 * np.ptp(ours)


def test_event_march_off_the_orbit_at_large_amplitude(ideal, monkeypatch):
    """Started 5 % off the orbit near resonance (contact loss on every cycle, the deflection up
    to about 100 static deflections), the event march runs through and follows the SciPy event
    reference. With the root find's old tolerance (its switching function below 1e-13, under
    the round-off of one read from the dense output at that amplitude) it failed after 17
    segments: the march now says why."""
    from gearjax.dynamics import impact_march
    from gearjax.dynamics.contact import Contact, NonlinearModel, back_side_phase, params
    from gearjax.dynamics.impact_march import march_nonlinear, march_segments, time_grid
    from gearjax.dynamics.nonlinear import nonlinear_response

    speed = 13642.857142857143
    contact = Contact(60e-6, back_side_phase(PAIR))
    op = Operating(rpm(speed), TORQUE, 0.1, 0.05)
    one = nonlinear_response(ideal, contact, op, M)  # (the impacting orbit)
    xs = float(ideal.static_deflection(TORQUE))
    start = (1.05 * float(one.dte[0]), float(one.dte_rate[0]))
    res = march_nonlinear(NonlinearModel(ideal, contact), op, cycles=8, samples_per_cycle=M,
                          initial_state=start)
    ours = np.asarray(res.dte)
    assert np.max(ours) > 50 * xs and np.min(ours) < 0  # large, and the teeth separate
    ref, _, _ = reference_cycles(PAIR, KBAR, TORQUE, 60e-6, speed, 0.1, 0.05, start,
                                 cycles=8, samples_per_cycle=M)
    assert np.max(np.abs(ref[:, 0] - ours[:8 * M])) < 1e-7 * np.ptp(ours)

    # the old tolerance (a plain jit: the stored program's key does not see the constant)
    monkeypatch.setattr(impact_march, "ROOT_ATOL", 1e-13)
    nl = NonlinearModel(ideal, contact)
    ts, jump_ts = time_grid(nl, 8, M)
    y0 = jnp.array([start[0] / xs, start[1] * float(PAIR.mesh_period(op.speed)) / xs])
    _, segments, ok, why = eqx.filter_jit(march_segments)(
        nl, params(nl, op), y0, jnp.asarray(ts), jnp.asarray(jump_ts), window=M + 1)
    assert not bool(ok) and int(segments) < 8 * 4
    assert impact_march.FAILURES[int(why)] == "the root find of a contact switch did not converge"


def test_declared_jumps_are_where_the_field_jumps(ideal):
    """The nonlinear model declares the drive side's jump phases exactly, not rounded: rounded
    to 14 decimals, the pitch point was declared 2.6e-15 before the friction reversal, the
    first step after it straddled the reversal, and without impact_march.DT_MIN the 100 rpm
    event march stalled there. Phases within round-off of each other are one."""
    from gearjax.dynamics.contact import Contact, NonlinearModel, back_side_phase

    nl = NonlinearModel(ideal, Contact(60e-6, back_side_phase(PAIR)))
    jumps = nl.jump_phases()
    assert float(PAIR.pitch_point_roll) % 1.0 in jumps
    assert all(p in jumps for p in ideal.jump_phases())
    assert all(0 <= p < 1 for p in jumps) and np.min(np.diff(jumps)) > 1e-14


def test_the_event_march_holds_no_host_callback(ideal):
    """No host callback in the march's program (diffrax's check of SaveAt(ts=...) from a
    traced start was one), so the compilation cache and the program store keep it."""
    from gearjax.dynamics.contact import params
    from gearjax.dynamics.impact_march import march_segments, time_grid

    nl, op, *_ = _orbit(ideal, 60e-6, 13300.0, 0.1, 0.05)
    ts, jump_ts = time_grid(nl, 2, M)
    text = eqx.filter_jit(march_segments).lower(
        nl, params(nl, op), jnp.array([1.0, 0.0]), jnp.asarray(ts), jnp.asarray(jump_ts),
        window=M + 1).as_text()
    assert "while" in text and "callback" not in text


def test_orbit_gradients_match_finite_differences(ideal):
    nl, op, coef, p, found, samples, stats = _orbit(ideal, 60e-6, 13300.0, 0.1, 0.05)
    x_start = found.orbit.x0

    def ptp(mu, b_hat):
        q = eqx_replace(p, mu, b_hat)
        o = sh.shoot(nl, coef, q, x_start)
        _, s, _ = sw.cycle(nl, coef, q, o.x0)
        return jnp.max(s[:, 0]) - jnp.min(s[:, 0])

    # one compiled program (a forward-mode pass) gives the values and both derivatives
    jvp = jax.jit(lambda args, tangents: jax.jvp(ptp, args, tangents))
    base = (p.mu, p.b_hat)
    unit = [tuple(jnp.asarray(float(i == j), jnp.asarray(b).dtype) for j, b in enumerate(base))
            for i in range(2)]
    for i, h in enumerate((1e-5, 1e-4)):
        g = jvp(base, unit[i])[1]
        up = jvp(tuple(b + h * u for b, u in zip(base, unit[i], strict=True)), unit[i])[0]
        down = jvp(tuple(b - h * u for b, u in zip(base, unit[i], strict=True)), unit[i])[0]
        fd = (up - down) / (2 * h)
        assert float(g) == pytest.approx(float(fd), rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("args, key", [
    (["--backlash", "-1 mm"], "--backlash"),
    (["--backlash", "3 s"], "--backlash"),
    (["--back-side-phase", "1.5"], "--back-side-phase"),
    (["--back-side-phase", "x"], "--back-side-phase"),
    (["--start-dte", "1 um"], "--start-dte"),
])
def test_bad_nonlinear_input(tmp_path, args, key):
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "gearjax.cli", "simulate", "--preset", "nasa-art",
           "--speed-rpm", "13300", "--out", str(tmp_path / "x.csv"), *args]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in result.stderr
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("budget", [0, -3, 2.5, True, "200"])
def test_settle_budget_is_a_whole_number(ideal, budget):
    """The settling budget of the orbit search (an input of its program, so a new budget
    compiles nothing) is refused by name unless it is a whole number >= 1."""
    from gearjax.dynamics.contact import Contact, back_side_phase
    from gearjax.dynamics.nonlinear import nonlinear_response
    from gearjax.errors import GearInputError
    from gearjax.sweep_nonlinear import nonlinear_sweep

    op = Operating(rpm(13300.0), TORQUE, 0.1, 0.05)
    with pytest.raises(GearInputError, match="settle_cycles.*whole number >= 1"):
        nonlinear_response(ideal, Contact(60e-6, back_side_phase(PAIR)), op, M,
                           settle_cycles=budget)
    with pytest.raises(GearInputError, match="settle_cycles.*whole number >= 1"):
        nonlinear_sweep(ideal, [13300.0], mu=(0.1,), torque=(TORQUE,), backlash=60e-6,
                        samples_per_cycle=M, progress=False, settle_cycles=budget)


def test_concrete_post_processing_in_numpy_traced_in_jax():
    """On concrete inputs (the CLI's single point) the mesh forces, the sampled friction loss
    and the linear periodic response run in NumPy (no small XLA program per operation);
    traced, the same code gives JAX arrays, equal to rounding."""
    from gearjax.dynamics.contact import Contact, NonlinearModel, back_side_phase, mesh_force
    from gearjax.dynamics.efficiency import sampled_power_loss

    model = DTEModel(EqualSharing(PAIR, KBAR))
    nl = NonlinearModel(model, Contact(60e-6, back_side_phase(PAIR)))
    op = Operating(rpm(6000.0), TORQUE, 0.1, 0.05)
    tau = np.arange(64) / 64
    xs = float(model.static_deflection(TORQUE))
    dte = xs * (1 + 1.5 * np.sin(2 * np.pi * tau))  # unloads (and hits the back) somewhere
    rate = np.gradient(dte) * 64 / float(model.pair.mesh_period(op.speed))
    assert isinstance(model.slot_terms(tau)["k"], np.ndarray)  # concrete: NumPy terms
    traced_k = jax.jit(lambda t: model.slot_terms(t)["k"])(tau)
    assert isinstance(traced_k, jax.Array)
    np.testing.assert_allclose(model.slot_terms(tau)["k"], traced_k, rtol=1e-14)
    drive, back = mesh_force(nl, op, tau, dte, rate)
    assert isinstance(drive, np.ndarray) and isinstance(back, np.ndarray)
    assert (drive == 0).any() and (drive > 0).any()
    t_drive, t_back = jax.jit(lambda *a: mesh_force(nl, op, *a))(tau, dte, rate)
    assert isinstance(t_drive, jax.Array)
    np.testing.assert_allclose(drive, t_drive, rtol=1e-14, atol=1e-9)
    np.testing.assert_allclose(back, t_back, rtol=1e-14, atol=1e-9)
    loss = sampled_power_loss(model, op, tau, drive)
    assert loss > 0 and loss == pytest.approx(sampled_power_loss(
        model, op, jnp.asarray(tau), jnp.asarray(drive)), rel=1e-14)
    from gearjax.dynamics.periodic import _solve_jit, coefficients_jit, to_physical
    from gearjax.dynamics.substeps import make_grid

    lin = periodic_response(model, op, M)
    assert isinstance(lin.dte, np.ndarray)
    grid = make_grid(model, op.speed, M, None, op.mu, op.zeta)
    ss = _solve_jit(model, op, coefficients_jit(model, grid))
    traced = jax.jit(lambda s: to_physical(model, op, grid, s).dte)(ss)
    assert isinstance(traced, jax.Array)
    np.testing.assert_allclose(lin.dte, traced, rtol=1e-14)
