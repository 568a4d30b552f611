"""Fit time: gearjax's Levenberg-Marquardt with forward-mode Jacobians through the solver,
against SciPy's ``least_squares`` on the same compiled residuals with finite differences.

Synthetic NASA-ART data: three speeds, 600 samples each, 2 % noise, unknown phases and
offsets; mu and zeta fitted from a start far from the truth. Both fits run in this process;
the ratio of their warm times is printed (the residual function is compiled once and shared,
so the comparison isolates the derivative and the optimiser).

Run: ``python experiments/benchmarks/bench_fit.py``.
"""

from __future__ import annotations

import time

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from paper_grid import synthetic_traces
from scipy.optimize import least_squares

import gearjax
from gearjax.dynamics import DTEModel
from gearjax.fit import Trace, _residuals, fit
from gearjax.stiffness.factory import build_stiffness
from gearjax.study import paper_mean_stiffness

MU, ZETA = 0.08, 0.04


def main():
    pf = gearjax.load_preset("nasa-art")
    model = DTEModel(build_stiffness(pf, "ltca", mean=paper_mean_stiffness()))
    rng = np.random.default_rng(0)
    traces = synthetic_traces(model, pf, (3000.0, 5000.0, 7000.0), (MU,) * 3, ZETA, rng,
                              cycles=15, samples=600, noise=0.02, offset=3e-6)

    t0 = time.perf_counter()
    cold = fit(model, traces, mu=0.3, damping_ratio=0.2)
    t_cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm = fit(model, traces, mu=0.3, damping_ratio=0.2)
    t_warm = time.perf_counter() - t0

    # SciPy baseline on the same residuals (compiled once), 2-point finite differences
    from gearjax.dynamics.substeps import make_grid
    from gearjax.fit import _Problem

    grid = make_grid(model, np.array([tr.speed for tr in traces]), 256)
    problem = _Problem(
        base=model.stiffness, base_mean=model.mean_stiffness, grid=grid,
        speeds=jnp.asarray([tr.speed for tr in traces]),
        torques=jnp.asarray([tr.torque for tr in traces]),
        periods=jnp.asarray([float(model.pair.mesh_period(tr.speed)) for tr in traces]),
        times=tuple(jnp.asarray(tr.time_s) for tr in traces),
        data=tuple(jnp.asarray(tr.dte_m) for tr in traces),
        start=jnp.asarray([0.3, 0.2, 1.0]), scale_d=jnp.asarray(1e-5),
        weights=jnp.ones(3), fit_idx=(0, 1), elastic_only=False, profile_error=None)
    resid = eqx.filter_jit(lambda y, p: _residuals(y, p))
    y0 = (jnp.log(jnp.asarray([0.3, 0.2])), jnp.asarray(cold.phases),
          jnp.asarray(cold.offsets_m))  # same phases as gearjax found: a generous start

    def f(x):
        return np.asarray(resid((jnp.asarray(x[:2]), jnp.asarray(x[2:5]),
                                 jnp.asarray(x[5:])), problem))

    x0 = np.concatenate([np.asarray(a) for a in y0])
    f(x0)  # compile
    t0 = time.perf_counter()
    sp = least_squares(f, x0, method="trf", x_scale="jac", xtol=1e-12, ftol=1e-12,
                       gtol=1e-12)
    t_scipy = time.perf_counter() - t0
    mu_sp, zeta_sp = np.exp(sp.x[:2])

    print("gearjax fit (Levenberg-Marquardt in one compiled program, forward-mode Jacobian), "
          "3 traces x 600 samples")
    print(f"  cold (compile + fit)  {t_cold:7.2f} s   mu = {cold.estimates['mu']:.5f} "
          f"+- {cold.std_errors['mu']:.5f}, zeta = {cold.estimates['damping_ratio']:.5f} "
          f"+- {cold.std_errors['damping_ratio']:.5f}  (true {MU}, {ZETA})")
    print(f"  warm                  {t_warm:7.2f} s   {warm.iterations} iterations")
    print("SciPy least_squares (trf, 2-point finite differences), same compiled residuals")
    print(f"  warm                  {t_scipy:7.2f} s   {sp.nfev} evaluations, "
          f"{sp.njev} FD Jacobians, "
          f"mu = {mu_sp:.5f}, zeta = {zeta_sp:.5f}")
    print(f"RATIO warm: SciPy-FD / gearjax = {t_scipy / t_warm:.1f}x")

    # the objectives and optimisers on the same traces, and on the traces with 5 % outliers
    spiked = []
    for tr in traces:
        d = tr.dte_m.copy()
        k = rng.choice(d.size, d.size // 20, replace=False)
        d[k] += rng.choice([-1.0, 1.0], k.size) * 0.5 * np.ptp(d)
        spiked.append(Trace(tr.time_s, d, tr.speed, tr.torque))
    print("objectives and optimisers (cold = first call of that combination in this process)")
    print(f"  {'traces':9s} {'loss':6s} {'optimizer':9s} {'cold':>7s} {'warm':>7s} {'steps':>6s}"
          f"  {'mu':>16s}  {'zeta':>16s}")
    for label, data in (("clean", traces), ("outliers", spiked)):
        for loss, opt, steps in (("l2", "lm", 200), ("l2", "lbfgs", 200),
                                 ("huber", "lbfgs", 200), ("l2", "adam", 2000)):
            times = []
            for _ in range(2):
                t0 = time.perf_counter()
                r = fit(model, data, mu=0.3, damping_ratio=0.2, loss=loss, optimizer=opt,
                        max_steps=steps)
                times.append(time.perf_counter() - t0)
            e, sd = r.estimates, r.std_errors
            print(f"  {label:9s} {loss:6s} {opt:9s} {times[0]:6.2f}s {times[1]:6.2f}s "
                  f"{r.iterations:6d}  {e['mu']:.5f}+-{sd['mu']:.5f}  "
                  f"{e['damping_ratio']:.5f}+-{sd['damping_ratio']:.5f}"
                  + ("" if r.converged else f"  NOT CONVERGED: {r.reason}"))
    print(f"  truth: mu = {MU}, zeta = {ZETA}")


if __name__ == "__main__":
    main()
