"""Identification of mu and zeta from noisy synthetic DTE traces with unknown phase."""

import json
import warnings

import jax.numpy as jnp
import numpy as np
import pytest

import gearjax
from gearjax.cli import main
from gearjax.dynamics import DTEModel, Operating, periodic_response, rpm, sample_steady_state
from gearjax.errors import GearInputError
from gearjax.fit import (
    IdentifiabilityWarning,
    Trace,
    _jacobian,
    _Problem,
    check_trace,
    fit,
    load_trace_csv,
)
from gearjax.stiffness.factory import build_stiffness
from gearjax.study import paper_mean_stiffness

MU, ZETA = 0.08, 0.04
SPEEDS = (3000.0, 5500.0)


@pytest.fixture(scope="module")
def setup():
    pf = gearjax.load_preset("nasa-art")
    model = DTEModel(build_stiffness(pf, "ltca", mean=paper_mean_stiffness()))
    clean = []
    for k, sp in enumerate(SPEEDS):
        op = Operating(rpm(sp), pf.input_torque, MU, ZETA)
        res = periodic_response(model, op, 1024)  # finer than the fit's grid
        tc = float(model.pair.mesh_period(op.speed))
        t = np.sort(np.random.default_rng(k).uniform(0, 12 * tc, 480))  # non-uniform times
        d = np.asarray(sample_steady_state(res, t, tc, 0.37 * (k + 1)))
        clean.append((t, d + 4e-6, float(op.speed)))
    return pf, model, clean


def _noisy(pf, clean, seed, level=0.02):
    rng = np.random.default_rng(100 + seed)
    return [Trace(t, d + rng.normal(0, level * np.ptp(d), d.size), sp, pf.input_torque)
            for t, d, sp in clean]


def test_recovers_known_parameters_from_far_start(setup):
    pf, model, clean = setup
    res = fit(model, _noisy(pf, clean, 0), ("mu", "damping_ratio"), mu=0.3, damping_ratio=0.2)
    assert res.converged
    for name, truth in (("mu", MU), ("damping_ratio", ZETA)):
        # one noisy draw: the truth lies within 3 standard errors (the 2-SE coverage over
        # repeated draws is checked in the Monte-Carlo test below)
        assert abs(res.estimates[name] - truth) < 3 * res.std_errors[name], name
        assert res.std_errors[name] < 0.05 * truth
    assert res.rms_residual_m == pytest.approx(
        0.02 * np.mean([np.ptp(d) for _, d, _ in clean]), rel=0.3)


def test_standard_errors_match_monte_carlo_scatter(setup):
    pf, model, clean = setup
    est, se = [], []
    for seed in range(1, 9):
        res = fit(model, _noisy(pf, clean, seed), ("mu", "damping_ratio"), mu=0.1,
                  damping_ratio=0.05)
        assert res.converged
        est.append([res.estimates["mu"], res.estimates["damping_ratio"]])
        se.append([res.std_errors["mu"], res.std_errors["damping_ratio"]])
    est_a, se_a = np.asarray(est), np.asarray(se)
    within = np.abs(est_a - [MU, ZETA]) < 2 * se_a
    assert within.sum(0).min() >= 6  # about 95 % of draws within 2 SE: at least 6 of 8
    scatter = np.std(est, axis=0, ddof=1)
    ratio = scatter / np.mean(se, axis=0)
    # 8 fits: the sample standard deviation itself is uncertain by about 25 %
    assert np.all((ratio > 0.5) & (ratio < 1.7)), ratio
    assert np.all(np.abs(np.mean(est, axis=0) - [MU, ZETA]) < 3 * np.mean(se, axis=0) / np.sqrt(8))


