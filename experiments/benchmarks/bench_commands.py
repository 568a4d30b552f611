"""Time to a first answer: every CLI command from a clean compilation cache, then again.

Each command runs as a user would run it, in a fresh Python process, with
``GEARJAX_CACHE_DIR`` pointing at a new, empty folder: the first run compiles and fills the
cache, the second finds its programs there. With ``JAX_LOG_COMPILES=1`` the number of XLA
compilations and their total time are read from each run's log. The baseline is the floor no
command can beat, measured the same way: a Python process that only imports jax.

Run: ``python experiments/benchmarks/bench_commands.py [--main-job]``. ``--main-job`` adds the
default ``gearjax sweep`` (minutes on a 2-core CPU).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {  # issue 13, on a 2-core CPU: (first run, second run) in seconds
    "geometry": (1.5, 1.0),
    "stiffness --model ltca": (4.0, 1.5),
    "simulate (periodic, LTCA)": (6.0, 2.0),
    "fit, 2 parameters, 3 traces": (10.0, 3.0),
    "main job (sweep)": (15.0, 8.0),
}


def run(args, cache: Path, cwd: Path, log_compiles: bool = True) -> tuple[float, int, int, float]:
    """Wall time, XLA programs compiled, programs loaded from the cache, and the seconds both
    took, of one command."""
    env = {**os.environ, "GEARJAX_CACHE_DIR": str(cache), "JAX_LOG_COMPILES": "1"}
    if not log_compiles:
        env.pop("JAX_LOG_COMPILES")
    t = time.perf_counter()
    res = subprocess.run(args, capture_output=True, text=True, cwd=cwd, env=env)
    wall = time.perf_counter() - t
    if res.returncode != 0:
        sys.exit(f"{' '.join(args)} failed:\n{res.stderr[-3000:]}")
    times = [float(x) for x in re.findall(r"Finished XLA compilation of .* in ([0-9.e-]+) sec",
                                          res.stderr)]
    hits = res.stderr.count("Persistent compilation cache hit")
    return wall, len(times) - hits, hits, sum(times)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--main-job", action="store_true", help="also time `gearjax sweep`")
    args = parser.parse_args(argv)
    cli = [sys.executable, "-m", "gearjax.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        # measured traces for the fit, written (and timed) before the cache is cleared
        for rpm in (3000, 5000, 7000):
            run([*cli, "simulate", "--preset", "nasa-art", "--speed-rpm", str(rpm), "--mu",
                 "0.08", "--damping-ratio", "0.04", "--out", f"t{rpm}.csv"],
                work / "cache-traces", work, log_compiles=False)
        commands = {
            "geometry": [*cli, "geometry", "--preset", "nasa-art", "--json"],
            "stiffness --model ltca": [*cli, "stiffness", "--preset", "nasa-art", "--model",
                                       "ltca", "--out", "k.csv"],
            "simulate (periodic, LTCA)": [*cli, "simulate", "--preset", "nasa-art",
                                          "--speed-rpm", "3000", "--mu", "0.1", "--out",
                                          "s.csv"],
            "fit, 2 parameters, 3 traces": [*cli, "fit", "--preset", "nasa-art", "--trace",
                                            "t3000.csv", "--trace", "t5000.csv", "--trace",
                                            "t7000.csv", "--speed-rpm", "3000,5000,7000"],
            # no target: the event march, whose program no cache kept before session 22
            "simulate --method march (nonlinear, 14500 rpm)": [
                *cli, "simulate", "--preset", "nasa-art", "--speed-rpm", "14500", "--mu", "0.1",
                "--method", "march", "--out", "m.csv"],
        }
        if args.main_job:
            commands["main job (sweep)"] = [*cli, "sweep", "--out", "main"]
        floor = [run([sys.executable, "-c", "import jax"], work / "cache-floor", work,
                     log_compiles=False)[0] for _ in range(3)]
        print(f"floor: a Python process that imports jax: {min(floor):.2f} s "
              "(best of 3)\n")
        print(f"{'command':30s} {'first run':>10s} {'programs':>14s} {'second run':>11s} "
              f"{'programs':>14s} {'target':>12s}")
        for name, cmd in commands.items():
            cache = work / f"cache-{len(name)}-{name.split()[0]}"
            first = run(cmd, cache, work)
            second = run(cmd, cache, work)
            target = TARGETS.get(name)
            shown = f"{target[0]:5.1f}/{target[1]:.1f} s" if target else "-"
            print(f"{name:30s} {first[0]:9.2f}s {first[1]:4d}+{first[2]:3d} {first[3]:5.1f}s "
                  f"{second[0]:10.2f}s {second[1]:4d}+{second[2]:3d} {second[3]:5.1f}s "
                  f"{shown:>12s}")
        print("\nprograms: XLA programs compiled + loaded from the cache, and the seconds "
              "both took (JAX_LOG_COMPILES=1); the rest of a run is Python start-up, imports, "
              "tracing and lowering (which the cache cannot skip) and the computation")


if __name__ == "__main__":
    main()
