"""Periodic orbits of the nonlinear mesh by shooting, their Floquet multipliers and period.

A period-``n`` orbit is a fixed point of ``P^n`` (``P`` the one-cycle map of
:mod:`~gearjax.dynamics.switching`). :func:`shoot` solves ``P^n(x) - x = 0`` by Newton's method
with the monodromy ``D P^n`` from forward-mode differentiation through the
located switches; the eigenvalues of ``D P^n`` at the orbit are its Floquet multipliers (all
inside the unit circle: stable; one through -1: period doubling; through +1: a fold, where the
response jumps). Gradients of an orbit with respect to the parameters follow from the implicit
function theorem (see :func:`shoot`).

:func:`find_orbit` is what a rig does: it marches from a start until the transient has died,
reads the period (1..8) off the Poincare samples (the state at phase 0 of each cycle), and
polishes the orbit by shooting; a response with no period up to ``MAX_PERIOD`` within the
settling budget (quasi-periodic, chaotic, or still settling) is reported as period 0 with its
Poincare samples, and one whose amplitude grows without bound as period -1.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .contact import NonlinearModel, Params
from .switching import CycleStats, Pass, advance, cycle, cycle_map, prepare
from .switching_grid import SwitchingCoefficients

MAX_PERIOD = 8
POINCARE = 2 * MAX_PERIOD  # Poincare samples kept after the transient
STABLE_TOL = 1e-7  # |lambda| above 1 + this is unstable
_PERIOD_TOL = 1e-6  # Poincare samples repeating to this (over the DTE scale) have that period
NEWTON_TOL = 1e-11  # shooting's step tolerance, relative to the state
NEWTON_STEPS = 12  # and its most Newton iterations
UNBOUNDED = 1e3
"""A settled response reaching this many static deflections has no bounded steady state: its
amplitude grows through the back-side impacts (the multipliers of the orbit it left exceed 1).
Reported as period -1."""


def _multipliers(jac: Array) -> Array:
    """Eigenvalues of a 2x2 real matrix, complex (closed form: differentiable, no LAPACK)."""
    half_tr = 0.5 * (jac[0, 0] + jac[1, 1])
    det = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
    disc = jnp.sqrt((half_tr**2 - det).astype(complex))
    return jnp.stack([half_tr + disc, half_tr - disc])


class Orbit(eqx.Module):
    """A fixed point of ``P^period`` (normalised state at phase 0) and its stability."""

    x0: Array
    period: Array
    multipliers: Array
    stable: Array
    converged: Array


def power_map(model, coef, p, x, period):
    return advance(model, coef, p, x, period)


def _power_and_points(model, pre: Pass, x, period):
    """``P^n(x)`` and the states ``P^k(x)`` after ``k = 1 .. MAX_PERIOD`` cycles
    (``(MAX_PERIOD, 2)``; rows past ``n`` hold ``x``): what :func:`minimal_period` reads, from
    the same pass."""
    def body(k, c):
        y, points = c
        y = cycle_map(model, pre, pre.p, y)
        return y, jnp.where(k < MAX_PERIOD, points.at[k].set(y), points)

    return jax.lax.fori_loop(0, period, body, (x, jnp.broadcast_to(x, (MAX_PERIOD, 2))))


def _power_and_first(model, pre: Pass, x, period):
    """``P^n(x)``, and the samples and :class:`~gearjax.dynamics.switching.CycleStats` of
    the first of those cycles (no derivatives: what a sweep reports of a period-1 orbit)."""
    def body(k, c):
        y, samples, stats = c
        y, s, st = cycle(model, pre, pre.p, y)
        first = k == 0
        samples = jnp.where(first, jax.lax.stop_gradient(s), samples)
        stats = jax.tree_util.tree_map(lambda a, b: jnp.where(first, a, b),
                                       jax.lax.stop_gradient(st), stats)
        return y, samples, stats

    y, samples, stats = jax.lax.fori_loop(0, period, body, (x, *_no_pass(pre, x.dtype)))
    return y, (samples, stats)


def _no_pass(pre: Pass, dtype):
    """Zero samples and statistics of a pass over ``pre``'s cycle (a loop's first carry)."""
    zero = jnp.zeros((), dtype)
    return (jnp.zeros((pre.coef.grid.samples_per_cycle, 2), dtype),
            CycleStats(zero, zero, zero, zero))


@eqx.filter_jit
def _value_and_jac(model, pre: Pass, x, period, collect: bool = False, sampled: bool = False):
    """``P^n(x)``, ``D P^n(x)`` and (``collect``) :func:`_power_and_points`'s states or
    (``sampled``) :func:`_power_and_first`'s samples and statistics, else None, from one
    forward-mode pass; compiled on its own, so that each Newton iteration and every solver
    that shoots share one trace."""
    def f(y):
        if collect:
            out, extra = _power_and_points(model, pre, y, period)
        elif sampled:
            out, extra = _power_and_first(model, pre, y, period)
        else:
            out, extra = power_map(model, pre, pre.p, y, period), None
        return out, (out, extra)

    jac, (val, extra) = jax.jacfwd(f, has_aux=True)(x)
    return val, jac, jax.lax.stop_gradient(extra)


def shoot(model: NonlinearModel, coef: SwitchingCoefficients | Pass, p: Params, x_start: Array,
          period=1, *, tol: float = NEWTON_TOL, max_steps: int = NEWTON_STEPS,
          differentiable: bool = True) -> Orbit:
    """Newton on ``P^period(x) - x`` from ``x_start``; jittable, ``period`` may be traced.

    Each iteration takes ``P^n`` and its Jacobian ``D P^n`` from one forward-mode pass
    (``jax.jacfwd`` with the value as auxiliary output). The converged ``x`` then goes through
    one implicit-function step ``x - (D P^n - I)^-1 (P^n(x) - x)`` with the last iteration's
    Jacobian held constant (and one plain pass of the map for ``P^n(x)``), which leaves the
    value unchanged (the residual is ~1e-12) and gives exactly the implicit-function
    derivative ``dx/dtheta = -(D P^n - I)^-1 dP^n/dtheta`` in forward and reverse mode. The
    multipliers are that Jacobian's eigenvalues (taken within ``tol`` of the orbit).
    (optimistix's Newton gives the same orbits, but measured about 6x slower here: its
    Jacobian path evaluates the map several times per iteration.)

    With ``differentiable=False`` (callers that need no derivatives of the orbit, such as the
    sweeps) no pass follows the loop: the orbit moves by the square of the last step (below
    1e-20) and the compiled program holds one copy of the map fewer.
    """
    return _shoot(model, coef, p, x_start, period, tol, max_steps, differentiable, False)[0]


def shoot_sampled(model, coef, p, x_start, period=1):
    """``(orbit, (samples, stats))``: :func:`shoot` with ``differentiable=False``, and the
    samples and :class:`~gearjax.dynamics.switching.CycleStats` of the first cycle from the
    last point where Newton took ``P^n`` and its Jacobian: within the step tolerance of the
    orbit (a relative ``NEWTON_TOL``) once it has converged, so that a caller that reports a
    period-1 orbit's samples needs no further pass over the cycle."""
    return _shoot(model, coef, p, x_start, period, NEWTON_TOL, NEWTON_STEPS, False, False,
                  True)