def test_jacobian_against_finite_differences(setup):
    pf, model, clean = setup
    traces = _noisy(pf, clean, 0)
    res = fit(model, traces, ("mu", "damping_ratio"), mu=MU, damping_ratio=ZETA)
    from gearjax.dynamics.substeps import make_grid

    grid = make_grid(model, np.array(SPEEDS) * np.pi / 30, 256)
    prob = _Problem(base=model.stiffness, base_mean=model.mean_stiffness, grid=grid,
                    speeds=jnp.asarray([c[2] for c in clean]),
                    torques=jnp.full(2, pf.input_torque),
                    periods=jnp.asarray([float(model.pair.mesh_period(c[2])) for c in clean]),
                    times=tuple(jnp.asarray(tr.time_s) for tr in traces),
                    data=tuple(jnp.asarray(tr.dte_m) for tr in traces),
                    start=jnp.asarray([MU, ZETA, 1.0]), scale_d=jnp.asarray(1e-5),
                    weights=jnp.ones(2), fit_idx=(0, 1), elastic_only=False,
                    profile_error=None)
    p = jnp.asarray([res.estimates["mu"], res.estimates["damping_ratio"], 1.0])
    ph, off = jnp.asarray(res.phases), jnp.asarray(res.offsets_m)
    r0, jac = _jacobian(prob, p, ph, off)
    for i, h in enumerate((1e-6, 1e-6)):
        dp = jnp.zeros(3).at[i].set(h)
        fd = (prob.residuals(p + dp, ph, off) - prob.residuals(p - dp, ph, off)) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd, rtol=1e-4, atol=1e-6 * float(jnp.abs(fd).max()))


def test_unidentifiable_parameter_warns(setup):
    """Noise far above the friction and damping signatures: neither is determined."""
    pf, model, clean = setup
    t, d, sp = clean[0]
    noisy = d + np.random.default_rng(3).normal(0, 3 * np.ptp(d), d.size)
    with pytest.warns(IdentifiabilityWarning, match="not identifiable"):
        res = fit(model, [Trace(t, noisy, sp, pf.input_torque)], ("mu", "damping_ratio"),
                  mu=0.1, damping_ratio=0.05)
    assert res.warnings


@pytest.mark.parametrize("t, d, words", [
    (np.linspace(0, 1, 100), np.full(100, np.nan), "not a finite number"),
    (np.linspace(0, 1, 10), np.linspace(0, 1e-6, 10), "at least 16"),
    (np.r_[np.linspace(0, 1, 50), 0.5], np.linspace(0, 1e-6, 51), "does not increase"),
    (np.linspace(0, 1, 100), np.sin(np.linspace(0, 10, 100)) * 12.0, "metres"),
])
def test_bad_traces(t, d, words):
    with pytest.raises(GearInputError, match=words):
        check_trace(t, d)


def test_trace_too_short_for_a_cycle(setup):
    pf, model, clean = setup
    t, d, sp = clean[0]
    keep = t < 0.5 * float(model.pair.mesh_period(sp))
    with pytest.raises(GearInputError, match="mesh cycle"):
        fit(model, [Trace(t[keep], d[keep], sp, pf.input_torque)])


def test_trace_csv_columns(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("t,dte\n0,1\n")
    with pytest.raises(GearInputError, match="time_s and dte_m"):
        load_trace_csv(path)
    # what spreadsheets and `gearjax simulate --out` write reads: BOM, CRLF, blank lines and
    # extra columns (only time_s and dte_m are used)
    rows = "\r\n".join(f"{k * 1e-5:.6g},{k},{1e-6 * np.sin(k / 3):.9g}" for k in range(40))
    path.write_bytes(("\ufefftime_s,phase,dte_m\r\n\r\n" + rows + "\r\n\r\n").encode())
    t, d = load_trace_csv(path)
    assert t.size == 40 and abs(d[3] - 1e-6 * np.sin(1.0)) < 1e-15


def test_fit_cli(setup, tmp_path, capsys):
    pf, model, clean = setup
    t, d, sp = clean[0]
    d = d + np.random.default_rng(9).normal(0, 0.01 * np.ptp(d), d.size)
    path = tmp_path / "trace.csv"
    np.savetxt(path, np.column_stack([t, d]), delimiter=",", header="time_s,dte_m",
               comments="", fmt="%.15g")
    plot = tmp_path / "fit.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        assert main(["fit", "--trace", str(path), "--preset", "nasa-art", "--speed-rpm",
                     str(SPEEDS[0]), "--torque", "2000 lbf*in", "--mean-stiffness",
                     "4.56e6 lbf/in", "--mu0", "0.2", "--damping-ratio", "0.1", "--json",
                     "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("mu", "mu_std", "damping_ratio", "damping_ratio_std", "converged",
                "rms_residual_m"):
        assert key in out
    assert out["converged"] and abs(out["mu"] - MU) < 3 * out["mu_std"]
    assert plot.stat().st_size > 10_000


