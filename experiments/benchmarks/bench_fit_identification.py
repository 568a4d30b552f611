"""Identification across speeds: run-up order amplitudes, one friction value per trace, and a
friction law's scale; cold (first call in this process: compile + fit) and warm times.

- Run-up: 50 speeds x orders 1-5 of NASA-ART (LTCA stiffness), from the sweep at 256 samples
  per cycle with 5 % log-normal noise; mu and zeta fitted with optax L-BFGS (the default) and
  with Levenberg-Marquardt, against SciPy's ``least_squares`` (trf, 2-point finite
  differences) on the same compiled log-amplitude residuals, in this process (ratio printed).
- Per trace: three traces (3000, 6000, 9000 rpm) with mu = 0.05, 0.08, 0.11 and one zeta.
- Law: the same three speeds with the Xu-Kahraman law at scale 1.3; friction_scale and zeta.

Run: ``python experiments/benchmarks/bench_fit_identification.py``.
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
from gearjax.fit import fit
from gearjax.fit_runup import check_runup, fit_runup
from gearjax.friction import make_law
from gearjax.stiffness.factory import build_stiffness
from gearjax.sweep import sweep

_TRACES = dict(cycles=12, samples=500, noise=0.01, offset=2e-6)


def _timed(fn, *args, **kw):
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0


def runup(pf, model, rng):
    mu, zeta = 0.08, 0.05
    speeds = np.linspace(2000, 14000, 50)
    ds = sweep(model, speeds, mu=[mu], damping_ratio=[zeta], torque=[pf.input_torque],
               progress=False)
    amp = ds.order_amplitude_m.sel(order=slice(1, 5)).values.squeeze()
    amp = amp * np.exp(rng.normal(0, 0.05, amp.shape))
    ru = check_runup(np.repeat(speeds, 5), np.tile(np.arange(1, 6), 50), amp.ravel(),
                     pf.input_torque)
    print(f"run-up: 50 speeds x 5 orders, truth mu = {mu}, zeta = {zeta}, 5 % noise")
    warm_of = {}
    for opt in ("lbfgs", "lm"):
        r, cold = _timed(fit_runup, model, ru, mu=0.04, damping_ratio=0.03, optimizer=opt)
        r, warm = _timed(fit_runup, model, ru, mu=0.04, damping_ratio=0.03, optimizer=opt)
        warm_of[opt] = warm
        print(f"  {opt:6s} cold {cold:6.2f} s  warm {warm:6.2f} s  {r.iterations:4d} it  "
              f"mu = {r.estimates['mu']:.5f}+-{r.std_errors['mu']:.5f}  zeta = "
              f"{r.estimates['damping_ratio']:.5f}+-{r.std_errors['damping_ratio']:.5f}")
    # SciPy on the same compiled residuals
    from gearjax.dynamics.periodic import coefficients_jit, fold_law
    from gearjax.dynamics.substeps import make_grid
    from gearjax.fit_runup import _RunupProblem

    omega, row = np.unique(ru.speed_rpm, return_inverse=True)
    omega = omega * np.pi / 30
    coef, per_speed = fold_law(model, coefficients_jit(model, make_grid(model, omega, 64, mu=0.2,
                                                                       zeta=0.1)),
                               jnp.asarray(omega), jnp.full(omega.shape, pf.input_torque))
    problem = _RunupProblem(
        base=model.stiffness, base_mean=model.mean_stiffness,
        coef=coef, coef_per_speed=per_speed, speeds=jnp.asarray(omega),
        torque=jnp.asarray(pf.input_torque), row_speed=jnp.asarray(row),
        row_order=jnp.asarray(ru.order - 1), log_amp=jnp.log(jnp.asarray(ru.amplitude_m)),
        start=jnp.asarray([0.04, 0.03, 1.0]), scale_d=jnp.asarray(1.0), fit_idx=(0, 1),
        orders=5, elastic_only=False, profile_error=None)
    resid = eqx.filter_jit(lambda th, q: q.residuals(q.physical(th), None, None))

    def f(x):
        return np.asarray(resid(jnp.asarray(x), problem))

    x0 = np.log([0.04, 0.03])
    f(x0)
    sp, t_sp = _timed(least_squares, f, x0, method="trf", xtol=1e-10, ftol=1e-10, gtol=1e-10)
    print(f"  SciPy least_squares (FD), same residuals: warm {t_sp:6.2f} s, {sp.nfev} "
          f"evaluations, mu = {np.exp(sp.x[0]):.5f}, zeta = {np.exp(sp.x[1]):.5f}")
    print(f"RATIO run-up warm: SciPy-FD / gearjax L-BFGS = {t_sp / warm_of['lbfgs']:.2f}x, "
          f"SciPy-FD / gearjax LM = {t_sp / warm_of['lm']:.2f}x")


def per_trace_and_law(pf, model, rng):
    speeds, mus, zeta = (3000.0, 6000.0, 9000.0), (0.05, 0.08, 0.11), 0.05
    traces = synthetic_traces(model, pf, speeds, mus, zeta, rng, **_TRACES)
    print(f"per-trace mu: 3 traces x 500 samples, truth mu = {mus}, zeta = {zeta}, 1 % noise")
    for opt in ("lm", "lbfgs"):
        r, cold = _timed(fit, model, traces, ("mu_per_trace", "damping_ratio"), mu=0.07,
                         damping_ratio=0.03, optimizer=opt)
        r, warm = _timed(fit, model, traces, ("mu_per_trace", "damping_ratio"), mu=0.07,
                         damping_ratio=0.03, optimizer=opt)
        per = ", ".join(f"{m:.4f}+-{s:.4f}" for m, s in zip(r.mu_per_trace, r.mu_per_trace_std,
                                                            strict=True))
        print(f"  {opt:6s} cold {cold:6.2f} s  warm {warm:6.2f} s  {r.iterations:4d} it  "
              f"mu = {per}  zeta = {r.estimates['damping_ratio']:.5f}")
    law_model = DTEModel(model.stiffness, friction=make_law("xu-kahraman",
                                                            pf.friction_lubricant()))
    traces = synthetic_traces(law_model, pf, speeds, (1.3,) * 3, zeta, rng, **_TRACES)
    print("Xu-Kahraman law, scale 1.3, 3 traces x 500 samples, 1 % noise")
    r, cold = _timed(fit, law_model, traces, ("friction_scale", "damping_ratio"),
                     damping_ratio=0.03)
    r, warm = _timed(fit, law_model, traces, ("friction_scale", "damping_ratio"),
                     damping_ratio=0.03)
    print(f"  lm     cold {cold:6.2f} s  warm {warm:6.2f} s  {r.iterations:4d} it  "
          f"scale = {r.estimates['friction_scale']:.4f}+-{r.std_errors['friction_scale']:.4f}"
          f"  zeta = {r.estimates['damping_ratio']:.5f}")


def main():
    pf = gearjax.load_preset("nasa-art")
    model, t_build = _timed(lambda: DTEModel(build_stiffness(pf, "ltca")))
    print(f"model (LTCA table) built in {t_build:.2f} s")
    rng = np.random.default_rng(0)
    runup(pf, model, rng)
    per_trace_and_law(pf, model, rng)


if __name__ == "__main__":
    main()