def _shoot(model, coef, p, x_start, period, tol, max_steps, differentiable, collect,
           sampled=False):
    """:func:`shoot`, and (``collect``) the states after ``1 .. MAX_PERIOD`` cycles from the
    last Newton iterate (within ``tol`` of the orbit: what :func:`polished` reads its minimal
    period from, with no further pass over the map), or (``sampled``) that iterate's
    first-cycle samples and statistics (:func:`shoot_sampled`), else None."""
    pre = prepare(model, coef, p)  # the law and the substep maps, once

    def body(c):
        x, k, _, _, _, _ = c
        val, jac, extra = _value_and_jac(model, jax.lax.stop_gradient(pre), x, period,
                                         collect, sampled)
        dx = jnp.linalg.solve(jac - jnp.eye(2), x - val)
        return x + dx, k + 1, jnp.max(jnp.abs(dx)), jac, val - x, extra

    def cond(c):
        x, k, size, _, _, _ = c
        return (k < max_steps) & (size > tol * (1 + jnp.max(jnp.abs(x)))) & jnp.isfinite(size)

    x_start = jax.lax.stop_gradient(x_start)
    if collect:
        extra = jnp.broadcast_to(x_start, (MAX_PERIOD, 2))
    elif sampled:
        extra = _no_pass(pre, x_start.dtype)
    else:
        extra = None
    init = (x_start, jnp.asarray(0), jnp.asarray(1e300), jnp.eye(2), jnp.zeros_like(x_start),
            extra)
    x, _, size, jac, res, points = jax.lax.while_loop(cond, body, init)
    x = jax.lax.stop_gradient(x)
    if differentiable:
        # the implicit-function step, with the last iteration's Jacobian (at a point within
        # tol of x; the multipliers move by as little): derivatives with respect to p flow
        # only through this value of the map
        res = power_map(model, pre, pre.p, x, period) - x
        x0 = x - jnp.linalg.solve(jax.lax.stop_gradient(jac) - jnp.eye(2), res)
    else:
        x0 = x
    lam = _multipliers(jac)
    scale = 1 + jnp.max(jnp.abs(x))
    ok = jnp.all(jnp.isfinite(x0)) & (jnp.max(jnp.abs(res)) <= 1e-7 * scale) & (
        size <= 1e-6 * scale)
    orbit = Orbit(x0=x0, period=jnp.asarray(period), multipliers=lam,
                  stable=ok & (jnp.max(jnp.abs(lam)) <= 1 + STABLE_TOL), converged=ok)
    return orbit, points


