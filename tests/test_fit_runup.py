"""Identification from run-up order amplitudes: recovery from noisy sweep data, the CSV
reader's refusals and the CLI."""

import json

import numpy as np
import pytest

import gearjax
from gearjax.cli import main
from gearjax.dynamics import DTEModel
from gearjax.errors import GearInputError
from gearjax.fit_runup import check_runup, fit_runup, load_runup_csv
from gearjax.stiffness.factory import build_stiffness
from gearjax.sweep import sweep

MU, ZETA = 0.08, 0.05


@pytest.fixture(scope="module")
def data():
    """50 speeds x orders 1-5 of the sweep (256 samples per cycle, finer than the fit's 64),
    with 5 % log-normal noise."""
    pf = gearjax.load_preset("nasa-art")
    model = DTEModel(build_stiffness(pf, "ideal"))
    speeds = np.linspace(2000, 14000, 50)
    ds = sweep(model, speeds, mu=[MU], damping_ratio=[ZETA], torque=[pf.input_torque],
               progress=False)
    amp = ds.order_amplitude_m.sel(order=slice(1, 5)).values.squeeze()
    rng = np.random.default_rng(3)
    noisy = amp * np.exp(rng.normal(0, 0.05, amp.shape))
    return pf, model, speeds, noisy


def test_runup_recovers_mu_and_damping(data):
    pf, model, speeds, amp = data
    ru = check_runup(np.repeat(speeds, 5), np.tile(np.arange(1, 6), speeds.size), amp.ravel(),
                     pf.input_torque)
    res = fit_runup(model, ru, ("mu", "damping_ratio"), mu=0.04, damping_ratio=0.03)
    assert res.converged, res.reason
    for name, truth in (("mu", MU), ("damping_ratio", ZETA)):
        est, se = res.estimates[name], res.std_errors[name]
        assert abs(est / truth - 1) < 0.1 and abs(est - truth) < 3 * se, (name, est, se)
    assert res.rms_log_residual == pytest.approx(0.05, rel=0.2)  # the noise put in
    assert res.optimizer == "lm"  # the default for least squares, as for traces
    bfgs = fit_runup(model, ru, ("mu", "damping_ratio"), mu=0.04, damping_ratio=0.03,
                     optimizer="lbfgs")
    assert abs(bfgs.estimates["mu"] / res.estimates["mu"] - 1) < 1e-6


def test_a_runup_at_a_torque_past_the_models_range_is_refused(data):
    pf, model, speeds, amp = data
    ru = check_runup(np.repeat(speeds, 5), np.tile(np.arange(1, 6), speeds.size), amp.ravel(),
                     1e6)
    with pytest.raises(GearInputError, match=r"torque = 1000000.0: deflects the mesh"):
        fit_runup(model, ru)


def test_runup_csv_and_cli(data, tmp_path, capsys):
    pf, model, speeds, amp = data
    path = tmp_path / "runup.csv"
    rows = [f"{s:g},{o + 1},{amp[i, o]:.8e}" for i, s in enumerate(speeds) for o in range(5)]
    path.write_text("speed_rpm,order,amplitude_m,comment\n"
                    + "\n".join(r + ",x" for r in rows) + "\n")
    ru = load_runup_csv(path, pf.input_torque)
    assert ru.order.size == 250 and ru.order.dtype.kind == "i"
    assert main(["fit", "--preset", "nasa-art", "--runup", str(path), "--stiffness", "ideal",
                 "--json", "--plot", str(tmp_path / "ru.png")]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert "run-up fit:" in captured.err and "evaluations" in captured.err  # progress line
    assert abs(out["mu"] / MU - 1) < 0.1 and abs(out["damping_ratio"] / ZETA - 1) < 0.1
    assert out["phases"] == [] and "rms_log_residual" in out and (tmp_path / "ru.png").exists()
    bad = tmp_path / "bad.csv"
    for text, key in (("speed_rpm,order\n1000,1\n", "columns"),
                      ("speed_rpm,order,amplitude_m\n1000,1,1e-6\n2000,1,0\n3000,1,1e-6\n",
                       "amplitude_m"),
                      ("speed_rpm,order,amplitude_m\n1000,1.5,1e-6\n2000,1,1e-6\n3000,1,1e-6\n",
                       "order"),
                      ("speed_rpm,order,amplitude_m\n1000,1,1e-6\n1000,1,2e-6\n3000,1,1e-6\n",
                       "once")):
        bad.write_text(text)
        with pytest.raises(GearInputError, match=key):
            load_runup_csv(bad, 200.0)
    for extra, key in ((["--trace", str(path)], "--trace"),
                       (["--speed-rpm", "3000"], "--speed-rpm"),
                       (["--fit", "mu_per_trace"], "--fit")):
        assert main(["fit", "--preset", "nasa-art", "--runup", str(path)] + extra) == 2
        assert key in capsys.readouterr().err


def test_the_optax_fit_holds_no_host_callback(data, monkeypatch):
    """The optax fit's program has no host callback (its progress line is printed between
    calls, as Levenberg-Marquardt's), so the compilation caches can keep it: with a callback
    inside, every process traced and compiled it afresh (17 s of each first run-up fit)."""
    import equinox as eqx

    from gearjax import optimisers

    pf, model, speeds, amp = data
    ru = check_runup(np.repeat(speeds, 5), np.tile(np.arange(1, 6), speeds.size), amp.ravel(),
                     pf.input_torque)
    calls, real = [], optimisers._optax_iterations
    monkeypatch.setattr(optimisers, "_optax_iterations", lambda *a: calls.append(a) or real(*a))
    fit_runup(model, ru, max_steps=2, optimizer="lbfgs")
    assert len(calls) == 1
    text = eqx.filter_jit(real.__wrapped__).lower(*calls[0]).as_text()
    assert "while" in text and "callback" not in text
