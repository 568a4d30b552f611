"""Six-DOF sweep speed: the paper grid with bearings, against a SciPy ``solve_ivp`` loop.

The baseline is what a user writes today for the six-DOF pair: the twelve physical states
(docs/physics.md section 7) with a plain NumPy right-hand side (pair stiffness from a
4096-sample table by ``np.interp``), DOP853 at rtol 1e-7, marched from the static deflection
until the slowest bearing mode has decayed to 1e-6 (``14 / (zeta_b omega_b)`` seconds: far
more mesh cycles at high speed than at low), the last cycle kept. It runs on a few speeds and
is extrapolated per point. gearjax solves the paper grid (1000-15000 rpm in 10 rpm steps,
mu = 0 and 0.1: 2802 exact periodic steady states) in one sweep. Also printed: the substep
rule's accuracy (default substeps against 32 per sample, at the slowest speed of each group of
speeds that share a grid).

Run: ``python experiments/benchmarks/bench_six_dof.py [--baseline-points N]``.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from paper_grid import MUS, SPEEDS_RPM, paper_model, time_sweep
from scipy.integrate import solve_ivp

from gearjax.dynamics import DTEModel, Operating, rpm
from gearjax.dynamics import six_dof as s6
from gearjax.stiffness import evaluate

RTOL = 1e-7


def scipy_point(model: DTEModel, b, table, speed, torque, mu, zeta, samples=256):
    """One speed, six DOF, the way a SciPy user would write it. Returns the DTE and the
    pinion's OLOA bearing force over the last cycle, and the cycles marched."""
    pair = model.pair
    phase_tab, k_tab = table
    slots = np.asarray(model.stiffness.slots)
    me, kbar = float(pair.effective_mass), float(model.mean_stiffness)
    c_ratio = 2 * zeta * math.sqrt(me / kbar)
    tc = 2 * math.pi / (pair.pinion.teeth * speed)
    s_a, pb, u_p = float(pair.s_A), float(pair.base_pitch), float(pair.pitch_point_roll)
    rb1, rb2 = (float(r) for r in pair.base_radii)
    j1, j2 = float(pair.pinion.inertia), float(pair.gear.inertia)
    t1t2 = float(pair.line_of_action_length)
    m, ky, kx, cy, cx = (np.asarray(a, dtype=float) for a in (
        b.mass, b.stiffness_loa, b.stiffness_oloa, b.damping_loa, b.damping_oloa))

    def rhs(t, y):
        tau = (t / tc) % 1.0
        k = np.array([np.interp(tau, phase_tab, k_tab[:, i], period=1.0)
                      for i in range(k_tab.shape[1])])
        u = tau + slots
        s = s_a + u * pb
        sig = np.sign(u_p - u)
        d = rb1 * y[0] - rb2 * y[1] + y[2] - y[3]
        dd = rb1 * y[6] - rb2 * y[7] + y[8] - y[9]
        n = k * d + c_ratio * k * dd
        total, fr = n.sum(), mu * np.sum(sig * n)
        acc = [(torque - rb1 * total + mu * np.sum(sig * n * s)) / j1,
               (-torque * rb2 / rb1 + rb2 * total - mu * np.sum(sig * n * (t1t2 - s))) / j2,
               (-total - ky[0] * y[2] - cy[0] * y[8]) / m[0],
               (total - ky[1] * y[3] - cy[1] * y[9]) / m[1],
               (fr - kx[0] * y[4] - cx[0] * y[10]) / m[0],
               (-fr - kx[1] * y[5] - cx[1] * y[11]) / m[1]]
        return np.concatenate([y[6:], acc])

    omega = np.sqrt(np.concatenate([ky, kx]) / np.concatenate([m, m]))
    zb = np.concatenate([cy, cx]) / (2 * np.sqrt(np.concatenate([ky, kx] ) * np.concatenate(
        [m, m])))
    cycles = max(60, math.ceil(14 / float(np.min(zb * omega)) / tc))
    y0 = np.zeros(12)
    y0[0] = torque / rb1 / float(np.sum(k_tab[0])) / rb1
    t_eval = (cycles - 1 + np.arange(samples) / samples) * tc
    sol = solve_ivp(rhs, (0.0, cycles * tc), y0, method="DOP853", rtol=RTOL, atol=1e-15,
                    t_eval=t_eval)
    return (rb1 * sol.y[0] - rb2 * sol.y[1] + sol.y[2] - sol.y[3],
            -(kx[0] * sol.y[4] + cx[0] * sol.y[10]), cycles)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-points", type=int, default=3,
                        help="SciPy points timed (spread over the speed range, mu = 0.1)")
    args = parser.parse_args(argv)

    pf, mesh, t_model = paper_model()
    torque = pf.input_torque
    b = pf.bearings()
    speeds, mus = SPEEDS_RPM, list(MUS)
    ds, cold, warm = time_sweep(mesh, torque, repeats=2, bearings=b)
    n_points = ds["dte_ptp_m"].size

    model = s6.SixDOFModel(mesh, b)
    rule = {}  # at the slowest speed of each speed group (its largest h max|lambda|)
    for part in ds.attrs["substeps_by_speed"].split("; "):
        lo = float(part.split("-")[0])
        op = Operating(rpm(lo), torque, 0.1, 0.05)
        auto = s6.periodic_response_6dof(model, op).histories
        fine = s6.periodic_response_6dof(model, op, substeps=32).histories
        rule[part] = max(float(np.max(np.abs(np.asarray(auto[k]) - fine[k])) / np.ptp(fine[k]))
                         for k in ("dte_m", "mesh_force_n", "pinion_bearing_oloa_n",
                                   "gear_bearing_loa_n"))

    phase_tab = np.arange(4096) / 4096
    k_tab = np.asarray(evaluate(mesh.stiffness, phase_tab))
    pick = np.linspace(0, speeds.size - 1, max(args.baseline_points, 1)).astype(int)
    print(f"gearjax sweeps done (cold {cold:.1f} s, warm {warm:.1f} s); SciPy loop...",
          flush=True)
    errors, t_scipy, cycles = [], 0.0, []
    for i in pick:
        t = time.perf_counter()
        dte, oloa, n_cyc = scipy_point(mesh, b, (phase_tab, k_tab), speeds[i] * math.pi / 30,
                                       torque, 0.1, 0.05)
        t_scipy += time.perf_counter() - t
        cycles.append(n_cyc)
        print(f"  SciPy point {speeds[i]:g} rpm: {n_cyc} cycles, "
              f"{time.perf_counter() - t:.1f} s", flush=True)
        sel = ds.sel(mu=0.1).isel(speed_rpm=i)
        errors.append(max(np.max(np.abs(sel["dte_m"].values - dte)) / np.ptp(dte),
                          np.max(np.abs(sel["pinion_bearing_oloa_n"].values - oloa))
                          / np.ptp(oloa)))
    per_point = t_scipy / pick.size
    scipy_total = per_point * n_points
    print(f"gearjax six-DOF sweep of {n_points} steady states ({speeds.size} speeds x "
          f"{len(mus)} mu), {os.cpu_count()} CPU cores, jax {__import__('jax').__version__}, "
          f"substeps per sample by speed: {ds.attrs['substeps_by_speed']}")
    print(f"  model build (LTCA, kinks, mean)   {t_model:8.3f} s")
    print(f"  cold sweep (compile + run)        {cold:8.3f} s")
    print(f"  warm sweep (median of 2)          {warm:8.3f} s  "
          f"({warm / n_points * 1e3:.2f} ms per steady state)")
    print("  substep rule at each group's slowest speed, max over DTE, mesh and bearing "
          "forces of |auto - 32 substeps| / ptp:")
    for part, err in rule.items():
        print(f"    {part:<24} {err:.1e}")
    print(f"SciPy solve_ivp loop, DOP853 rtol={RTOL:g}, 12 states, {pick.size} speeds timed "
          f"({min(cycles)}-{max(cycles)} cycles each, until the bearing modes decay)")
    print(f"  per point                         {per_point:8.3f} s")
    print(f"  extrapolated to {n_points} points      {scipy_total:8.1f} s")
    print(f"  max |gearjax - SciPy| / ptp (DTE, OLOA force)  {max(errors):8.2e}")
    print(f"RATIO warm: SciPy / gearjax = {scipy_total / warm:,.0f}x")
    print(f"RATIO cold: SciPy / gearjax = {scipy_total / (cold + t_model):,.0f}x")


if __name__ == "__main__":
    main()