def test_huber_fit_of_noise_free_traces(setup):
    """Noise-free traces: the noise level a least-squares pass leaves is the solver's (below
    NOISE_FLOOR), where the relative-gradient test cannot be met in double precision; the
    Huber pass must still stay at the truth and say it has converged."""
    pf, model, clean = setup
    traces = [Trace(t, d, sp, pf.input_torque) for t, d, sp in clean]
    res = fit(model, traces, ("mu", "damping_ratio"), mu=1.02 * MU, damping_ratio=1.02 * ZETA,
              loss="huber")
    assert res.converged, res.reason
    assert res.estimates["mu"] == pytest.approx(MU, rel=1e-5)
    assert res.estimates["damping_ratio"] == pytest.approx(ZETA, rel=1e-5)


def test_trace_from_xarray():
    import xarray as xr

    from gearjax.fit import trace_from_dataarray

    t = np.linspace(0, 1e-2, 200)
    da = xr.DataArray(1e-5 * np.sin(2 * np.pi * 400 * t), coords={"time_s": t},
                      dims="time_s", name="dte", attrs={"units": "m"})
    tt, dd = trace_from_dataarray(da)
    np.testing.assert_array_equal(tt, t)
    with pytest.raises(GearInputError, match="metres"):
        trace_from_dataarray(da.assign_attrs(units="um"))


