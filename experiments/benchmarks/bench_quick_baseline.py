"""The quickest SciPy loop a user would write, against gearjax's paper sweep.

``bench_sweep.py`` times a faithful but slow baseline (per-pair stiffness interpolated inside
the right-hand side, DOP853). A user in a hurry folds the pairs into two tables once, the
stiffness and damping sums with the friction factor, ``sum_j (1 - mu sigma_j beta_j) k_j``,
interpolates them with one ``np.interp`` each, and marches with RK45 at rtol 1e-7: far
quicker per speed, and less accurate (the stiffness jumps are not declared to the step-size
control). This script times that loop on a subset of the paper's speeds, extrapolates per
point, and prints both its accuracy and gearjax's against gearjax's exact periodic state
(which the tests check against rtol-1e-12 integrations to 1e-5 of the peak-to-peak).

Run: ``python experiments/benchmarks/bench_quick_baseline.py [--points N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from paper_grid import MUS, SPEEDS_RPM, paper_model, time_sweep
from scipy.integrate import solve_ivp

from gearjax.stiffness import evaluate

CYCLES = 60
RTOL = 1e-7


def quick_point(model, speed_rad_s, torque, mu, zeta, samples=256):
    """One speed, as a user in a hurry writes it: two tables, one np.interp each, RK45."""
    pair = model.pair
    tau = np.arange(4096) / 4096
    k = np.asarray(evaluate(model.stiffness, tau))
    u = tau[:, None] + np.asarray(model.stiffness.slots)
    s = float(pair.s_A) + u * float(pair.base_pitch)
    rb1, rb2 = (float(r) for r in pair.base_radii)
    j1, j2 = float(pair.pinion.inertia), float(pair.gear.inertia)
    t1t2 = float(pair.line_of_action_length)
    beta = (rb1 * s * j2 + rb2 * (t1t2 - s) * j1) / (j2 * rb1**2 + j1 * rb2**2)
    f = 1 - mu * np.sign(float(pair.pitch_point_roll) - u) * beta
    me, kbar = float(pair.effective_mass), float(model.mean_stiffness)
    stiff = (f * k).sum(1)
    damp = 2 * zeta * np.sqrt(me / kbar) * stiff
    tc = 2 * np.pi / (pair.pinion.teeth * speed_rad_s)
    w = torque / rb1

    def rhs(t, y):
        ph = (t / tc) % 1.0
        ks = np.interp(ph, tau, stiff, period=1.0)
        cs = np.interp(ph, tau, damp, period=1.0)
        return [y[1], (w - ks * y[0] - cs * y[1]) / me]

    t_eval = (CYCLES - 1 + np.arange(samples) / samples) * tc
    sol = solve_ivp(rhs, (0.0, CYCLES * tc), [w / stiff[0], 0.0], method="RK45", rtol=RTOL,
                    atol=1e-15, t_eval=t_eval)
    return sol.y[0]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=12, help="SciPy points timed")
    args = parser.parse_args(argv)
    pf, model, _ = paper_model()
    torque = pf.input_torque
    speeds, mus = SPEEDS_RPM, list(MUS)
    ds, _, warm = time_sweep(model, torque)
    n_points = ds["dte_ptp_m"].size
    pick = np.linspace(0, speeds.size - 1, max(args.points // 2, 1)).astype(int)
    errors, t_scipy = [], 0.0
    for mu in mus:
        for i in pick:
            t = time.perf_counter()
            ref = quick_point(model, speeds[i] * np.pi / 30, torque, mu, 0.05)
            t_scipy += time.perf_counter() - t
            exact = ds["dte_m"].sel(mu=mu).values[i]
            errors.append(float(np.max(np.abs(ref - exact)) / np.ptp(exact)))
    per_point = t_scipy / (2 * pick.size)
    total = per_point * n_points
    print(f"gearjax paper sweep, {n_points} steady states: warm {warm:.3f} s (median of 3)")
    print(f"quickest SciPy loop (2 tables, np.interp, RK45 rtol={RTOL:g}, {CYCLES} cycles), "
          f"{2 * pick.size} points timed")
    print(f"  per point                        {per_point:8.3f} s")
    print(f"  extrapolated to {n_points} points     {total:8.1f} s")
    print(f"  |SciPy - exact| / ptp DTE        median {np.median(errors):.2e}, "
          f"max {max(errors):.2e}")
    print(f"RATIO warm: SciPy / gearjax = {total / warm:,.0f}x")


if __name__ == "__main__":
    main()
