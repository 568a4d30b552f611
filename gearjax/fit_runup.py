"""Identification from run-up data: mesh-order amplitudes of the DTE against speed.

Rig data usually come as order tracks: the amplitude ``A_n`` of ``A_n cos(2 pi n tau + p)``
(the sweep's ``order_amplitude_m``) of mesh orders ``n`` at many speeds, from order tracking of
the encoders during a slow run-up or coast-down. Each row ``(speed, order, amplitude)`` is
modelled by the same order of the periodic steady state at that speed (quasi-static run-up:
the speed changes slowly against the mesh dynamics), and the residuals are in log amplitude,

    r_i = log A_model(speed_i, order_i; mu, zeta, s) - log A_i,

so that every order and speed counts by its relative error, not by its size (the resonance
peaks would dominate an absolute loss). There are no phase or offset nuisances: amplitudes
carry none. All speeds are solved in one batched call on one phase grid, and
Levenberg-Marquardt (the default, as for traces) or optax's L-BFGS minimise the sum of
squares; standard errors are the Gauss-Newton ones of :mod:`gearjax.fitting`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .dynamics.model import DTEModel, Operating, check_load
from .dynamics.periodic import coefficients_jit, fold_law, steady_state
from .dynamics.post import order_amplitudes
from .dynamics.substeps import make_grid
from .errors import GearInputError, SolverError
from .fit import FitResult
from .fitting import (
    PARAMETERS,
    IdentifiabilityWarning,
    _as_friction_scale,
    _checked_options,
    _jacobian,
    _solve,
    _statistics,
)
from .stiffness import Scaled
from .stored import stored_jit


@dataclass(frozen=True)
class Runup:
    """Order amplitudes against speed at one torque: rows of ``speed_rpm``, ``order`` (a mesh
    order, 1, 2, ...) and ``amplitude_m`` (m)."""

    speed_rpm: np.ndarray
    order: np.ndarray
    amplitude_m: np.ndarray
    torque: float
    name: str = "run-up"


def check_runup(speed_rpm, order, amplitude_m, torque: float, name: str = "run-up",
                max_order: int = 20) -> Runup:
    """Validate run-up rows; errors name the column and the row."""
    sp, od, am = (np.asarray(x, dtype=float) for x in (speed_rpm, order, amplitude_m))
    if not (sp.ndim == od.ndim == am.ndim == 1 and sp.shape == od.shape == am.shape):
        raise GearInputError(name, f"{sp.shape}", "speed_rpm, order and amplitude_m must be "
                             "columns of the same length")
    if sp.size < 3:
        raise GearInputError(name, f"{sp.size} rows", "needs at least 3 rows")
    checks = (("speed_rpm", sp, (sp > 0) & (sp <= 1e7), "must lie in (0, 1e7] rpm"),
              ("order", od, (od >= 1) & (od <= max_order) & (od == np.round(od)),
               f"must be a whole mesh order 1 ... {max_order}"),
              ("amplitude_m", am, (am > 0) & (am < 1e-2), "must lie in (0, 1 cm) (metres: "
               "1.2e-6, not 1.2 um; a zero amplitude has no logarithm)"))
    for col, arr, ok, allowed in checks:
        bad = np.nonzero(~(np.isfinite(arr) & ok))[0]
        if bad.size:
            raise GearInputError(f"{name}: {col}", arr[bad[0]], f"row {bad[0] + 1} {allowed}")
    rows = np.stack([sp, od], 1)
    if np.unique(rows, axis=0).shape[0] != rows.shape[0]:
        raise GearInputError(f"{name}: speed_rpm, order", "duplicates", "give each (speed, "
                             "order) pair once")
    if not (isinstance(torque, (int, float)) and math.isfinite(torque) and torque > 0):
        raise GearInputError("torque", torque, "must be greater than zero (N m)")
    return Runup(sp, od.astype(int), am, float(torque), name)


def load_runup_csv(path: str | Path, torque: float) -> Runup:
    """Read a run-up CSV with columns ``speed_rpm``, ``order``, ``amplitude_m`` (others are
    ignored)."""
    from .reading import numeric_columns, read_table

    header, rows = read_table(path, "--runup")
    need = ["speed_rpm", "order", "amplitude_m"]
    if any(c not in header for c in need):
        raise GearInputError(f"{Path(path).name}: columns", ",".join(header)[:80],
                             "needs the columns speed_rpm, order and amplitude_m")
    cols = numeric_columns(path, header, rows, need)
    return check_runup(cols["speed_rpm"], cols["order"], cols["amplitude_m"], torque,
                       Path(path).name)


class _RunupProblem(eqx.Module):
    """The log-amplitude residuals of a run-up (the problem interface of gearjax.fitting)."""

    base: object
    base_mean: jax.Array
    coef: object  # cycle coefficients of the base model, with the friction law at each speed
    speeds: jax.Array  # the distinct speeds (rad/s)
    torque: jax.Array
    row_speed: jax.Array  # per row: index into speeds
    row_order: jax.Array  # per row: mesh order - 1
    log_amp: jax.Array
    start: jax.Array  # (mu, zeta, stiffness scale)
    scale_d: jax.Array
    fit_idx: tuple[int, ...] = eqx.field(static=True)
    coef_per_speed: bool = eqx.field(static=True)  # coef batched over the speeds (a law)
    orders: int = eqx.field(static=True)
    elastic_only: bool = eqx.field(static=True)
    profile_error: object = eqx.field(static=True)
    times: tuple = ()  # no phase or offset nuisances

    def physical(self, theta):
        return self.start.at[jnp.asarray(self.fit_idx)].set(jnp.exp(theta))

    def amplitudes(self, p):
        """Order amplitudes (m), shape ``(speeds, orders)``."""
        # every stiffness scale shares the coefficients (kappa_j = k_j / k_bar), and the law's
        # coefficient depends on the nominal speed and load only: both are folded in already
        m = DTEModel(Scaled(self.base, p[2]), self.elastic_only, self.profile_error,
                     mean=p[2] * self.base_mean)
        xs = m.static_deflection(self.torque)

        def at(speed, coef):
            return steady_state(m, Operating(speed, self.torque, p[0], p[1]), coef).xi * xs

        if self.coef_per_speed:
            xi = jax.vmap(at)(self.speeds, self.coef)
        else:  # one batched solve (the speeds on the trailing axis inside)
            xi = at(self.speeds, self.coef)
        return order_amplitudes(xi, self.orders)

    def residuals(self, p, phases, offsets):
        amp = self.amplitudes(p)[self.row_speed, self.row_order]
        return jnp.log(amp) - self.log_amp


_amplitudes_jit = stored_jit(lambda problem, p: problem.amplitudes(p),
                             label="the run-up fit's order amplitudes")



def fit_runup(
    model: DTEModel,
    runup: Runup,
    fit: tuple[str, ...] = ("mu", "damping_ratio"),
    *,
    mu: float = 0.05,
    damping_ratio: float = 0.05,
    stiffness_scale: float = 1.0,
    friction_scale: float = 1.0,
    samples_per_cycle: int = 64,
    max_steps: int = 500,
    loss: str = "l2",
    optimizer: str | None = None,
) -> FitResult:
    """Fit ``fit`` (``mu`` or ``friction_scale``, ``damping_ratio``, ``stiffness_scale``) to
    the order amplitudes of a run-up (module docstring). ``optimizer``: ``lm`` (the default for
    ``l2``), ``lbfgs`` (optax, the default for ``huber``) or ``adam``; ``loss``: ``l2`` or
    ``huber`` (of the log residuals: not in noise levels, the log residual is already
    relative). ``samples_per_cycle`` (default 64) must exceed twice the highest order.

    The result's ``rms_residual_m`` is the rms of ``A_model - A`` (m); ``model_traces`` holds
    one array, the model's amplitude of every row.
    """
    fit, start, law, optimizer = _checked_options(
        model, fit, dict(mu=mu, damping_ratio=damping_ratio, stiffness_scale=stiffness_scale),
        friction_scale, loss, optimizer, max_steps, PARAMETERS + ("friction_scale",), "lm")
    if not isinstance(runup, Runup):
        raise GearInputError("runup", type(runup).__name__, "must be a Runup (check_runup)")
    check_load(model, runup.torque)
    orders = int(runup.order.max())
    if isinstance(samples_per_cycle, bool) or not isinstance(samples_per_cycle, int) or \
            samples_per_cycle <= 2 * orders + 1:
        raise GearInputError("samples_per_cycle", samples_per_cycle,
                             f"must be an integer above {2 * orders + 1} (orders up to {orders})")
    speeds_rpm, row_speed = np.unique(runup.speed_rpm, return_inverse=True)
    omega = speeds_rpm * math.pi / 30
    grid = make_grid(model, omega, samples_per_cycle, mu=max(start["mu"], 0.2),
                     zeta=max(damping_ratio, 0.1))
    coef, per_speed = fold_law(model, coefficients_jit(model, grid), jnp.asarray(omega),
                               jnp.full(omega.shape, runup.torque))
    problem = _RunupProblem(
        base=model.stiffness, base_mean=model.mean_stiffness, coef=coef,
        coef_per_speed=per_speed,
        speeds=jnp.asarray(omega), torque=jnp.asarray(runup.torque, dtype=float),
        row_speed=jnp.asarray(row_speed), row_order=jnp.asarray(runup.order - 1),
        log_amp=jnp.log(jnp.asarray(runup.amplitude_m)),
        start=jnp.asarray([start[n] for n in PARAMETERS], dtype=float),
        scale_d=jnp.asarray(1.0), fit_idx=tuple(PARAMETERS.index(n) for n in fit),
        orders=orders, elastic_only=model.friction_on_elastic_only,
        profile_error=model.profile_error)
    theta0 = jnp.log(problem.start[jnp.asarray(problem.fit_idx)])
    empty = jnp.zeros((0,))
    y, iterations, converged, stop, at = _solve(problem, (theta0, empty, empty), loss,
                                                optimizer, max_steps)
    p_hat = problem.physical(y[0])
    est = {n: float(p_hat[i]) for i, n in enumerate(PARAMETERS)}
    if at is None:
        at = _jacobian(problem, p_hat, empty, empty)
    r, jac = (np.asarray(x) for x in at)
    if not (np.isfinite(r).all() and np.isfinite(jac).all()):
        raise SolverError("the run-up residuals or their Jacobian are not finite at the "
                          f"estimate ({', '.join(f'{n} = {est[n]:.4g}' for n in fit)})")
    cov, std, warns = _statistics(r, jac, loss, fit, est, "", "this run-up")
    names = fit
    if law.name != "coulomb":
        names, warns = _as_friction_scale(est, std, names, warns)
    for w in warns:
        warnings.warn(w, IdentifiabilityWarning, stacklevel=2)
    model_amp = np.asarray(_amplitudes_jit(problem, p_hat))[row_speed, runup.order - 1]
    rms_log = float(np.sqrt(np.mean(r**2)))
    spread = float(np.std(np.log(runup.amplitude_m)))
    reason = "" if converged else f"the optimiser stopped: {stop}"
    if not all(math.isfinite(v) for v in (*est.values(), *std.values(), rms_log)):
        converged, reason = False, "non-finite estimates or residual"
    elif not rms_log < spread:
        converged = False
        reason = (f"the rms log-amplitude residual {rms_log:.3g} is not smaller than the "
                  f"spread of the log amplitudes, {spread:.3g}: the model does not explain "
                  "the data")
    return FitResult(
        estimates=est, std_errors=std, phases=[], offsets_m=[],
        rms_residual_m=float(np.sqrt(np.mean((model_amp - runup.amplitude_m) ** 2))),
        iterations=iterations, converged=converged, covariance=cov[:len(fit), :len(fit)],
        fitted=names, warnings=warns, model_traces=[model_amp], reason=reason, loss=loss,
        optimizer=optimizer, friction_law=law.describe(), rms_log_residual=rms_log)
