"""Identification: fit friction, damping and a stiffness scale to measured DTE traces.

Each trace (a steady-state DTE record at a known speed and torque) is modelled as the periodic
steady state of :mod:`gearjax.dynamics`, sampled at the trace's times with an unknown mesh-phase
offset ``phi_k`` and an unknown constant offset ``d_k`` (a measurement's zero is arbitrary):

    model_k(t) = delta_ss((t / t_c + phi_k) mod 1; mu, zeta, s) + d_k.

The parameters are kept physical by reparametrisation (``mu = exp(a)``, ``zeta = exp(b)``,
stiffness scale ``s = exp(c)``) and the least-squares problem is solved by Levenberg-Marquardt
(:func:`gearjax.optimisers._levenberg_marquardt`, one compiled program that also returns the
Jacobian for the statistics) with forward-mode Jacobians through the solver. Phases are
started from a scan of the cross-correlation with the model at the initial guess. Standard
errors come from the Gauss-Newton covariance ``s^2 (J^T J)^-1`` in the physical parameters,
``s^2`` the residual variance; a warning is raised when ``J^T J`` is (nearly) singular in a
fitted direction or a relative standard error exceeds 1: that parameter is not identifiable
from the data given.

Objectives that are not plain least squares go to optax (``optimizer="lbfgs"``: L-BFGS with
its zoom line search; or ``"adam"``), on the same parameters (offsets in units of the largest
trace's peak-to-peak, so every unknown is of order one), with reverse-mode gradients through
the solver. ``loss="huber"`` is the robust choice for traces with outliers or dropouts: the
residuals are first scaled by each trace's noise level (the median absolute deviation of a
least-squares pass, which outliers barely move), then the Huber loss with the classic
threshold of 1.345 noise levels (95 % efficiency for Gaussian noise) is minimised (a noise
level below ``NOISE_FLOOR`` = 1e-6 of that peak-to-peak, noise-free synthetic traces, counts as
that floor: smaller is the solver's own error). L-BFGS stops when the relative gradient is below
1e-9 or the objective stalls; a stalled fit has converged when the Gauss-Newton step still left
is below 1e-3 standard errors (rounding, not distance from the minimum, held the gradient up).
Standard errors of a Huber fit are the Gauss-Newton ones with the Huber weights ``psi(r)/r`` (the
iteratively reweighted least-squares covariance), an approximation.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .dynamics.model import DTEModel, Operating, check_load
from .dynamics.periodic import coefficients_jit, cycle_coefficients, fold_law, steady_state
from .dynamics.post import periodic_hermite
from .dynamics.substeps import make_grid
from .errors import GearInputError, SolverError
from .fitting import (  # noqa: F401  (re-exported: the fit's public names and test hooks)
    HUBER_DELTA,
    LOSSES,
    NOISE_FLOOR,
    OPTIMIZERS,
    PARAMETERS,
    PER_TRACE,
    IdentifiabilityWarning,
    _as_friction_scale,
    _checked_options,
    _jacobian,
    _noise_mad,
    _noise_rms,
    _residuals,
    _solve,
    _statistics,
)
from .stiffness import Scaled
from .stored import stored_jit
from .traces import (  # noqa: F401  (re-exported: gearjax.fit.Trace and the readers)
    MIN_DTE_PTP,
    Trace,
    check_trace,
    load_trace_csv,
    trace_from_dataarray,
)


@dataclass
class FitResult:
    """Estimates (physical units), standard errors and diagnostics of a fit."""

    estimates: dict[str, float]
    std_errors: dict[str, float]
    phases: list[float]
    offsets_m: list[float]
    rms_residual_m: float
    iterations: int
    converged: bool
    covariance: np.ndarray
    fitted: tuple[str, ...]
    warnings: list[str] = field(default_factory=list)
    model_traces: list[np.ndarray] = field(default_factory=list)
    reason: str = ""  # why it is not converged ("" when it is)
    loss: str = "l2"
    optimizer: str = "lm"
    friction_law: str = "coulomb"
    mu_per_trace: list[float] | None = None  # with --fit mu_per_trace, in the traces' order
    mu_per_trace_std: list[float] | None = None
    rms_log_residual: float | None = None  # run-up fits: rms of the log-amplitude residual

    def as_dict(self) -> dict:
        out = {"converged": self.converged, "reason": self.reason, "loss": self.loss,
               "optimizer": self.optimizer,
               "iterations": self.iterations,
               "rms_residual_m": self.rms_residual_m, "phases": self.phases,
               "offsets_m": self.offsets_m, "warnings": self.warnings}
        law = "friction_scale" in self.estimates  # mu is then the law's scale: one name
        for name in PARAMETERS + ("friction_scale",):
            if name in self.estimates and not ((law or self.mu_per_trace) and name == "mu"):
                out[name] = self.estimates[name]
                out[f"{name}_std"] = self.std_errors.get(name, 0.0)
        if self.rms_log_residual is not None:
            out["rms_log_residual"] = self.rms_log_residual
        if self.mu_per_trace is not None:
            out["mu_per_trace"] = self.mu_per_trace
            out["mu_per_trace_std"] = self.mu_per_trace_std
        out["friction_law"] = self.friction_law
        return out


class _Problem(eqx.Module):
    """Everything a fit's residuals need; arrays are leaves, so new data reuse the compile."""

    base: object
    base_mean: jax.Array
    grid: object
    speeds: jax.Array
    torques: jax.Array
    periods: jax.Array
    times: tuple
    data: tuple
    start: jax.Array  # (mu, zeta, scale, mu of trace 1, ..., mu of trace n)
    scale_d: jax.Array
    weights: jax.Array  # per trace: scale_d / (its noise level); 1 before it is estimated
    fit_idx: tuple[int, ...] = eqx.field(static=True)
    elastic_only: bool = eqx.field(static=True)
    profile_error: object = eqx.field(static=True)
    per_trace: bool = eqx.field(static=True, default=False)  # each trace its own mu
    coef: object = None  # the cycle coefficients of the base model (None: formed per call)
    coef_per_trace: bool = eqx.field(static=True, default=False)  # coef batched over traces

    def physical(self, theta):
        return self.start.at[jnp.asarray(self.fit_idx)].set(jnp.exp(theta))

    def cycles(self, p):
        m = DTEModel(Scaled(self.base, p[2]), self.elastic_only, self.profile_error,
                     mean=p[2] * self.base_mean)
        # kappa_j = k_j / k_bar does not change with the stiffness scale: the coefficients of
        # the base model serve every scale (the scale enters through r and x_s alone); a
        # friction law is folded into them per trace (fold_law)
        coef = cycle_coefficients(m, self.grid) if self.coef is None else self.coef

        def one(speed, torque, mu, coef):  # every trace shares the phase grid: one solve
            ss = steady_state(m, Operating(speed, torque, mu, p[1]), coef)
            xs = m.static_deflection(torque)
            return ss.xi * xs, ss.dxi * xs

        n = len(self.times)
        mus = p[3:3 + n] if self.per_trace else jnp.full(n, p[0])
        xi, dxi = jax.vmap(one, in_axes=(0, 0, 0, 0 if self.coef_per_trace else None))(
            self.speeds, self.torques, mus, coef)
        return [(xi[k], dxi[k]) for k in range(len(self.times))]

    def model_traces(self, p, phases, offsets):
        return [periodic_hermite(xi, dxi, self.times[k] / self.periods[k] + phases[k])
                + offsets[k] for k, (xi, dxi) in enumerate(self.cycles(p))]

    def residuals(self, p, phases, offsets):
        pred = self.model_traces(p, phases, offsets)
        return jnp.concatenate([(pk - dk) * (w / self.scale_d)
                                for pk, dk, w in zip(pred, self.data, self.weights,
                                                     strict=True)])


