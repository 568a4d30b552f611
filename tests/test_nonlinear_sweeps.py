"""The nonlinear mesh over speed: bistable run-up/coast-down, continuation through the fold,
the period-doubled orbit at the parametric resonance, a long march from rest."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from nonlinear_common import CYCLE as _CYCLE
from nonlinear_common import FIND as _FIND
from nonlinear_common import KBAR, PAIR, TORQUE, M
from nonlinear_common import orbit as _orbit
from reference_impact import reference_cycles

from gearjax.dynamics import DTEModel, Operating, periodic_response, rpm
from gearjax.dynamics import switching as sw
from gearjax.dynamics import switching_grid as sg
from gearjax.dynamics.contact import Contact, NonlinearModel, back_side_phase, params
from gearjax.stiffness import EqualSharing


@pytest.fixture(scope="module")
def ideal():
    return DTEModel(EqualSharing(PAIR, KBAR))


@pytest.fixture(scope="module")
def bistable(ideal):
    from gearjax.sweep_nonlinear import nonlinear_sweep

    speeds = [11000.0, 12000.0, 13000.0, 14000.0, 15000.0, 16000.0]
    return nonlinear_sweep(ideal, speeds, mu=(0.1,), torque=(TORQUE,), backlash=60e-6,
                           samples_per_cycle=M, progress=False, settle_cycles=150)


def test_the_speed_scan_is_made_ready_ahead_for_the_calls(ideal, monkeypatch):
    """The program the sweep compiles in a thread beside its linear states
    (``precompile``) is the one its chunks call: one key for all of them, so that nothing
    is traced or compiled twice."""
    import gearjax.stored as stored
    from gearjax.sweep_nonlinear import nonlinear_sweep

    keys = []
    real = stored._key

    def recorded(name, args):
        found = real(name, args)
        if "speed_scan.lines" in name:
            keys.append(None if found is None else found[0])
        return found

    monkeypatch.setattr(stored, "_key", recorded)
    speeds = [11000.0, 12000.0, 13000.0, 14000.0, 15000.0, 16000.0]  # (the fixture's programs)
    nonlinear_sweep(ideal, speeds, mu=(0.1,), torque=(TORQUE,), backlash=60e-6,
                    samples_per_cycle=M, progress=False, settle_cycles=150)
    assert len(keys) >= 3  # the thread's and two lines' calls
    assert len(set(keys)) == 1 and keys[0] is not None


def test_run_up_and_coast_down_differ_where_bistable(bistable):
    """Softening: the coast-down stays on the impacting branch far below the speed where the
    run-up leaves the no-impact branch; at 11000-12000 rpm both orbits are stable."""
    ds = bistable
    sel = ds.sel(mu=0.1, speed_rpm=[11000.0, 12000.0])
    up, down = sel["dte_ptp_m"].sel(direction="up"), sel["dte_ptp_m"].sel(direction="down")
    assert (sel["stable"] == 1).all()
    assert (sel["contact_loss"].sel(direction="up") == 0).all()  # the linear orbit
    assert (sel["contact_loss"].sel(direction="down") == 1).all()  # the impacting orbit
    assert (down > 2 * up).all()
    lin = sel["dte_ptp_linear_m"].sel(direction="up")
    assert np.allclose(up, lin, rtol=1e-9)
    assert set(ds["period"].values.ravel()) == {1}
    assert ds["dte_ptp_m"].attrs["units"] == "m"


def test_continuation_through_the_fold(ideal, bistable):
    """From the single-sided impact orbit at 14000 rpm toward lower speeds: the branch is the
    coast-down sweep's (same orbits at 11000-13000 rpm), stays stable down to a saddle-node fold
    near 9300 rpm, where a real multiplier leaves through +1, and turns back unstable."""
    from gearjax.dynamics.continuation import continue_branch

    nl, op, coef, p, found, samples, stats = _orbit(ideal, 60e-6, 14000.0, 0.1, 0.05)
    assert float(stats.back_contact) == 0 and float(stats.free_flight) > 0.3
    branch = continue_branch(ideal, nl.contact, op, 9000.0, found.orbit.x0,
                             samples_per_cycle=M, slowest_rpm=6000.0, max_points=80)
    assert branch.folds_rpm.size >= 1
    fold = branch.folds_rpm[0]
    assert 9000.0 < fold < 9600.0, branch.folds_rpm
    turn = int(np.argmax(np.diff(branch.speed_rpm) > 0))  # the first point past the fold
    assert branch.stable[:turn - 1].all()
    past = np.abs(branch.multipliers[turn + 2:turn + 6])
    assert (past.max(-1) > 1.5).all() and not branch.stable[turn + 2:turn + 6].any()
    stable_part = slice(0, turn)
    for speed in (11000.0, 12000.0, 13000.0):
        on_branch = np.interp(speed, branch.speed_rpm[stable_part][::-1],
                              branch.dte_ptp_m[stable_part][::-1])
        swept = float(bistable["dte_ptp_m"].sel(direction="down", mu=0.1, speed_rpm=speed))
        assert on_branch == pytest.approx(swept, rel=2e-3)


def test_period_doubled_orbit_at_the_parametric_resonance(ideal):
    """Mesh frequency near twice the natural frequency: the linear mesh is parametrically
    unstable, the nonlinear mesh settles on a stable period-2 sub-harmonic orbit, which the
    independent SciPy reference closes after two cycles (and not after one)."""
    backlash, speed, mu, zeta = 60e-6, 34000.0, 0.1, 0.04
    op = Operating(rpm(speed), TORQUE, mu, zeta)
    lin = periodic_response(ideal, op, M, allow_unstable=True)
    assert not bool(lin.stable)
    nl = NonlinearModel(ideal, Contact(backlash, back_side_phase(PAIR)))
    q = sg.substeps_for(nl, [rpm(6000.0)], [zeta], M)
    coef = sg.compiled_coefficients(nl, sg.make_switching_grid(nl, M, q))
    p = params(nl, op)
    found = _FIND(nl, coef, p, jnp.array([1.0, 0.0]), 600)
    orbit = found.orbit
    assert int(orbit.period) == 2 and bool(orbit.stable)
    assert np.max(np.abs(np.asarray(orbit.multipliers))) < 1
    xs = float(ideal.static_deflection(TORQUE))
    tc = float(ideal.pair.mesh_period(op.speed))
    x0 = np.asarray(orbit.x0)
    ref, end, _ = reference_cycles(PAIR, KBAR, TORQUE, backlash, speed, mu, zeta,
                                   (x0[0] * xs, x0[1] * xs / tc), cycles=2, samples_per_cycle=M)
    ptp = np.ptp(ref[:, 0])
    assert abs(end[0] - x0[0] * xs) < 1e-6 * ptp  # closes after two cycles
    assert abs(ref[M, 0] - x0[0] * xs) > 0.1 * ptp  # but not after one

    # a coast-down into the resonance: linear at 35500 rpm, marched onto the period-2 orbit at
    # 35000 rpm, and shot from there (period 2) at this speed, where it is the orbit above
    from gearjax.sweep_nonlinear import nonlinear_sweep

    ds = nonlinear_sweep(ideal, [speed, 35000.0, 35500.0], mu=(mu,), damping_ratio=(zeta,),
                         torque=(TORQUE,), backlash=backlash, samples_per_cycle=M,
                         progress=False, settle_cycles=300, direction="down").squeeze()
    assert list(ds["period"].values) == [2, 2, 1]
    assert list(ds["solution_method"].values) == [1, 2, 0]
    assert ds["stable"].all()
    pc = np.asarray(ds["poincare_dte_m"])[0, :2]
    assert min(abs(pc[0] - x0[0] * xs), abs(pc[1] - x0[0] * xs)) < 1e-6 * ptp
    one = _CYCLE(nl, coef, p, orbit.x0)
    assert abs(float(one[0][0]) * xs - ref[M, 0]) < 1e-6 * ptp


def test_long_march_from_rest_lands_on_the_shot_orbit(ideal):
    """400 mesh cycles marched from the static deflection at rest (the located-switch cycle
    map, no Newton) end on the orbit that shooting found from the linear steady state."""
    nl, op, coef, p, found, samples, stats = _orbit(ideal, 60e-6, 13300.0, 0.1, 0.05)
    advance = eqx.filter_jit(sw.advance)
    x = np.asarray(advance(nl, coef, p, jnp.array([1.0, 0.0]), 400))
    x0 = np.asarray(found.orbit.x0)
    scale = np.ptp(np.asarray(samples[:, 0]))
    assert np.max(np.abs(x - x0)) < 1e-6 * scale


_TWO_DEVICES = """
import sys, numpy as np, jax
jax.config.update("jax_enable_x64", True)
from gearjax.cli.cache import enable_compilation_cache
enable_compilation_cache()
assert len(jax.devices()) == 2, jax.devices()
sys.path.insert(0, sys.argv[2])
from nonlinear_common import KBAR, PAIR, TORQUE, M
from gearjax.dynamics import DTEModel
from gearjax.stiffness import EqualSharing
from gearjax.sweep_nonlinear import nonlinear_sweep
model = DTEModel(EqualSharing(PAIR, KBAR))
speeds = [11000.0, 12000.0, 13000.0, 14000.0, 15000.0, 16000.0]
kw = dict(torque=(TORQUE,), backlash=60e-6, samples_per_cycle=M, progress=False,
          settle_cycles=150)
