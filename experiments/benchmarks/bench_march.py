"""Time marching of the nonlinear mesh against the SciPy loop a user would write, same process.

What ``gearjax simulate --method march`` runs (:func:`gearjax.dynamics.impact_march.
march_nonlinear`: diffrax ``Dopri8``, every contact switch located by an event, every known
jump a step end) against ``solve_ivp`` (DOP853) with an event per switch and a segment per
known jump (``tests/reference_impact.py``, written from the physics notes alone), at the same
relative tolerance, from the same state: 1.05 times the periodic orbit's deflection at phase
0, with its velocity (a transient that settles back onto the orbit). (From the static
deflection at rest the SciPy loop did not finish a single cycle in 300 s at 13300 rpm, where
gearjax marched 5 cycles in 13 segments: not investigated; the tests use that reference on
orbits only.)

Model: NASA-ART, equal load sharing with the paper's mean stiffness (so the SciPy right-hand
side is exact and cheap), mu = 0.1, zeta = 0.05, backlash 60 um, 2000 lbf in; ``CYCLES`` mesh
cycles of 256 samples at 13300 rpm (the teeth separate on every cycle) and at 6000 rpm (they
stay in contact). Then a batch of speeds (``march_nonlinear_batch``: one vmapped program)
against the SciPy loop over the same speeds, timed at a few of them and extrapolated.

    python experiments/benchmarks/bench_march.py [--quick]

Prints the times, the ratios SciPy / gearjax (warm: the program compiled; cold: the first
call, tracing and compiling included, with no compilation cache) and the largest difference
between the two marches as a fraction of the peak-to-peak DTE.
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
from gearjax.dynamics import DTEModel, Operating, rpm  # noqa: E402
from gearjax.dynamics.contact import Contact, NonlinearModel, back_side_phase  # noqa: E402
from gearjax.dynamics.impact_march import march_nonlinear, march_nonlinear_batch  # noqa: E402
from gearjax.dynamics.nonlinear import nonlinear_response  # noqa: E402
from gearjax.stiffness import EqualSharing  # noqa: E402

LBF_IN = 4.4482216152605 * 0.0254
KBAR = 4.56e6 * 4.4482216152605 / 0.0254
BACKLASH = 60e-6
MU, ZETA = 0.1, 0.05
M = 256
RTOL = 1e-10  # both marches (gearjax's default; atol 1e-12 of the static deflection)


def _timed(fun):
    t = time.perf_counter()
    out = fun()
    jax.block_until_ready(out)
    return out, time.perf_counter() - t


def main(quick: bool = False) -> dict:
    from reference_impact import reference_cycles

    cycles = 20 if quick else 60
    pair = gearjax.load_preset("nasa-art").pair
    model = DTEModel(EqualSharing(pair, KBAR))
    contact = Contact(BACKLASH, back_side_phase(pair))
    nl = NonlinearModel(model, contact)
    torque = 2000 * LBF_IN
    result = {"cycles": cycles, "samples_per_cycle": M, "rtol": RTOL}

    def start_near_orbit(speed):
        one = nonlinear_response(model, contact, Operating(rpm(speed), torque, MU, ZETA), M)
        return float(one.dte[0]) * 1.05, float(one.dte_rate[0])

    for speed in (13300.0, 6000.0):
        op = Operating(rpm(speed), torque, MU, ZETA)
        start = start_near_orbit(speed)

        def ours(op=op, start=start):
            return march_nonlinear(nl, op, cycles, M, start, rtol=RTOL)

        res, cold = _timed(ours)
        res, warm = _timed(ours)
        ours_dte = np.asarray(res.dte)
        t = time.perf_counter()
        ref, _, _ = reference_cycles(pair, KBAR, torque, BACKLASH, speed, MU, ZETA, start,
                                     cycles=cycles, samples_per_cycle=M, rtol=RTOL)
        scipy_s = time.perf_counter() - t
        n = min(len(ref), len(ours_dte))
        ptp = float(np.ptp(ours_dte[n - M:n]))
        diff = float(np.max(np.abs(ref[:n, 0] - ours_dte[:n]))) / ptp
        lost = bool(np.min(ours_dte[n - M:n]) <= 0)
        tag = f"{int(speed)}rpm"
        result.update({
            f"{tag}_teeth_separate": lost,
            f"{tag}_gearjax_cold_s": cold,
            f"{tag}_gearjax_warm_s": warm,
            f"{tag}_scipy_s": scipy_s,
            f"{tag}_ratio_warm": scipy_s / warm,
            f"{tag}_ratio_cold": scipy_s / cold,
            f"{tag}_max_diff_of_ptp": diff,
        })

    # a batch of speeds through the contact-loss range: one vmapped program
    speeds = np.linspace(12500.0, 14500.0, 8 if quick else 32)
    ops = Operating(rpm(speeds), np.full(speeds.size, torque), np.full(speeds.size, MU),
                    np.full(speeds.size, ZETA))

    starts = np.array([start_near_orbit(s) for s in speeds])

    def batch():
        return march_nonlinear_batch(nl, ops, cycles, M, (starts[:, 0], starts[:, 1]),
                                     rtol=RTOL)

    (_, dte, rate, ok), cold = _timed(batch)
    (_, dte, rate, ok), warm = _timed(batch)
    probe = list(range(0, speeds.size, max(1, speeds.size // 4)))[:4]
    per_speed, diffs = [], []
    for i in probe:
        t = time.perf_counter()
        ref, _, _ = reference_cycles(pair, KBAR, torque, BACKLASH, float(speeds[i]), MU, ZETA,
                                     tuple(starts[i]), cycles=cycles, samples_per_cycle=M,
                                     rtol=RTOL)
        per_speed.append(time.perf_counter() - t)
        ours_dte = np.asarray(dte[i])
        n = min(len(ref), len(ours_dte))
        diffs.append(float(np.max(np.abs(ref[:n, 0] - ours_dte[:n])))
                     / float(np.ptp(ours_dte[n - M:n])))
    scipy_s = float(np.mean(per_speed)) * speeds.size
    result.update({
        "batch_points": int(speeds.size),
        "batch_all_ok": bool(np.all(np.asarray(ok))),
        "batch_devices": len(jax.devices()),
        "batch_gearjax_cold_s": cold,
        "batch_gearjax_warm_s": warm,
        "batch_scipy_per_speed_s": float(np.mean(per_speed)),
        "batch_scipy_extrapolated_s": scipy_s,
        "batch_ratio_warm": scipy_s / warm,
        "batch_ratio_cold": scipy_s / cold,
        "batch_max_diff_of_ptp": max(diffs),
    })
    for key, value in result.items():
        print(f"{key:32s} {value}")
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20 cycles, 8 batch speeds")
    args = parser.parse_args()
    from gearjax.cli import use_cpu_cores

    use_cpu_cores()
    main(args.quick)