def poincare(model, coef, p, x, count: int = POINCARE):
    """The states at phase 0 of ``count`` successive cycles from ``x`` (``(count, 2)``)."""
    coef = prepare(model, coef, p)  # the law and the substep maps, once

    def body(x, _):
        x1 = cycle_map(model, coef, p, x)
        return x1, x1

    return jax.lax.scan(body, x, None, length=count)[1]


def detect_period(samples: Array) -> Array:
    """Smallest ``n <= MAX_PERIOD`` with ``samples[k + n] == samples[k]`` (to tolerance), 0 if
    none; ``samples`` (POINCARE, 2), the last ``MAX_PERIOD`` compared."""
    scale = 1.0 + jnp.max(jnp.abs(samples[:, 0]))
    last = samples[-MAX_PERIOD:]
    periods = jnp.arange(1, MAX_PERIOD + 1)

    def mismatch(n):
        shifted = jax.lax.dynamic_slice_in_dim(samples, POINCARE - MAX_PERIOD - n, MAX_PERIOD)
        return jnp.max(jnp.abs(shifted - last)) / scale

    err = jax.vmap(mismatch)(periods)
    good = err <= _PERIOD_TOL
    return jnp.where(jnp.any(good), periods[jnp.argmax(good)], 0)


def minimal_period(points: Array, x0: Array, period) -> Array:
    """Smallest ``k <= period`` with ``P^k(x0) = x0`` (to 1e-8), ``points[k - 1] = P^k(x0)``.

    A decaying transient can repeat better at a shift of 2 or 3 cycles than at 1 (its
    multipliers rotating by 1/2 or 1/3 turn per cycle), and Newton on ``P^n`` then converges
    to a period-1 orbit, which is a fixed point of ``P^n`` as well: this gives its true period.
    """
    scale = 1.0 + jnp.max(jnp.abs(x0))
    k = jnp.arange(1, points.shape[0] + 1)
    back = (jnp.max(jnp.abs(points - x0), -1) <= 1e-8 * scale) & (k <= period)
    return jnp.where(jnp.any(back), k[jnp.argmax(back)], period)