def test_robust_fit_with_outliers(setup):
    """Traces with 5 % outliers (spikes of half the peak-to-peak, as dropouts and encoder
    glitches give): least squares is pulled off the truth, the Huber loss (optax L-BFGS) is
    not; on clean traces L-BFGS on the least-squares objective lands where LM does."""
    pf, model, clean = setup
    rng = np.random.default_rng(5)
    traces = _noisy(pf, clean, 3)
    for tr in traces:
        k = rng.choice(tr.dte_m.size, tr.dte_m.size // 20, replace=False)
        tr.dte_m[k] += rng.choice([-1.0, 1.0], k.size) * 0.5 * np.ptp(tr.dte_m)
    names = ("mu", "damping_ratio")
    l2 = fit(model, traces, names, mu=0.3, damping_ratio=0.2)
    hub = fit(model, traces, names, mu=0.3, damping_ratio=0.2, loss="huber")
    assert hub.converged and hub.optimizer == "lbfgs" and hub.loss == "huber"
    off = {"l2": 0.0, "huber": 0.0}  # summed relative errors of both parameters
    for name, truth in (("mu", MU), ("damping_ratio", ZETA)):
        err_l2 = abs(l2.estimates[name] - truth)
        err_hub = abs(hub.estimates[name] - truth)
        assert err_hub < 0.05 * truth and err_hub < 3 * hub.std_errors[name], name
        assert hub.std_errors[name] < l2.std_errors[name], name
        off["l2"] += err_l2 / truth
        off["huber"] += err_hub / truth
    assert off["huber"] < off["l2"], off
    clean_traces = _noisy(pf, clean, 4)
    lm = fit(model, clean_traces, names, mu=0.3, damping_ratio=0.2)
    lb = fit(model, clean_traces, names, mu=0.3, damping_ratio=0.2, optimizer="lbfgs")
    assert lb.converged
    for name in names:
        assert lb.estimates[name] == pytest.approx(lm.estimates[name], rel=1e-5)
        assert lb.std_errors[name] == pytest.approx(lm.std_errors[name], rel=1e-3)


@pytest.mark.parametrize("kwargs, words", [
    ({"loss": "cauchy"}, ["loss", "cauchy", "huber"]),
    ({"optimizer": "sgd"}, ["optimizer", "sgd", "lbfgs"]),
    ({"loss": "huber", "optimizer": "lm"}, ["optimizer", "least squares"]),
    ({"max_steps": 0}, ["max_steps", ">= 1"]),
])
def test_bad_fit_options(setup, kwargs, words):
    pf, model, clean = setup
    with pytest.raises(GearInputError) as err:
        fit(model, _noisy(pf, clean, 0), **kwargs)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_a_trace_at_a_torque_past_the_models_range_is_refused(setup):
    """The traces' torque is checked as the solvers check it (gearjax.dynamics.model.
    check_load): 1e6 N m deflects NASA-ART's mesh by metres."""
    pf, model, clean = setup
    traces = _noisy(pf, clean, 0)
    traces[-1] = Trace(traces[-1].time_s, traces[-1].dte_m, traces[-1].speed, 1e6)
    with pytest.raises(GearInputError, match=r"torque = 1000000.0: deflects the mesh"):
        fit(model, traces)


def test_fit_cli_robust_options(setup, tmp_path, capsys):
    pf, model, clean = setup
    t, d, sp = clean[0]
    path = tmp_path / "trace.csv"
    np.savetxt(path, np.column_stack([t, d]), delimiter=",", header="time_s,dte_m",
               comments="", fmt="%.15g")
    base = ["fit", "--trace", str(path), "--preset", "nasa-art", "--speed-rpm", str(SPEEDS[0])]
    assert main([*base, "--loss", "huber", "--optimizer", "lm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--optimizer" in err[0] and "huber" in err[0]
    with pytest.raises(SystemExit) as ex:
        main([*base, "--loss", "cauchy"])
    assert ex.value.code == 2
    assert "--loss" in capsys.readouterr().err


def test_per_trace_friction_from_an_independent_model():
    """Three speeds, each with its own mu, one damping ratio: traces from the independent
    SciPy two-DOF integration (tests/helpers.py), 1 % noise, unknown phases and offsets.
    mu_per_trace within 5 %, the shared zeta within 10 %, the truth inside 3 standard errors."""
    from helpers import two_dof_reference

    from gearjax.stiffness import PairCurve, PotentialEnergy

    pf = gearjax.load_preset("nasa-art")
    pair = pf.pair
    u = np.linspace(0, float(pair.contact_ratio), 41)
    curve = (u, np.asarray(PotentialEnergy(pair).curve(u)))
    model = DTEModel(PairCurve(pair, *curve))
    truth_mu, zeta, torque = (0.05, 0.08, 0.11), 0.05, 225.97
    rng = np.random.default_rng(7)
    traces = []
    for k, (sp, mu) in enumerate(zip((3000.0, 6000.0, 9000.0), truth_mu, strict=True)):
        speed = float(rpm(sp))
        # (25 cycles: at 9000 rpm 45 natural periods, the start transient down to 1e-6)
        d = two_dof_reference(pair, curve, speed, torque, mu, zeta, cycles=25, samples=96)
        tc = float(pair.mesh_period(speed))
        shift = int(rng.integers(96))
        d = np.roll(np.tile(d, 3), shift) + 3e-6 * (k - 1)
        d = d + rng.normal(0, 0.01 * np.ptp(d), d.size)
        traces.append(Trace(np.arange(d.size) * tc / 96, d, speed, torque, name=f"{sp:g} rpm"))
    res = fit(model, traces, ("mu_per_trace", "damping_ratio"), mu=0.07, damping_ratio=0.03,
              samples_per_cycle=96)
    assert res.converged, res.reason
    assert res.fitted == ("mu_per_trace", "damping_ratio")
    for est, se, mu in zip(res.mu_per_trace, res.mu_per_trace_std, truth_mu, strict=True):
        assert abs(est / mu - 1) < 0.05 and abs(est - mu) < 3 * se, (est, se, mu)
    z, zs = res.estimates["damping_ratio"], res.std_errors["damping_ratio"]
    assert abs(z / zeta - 1) < 0.1 and abs(z - zeta) < 3 * zs, (z, zs)
    d = res.as_dict()
    assert len(d["mu_per_trace"]) == 3 and "mu" not in d
    with pytest.raises(GearInputError, match="not both"):
        fit(model, traces, ("mu", "mu_per_trace"))