both = nonlinear_sweep(model, speeds, mu=(0.1,), **kw)  # one line per device
up = nonlinear_sweep(model, speeds, mu=(0.0, 0.05, 0.1), direction="up", **kw)  # 3 on 2
np.savez(sys.argv[1], both=both["dte_m"].values, up=up["dte_m"].values.squeeze(),
         up_mu=up["mu"].values, period=both["period"].values)
"""


def test_lines_side_by_side_on_two_devices_match_one(bistable, tmp_path):
    """The lines of a sweep (direction, mu) run one per device: on two CPU devices, with the
    pairs padded when the lines are odd in number, every orbit is the one-device orbit."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, JAX_PLATFORMS="cpu", JAX_NUM_CPU_DEVICES="2")
    out = tmp_path / "two.npz"
    subprocess.run([sys.executable, "-c", _TWO_DEVICES, str(out), str(Path(__file__).parent)],
                   env=env, check=True, timeout=600)
    two = np.load(out)
    one = bistable["dte_m"].sel(mu=0.1).values
    np.testing.assert_allclose(two["both"].squeeze(), one, rtol=0, atol=1e-12 * np.ptp(one))
    assert list(two["up_mu"]) == [0.0, 0.05, 0.1]
    np.testing.assert_allclose(two["up"][2], one[0], rtol=0, atol=1e-12 * np.ptp(one))
    assert not np.allclose(two["up"][0], two["up"][2])  # the mu=0 line is a line of its own
