"""The hostile-user battery, through the CLI as a subprocess.

Each case asserts the exit status (2 bad input, 3 failed solve, 1 disk, 130 interrupt), a
one-line message naming the right option or key, no traceback, and the files left behind.
The cases run two at a time in one fixture, so the battery costs about a minute.
"""

from __future__ import annotations

import copy
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from helpers import NASA_ART, to_toml


def _pair(edit=None, encoding="utf-8", newline="\n"):
    def make(folder: Path) -> str:
        data = copy.deepcopy(NASA_ART)
        if edit:
            edit(data)
        path = folder / "pair.toml"
        path.write_text(to_toml(data), encoding=encoding, newline=newline)
        return str(path)
    return make


def _file(name, content: bytes):
    def make(folder: Path) -> str:
        (folder / name).write_bytes(content)
        return str(folder / name)
    return make


def _set(section, key, value):
    return lambda d: d.setdefault(section, {}).__setitem__(key, value) if section else \
        d.__setitem__(key, value)


def _module(value):
    def edit(d):
        d["mesh"].pop("diametral_pitch")
        d["mesh"]["module"] = value
    return edit


_TRACE_ROWS = "\n".join(f"{k * 1e-5:.6g},{1e-25 * (k % 7):.3g}" for k in range(200))
_CURVE = "\n".join(f"{0.05 * k:.4f},{v}" for k, v in enumerate([3e8] * 10 + [3e298] * 20))