@stored_jit(label="the fitted model's cycles")
def _cycles(problem, p):
    return problem.cycles(p)


@eqx.filter_jit
def _model_traces(problem, p, phases, offsets):
    return problem.model_traces(p, phases, offsets)


def _traces_at(problem, y, at):
    """The model traces at ``y``: from the weighted residuals ``at[0]`` where the optimiser
    returned them (``model = data + r scale_d / weight``), else one model evaluation."""
    if at is None:
        theta, phases, offsets = y
        return _model_traces(problem, problem.physical(theta), phases, offsets)
    r = np.asarray(at[0])
    cuts = np.cumsum([d.shape[0] for d in problem.data])[:-1]
    scale, w = float(problem.scale_d), np.asarray(problem.weights)
    return [np.asarray(d) + rk * scale / wk
            for d, rk, wk in zip(problem.data, np.split(r, cuts), w, strict=True)]


def fit(
    model: DTEModel,
    traces: list[Trace],
    fit: tuple[str, ...] = ("mu", "damping_ratio"),
    *,
    mu: float = 0.05,
    damping_ratio: float = 0.05,
    stiffness_scale: float = 1.0,
    samples_per_cycle: int = 256,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_steps: int = 200,
    loss: str = "l2",
    optimizer: str | None = None,
    friction_scale: float = 1.0,
) -> FitResult:
    """Fit ``fit`` (a subset of ``mu``, ``damping_ratio``, ``stiffness_scale``, or
    ``mu_per_trace`` in place of ``mu``: one friction value per trace, the rest shared) to
    ``traces``.

    The others stay at the values given (``mu``, ``damping_ratio`` and ``stiffness_scale`` are
    the starting guesses of the fitted ones). ``loss``: ``l2`` (least squares) or ``huber``
    (robust to outliers); ``optimizer``: ``lm`` (Levenberg-Marquardt, the default for ``l2``),
    ``lbfgs`` (optax, the default for ``huber``) or ``adam`` (optax; ``max_steps`` then counts
    Adam steps, give thousands). Returns a :class:`FitResult`.

    With a friction law other than Coulomb in ``model``, the operating point's ``mu`` is the
    scale factor on that law: fit ``friction_scale`` (start ``friction_scale``) instead of
    ``mu``; the result reports it under that name.
    """
    fit, start, law, optimizer = _checked_options(
        model, fit, dict(mu=mu, damping_ratio=damping_ratio, stiffness_scale=stiffness_scale),
        friction_scale, loss, optimizer, max_steps, PARAMETERS + (PER_TRACE,), "lm")
    coulomb = law.name == "coulomb"
    per_trace = PER_TRACE in fit
    mu = start["mu"]
    if not traces:
        raise GearInputError("traces", [], "give at least one trace")
    n_tr = len(traces)
    # the fitted entries of the parameter vector (mu, zeta, scale, mu_1 .. mu_n)
    expanded = tuple(n for f in fit for n in ([f"{PER_TRACE}[{k}]" for k in range(n_tr)]
                                               if f == PER_TRACE else [f]))
    index = {**{n: i for i, n in enumerate(PARAMETERS)},
             **{f"{PER_TRACE}[{k}]": 3 + k for k in range(n_tr)}}
    checked = []
    for tr in traces:
        if not (tr.speed > 0 and tr.torque > 0):
            raise GearInputError(f"{tr.name}: speed/torque", (tr.speed, tr.torque),
                                 "must both be greater than zero")
        check_load(model, tr.torque)
        tc = float(model.pair.mesh_period(tr.speed))
        t, d = check_trace(tr.time_s, tr.dte_m, tr.name, 1.0, tc)
        checked.append((t, d, tc))
    grid = make_grid(model, np.asarray([tr.speed for tr in traces]), samples_per_cycle,
                     mu=max(mu, 0.2), zeta=max(damping_ratio, 0.1))
    speeds = jnp.asarray([tr.speed for tr in traces], dtype=float)
    torques = jnp.asarray([tr.torque for tr in traces], dtype=float)
    # the law folded in per trace: the compiled programs are the Coulomb ones
    coef, per_coef = fold_law(model, coefficients_jit(model, grid), speeds, torques)
    problem = _Problem(
        base=model.stiffness, base_mean=model.mean_stiffness, grid=grid,
        speeds=speeds, torques=torques, periods=jnp.asarray([c[2] for c in checked]),
        times=tuple(jnp.asarray(c[0]) for c in checked),
        data=tuple(jnp.asarray(c[1]) for c in checked),
        start=jnp.asarray([start[n] for n in PARAMETERS] + [mu] * n_tr, dtype=float),
        scale_d=jnp.asarray(max(np.ptp(c[1]) for c in checked)),
        weights=jnp.ones(len(checked)),
        fit_idx=tuple(index[n] for n in expanded),
        elastic_only=model.friction_on_elastic_only, profile_error=model.profile_error,
        per_trace=per_trace, coef=coef, coef_per_trace=per_coef)

    # starting phases and offsets: scan the phase against the model at the starting guess
    phases0, offsets0 = [], []
    m_s = samples_per_cycle
    for k, (xi, _) in enumerate(jax.tree_util.tree_map(np.asarray,
                                                        _cycles(problem, problem.start))):
        t, d, tc = checked[k]
        trial = np.arange(m_s) / m_s
        idx = np.floor(np.mod(t[None, :] / tc + trial[:, None], 1.0) * m_s).astype(int) % m_s
        pred = np.asarray(xi)[idx]
        off = (d[None, :] - pred).mean(1)
        best = int(np.argmin(((pred + off[:, None] - d[None, :]) ** 2).sum(1)))
        phases0.append(trial[best])
        offsets0.append(off[best])
    theta0 = jnp.asarray(np.log(np.asarray(problem.start)[list(problem.fit_idx)]))
    y0 = (theta0, jnp.asarray(phases0), jnp.asarray(offsets0))
    noise_of = _noise_rms if loss == "l2" else _noise_mad
    y, iterations, converged, stop, at = _solve(problem, y0, "l2", optimizer, max_steps, rtol,
                                                atol)
    if len(checked) > 1 or loss == "huber":
        # traces may differ in noise: weight each by its own residual level, and refit (the
        # Huber loss needs the residuals in noise levels)
        pred = _traces_at(problem, y, at)
        n_par = (len(problem.fit_idx) + 2 * len(checked)) / len(checked)
        noise = np.array([noise_of(np.asarray(pk) - c[1], n_par)
                          for pk, c in zip(pred, checked, strict=True)])
        noise = np.maximum(noise, NOISE_FLOOR * float(problem.scale_d))
        weights = float(problem.scale_d) / noise
        problem = eqx.tree_at(lambda q: q.weights, problem, jnp.asarray(weights))
        y, more, converged, stop, at = _solve(problem, y, loss, optimizer, max_steps, rtol, atol,
                                              NOISE_FLOOR * weights.max())
        iterations += more
    theta, phases, offsets = y
    p_hat = problem.physical(theta)
    est = {n: float(p_hat[i]) for n, i in index.items()}
    fit_names, fit = fit, expanded  # per fitted entry from here on

    # Gauss-Newton covariance s^2 (J^T J)^-1 in the physical parameters (and the nuisances);
    # residuals and Jacobian are both in units of scale_d, which cancels.
    if at is None:
        at = _jacobian(problem, p_hat, phases, offsets)
    r, jac = (np.asarray(x) for x in at)
    if not (np.isfinite(r).all() and np.isfinite(jac).all()):
        raise SolverError(f"the residuals or their Jacobian are not finite at the estimate "
                          f"({', '.join(f'{n} = {est[n]:.4g}' for n in fit)}): no standard "
                          "errors")
    cov, std, warns = _statistics(r, jac, loss, fit, est, "the phase/offset nuisances",
                                  "these traces")
    if not coulomb:
        fit_names, warns = _as_friction_scale(est, std, fit_names, warns)
    per = [f"{PER_TRACE}[{k}]" for k in range(n_tr)] if per_trace else None
    for w in warns:
        warnings.warn(w, IdentifiabilityWarning, stacklevel=2)
    model_traces = [np.asarray(x) for x in _traces_at(problem, y, (r, jac))]
    rms = float(np.sqrt(np.mean(np.concatenate(
        [(mt - c[1]) ** 2 for mt, c in zip(model_traces, checked, strict=True)]))))
    # the residual of the best constant per trace: a fit must explain more than that
    spread = float(np.sqrt(np.mean(np.concatenate([(c[1] - c[1].mean()) ** 2
                                                    for c in checked]))))
    reason = "" if converged else f"the optimiser stopped: {stop}"
    finite = all(math.isfinite(v) for v in (*est.values(), *std.values(), rms))
    if not finite:
        converged, reason = False, "non-finite estimates or residual"
    elif not rms < spread:
        converged = False
        reason = (f"the rms residual {rms:.4g} m is not smaller than the traces' own rms "
                  f"about their means, {spread:.4g} m: the model does not explain the data")
    return FitResult(
        estimates=est, std_errors=std, phases=[float(x) % 1.0 for x in phases],
        offsets_m=[float(x) for x in offsets], rms_residual_m=rms,
        iterations=iterations, converged=converged, covariance=cov[
            :len(fit), :len(fit)], fitted=fit_names, warnings=warns, model_traces=model_traces,
        reason=reason, loss=loss, optimizer=optimizer, friction_law=law.describe(),
        mu_per_trace=None if per is None else [est[n] for n in per],
        mu_per_trace_std=None if per is None else [std[n] for n in per])
