"""Sweep speed: gearjax's periodic steady states against a SciPy ``solve_ivp`` loop.

The baseline is what a user writes today: for each speed, march the single-DOF DTE equation
with SciPy's DOP853 over 60 mesh cycles from the static deflection (stiffness per pair from a
4096-sample table with ``np.interp``, friction sign and lever arms from the geometry), and take
the last cycle. It runs on a subset of the speeds and is extrapolated per point; gearjax runs
the full paper sweep (1000-15000 rpm in 10 rpm steps, mu = 0 and 0.1: 2802 steady states).
Accuracy is matched by reporting the largest difference between the two, over the subset, as a
fraction of the peak-to-peak DTE.

Run: ``python experiments/benchmarks/bench_sweep.py [--baseline-points N]``. Prints times
and ratios measured in this process (and the main job's wall time in a subprocess).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np
from paper_grid import MUS, SPEEDS_RPM, paper_model, time_sweep
from scipy.integrate import solve_ivp

from gearjax.dynamics import DTEModel
from gearjax.stiffness import evaluate

CYCLES = 60
RTOL = 1e-7  # a typical user setting; the achieved accuracy is printed


def scipy_point(model: DTEModel, table, speed_rad_s, torque, mu, zeta, samples=256):
    """One speed the way a SciPy user would do it (physical units, one solve_ivp call)."""
    pair = model.pair
    phase_tab, k_tab = table
    slots = np.asarray(model.stiffness.slots)
    me, kbar = float(pair.effective_mass), float(model.mean_stiffness)
    c_ratio = 2 * zeta * np.sqrt(me / kbar)
    tc = 2 * np.pi / (pair.pinion.teeth * speed_rad_s)
    w = torque / float(pair.base_radii[0])
    s_a, pb, u_p = float(pair.s_A), float(pair.base_pitch), float(pair.pitch_point_roll)
    rb1, rb2 = (float(r) for r in pair.base_radii)
    j1, j2 = float(pair.pinion.inertia), float(pair.gear.inertia)
    t1t2 = float(pair.line_of_action_length)
    den = j2 * rb1**2 + j1 * rb2**2

    def factors(t):
        tau = (t / tc) % 1.0
        k = np.array([np.interp(tau, phase_tab, k_tab[:, i], period=1.0)
                      for i in range(k_tab.shape[1])])
        u = tau + slots
        s = s_a + u * pb
        beta = (rb1 * s * j2 + rb2 * (t1t2 - s) * j1) / den
        return k, 1 - mu * np.sign(u_p - u) * beta

    def rhs(t, y):
        k, f = factors(t)
        n_sum = np.sum(f * k) * y[0] + np.sum(f * c_ratio * k) * y[1]
        return [y[1], (w - n_sum) / me]

    k0, f0 = factors(0.0)
    t_eval = (CYCLES - 1 + np.arange(samples) / samples) * tc
    sol = solve_ivp(rhs, (0.0, CYCLES * tc), [w / np.sum(f0 * k0), 0.0], method="DOP853",
                    rtol=RTOL, atol=1e-15, t_eval=t_eval)
    return sol.y[0]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-points", type=int, default=4,
                        help="SciPy points timed (spread over the speed range, both mu)")
    parser.add_argument("--no-main-job", action="store_true")
    args = parser.parse_args(argv)

    pf, model, t_model = paper_model()
    torque = pf.input_torque
    speeds, mus = SPEEDS_RPM, list(MUS)
    ds, cold, warm = time_sweep(model, torque)
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    n_points = ds["dte_ptp_m"].size

    phase_tab = np.arange(4096) / 4096
    k_tab = np.asarray(evaluate(model.stiffness, phase_tab))
    pick = np.linspace(0, speeds.size - 1, max(args.baseline_points // 2, 1)).astype(int)
    errors, t_scipy = [], 0.0
    for mu in mus:
        for i in pick:
            t = time.perf_counter()
            ref = scipy_point(model, (phase_tab, k_tab), speeds[i] * np.pi / 30, torque, mu,
                              0.05)
            t_scipy += time.perf_counter() - t
            ours = ds["dte_m"].sel(mu=mu).values[i]
            errors.append(np.max(np.abs(ours - ref)) / np.ptp(ours))
    per_point = t_scipy / (pick.size * len(mus))
    scipy_total = per_point * n_points

    print(f"gearjax sweep of {n_points} steady states ({speeds.size} speeds x {len(mus)} mu), "
          f"{os.cpu_count()} CPU cores, jax {__import__('jax').__version__}")
    print(f"  model build (LTCA, kinks, mean)   {t_model:8.3f} s")
    print(f"  cold sweep (compile + run)        {cold:8.3f} s")
    print(f"  warm sweep (median of 3)          {warm:8.3f} s  "
          f"({warm / n_points * 1e6:.1f} us per steady state)")
    print(f"  peak resident memory so far       {rss_gb:8.3f} GB")
    print(f"SciPy solve_ivp loop, DOP853 rtol={RTOL:g}, {CYCLES} cycles per speed, "
          f"{pick.size * len(mus)} points timed")
    print(f"  per point                         {per_point:8.3f} s")
    print(f"  extrapolated to {n_points} points      {scipy_total:8.1f} s")
    print(f"  max |gearjax - SciPy| / ptp DTE   {max(errors):8.2e}")
    print(f"RATIO warm: SciPy / gearjax = {scipy_total / warm:,.0f}x")
    print(f"RATIO cold: SciPy / gearjax = {scipy_total / (cold + t_model):,.0f}x")
    if not args.no_main_job:
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, GEARJAX_CACHE_DIR=os.path.join(tmp, "cache"))
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "gearjax.cli", "sweep", "--quiet", "--out",
                            os.path.join(tmp, "out")], check=True, env=env,
                           stdout=subprocess.DEVNULL)
            print(f"main job 'gearjax sweep' (cold cache, compile and figures included): "
                  f"{time.perf_counter() - t:.1f} s")


if __name__ == "__main__":
    main()