# name: (args (FILE -> the made file's path), maker or None, rc, words in stderr, must not exist)
CASES = {
    "binary gear file": (["geometry", "--pair", "FILE"], _file("g.toml", b"\x00\xff\x01bin"),
                         2, ["--pair", "binary"], []),
    "latin-1 gear file": (["geometry", "--pair", "FILE"],
                          _file("g.toml", 'name = "Zahnr\xe4der"\n'.encode("latin-1")),
                          2, ["--pair", "UTF-8", "line 1"], []),
    "teeth as a list": (["geometry", "--pair", "FILE"], _pair(_set("pinion", "teeth", [19])),
                        2, ["pinion.teeth", "whole number"], []),
    "relief shape as a list": (
        ["geometry", "--pair", "FILE"],
        _pair(lambda d: d["pinion"].update(tip_relief="0.01 mm", tip_relief_shape=["linear"],
                                           tip_relief_start_diameter="3.3 in")),
        2, ["pinion.tip_relief_shape"], []),
    "module 1e-9 m": (["geometry", "--pair", "FILE"], _pair(_module(1e-9)),
                      2, ["mesh.module", "physical range"], []),
    "200,000 digits": (["geometry", "--pair", "FILE"],
                       _pair(_set("pinion", "face_width", "1" + "0" * 200_000 + " mm")),
                       2, ["pinion.face_width", "characters"], []),
    "negative input_torque": (["simulate", "--pair", "FILE", "--speed-rpm", "3000"],
                              _pair(_set("operating", "input_torque", "-5 N*m")),
                              2, ["operating.input_torque", "'-5 N*m'", "greater than zero"], []),
    "BOM and CRLF accepted": (["geometry", "--pair", "FILE"],
                              _pair(encoding="utf-8-sig", newline="\r\n"), 0, [], []),
    "unknown figure suffix": (["simulate", "--preset", "nasa-art", "--speed-rpm", "3000",
                               "--out", "s.csv", "--plot", "s.xyz"], None,
                              2, ["--plot", ".png"], ["s.csv"]),
    "infinite range": (["sweep", "--speed-rpm", "1000:inf:10", "--out", "sw"], None,
                       2, ["--speed-rpm", "finite"], ["sw"]),
    "range too fine": (["sweep", "--speed-rpm", "1000:15000:1e-9", "--out", "sw"], None,
                       2, ["--speed-rpm", "STEP at least"], ["sw"]),
    "sweep too large": (["sweep", "--speed-rpm", "1:560000:1", "--mu", "0", "--out", "sw"],
                        None, 2, ["--speed-rpm", "--force"], ["sw"]),
    "empty --out": (["sweep", "--out", ""], None, 2, ["--out", "empty"], []),
    "empty --preset": (["geometry", "--preset="], None, 2, ["--preset = ''", "unknown preset"],
                       []),
    "empty --pair": (["sweep", "--pair=", "--out", "sw"], None, 2, ["--pair = ''", "empty"],
                     ["sw"]),
    "empty --torque": (["sweep", "--torque=", "--out", "sw"], None, 2,
                       ["--torque = ''", "empty"], ["sw"]),
    "refused list, no note on its order": (["sweep", "--damping-ratio", "0.1,0,-0.1", "--out",
                                            "sw"], None, 2, ["--damping-ratio", "[0, 100]"],
                                           ["sw"]),
    "sweep past 1e7 rpm": (["sweep", "--speed-rpm", "1000,2e7", "--out", "sw"], None, 2,
                           ["--speed-rpm", "(0, 1e+07]"], ["sw"]),
    "unknown friction law": (["simulate", "--preset", "nasa-art", "--speed-rpm", "3000",
                              "--friction-law", "nope"], None, 2,
                             ["--friction-law = 'nope'", "coulomb"], []),
    "speed 0.001 rpm": (["simulate", "--preset", "nasa-art", "--speed-rpm", "0.001",
                         "--contact", "linear"], None, 2,
                        ["--speed-rpm", "substeps", "are allowed", "rpm up"],
                        []),
    "speed 1e308 rpm": (["simulate", "--preset", "nasa-art", "--speed-rpm", "1e308"], None,
                        2, ["--speed-rpm", "1e+07"], []),
    "mean stiffness 1e30": (["simulate", "--preset", "nasa-art", "--speed-rpm", "3000",
                             "--mean-stiffness", "1e30 N/m"], None,
                            2, ["--mean-stiffness", "physical range"], []),
    "samples 1e6": (["stiffness", "--preset", "nasa-art", "--samples-per-cycle", "1000000"],
                    None, 2, ["--samples-per-cycle", "16384"], []),
    "march of 1e5 cycles": (["simulate", "--preset", "nasa-art", "--speed-rpm", "3000",
                             "--method", "march", "--cycles", "100000", "--out", "m.csv"],
                            None, 2, ["--cycles", "--force"], ["m.csv"]),
    "100,000-character torque": (["simulate", "--preset", "nasa-art", "--speed-rpm", "3000",
                                  "--torque", "1" * 100_000], None,
                                 2, ["--torque", "characters"], []),
    "zero torque": (["simulate", "--preset", "nasa-art", "--speed-rpm", "3000", "--torque",
                     "0"], None, 2, ["--torque = '0'", "greater than zero"], []),
    "table of 3e298 N/m": (["stiffness", "--preset", "nasa-art", "--model", "table", "--table",
                            "FILE"], _file("t.csv", f"cycle,stiffness_n_per_m\n{_CURVE}\n"
                                           .encode()),
                           2, ["t.csv, line 12", "stiffness_n_per_m"], []),
    "zero-stiffness table": (["stiffness", "--preset", "nasa-art", "--model", "ltca", "--table",
                              "FILE"],
                             _file("t.csv", ("cycle,stiffness_n_per_m\n" + "\n".join(
                                 f"{0.05 * k:.2f},0" for k in range(40)) + "\n").encode()),
                             2, ["t.csv, line", "in contact"], []),
    "binary trace": (["fit", "--preset", "nasa-art", "--trace", "FILE", "--speed-rpm", "3000"],
                     _file("tr.csv", b"\x00\x01\x02"), 2, ["--trace", "binary"], []),
    "ragged trace row": (["fit", "--preset", "nasa-art", "--trace", "FILE", "--speed-rpm",
                          "3000"], _file("tr.csv", b"\xef\xbb\xbftime_s,dte_m\r\n0,1e-6\r\n"
                                         b"\r\n1e-5\r\n"),
                         2, ["tr.csv, line 4", "1 values"], []),
    "trace of 1e-25 m": (["fit", "--preset", "nasa-art", "--trace", "FILE", "--speed-rpm",
                          "3000"], _file("tr.csv", f"time_s,dte_m\n{_TRACE_ROWS}\n".encode()),
                         2, ["dte_m", "peak-to-peak below"], []),
    "output on a full disk": (["stiffness", "--preset", "nasa-art", "--model", "ideal",
                               "--out", "/dev/full"], None, 1, ["/dev/full", "space"], []),
    "figure to /dev/full": (["stiffness", "--preset", "nasa-art", "--model", "ideal",
                             "--plot", "/dev/full"], None, 2, ["--plot", "figure suffix"], []),
    "figure where no file can be made": (["stiffness", "--preset", "nasa-art", "--model",
                                          "ideal", "--plot", "/proc/x.png"], None,
                                         2, ["--plot", "cannot be written"], []),
}


