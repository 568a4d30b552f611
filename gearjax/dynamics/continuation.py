"""Branches of period-1 orbits against speed by pseudo-arclength continuation, through folds.

The unknowns are ``z = (xi_0, xi_0', r)``: the orbit's normalised state at phase 0 and the
frequency ratio ``r = omega_n t_c`` (speed ``Omega_1 = 2 pi omega_n / (z_1 r)``). A point of
the branch solves ``F(z) = P(x_0; r) - x_0 = 0`` (two equations, three unknowns). From a point
``z`` with unit tangent ``t`` (the null vector of ``DF``: the cross product of its two rows,
oriented like the previous tangent), the predictor ``z + ds t`` is corrected by Newton on
``[F(z); t . (z - z_pred)] = 0``, which stays well posed where the branch turns back in speed
(a fold, ``dr/ds = 0``), so the coexisting orbits of a bistable range, the unstable branch
between them and the fold (jump) speeds all come out. The step ``ds`` halves when Newton fails
and grows when it converges quickly. Floquet multipliers come from ``D_x P = D_x F + I``.

Orbits are piecewise smooth where they first touch a switching surface (grazing, e.g. where
the no-impact orbit reaches zero DTE): the branch is continuous but has a kink there, which
the step control passes.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..stored import stored_jit
from .contact import Contact, NonlinearModel, params
from .model import DTEModel, Operating
from .shooting import STABLE_TOL, _multipliers
from .switching import compiled_cycle, cycle_map
from .switching_grid import compiled_coefficients, make_switching_grid, substeps_for

_NEWTON_STEPS = 8
_TOL = 1e-10


class Branch(eqx.Module):
    """Points along a branch (in order of arclength).

    Attributes:
        speed_rpm, dte_ptp_m: speed and peak-to-peak DTE of each orbit.
        x0: normalised state at phase 0 (``(N, 2)``); multipliers (``(N, 2)`` complex);
        stable: all multipliers inside the unit circle.
        folds_rpm: speeds where the branch turns back (``dr/ds`` changes sign), interpolated.
    """

    speed_rpm: np.ndarray
    dte_ptp_m: np.ndarray
    x0: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    folds_rpm: np.ndarray


def _at(p, r):
    """``p`` at the frequency ratio ``r``: ``r = omega_n t_c`` is proportional to
    ``1 / speed``, so the speed (which a friction law reads) follows."""
    return eqx.tree_at(lambda a: (a.r, a.speed), p, (r, p.speed * p.r / r))


def _residual(model, coef, p, z):
    return cycle_map(model, coef, _at(p, z[2]), z[:2]) - z[:2]


@stored_jit(label="the continuation's corrector")
def _correct(model, coef, p, z_pred, tangent):
    """Newton on the extended system from ``z_pred``. The residual and its Jacobian come from
    one forward-mode pass, and the last iteration's Jacobian gives the tangent and the
    multipliers (the point moves by that iteration's step, below the tolerance, after it), so
    the program holds one linearised copy of the cycle map (compiling it costs a third of
    what three copies did)."""
    def g(z):
        out = jnp.concatenate([_residual(model, coef, p, z), (tangent @ (z - z_pred))[None]])
        return out, out

    def body(c):
        z, k, _, _ = c
        jac, val = jax.jacfwd(g, has_aux=True)(z)
        dz = jnp.linalg.solve(jac, -val)
        return z + dz, k + 1, jnp.max(jnp.abs(dz)), jac

    def cond(c):
        _, k, size, _ = c
        return (k < _NEWTON_STEPS) & (size > _TOL * (1 + jnp.max(jnp.abs(z_pred))))

    init = (z_pred, jnp.asarray(0), jnp.asarray(jnp.inf), jnp.zeros((3, 3), z_pred.dtype))
    z, k, size, jac = jax.lax.while_loop(cond, body, init)
    jac = jac[:2]  # D F, (2, 3)
    t = jnp.cross(jac[0], jac[1])
    t = t / jnp.linalg.norm(t)
    t = jnp.where(t @ tangent < 0, -t, t)
    lam = _multipliers(jac[:, :2] + jnp.eye(2))
    ok = (size <= _TOL * (1 + jnp.max(jnp.abs(z_pred)))) & jnp.all(jnp.isfinite(z))
    return z, t, lam, ok, k


def _ptp(model, coef, p, z) -> float:
    """Peak-to-peak normalised DTE of the orbit through ``z`` (the shared cycle program)."""
    _, samples, _ = compiled_cycle(model, coef, _at(p, z[2]), z[:2])
    return float(np.ptp(np.asarray(samples[:, 0])))


def continue_branch(model: DTEModel, contact: Contact, op: Operating, stop_rpm: float, x0,
                    *, ds: float = 0.05, ds_max: float = 0.4, max_points: int = 400,
                    samples_per_cycle: int = 128, slowest_rpm: float | None = None) -> Branch:
    """Follow the period-1 orbit through ``x0`` (normalised, at ``op.speed``) toward
    ``stop_rpm``, through folds, until the speed leaves the range between the two, or
    ``max_points``.

    ``ds`` is the arclength step in the normalised ``(xi, xi', r)`` space. ``slowest_rpm``
    sets the substep grid (default the lower end of the range).
    """
    nl = NonlinearModel(model, contact)
    lin = model
    start_rpm = float(op.speed) * 30 / np.pi
    lo, hi = sorted((start_rpm, float(stop_rpm)))
    slowest = (slowest_rpm or lo) * np.pi / 30
    q = substeps_for(nl, [slowest], [op.zeta], samples_per_cycle)
    coef = compiled_coefficients(nl, make_switching_grid(nl, samples_per_cycle, q))
    p = params(nl, op)
    omega_n = float(lin.natural_frequency())
    teeth = lin.pair.pinion.teeth

    def rpm_of(r):
        return 2 * np.pi * omega_n / (teeth * r) * 30 / np.pi

    xs = float(lin.static_deflection(op.torque))
    direction = -1.0 if stop_rpm > start_rpm else 1.0  # r falls as the speed rises
    z = jnp.array([float(x0[0]), float(x0[1]), float(p.r)])
    tangent = jnp.array([0.0, 0.0, direction])
    z, tangent, lam, ok, _ = _correct(nl, coef, p, z, tangent)
    if not bool(ok):
        raise RuntimeError("continuation: the start is not a period-1 orbit")
    points = [(z, lam, _ptp(nl, coef, p, z))]
    tangents = [tangent]
    step = ds
    while len(points) < max_points:
        z_new, t_new, lam, ok, k = _correct(nl, coef, p, z + step * tangent, tangent)
        if not bool(ok) or float(jnp.linalg.norm(z_new - z)) > 3 * step:
            step /= 2
            if step < 1e-6:
                break
            continue
        z, tangent = z_new, t_new
        points.append((z, lam, _ptp(nl, coef, p, z)))
        tangents.append(tangent)
        if int(k) <= 3:
            step = min(step * 1.5, ds_max)
        speed = rpm_of(float(z[2]))
        if not lo <= speed <= hi:
            break
    zs = np.array([np.asarray(pt[0]) for pt in points])
    lams = np.array([np.asarray(pt[1]) for pt in points])
    dr = np.array([float(t[2]) for t in tangents])
    speeds = rpm_of(zs[:, 2])
    folds = []
    for i in np.nonzero(np.sign(dr[1:]) != np.sign(dr[:-1]))[0]:
        w = dr[i] / (dr[i] - dr[i + 1])
        folds.append(speeds[i] + w * (speeds[i + 1] - speeds[i]))
    return Branch(speed_rpm=speeds, dte_ptp_m=np.array([float(pt[2]) for pt in points]) * xs,
                  x0=zs[:, :2], multipliers=lams,
                  stable=np.max(np.abs(lams), -1) <= 1 + STABLE_TOL,
                  folds_rpm=np.array(folds))
