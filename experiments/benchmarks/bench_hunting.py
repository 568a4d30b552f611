"""Tooth errors over the hunting period: gearjax against a SciPy ``solve_ivp`` loop.

NASA-ART (LTCA at the paper's mean stiffness), random pitch deviations on both gears (1 um
RMS, closing the circle) and 5 um runout on each, mu = 0.1, zeta = 0.05; the hunting period is
775 mesh cycles. gearjax solves the exact periodic steady state over it at every speed of a
grid (:func:`gearjax.sweep_hunting.hunting_sweep`, 32 samples per cycle). The baseline is what
a SciPy user writes: the single-DOF equation with a plain NumPy right-hand side (pair
stiffness interpolated linearly in a 4096-sample table), DOP853 at rtol 1e-7, piecewise
between the stiffness jumps, marched over two hunting periods per speed (the first lets the
transient decay), timed over ``--cycles`` mesh cycles and extrapolated to the 1550. With
``--full`` it also marches one speed over the two periods and prints how far the two steady
states differ.

Run: ``python experiments/benchmarks/bench_hunting.py [--speeds N] [--cycles C] [--full]``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from paper_grid import paper_model
from scipy.integrate import solve_ivp

from gearjax.dynamics import Operating, rpm
from gearjax.dynamics.hunting import (
    hunting_period,
    hunting_response,
    make_tooth_errors,
    pair_errors,
)
from gearjax.stiffness import evaluate
from gearjax.sweep_hunting import hunting_sweep

RTOL = 1e-7


def scipy_march(model, errors, speed_rpm, torque, mu, zeta, cycles, samples=32):
    """The single-DOF DTE marched over ``cycles`` mesh cycles from the static deflection;
    returns the samples of every cycle ``(cycles, samples)``."""
    pair = model.pair
    tab = np.arange(4096) / 4096
    k_tab = np.asarray(evaluate(model.stiffness, tab))
    slots = np.asarray(model.stiffness.slots)
    me, kbar = float(pair.effective_mass), float(model.mean_stiffness)
    c_ratio = 2 * zeta * math.sqrt(me / kbar)
    w = float(pair.transmitted_load(torque))
    tc = float(pair.mesh_period(rpm(speed_rpm)))
    s_a, pb = float(pair.s_A), float(pair.base_pitch)
    u_p = float(pair.pitch_point_roll)
    beta = lambda s: np.asarray(pair.beta(s))  # noqa: E731
    n_h = hunting_period(pair)
    pitch = np.asarray(pair_errors(pair, errors, np.arange(-4, n_h + 4)))
    orders = [np.asarray(errors.pinion_orders), np.asarray(errors.gear_orders)]
    zs = (pair.pinion.teeth, pair.gear.teeth)

    def common(c):
        e = de = 0.0
        for o, z in zip(orders, zs, strict=True):
            k = np.arange(1, o.shape[0] + 1)
            x = 2 * np.pi * k * c / z
            e += np.sum(o[:, 0] * np.cos(x) + o[:, 1] * np.sin(x))
            de += np.sum((-o[:, 0] * np.sin(x) + o[:, 1] * np.cos(x)) * 2 * np.pi * k / z)
        return e, de / tc

    u_grid = tab[:, None] + slots
    s_grid = s_a + u_grid * pb
    b_grid = beta(s_grid)

    def rhs(t, y):
        c = t / tc
        cyc = math.floor(c)
        x = (c - cyc) * 4096
        i = int(x) % 4096
        k = k_tab[i] + (x - int(x)) * (k_tab[(i + 1) % 4096] - k_tab[i])  # linear interpolation
        u = (c - cyc) + slots
        sig = np.sign(u_p - u)
        e0, de0 = common(c)
        e = pitch[(cyc - slots) % n_h + 4] + e0
        n = k * (y[0] - e) + c_ratio * k * (y[1] - de0)
        return [y[1], (w - np.sum((1 - mu * sig * b_grid[i]) * n)) / me]

    y = [w / k_tab[0].sum(), 0.0]
    out = np.zeros((cycles, samples))
    grid = np.arange(samples) / samples
    jumps = sorted({0.0, 1.0, *(float(j) % 1.0 for j in model.jump_phases())})
    for c in range(cycles):  # piecewise between the jumps, as a careful user does
        for a, b in zip(jumps[:-1], jumps[1:], strict=True):
            pick = (grid >= a) & (grid < b)
            sol = solve_ivp(rhs, ((c + a) * tc, (c + b) * tc), y, method="DOP853", rtol=RTOL,
                            atol=1e-12 * w / kbar,
                            t_eval=np.append((c + grid[pick]) * tc, (c + b) * tc))
            out[c, pick] = sol.y[0][:-1]
            y = sol.y[:, -1]
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--speeds", type=int, default=141, help="speeds in 1000-15000 rpm")
    parser.add_argument("--cycles", type=int, default=40, help="SciPy cycles timed")
    parser.add_argument("--full", action="store_true", help="SciPy over two hunting periods")
    args = parser.parse_args()
    pf, model, _ = paper_model()
    pair = model.pair
    rng = np.random.default_rng(0)
    f1, f2 = (rng.normal(0, 1e-6, z) for z in (pair.pinion.teeth, pair.gear.teeth))
    errors = make_tooth_errors(pair, pinion_pitch=f1 - f1.mean(), gear_pitch=f2 - f2.mean(),
                               pinion_runout=5e-6, gear_runout=5e-6, gear_runout_phase=1.0)
    torque, mu, zeta = pf.input_torque, 0.1, 0.05
    n_h = hunting_period(pair)
    speeds = np.linspace(1000.0, 15000.0, args.speeds)
    t = time.perf_counter()
    hunting_sweep(model, errors, speeds, [mu], [zeta], [torque], progress=False)
    cold = time.perf_counter() - t
    t = time.perf_counter()
    hunting_sweep(model, errors, speeds, [mu], [zeta], [torque], progress=False)
    warm = time.perf_counter() - t
    t = time.perf_counter()
    scipy_march(model, errors, 5000.0, torque, mu, zeta, args.cycles)
    per_cycle = (time.perf_counter() - t) / args.cycles
    per_point = per_cycle * 2 * n_h
    print(f"hunting period: {n_h} mesh cycles; gearjax sweep of {speeds.size} speeds: "
          f"{cold:.1f} s cold, {warm:.2f} s warm ({warm / speeds.size * 1e3:.1f} ms a point)")
    print(f"SciPy loop: {per_cycle * 1e3:.1f} ms a mesh cycle (timed over {args.cycles}), "
          f"{per_point:.0f} s a point over two hunting periods (extrapolated)")
    print(f"ratio, warm: {per_point * speeds.size / warm:,.0f}x; cold: "
          f"{per_point * speeds.size / cold:,.0f}x")
    if args.full:
        res = hunting_response(model, Operating(rpm(5000.0), torque, mu, zeta), errors, 32)
        ref = scipy_march(model, errors, 5000.0, torque, mu, zeta, 2 * n_h)[n_h:]
        got = np.asarray(res.dte).reshape(n_h, 32)
        print(f"at 5000 rpm: max |gearjax - SciPy| / peak-to-peak = "
              f"{np.max(np.abs(got - ref)) / np.ptp(ref):.2e} (SciPy rtol {RTOL:g})")


if __name__ == "__main__":
    main()