def _run(args, cwd, timeout=300):
    # the user's compilation cache, as a user's runs share it (cases that compile the same
    # programs then compile them once)
    return subprocess.run([sys.executable, "-m", "gearjax.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


@pytest.fixture(scope="module")
def battery(tmp_path_factory):
    root = tmp_path_factory.mktemp("battery")

    def one(item):
        name, (args, make, *_rest) = item
        folder = root / "".join(c if c.isalnum() else "_" for c in name)
        folder.mkdir()
        path = make(folder) if make else None
        args = [path if a == "FILE" else a for a in args]
        before = set(os.listdir(folder))
        result = _run(args, folder)
        return name, (result, folder, before)

    with ThreadPoolExecutor(2) as pool:
        return dict(pool.map(one, CASES.items()))


@pytest.mark.parametrize("name", list(CASES))
def test_battery(battery, name):
    _, _, rc, words, absent = CASES[name]
    result, folder, before = battery[name]
    lines = result.stderr.strip().splitlines()
    assert result.returncode == rc, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    if rc:
        assert len(lines) == 1, result.stderr
        for w in words:
            assert w in lines[0], lines[0]
        assert result.stdout == ""
    for name_ in absent:
        assert not (folder / name_).exists()
    left = set(os.listdir(folder)) - before - {"cache"}
    assert not [f for f in left if f.endswith(".tmp") or "staging" in f or "lock" in f], left
    if rc:
        assert not left - {"cache"}, left  # bad input leaves nothing behind


def test_a_speed_too_slow_for_the_substeps_is_one_line(tmp_path):
    """A nonlinear sweep refused for its slowest speed (the substeps it would need) says so
    in one line on stderr: no progress bar started before it (stdout has the sweep's
    description), and no folder."""
    result = _run(["sweep", "--speed-rpm", "0.001", "--out", "sw"], tmp_path)
    assert result.returncode == 2, result.stderr[-2000:]
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--speed-rpm = '0.001'" in lines[0], result.stderr
    assert "substeps" in lines[0] and "rpm up" in lines[0]
    assert not (tmp_path / "sw").exists()


def test_lists_sorted_deduplicated_and_lock(tmp_path):
    """Unsorted, repeated lists are sorted and de-duplicated (said on stderr) and the figures
    are drawn; a folder locked by a live run is refused; an interrupted run leaves nothing."""
    args = ["sweep", "--preset", "nasa-art", "--speed-rpm", "5000,1000,3000,1000", "--mu",
            "0.1,0.1,0", "--contact", "linear", "--stiffness", "ideal", "--quiet", "--out", "sw"]
    result = _run(args, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "--speed-rpm: sorted, repeats removed; using 1000, 3000, 5000" in result.stderr
    assert "--mu: sorted, repeats removed" in result.stderr
    import xarray as xr

    with xr.open_dataset(tmp_path / "sw" / "sweep.nc", engine="h5netcdf") as ds:
        assert list(ds.speed_rpm.values) == [1000.0, 3000.0, 5000.0]
        assert list(ds.mu.values) == [0.0, 0.1]
    assert (tmp_path / "sw" / "ptp_vs_speed.png").stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []

    # a live process holds the folder: refused, nothing changes
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / ".sw.gearjax-lock").write_text(str(holder.pid))
        stamp = (tmp_path / "sw" / "sweep.nc").stat().st_mtime_ns
        refused = _run(args, tmp_path)
        assert refused.returncode == 2
        assert "in use by another gearjax run" in refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 3  # two list notes and the error
        assert (tmp_path / "sw" / "sweep.nc").stat().st_mtime_ns == stamp
    finally:
        holder.kill()
        holder.wait()
    # its process is gone: the stale lock is taken over (this run then fails on its missing
    # table, after taking the folder: the lock goes and the folder is as it was)
    again = _run(args[:-3] + ["--stiffness", "table", "--table", "missing.csv", "--out", "sw"],
                 tmp_path)
    assert again.returncode == 2, again.stderr[-2000:]
    assert "in use" not in again.stderr and "missing.csv" in again.stderr
    assert not (tmp_path / ".sw.gearjax-lock").exists()
    assert (tmp_path / "sw" / "sweep.nc").stat().st_mtime_ns == stamp


def test_interrupt_leaves_nothing(tmp_path):
    env = {**os.environ, "GEARJAX_CACHE_DIR": str(tmp_path / "cache")}
    # a shell's background job (CI may run us as one) inherits SIGINT ignored, and Python
    # keeps an ignored SIGINT: the child restores Python's handler, as under a terminal
    launch = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler);"
              " sys.argv = ['gearjax', 'sweep', '--speed-rpm', '1000:15000:50', '--out', 'sw'];"
              " runpy.run_module('gearjax.cli', run_name='__main__')")
    proc = subprocess.Popen([sys.executable, "-c", launch], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (tmp_path / ".sw.gearjax-lock").exists():
            time.sleep(0.2)
        assert (tmp_path / ".sw.gearjax-lock").exists(), "the sweep never took its folder"
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=180)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("gearjax: interrupted"), err[-500:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache"]