class Found(eqx.Module):
    """Result of :func:`find_orbit`: the orbit (if a period was found) and the Poincare
    samples of the settled response (``(POINCARE, 2)``, normalised)."""

    orbit: Orbit
    poincare: Array


def find_orbit(model, coef, p, x_start, settle_cycles: int = 200, *,
               differentiable: bool = True) -> Found:
    """March from ``x_start`` until the Poincare samples repeat (at most ``settle_cycles``
    cycles beyond the first block of POINCARE), read the period, shoot ``P^period``.

    Jittable; the Newton polish starts from the last Poincare sample of that period
    (``differentiable`` as in :func:`shoot`).
    """
    coef = prepare(model, coef, p)  # the law and the substep maps, once
    samples, period, start = settle(model, coef, p, x_start, settle_cycles)
    orbit, points = _shoot(model, coef, p, start, jnp.maximum(period, 1), NEWTON_TOL,
                           NEWTON_STEPS, differentiable, True)
    return polished(model, coef, p, samples, period, start, orbit, points=points)


def settle(model, coef, p, x_start, settle_cycles: int = 200):
    """The march of :func:`find_orbit`: ``(samples, period, start)``, the Poincare samples of
    the settled response, the period they repeat with (0: none, -1: unbounded) and the
    state to shoot from. It marches blocks of ``POINCARE`` cycles, the first from
    ``x_start``, until a block has settled (:func:`settled_period` not 0) or
    ``settle_blocks`` more have run."""
    coef = prepare(model, coef, p)
    blocks = settle_blocks(settle_cycles)

    def cond(c):
        k, samples = c
        return (k == 0) | ((k <= blocks) & (settled_period(samples) == 0))

    def body(c):  # the first block starts from x_start
        k, samples = c
        return k + 1, poincare(model, coef, p, samples[-1])

    init = jnp.broadcast_to(jax.lax.stop_gradient(x_start), (POINCARE, 2))
    _, samples = jax.lax.while_loop(cond, body, (jnp.asarray(0), init))
    return samples, settled_period(samples), samples[-1]


def settle_blocks(settle_cycles):
    """Blocks of ``POINCARE`` cycles that :func:`settle` marches at most after the first
    (``settle_cycles`` may be traced)."""
    return jnp.maximum(1, -(-jnp.asarray(settle_cycles) // POINCARE))


def settled_period(samples: Array) -> Array:
    """The period of a block of Poincare samples: 1 .. MAX_PERIOD, -1 where the response is
    unbounded, 0 where neither (not settled: :func:`settle` marches on)."""
    diverged = ~jnp.all(jnp.isfinite(samples)) | (jnp.max(jnp.abs(samples[:, 0])) > UNBOUNDED)
    return jnp.where(diverged, -1, detect_period(samples))


def polished(model, coef, p, samples, period, start, orbit: Orbit, minimal: bool = True,
             points: Array | None = None) -> Found:
    """:func:`find_orbit`'s verdict on the ``orbit`` shot from :func:`settle`'s ``start``;
    ``minimal=False`` leaves a period above 1 unreduced (:func:`minimal_period`), for a
    caller that reduces it from Poincare points of its own. ``points``: the states after
    ``1 .. MAX_PERIOD`` cycles from the orbit (the shooting's, :func:`_shoot`); None: marched
    here where the period is above 1."""
    # still settling (a multiplier near 1, close to a fold): Newton finds the orbit anyway
    period = jnp.where((period == 0) & orbit.converged & orbit.stable, 1, period)
    if minimal:
        if points is None:
            points = jax.lax.cond(
                period > 1, lambda _: poincare(model, coef, p, orbit.x0, MAX_PERIOD),
                lambda _: jnp.broadcast_to(orbit.x0, (MAX_PERIOD, 2)), None)
        period = jnp.where(period > 1, minimal_period(points, orbit.x0, period), period)
    none = period <= 0
    orbit = Orbit(x0=jnp.where(none, start, orbit.x0), period=period,
                  multipliers=orbit.multipliers, stable=orbit.stable & ~none,
                  converged=orbit.converged & ~none)
    return Found(orbit=orbit, poincare=samples)
