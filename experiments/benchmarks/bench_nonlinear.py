"""Nonlinear-mesh sweep against the SciPy loop a user would write, same model, same process.

Model: NASA-ART, equal load sharing with the paper's mean stiffness (so the SciPy right-hand
side is exact and cheap), mu = 0.1, zeta = 0.05, backlash 60 um, 2000 lbf in. Ours:
:func:`gearjax.sweep_nonlinear.nonlinear_sweep` over the paper grid (1000-15000 rpm, 10 rpm),
run-up and coast-down, cold (compile included) and warm. Baseline: ``solve_ivp`` (DOP853)
with events for every contact switch and a segment per known jump, marching ``CYCLES`` mesh
cycles from the previous speed's state (a rig-like run-up), timed at a few speeds in the
contact-loss range and extrapolated to the grid; its last cycle is compared with our orbit.

    python experiments/benchmarks/bench_nonlinear.py [--quick] [--devices N]

The run-up and the coast-down are independent lines of the sweep: as in the CLI, they run
side by side, one per CPU device, with one device per core by default (``--devices 1``: one
after the other). The SciPy loop runs on one core.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).parents[2] / "tests"))

import gearjax  # noqa: E402
from gearjax.dynamics import DTEModel  # noqa: E402
from gearjax.stiffness import EqualSharing  # noqa: E402
from gearjax.sweep_nonlinear import nonlinear_sweep  # noqa: E402

LBF_IN = 4.4482216152605 * 0.0254
KBAR = 4.56e6 * 4.4482216152605 / 0.0254
BACKLASH = 60e-6
MU, ZETA = 0.1, 0.05
CYCLES = 100  # mesh cycles the SciPy loop marches per speed
M = 256


def main(quick: bool = False) -> dict:
    from reference_impact import reference_cycles

    pair = gearjax.load_preset("nasa-art").pair
    model = DTEModel(EqualSharing(pair, KBAR))
    torque = 2000 * LBF_IN
    speeds = np.arange(1000.0, 15000.0 + 5, 100.0 if quick else 10.0)
    n_points = 2 * speeds.size

    t0 = time.perf_counter()
    ds = nonlinear_sweep(model, speeds, mu=(MU,), torque=(torque,), backlash=BACKLASH,
                         samples_per_cycle=M, progress=False)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    ds = nonlinear_sweep(model, speeds, mu=(MU,), torque=(torque,), backlash=BACKLASH,
                         samples_per_cycle=M, progress=False)
    warm = time.perf_counter() - t0
    up = ds.sel(direction="up", mu=MU)
    nonlinear_points = int((ds["solution_method"] > 0).sum())

    # the SciPy loop, run up through the contact-loss range
    probe = [s for s in (12800.0, 13000.0, 13200.0, 13400.0) if s <= speeds[-1]]
    first = up.sel(speed_rpm=probe[0], method="nearest")
    state = (float(first["dte_m"][0]), 0.0)
    per_speed, errors = [], []
    for rpm in probe:
        t1 = time.perf_counter()
        samples, state, _ = reference_cycles(pair, KBAR, torque, BACKLASH, rpm, MU, ZETA, state,
                                             cycles=CYCLES, samples_per_cycle=M, rtol=1e-9)
        per_speed.append(time.perf_counter() - t1)
        last = samples[-M:, 0]
        ours = up.sel(speed_rpm=rpm, method="nearest")
        ptp = float(ours["dte_ptp_m"])
        errors.append(abs(np.ptp(last) - ptp) / ptp)
    scipy_s = float(np.mean(per_speed)) * n_points
    result = {
        "devices": len(jax.devices()),
        "points": n_points,
        "nonlinear_points": nonlinear_points,
        "gearjax_cold_s": cold,
        "gearjax_warm_s": warm,
        "scipy_per_speed_s": float(np.mean(per_speed)),
        "scipy_extrapolated_s": scipy_s,
        "ratio_warm": scipy_s / warm,
        "ratio_cold": scipy_s / cold,
        "scipy_last_cycle_ptp_rel_diff": [float(e) for e in errors],
    }
    for key, value in result.items():
        print(f"{key:32s} {value}")
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 rpm steps")
    parser.add_argument("--devices", type=int, help="CPU devices (default: one per core)")
    args = parser.parse_args()
    if args.devices:
        jax.config.update("jax_num_cpu_devices", args.devices)
    else:
        from gearjax.cli import use_cpu_cores

        use_cpu_cores()
    main(args.quick)
