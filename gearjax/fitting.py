"""What every identification in gearjax shares: the fitted names and their start values, one
pass of an optimiser (:mod:`gearjax.optimisers`: Levenberg-Marquardt; L-BFGS and Adam from
optax) and when it has converged, the noise levels, the Jacobian and the Gauss-Newton
statistics.

A problem is any equinox module with ``start`` (the physical parameter vector), ``fit_idx``
(static: its fitted entries), ``scale_d`` (the residuals' unit), ``times`` (one entry per trace
with a phase and an offset nuisance; empty for none), ``physical(theta)`` (``theta`` the logs of
the fitted entries) and ``residuals(p, phases, offsets)``.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .errors import GearInputError, check_count
from .optimisers import (  # noqa: F401  (re-exported: the fits import them from here)
    HUBER_DELTA,
    LOSSES,
    OPTIMIZERS,
    Progress,
    _levenberg_marquardt,
    _optax_minimise,
    _residuals,
    progress_line,
)
from .stored import stored_jit

PARAMETERS = ("mu", "damping_ratio", "stiffness_scale")
PER_TRACE = "mu_per_trace"
"""One friction value per trace (with a friction law: one scale per trace), the others shared."""


class IdentifiabilityWarning(UserWarning):
    """A fitted parameter is (nearly) not determined by the traces."""


@stored_jit(label="the fit's Jacobian")
def _jacobian(problem, p, phases, offsets):
    """Residuals and their Jacobian in the physical fitted parameters and the nuisances."""
    n_fit, n_tr = len(problem.fit_idx), len(problem.times)
    idx = jnp.asarray(problem.fit_idx)

    def r_of(vec):
        q = p.at[idx].set(vec[:n_fit])
        return problem.residuals(q, vec[n_fit:n_fit + n_tr], vec[n_fit + n_tr:])

    vec = jnp.concatenate([p[idx], phases, offsets])
    return r_of(vec), jax.jacfwd(r_of)(vec)


def _noise_rms(residual, n_par):
    return float(np.sqrt(np.sum(residual**2) / max(residual.size - n_par, 1)))


def _noise_mad(residual, n_par):
    """Noise level from the median absolute deviation (outliers barely move it)."""
    return float(1.4826 * np.median(np.abs(residual - np.median(residual))))


NOISE_FLOOR = 1e-6
"""The smallest noise level residuals are taken to have, in their units (``scale_d``: the
largest peak-to-peak of the traces; log amplitude for a run-up): the steady-state solver's own
accuracy is 1e-7 ... 1e-8 of the peak-to-peak, so a smaller "noise" is the solver's, not the
data's (noise-free synthetic traces)."""

STEP_LEFT = 1e-3
"""An optax fit whose gradient test rounding prevents has converged when the Gauss-Newton step
still left is below this many standard errors (:func:`_step_left`)."""


def _irls_weights(r, loss: str) -> np.ndarray:
    """The row weights of the Gauss-Newton model of ``loss`` at residuals ``r``: the Huber
    weights ``psi(r) / r`` (iteratively reweighted least squares), ones for ``l2``."""
    if loss == "huber":
        return np.minimum(1.0, HUBER_DELTA / np.maximum(np.abs(r), 1e-300))
    return np.ones_like(r)


def _step_left(r, jac, loss: str, noise_floor: float) -> float:
    """The Gauss-Newton (for Huber: IRLS) step still left from the point of the residuals
    ``r`` and their Jacobian ``jac``, in standard errors: ``sqrt(g^T H^+ g / s^2)``, ``s^2``
    the residual variance (at least ``noise_floor^2``). Free of the parameters' and the
    residuals' scales, where a gradient norm is not."""
    r, jac = np.asarray(r), np.asarray(jac)
    w = _irls_weights(r, loss)  # psi(r) = w r
    g = jac.T @ (w * r)
    h = jac.T @ (w[:, None] * jac)
    s2 = max(float(w * r @ r) / max(jac.shape[0] - jac.shape[1], 1), noise_floor**2)
    left = float(g @ np.linalg.lstsq(h, g, rcond=1e-13)[0]) / s2
    return math.sqrt(max(left, 0.0)) if math.isfinite(left) else math.inf


def _solve(problem, y0, loss, optimizer, max_steps, rtol=1e-8, atol=1e-10,
           noise_floor=NOISE_FLOOR):
    """One pass of the chosen optimiser from ``y0``: ``(y, steps, converged, why, at)``;
    ``at``: the residuals and the physical Jacobian at ``y`` where the pass formed them, else
    None (then :func:`_jacobian` forms them). ``noise_floor``: :data:`NOISE_FLOOR` in the
    residuals' units."""
    if optimizer == "lm":
        y, steps, ok, r, jac = _levenberg_marquardt(problem, y0, max_steps, rtol, atol)
        steps, ok = int(steps), bool(ok)
        why = "" if ok else (f"Levenberg-Marquardt stopped after {steps} steps (max_steps)"
                             if steps >= max_steps else "Levenberg-Marquardt: the residuals "
                             "are not finite")
        return y, steps, ok, why, (r, jac)
    # the loss, the step budget and the tolerance are inputs: one program serves them all
    gtol = 1e-9 if optimizer == "lbfgs" else 1e-5
    y, steps, g = _optax_minimise(problem, y0, loss == "huber", optimizer, max_steps, 1e-9)
    if g <= gtol:
        return y, steps, True, "", None
    theta, phases, offsets = y
    at = _jacobian(problem, problem.physical(theta), phases, offsets)
    left = _step_left(*at, loss, noise_floor)
    ok = left <= STEP_LEFT
    why = "" if ok else (f"{optimizer} stopped after {steps} steps, relative gradient {g:.3g}, "
                         f"{left:.3g} standard errors from the minimum")
    return y, steps, ok, why, at


