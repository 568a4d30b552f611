"""CLI: stiffness, simulate and sweep commands, their files and their error paths."""

import json
import os
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

import gearjax
from gearjax.cli import main


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "gearjax.cli", *args], capture_output=True,
                          text=True, timeout=600)


def test_stiffness_cli(tmp_path, capsys):
    out, plot = tmp_path / "k.csv", tmp_path / "k.png"
    assert main(["stiffness", "--preset", "nasa-art", "--model", "ltca", "--samples-per-cycle",
                 "2048", "--out", str(out), "--plot", str(plot), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("mean_stiffness_n_per_m", "min_stiffness_n_per_m", "max_stiffness_n_per_m",
                "iso6336_c_gamma_n_per_m"):
        assert key in summary
    assert summary["max_neighbour_jump_over_mean"] < 0.02
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert {"phase", "total_stiffness_n_per_m", "pair0_stiffness_n_per_m", "ste_m",
            "pair0_load_n"} <= set(data.dtype.names)
    assert data["phase"].min() == 0 and data["phase"].max() < 1
    assert plot.stat().st_size > 10_000


@pytest.mark.parametrize("form", ["secant", "tangent"])
def test_stiffness_cli_loaded_state_matches_the_contact_solve(form):
    """The CSV's STE and loads (taken from the LTCA's evaluation program) equal the contact
    problem's own solution (``LoadedContact.solve``) to round-off (about 1e-12: the sums of
    ``k_j g_j`` cancel), and the loads sum to W."""
    from gearjax.stiffness.factory import build_stiffness
    from gearjax.stiffness.ltca import loaded_state

    pf = gearjax.load_preset("nasa-art")
    ltca = build_stiffness(pf, "ltca", tabulate=False, form=form)
    phase = np.arange(64) / 64
    ste, loads = loaded_state(ltca, phase)
    ref_ste, ref_loads = (np.asarray(a) for a in ltca.solve(jnp.asarray(phase)))
    np.testing.assert_allclose(ste, ref_ste, rtol=1e-11, atol=0)
    w = float(ltca.pair.transmitted_load(ltca.torque))
    np.testing.assert_allclose(loads, ref_loads, rtol=0, atol=1e-11 * w)
    np.testing.assert_allclose(loads.sum(-1), w, rtol=1e-13)
    assert (ref_loads > 0).sum(-1).max() >= 2  # pairs share the load somewhere


def test_stiffness_cli_scaled_ideal(capsys):
    assert main(["stiffness", "--preset", "nasa-art", "--model", "ideal", "--mean-stiffness",
                 "4.56e6 lbf/in", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["mean_stiffness_n_per_m"] == pytest.approx(7.9858e8, rel=1e-4)


def test_simulate_cli(tmp_path, capsys):
    out = tmp_path / "d.csv"
    assert main(["simulate", "--preset", "nasa-art", "--speed-rpm", "4000", "--torque",
                 "2000 lbf*in", "--mu", "0.1", "--damping-ratio", "0.05", "--mean-stiffness",
                 "4.56e6 lbf/in", "--out", str(out), "--json", "--samples-per-cycle", "128",
                 "--contact", "linear"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("dte_ptp_m", "dte_mean_m", "order_amplitude_m", "floquet_multipliers_abs"):
        assert key in summary
    assert len(summary["order_amplitude_m"]) == 10
    assert max(summary["floquet_multipliers_abs"]) < 1
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data.size == 128 and data["phase"][0] == 0
    assert np.ptp(data["dte_m"]) == pytest.approx(summary["dte_ptp_m"], rel=1e-9)
    assert list(summary["order_amplitude_m"]) == [str(n) for n in range(1, 11)]
    assert summary["dte_min_m"] == pytest.approx(data["dte_m"].min(), rel=1e-12)
    # the mean friction loss from the CSV's own forces (rectangle rule) is close to the exact
    g = gearjax.geometry_summary(gearjax.load_preset("nasa-art").pair)
    omega = 4000 * np.pi / 30 * (1 + g["pinion_teeth"] / g["gear_teeth"])
    loss = 0.0
    for col in (c for c in data.dtype.names if c.endswith("_normal_n")):
        j = -1 if col == "pair_next_normal_n" else int(col[4:-9])
        s_j = g["s_A_m"] + (data["phase"] + j) * g["base_pitch_m"]
        loss = loss + 0.1 * np.abs(data[col]) * np.abs(s_j - g["s_P_m"]) * omega
    assert summary["mesh_power_loss_w"] == pytest.approx(loss.mean(), rel=2e-3)
    torque = 2000 * 0.1129848290276167
    assert summary["efficiency"] == pytest.approx(
        1 - summary["mesh_power_loss_w"] / (torque * 4000 * np.pi / 30), rel=1e-12)


def test_simulate_march_cli(tmp_path, capsys):
    out = tmp_path / "m.csv"
    assert main(["simulate", "--preset", "nasa-art", "--speed-rpm", "8000", "--mu", "0.1",
                 "--damping-ratio", "0.05", "--stiffness", "analytical", "--method", "march",
                 "--cycles", "30", "--samples-per-cycle", "64", "--out", str(out),
                 "--json", "--contact", "linear"]) == 0
    summary = json.loads(capsys.readouterr().out)
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data.size == 30 * 64 + 1
    assert data["time_s"][-1] == pytest.approx(30 * 60 / (8000 * 25), rel=1e-12)
    assert summary["method"] == "march"


def test_quasi_static_event_march(capsys):
    """At 100 rpm (quasi-static: hundreds of natural periods per mesh cycle) the nonlinear
    event march once shrank its steps without end at a declared jump phase and failed; its
    smallest step (impact_march.DT_MIN) lets it through, one segment per cycle."""
    assert main(["simulate", "--preset", "nasa-art", "--speed-rpm", "100", "--mu", "0.1",
                 "--method", "march", "--cycles", "5",
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["segments"] == 5 and summary["dte_min_m"] > 0


def test_sweep_cli_small(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["sweep", "--speed-rpm", "2000:6000:500", "--mu", "0,0.1", "--out", str(out),
                 "--quiet", "--contact", "linear"]) == 0
    ds = xr.open_dataset(out / "sweep.nc", engine="h5netcdf")
    assert ds.sizes["speed_rpm"] == 9 and list(ds.mu.values) == [0.0, 0.1]
    assert (out / "order_rpm_mu0.1.png").exists() and (out / "difference_order.png").exists()
    assert (out / "ptp_vs_torque.png").exists()
    assert "efficiency outside" not in capsys.readouterr().err


def test_sweep_says_where_the_loss_exceeds_the_input_power(tmp_path, capsys):
    """At mu = 2 the linear model's mesh power loss exceeds the input power at some speeds
    (efficiency < 0): the sweep keeps the numbers and says how many points, on stderr."""
    out = tmp_path / "run"
    assert main(["sweep", "--speed-rpm", "2000:6000:500", "--mu", "0,2", "--out", str(out),
                 "--quiet", "--contact", "linear"]) == 0
    err = capsys.readouterr().err
    for name in ("sweep.nc", "torque_study.nc"):
        eff = xr.open_dataset(out / name, engine="h5netcdf")["efficiency"].values
        bad = int((np.isfinite(eff) & ((eff < 0) | (eff > 1))).sum())
        assert bad > 0 and f"{name}: at {bad} of {eff.size} points the mesh power loss" in err


@pytest.mark.parametrize("args, key", [
    (["simulate", "--preset", "nasa-art", "--speed-rpm", "-5", "--out", "x.csv"], "--speed-rpm"),
    (["simulate", "--preset", "nasa-art", "--speed-rpm", "100", "--mu", "abc", "--out",
      "x.csv"], "--mu"),
    (["simulate", "--preset", "nasa-art", "--speed-rpm", "100", "--torque", "3 m", "--out",
      "x.csv"], "--torque"),
    (["stiffness", "--preset", "nasa-art", "--model", "table"], "--table"),
    (["stiffness", "--preset", "nasa-art", "--mean-stiffness", "-1 N/m"], "--mean-stiffness"),
    (["sweep", "--speed-rpm", "5000:1000:10"], "--speed-rpm"),
    (["sweep", "--mu", "0,x"], "--mu"),
    (["stiffness", "--preset", "nasa-art", "--model", "magic"], "--model"),
])
def test_cli_errors_one_line(args, key, tmp_path):
    result = subprocess.run([sys.executable, "-m", "gearjax.cli", *args], capture_output=True,
                            text=True, timeout=600, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0], result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("args", [
    ["simulate", "--preset", "nasa-art", "--stiffness", "ideal", "--speed-rpm", "3000",
     "--torque", "1e6 N*m", "--out", "x.csv"],
    ["stiffness", "--preset", "nasa-art", "--model", "ltca", "--torque", "1e9 N*m", "--out",
     "x.csv"],
])
def test_a_torque_past_the_models_range_is_refused(args, tmp_path):
    """A torque that deflects the mesh by more than a tenth of the module (here metres) is
    refused by name with the deflection, and no file is written (the LTCA's own warnings on
    the fillet formula may come first)."""
    result = subprocess.run([sys.executable, "-m", "gearjax.cli", *args], capture_output=True,
                            text=True, timeout=600, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("gearjax: error: --torque = ") and "times the module" in last, last
    assert "Traceback" not in result.stderr and not (tmp_path / "x.csv").exists()


def test_a_response_with_no_period_is_not_passed_off_as_a_steady_state(tmp_path):
    """mu = 2 on NASA-ART's LTCA mesh: a bounded response with no period up to 8 cycles and
    a mesh power loss above the input power. Both are said on stderr, beside the summary."""
    result = subprocess.run([sys.executable, "-m", "gearjax.cli", "simulate", "--preset",
                             "nasa-art", "--speed-rpm", "3000", "--mu", "2", "--json"],
                            capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["period_cycles"] == 0
    warnings = [w for w in result.stderr.splitlines() if "Sainsot" not in w]
    assert "Traceback" not in result.stderr
    assert "no periodic response of up to 8 mesh cycles" in warnings[0], result.stderr
    # (one cycle of a chaotic response: its loss, here about 5 times the input power, is not
    # reproducible to the digit across machines, so the test reads the sign)
    efficient = 0 <= summary["efficiency"] <= 1
    assert len(warnings) == (1 if efficient else 2), result.stderr
    assert efficient or "is more than the input power" in warnings[1]


def test_unstable_cli_reports_and_fails(tmp_path):
    # equal load sharing, no damping, mesh frequency = twice the natural frequency
    result = _cli("simulate", "--preset", "nasa-art", "--speed-rpm", "32236", "--stiffness",
                  "ideal", "--mean-stiffness", "4.56e6 lbf/in", "--damping-ratio", "0",
                  "--out", str(tmp_path / "u.csv"))
    assert result.returncode == 3
    assert "unstable" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "u.csv").exists()


def test_second_run_compiles_nothing(tmp_path):
    """With the compilation cache on (the CLI's default), a second run of a command loads
    every XLA program it needs from the cache and compiles none; the first run says what it
    is compiling."""
    import os

    env = {**os.environ, "GEARJAX_CACHE_DIR": str(tmp_path / "cache"), "JAX_LOG_COMPILES": "1",
           "GEARJAX_COMPILE_NOTICE_AFTER": "0.5", "GEARJAX_COMPILE_NOTICES": "1"}
    args = [sys.executable, "-m", "gearjax.cli", "stiffness", "--preset", "nasa-art", "--model",
            "ltca", "--samples-per-cycle", "64", "--out", str(tmp_path / "k.csv")]
    runs = [subprocess.run(args, capture_output=True, text=True, env=env, cwd=tmp_path)
            for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    finished = [r.stderr.count("Finished XLA compilation") for r in runs]
    hits = [r.stderr.count("Persistent compilation cache hit") for r in runs]
    assert finished[0] > 10 and hits[0] < finished[0]  # the first run compiled
    assert hits[1] == finished[1] == finished[0]  # the second loaded all, compiled none
    # the first run's slow compiles were announced (the LTCA's takes seconds), the second's not
    assert "gearjax: compiling the stiffness model (first use" in runs[0].stderr
    assert "gearjax: compiled the stiffness model in " in runs[0].stderr
    assert "gearjax: compil" not in runs[1].stderr


def test_geometry_starts_no_backend():
    """``geometry`` (parser, gear file, summary, tooth report) runs without starting JAX's
    backend (no XLA program at all, not even a transfer): a subprocess, as a user runs it."""
    code = ("import jax\n"
            "from jax._src import xla_bridge\n"
            "from gearjax.cli import main\n"
            "assert main(['geometry', '--preset', 'nasa-art', '--json']) == 0\n"
            "print('BACKEND', bool(xla_bridge._backends))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "BACKEND False" in r.stdout, r.stdout[-500:]


def test_error_after_a_compile_is_one_line_on_a_pipe(tmp_path):
    """With an empty cache a bad speed is found only after the stiffness model compiled; stderr
    (a pipe here) still holds the one error line, no compile notice (those are for terminals,
    or GEARJAX_COMPILE_NOTICES=1)."""
    import os

    env = {**os.environ, "GEARJAX_CACHE_DIR": str(tmp_path / "cache"),
           "GEARJAX_COMPILE_NOTICE_AFTER": "0"}
    env.pop("GEARJAX_COMPILE_NOTICES", None)
    r = subprocess.run([sys.executable, "-m", "gearjax.cli", "simulate", "--preset", "nasa-art",
                        "--speed-rpm", "0.001", "--out", str(tmp_path / "x.csv")],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("gearjax: error: --speed-rpm")


@pytest.mark.parametrize("name,value", [("GEARJAX_COMPILE_NOTICE_AFTER", "abc"),
                                        ("GEARJAX_COMPILE_NOTICE_AFTER", "-1"),
                                        ("GEARJAX_COMPILE_NOTICE_AFTER", "nan"),
                                        ("GEARJAX_COMPILE_NOTICES", "yes")])
def test_bad_notice_settings_are_refused(name, value, monkeypatch, capsys):
    monkeypatch.setenv(name, value)
    assert main(["geometry", "--preset", "nasa-art", "--json"]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" not in line]
    assert err == [f"gearjax: error: {name} = '{value}': " + (
        "must be a number of seconds >= 0 (or unset: 1)" if name.endswith("AFTER") else
        "must be 1 (show), 0 (hide) or unset (shown on a terminal)")]


@pytest.mark.parametrize("value", ["yes", "2"])
def test_a_bad_store_strict_setting_is_refused(value, monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("GEARJAX_STORE_STRICT", value)
    out = tmp_path / "k.csv"
    assert main(["stiffness", "--preset", "nasa-art", "--model", "ideal", "--out",
                 str(out)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" not in line]
    assert err == [f"gearjax: error: GEARJAX_STORE_STRICT = '{value}': must be 1 (a program "
                   "that cannot be stored is an error), 0 or unset (it runs unstored)"]
    assert not out.exists()


def test_older_fusion_emitters_only_where_safe():
    """XLA_FLAGS gains the older CPU fusion emitters for a tested jaxlib, keeping the user's
    own flags; not for another jaxlib (XLA aborts on a flag it does not know), not where the
    user named the flag, not once the backend runs, not with GEARJAX_XLA_OLDER_EMITTERS=0;
    =1 forces it."""
    from gearjax.xla_options import FLAG, TESTED_JAXLIB, prefer_older_fusion_emitters

    def run(env, version=TESTED_JAXLIB[0], started=False):
        env = dict(env)
        return prefer_older_fusion_emitters(env, version, started), env.get("XLA_FLAGS")

    own = "--xla_force_host_platform_device_count=2"
    assert run({}) == (True, FLAG)
    assert run({"XLA_FLAGS": own}) == (True, f"{own} {FLAG}")
    assert run({}, "0.11.0") == (False, None)
    assert run({"GEARJAX_XLA_OLDER_EMITTERS": "1"}, "0.11.0") == (True, FLAG)
    assert run({"GEARJAX_XLA_OLDER_EMITTERS": "0"}) == (False, None)
    mine = "--xla_cpu_use_fusion_emitters=true"
    assert run({"XLA_FLAGS": mine}) == (False, mine)
    assert run({}, started=True) == (False, None)


def test_importing_gearjax_selects_them_before_the_backend_starts():
    import os

    from gearjax.xla_options import FLAG, TESTED_JAXLIB

    code = ("import os, jaxlib.version, gearjax, jax\n"
            "jax.numpy.ones(2).block_until_ready()\n"
            "print(jaxlib.version.__version__, repr(os.environ.get('XLA_FLAGS')))\n")
    env = {k: v for k, v in os.environ.items()
           if k not in ("XLA_FLAGS", "GEARJAX_XLA_OLDER_EMITTERS")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    version, flags = r.stdout.split(maxsplit=1)
    assert flags.strip() == (repr(FLAG) if version in TESTED_JAXLIB else "None")


def test_a_bad_older_emitters_choice_is_refused(monkeypatch, capsys):
    monkeypatch.setenv("GEARJAX_XLA_OLDER_EMITTERS", "yes")
    assert main(["geometry", "--preset", "nasa-art", "--json"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(
        "gearjax: error: GEARJAX_XLA_OLDER_EMITTERS = 'yes': must be 1")


def _cache_entry(folder, name, size, used):
    """A cache file of ``size`` bytes last used at ``used`` (seconds since the epoch)."""
    path = folder / name
    path.write_bytes(b"x" * size)
    os.utime(path, (used, used))
    return path


def test_the_caches_keep_the_recently_used_within_their_limit(tmp_path):
    """Over the limit, the least recently used entries go, down to three quarters of it: an
    XLA program with its ``-atime`` file, a stored program with its layout (the pair goes
    together, its recency the later of the two); a used entry stays; other files stay."""
    from gearjax.cache_prune import prune, touch

    xla, programs = tmp_path, tmp_path / "programs"
    programs.mkdir()
    day = 86400.0
    old_xla = [_cache_entry(xla, "jit_f-a-cache", 300, 1 * day),
               _cache_entry(xla, "jit_f-a-atime", 8, 1 * day)]
    old_program = [_cache_entry(programs, "b.jaxexport", 300, 2 * day),
                   _cache_entry(programs, "b.json", 10, 2 * day)]
    touched = _cache_entry(programs, "c.jaxexport", 300, 3 * day)
    _cache_entry(programs, "c.json", 10, 3 * day)
    recent = _cache_entry(xla, "jit_g-d-cache", 300, 4 * day)
    other = _cache_entry(xla, "thesis.tex", 5000, 0.0)
    touch(programs / "c.json")  # (loaded now: the most recent)
    assert prune(xla, programs, 2000) == (0, 0)  # 1228 bytes: within the limit
    assert prune(xla, programs, 1000) == (2, 618)  # down to 610 <= 750
    assert not any(f.exists() for f in old_xla + old_program)
    assert touched.exists() and recent.exists() and other.exists()
    assert prune(xla, programs, 100) == (2, 610)
    assert sorted(f.name for f in tmp_path.rglob("*") if f.is_file()) == ["thesis.tex"]


def test_the_caches_are_pruned_once_a_day_within_their_limit(tmp_path, monkeypatch):
    from gearjax.cache_prune import STAMP, prune_if_due

    programs = tmp_path / "programs"
    programs.mkdir()
    _cache_entry(tmp_path, "jit_f-a-cache", 2_000_000, 0.0)
    _cache_entry(tmp_path, "jit_f-b-cache", 2_000_000, 10.0)
    monkeypatch.setenv("GEARJAX_CACHE_MAX_MB", "0")  # no limit
    assert prune_if_due(str(tmp_path), str(programs), now=1e6) is None
    monkeypatch.setenv("GEARJAX_CACHE_MAX_MB", "3")
    assert prune_if_due(str(tmp_path), str(programs), now=1e6) == (1, 2_000_000)
    assert (tmp_path / STAMP).exists() and (tmp_path / "jit_f-b-cache").exists()
    monkeypatch.setenv("GEARJAX_CACHE_MAX_MB", "1")
    assert prune_if_due(str(tmp_path), str(programs), now=1e6 + 3600) is None  # not yet due
    assert prune_if_due(str(tmp_path), str(programs), now=1e6 + 86400) == (1, 2_000_000)
    monkeypatch.delenv("GEARJAX_CACHE_MAX_MB")
    _cache_entry(tmp_path, "jit_f-c-cache", 2_000_000, 20.0)  # 1024 MB by default
    assert prune_if_due(str(tmp_path), str(programs), now=1e6 + 2 * 86400) == (0, 0)


@pytest.mark.parametrize("value", ["lots", "-1", "inf"])
def test_a_bad_cache_limit_is_refused(monkeypatch, capsys, value):
    monkeypatch.setenv("GEARJAX_CACHE_MAX_MB", value)
    assert main(["geometry", "--preset", "nasa-art", "--json"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(
        f"gearjax: error: GEARJAX_CACHE_MAX_MB = {value!r}: must be a number of megabytes")


def test_human_summary_formats_every_value(capsys):
    from gearjax.cli.common import print_summary

    print_summary({"dte_ptp_m": 9.995812345e-06, "backlash_m": -0.0, "stable": True,
                   "order_amplitude_m": {"1": 2.7506259636725063e-06, "2": 4.1e-07},
                   "floquet_multipliers_abs": [0.183021, 0.183021]}, as_json=False)
    lines = capsys.readouterr().out.splitlines()
    assert lines == ["dte_ptp_m                9.9958e-06",
                     "backlash_m               0",
                     "stable                   True",
                     "order_amplitude_m        1: 2.7506e-06, 2: 4.1e-07",
                     "floquet_multipliers_abs  [0.18302, 0.18302]"]
    print_summary({"a": 1.0}, as_json=True)
    assert capsys.readouterr().out.endswith("}\n")


def test_cache_clear_empties_the_caches_and_nothing_else(tmp_path, monkeypatch, capsys):
    """``gearjax cache clear`` removes the compiled programs, the stored traced ones and the
    parsed units, both where they lie in the user cache folder (a folder each) and in
    ``GEARJAX_CACHE_DIR`` (the compiled ones in it, the others in subfolders); a file of
    another kind in ``GEARJAX_CACHE_DIR`` (a home folder typed by mistake) stays."""
    from gearjax.cli import main

    names = {"xla": "jit_f-0a1b-cache", "programs": "0a1b.jaxexport", "units": "0a1b.pickle"}
    monkeypatch.delenv("GEARJAX_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home"))
    folders = [tmp_path / "home" / "gearjax" / kind for kind in names]
    for folder, name in zip(folders, names.values(), strict=True):
        folder.mkdir(parents=True)
        (folder / name).write_bytes(b"x")
    assert main(["cache"]) == 0
    assert "3 cached files" in capsys.readouterr().out
    assert main(["cache", "clear"]) == 0
    assert "removed 3 cached files" in capsys.readouterr().out
    assert not any(folder.exists() for folder in folders)
    one = tmp_path / "one"
    monkeypatch.setenv("GEARJAX_CACHE_DIR", str(one))
    for kind in ("programs", "units"):
        (one / kind).mkdir(parents=True)
        (one / kind / names[kind]).write_bytes(b"x")
    (one / names["xla"]).write_bytes(b"x")
    (one / "thesis.tex").write_bytes(b"keep me")
    assert main(["cache", "clear"]) == 0
    assert "removed 3 cached files" in capsys.readouterr().out
    assert sorted(f.name for f in one.rglob("*")) == ["thesis.tex"]
    (one / "thesis.tex").unlink()
    assert main(["cache", "clear"]) == 0
    assert not one.exists()  # an empty cache folder goes too