def _checked_options(model, fit, start: dict, friction_scale, loss, optimizer, max_steps,
                     allowed, l2_default: str):
    """Validate a fit's names, start values and options; with a friction law ``mu`` is its
    scale (``friction_scale``). Returns ``(fit, start, law, optimizer)``."""
    law = model.friction
    coulomb = law.name == "coulomb"
    fit = tuple(fit)
    if "friction_scale" in fit:
        if coulomb:
            raise GearInputError("fit", "friction_scale", "scales a friction law; with the "
                                 "Coulomb law fit mu")
        if "mu" in fit:
            raise GearInputError("fit", ",".join(fit), "give mu or friction_scale, not both")
        fit = tuple("mu" if n == "friction_scale" else n for n in fit)
        start["mu"] = friction_scale
    elif "mu" in fit and not coulomb:
        raise GearInputError("fit", "mu", f"with the {law.name} law mu is its scale factor: "
                             "fit friction_scale")
    elif not coulomb:
        start["mu"] = friction_scale
    if loss not in LOSSES:
        raise GearInputError("loss", loss, f"must be one of {', '.join(LOSSES)}")
    optimizer = optimizer or (l2_default if loss == "l2" else "lbfgs")
    if optimizer not in OPTIMIZERS:
        raise GearInputError("optimizer", optimizer, f"must be one of {', '.join(OPTIMIZERS)}")
    if optimizer == "lm" and loss != "l2":
        raise GearInputError("optimizer", optimizer, f"solves least squares only; the {loss} "
                             "loss needs lbfgs or adam")
    check_count("max_steps", max_steps)
    fit = tuple(fit)
    for name in fit:
        if name not in allowed:
            raise GearInputError("fit", name, f"must be among {', '.join(allowed)}")
    if not fit or len(set(fit)) != len(fit):
        raise GearInputError("fit", ",".join(fit), "name each fitted parameter once")
    per_trace = PER_TRACE in fit
    if per_trace and "mu" in fit:
        raise GearInputError("fit", ",".join(fit), "give mu (shared) or mu_per_trace, not both")
    for name, value in start.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise GearInputError(name, value, "must be a finite number >= 0")
        if (name in fit or (name == "mu" and per_trace)) and not value > 0:
            raise GearInputError(name, value, "a fitted parameter's start value must be > 0")
    if not start["stiffness_scale"] > 0:
        raise GearInputError("stiffness_scale", start["stiffness_scale"], "must be > 0")
    return fit, start, law, optimizer


def _statistics(r, jac, loss: str, fit, est: dict, nuisances: str, data: str):
    """Gauss-Newton covariance ``s^2 (J^T J)^-1`` of the fitted parameters (first columns of
    ``jac``) and the identifiability warnings: ``(cov, std, warnings)``."""
    dof = max(jac.shape[0] - jac.shape[1], 1)
    if loss == "huber":  # IRLS: Huber weights psi(r)/r on the rows
        w = np.sqrt(_irls_weights(r, loss))
        r, jac = r * w, jac * w[:, None]
    s2 = float(r @ r) / dof
    jtj = jac.T @ jac
    col = np.sqrt(np.maximum(np.diag(jtj), 1e-300))
    scaled = jtj / np.outer(col, col)
    eig = np.linalg.eigvalsh(scaled)
    cond = float(eig.max() / max(eig.min(), 1e-300))
    cov = np.linalg.pinv(scaled, rcond=1e-13) / np.outer(col, col) * s2
    std = {n: float(np.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(fit)}
    warns = []
    if cond > 1e12:
        warns.append(f"J^T J is nearly singular (condition {cond:.2g}): some combination of "
                     f"{', '.join(fit)}{' and ' + nuisances if nuisances else ''} is not "
                     "determined")
    for n in fit:
        if not std[n] < abs(est[n]):
            warns.append(f"{n} is not identifiable from {data}: standard error "
                         f"{std[n]:.3g} exceeds the estimate {est[n]:.3g}")
    return cov, std, warns


def _as_friction_scale(est: dict, std: dict, names, warns):
    """With a friction law, report ``mu`` (its scale) as ``friction_scale``."""
    est["friction_scale"] = est["mu"]
    if "mu" in std:
        std["friction_scale"] = std.pop("mu")
    return (tuple("friction_scale" if n == "mu" else n for n in names),
            [w.replace("mu is not", "friction_scale is not") for w in warns])
