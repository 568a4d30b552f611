"""One mesh cycle of the nonlinear mesh with every contact switch located: the map ``P(x0)``.

The cycle is the shared :class:`~gearjax.dynamics.grid.PhaseGrid` (every known jump of the
coefficients, drive and back side, on a substep edge). In each substep the contact region is
fixed by the state at its start (:func:`~gearjax.dynamics.contact.sides`), and the
fourth-order Magnus step of the linear periodic solver advances it. If a switching function
(:func:`~gearjax.dynamics.contact.switches`) changes sign over the step, the substep is split
at its root: a cubic Hermite interpolant of the switching function along the old region's flow
gives the root to ``(r h)^4 / 384`` (about 1e-8 of the step), one Newton step on the Magnus
solution makes it exact to round-off, and the rest of the substep is taken in the new region.
So no switch is ever stepped across, and forward-mode derivatives through the located root
carry the saltation of the jump in the damping force (implicit-function form of the Newton
step). One switch per substep is resolved: a second one in the same substep (``r h <= 0.05``
makes that a grazing double crossing within 1/125 of a natural period) is counted in
``unresolved``, and results with ``unresolved > 0`` are flagged by the callers.

The coefficients at arbitrary phases (the split points) come from Chebyshev interpolants of
the per-slot terms on every smooth piece, as in the linear ``cycle_coefficients``
(:mod:`~gearjax.dynamics.switching_grid`).

Most of a cycle has no switch, so a pass does not visit every substep. The substep maps of the
two regions that fill almost all of a cycle (every active pair in drive contact; free flight,
a parabola) are built once per operating point (:class:`Pass`, :func:`prepare`) and composed
per output interval and, within groups of 16 intervals, from the group's start to each
interval's end. A group is taken in one step when the region it starts in holds through every
interval with no root of any switching function: the Bernstein control points of each
function's cubic Hermite over each interval (its values and rates at both ends, error
``(r w)^4 / 384``) keep one sign, clear of zero by more than that error. Otherwise its
intervals are taken one by one with the same test, and an interval that fails it (a switch,
a jump inside, back contact, a mixed region) substep by substep as described above. The
composed maps are the products of the substep maps, so the result is that of the substep
pass to round-off (5e-10 of the peak-to-peak over the main job), at about ``M / 16 + 2 k``
steps per cycle for ``k`` switches instead of ``M q``.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from ..stored import stored_jit
from .contact import (
    NonlinearModel,
    Params,
    drive_coefficients,
    region_coefficients,
    sides,
    switches,
)
from .magnus import matmul_aff, substep_maps
from .switching_grid import SwitchingCoefficients, at_operating_point, clenshaw_terms

_GAUSS = 0.5 - math.sqrt(3) / 6


def _apply(m, x):
    m11, m12, m13, m21, m22, m23 = m
    return jnp.stack([m11 * x[0] + m12 * x[1] + m13, m21 * x[0] + m22 * x[1] + m23])


class CycleStats(eqx.Module):
    """What one pass over the cycle saw: time (cycles) in free flight and in back contact,
    the number of located switches, and switches left unresolved (see module docstring)."""

    free_flight: Array
    back_contact: Array
    switches: Array
    unresolved: Array


class Pass(eqx.Module):
    """What a pass over the cycle at one operating point reuses: the coefficients (a friction
    law evaluated there), the parameters, and the maps of every substep and output interval
    in the two regions that fill almost all of a cycle (every active pair in drive contact,
    and free flight; back contact is rare and built where it happens). They depend on
    the operating point, not on the state, so the solvers that run many cycles at one point
    build them once (:func:`prepare`)."""

    coef: SwitchingCoefficients
    p: Params
    maps: Array  # (M, q, 2, 6): each substep's affine map, drive contact and free flight
    composed: Array  # (M, 2, 6): each output interval's
    prefix: Array  # (M / G, G, 2, 6): from a group's start to each of its intervals' ends
    whole: bool = eqx.field(static=True, default=True)
    """Take intervals and groups whole where no switch can occur (False: every substep, the
    reference the tests compare with)."""


def prepare(model: NonlinearModel, coef, p: Params, whole: bool = True) -> Pass:
    """The :class:`Pass` of ``coef`` at the operating point ``p`` (``coef`` itself if it is
    one already: it must then have been prepared for this ``p``); ``whole`` as in
    :attr:`Pass.whole`."""
    if isinstance(coef, Pass):
        return coef
    coef = at_operating_point(model, coef, p)
    elastic = model.linear.friction_on_elastic_only
    grid = coef.grid
    m, q = grid.samples_per_cycle, grid.substeps
    widths = jnp.asarray(grid.h).reshape(-1)
    drive = coef.drive.reshape((m * q,) + coef.drive.shape[2:])

    def uniform():  # the maps of every substep in drive contact, all at once
        c1, c2 = (drive_coefficients(drive[:, i], p, elastic) for i in (0, 1))
        return jnp.stack(substep_maps(widths, c1, c2), -1)  # (m q, 6)

    # free flight: xi'' = r^2 (the load alone), a parabola
    r2 = p.r**2 * jnp.ones_like(widths)
    free = jnp.stack([jnp.ones_like(widths), widths, 0.5 * r2 * widths**2,
                      jnp.zeros_like(widths), jnp.ones_like(widths), r2 * widths], -1)
    maps = jnp.stack([uniform(), free], 1)
    maps = maps.reshape(m, q, 2, 6)
    composed = _running(maps)[:, -1]
    return Pass(coef=coef, p=p, maps=maps, composed=composed,
                prefix=_prefix(composed, _group_size(m)), whole=whole)


def cycle(model: NonlinearModel, coef: SwitchingCoefficients | Pass, p: Params, x0: Array,
          save: bool = True):
    """One mesh cycle of the nonlinear mesh from the normalised state ``x0 = (xi, xi')``.

    ``coef`` may be a :class:`Pass` prepared for ``p`` (:func:`prepare`), which saves
    rebuilding the substep maps on every call.

    Returns ``(x1, samples, stats)``: the state after the cycle, the states at the output
    phases ``k / M`` (``(M, 2)``, ``samples[0] = x0``; ``None`` unless ``save``) and
    :class:`CycleStats`.
    """
    return _cycle(model, prepare(model, coef, p), x0, save)


@eqx.filter_jit
def _cycle(model: NonlinearModel, pre: Pass, x0: Array, save: bool):
    """:func:`cycle` of a prepared pass; compiled on its own, so every solver that runs cycles
    (and every transformation of it, ``jacfwd`` included) traces its body once."""
    n = model.n_slots
    elastic = model.linear.friction_on_elastic_only
    coef, p = pre.coef, pre.p
    cheb, lo, hi = coef.cheb, coef.lo, coef.hi

    # (split points and the substeps of back contact or a mixed region are rare: their
    # Chebyshev and Taylor steps run in loops, which keeps every program with a cycle smaller)
    def terms_at(tau, idx):
        return clenshaw_terms(cheb[idx], (2 * tau - (lo[idx] + hi[idx])) / (hi[idx] - lo[idx]),
                         loop=True)

    def flow(x, w, t1, t2, h, hb):
        c1 = region_coefficients(t1, h, hb, p, elastic)
        c2 = region_coefficients(t2, h, hb, p, elastic)
        return _apply(substep_maps(w, c1, c2, loop=True), x)

    def substep(carry, inp):
        x, acc = carry
        tau0, w, gauss, start, end, idx, maps = inp
        active = (gauss[0, :n] > 0) | (gauss[1, :n] > 0)
        g0, dg0 = switches(start, x[0], x[1], p, active)
        side = sides(g0, dg0)
        h, hb, _, known, region = _region(side, active, n)
        # drive contact and free flight use their precomputed maps; back contact and a mixed
        # region (profile errors) are built here
        x1 = jax.lax.cond(known, lambda: _apply(tuple(maps[region]), x),
                          lambda: flow(x, w, gauss[0], gauss[1], h, hb))
        g1, dg1 = switches(end, x1[0], x1[1], p, active)
        crossed = (g1 > 0) != (side > 0.5)

        def free(hh, hhb):
            return ((jnp.sum(hh * active) == 0) & (hhb == 0)).astype(x.dtype)

        def keep(_):
            return x1, _plain(jnp.stack([w * free(h, hb), w * hb, 0.0, 0.0]))

        def split(_):
            # cubic Hermite of each g on [0, 1] along the old region's flow; its root (a
            # guess only, so no derivatives: the Newton step below makes it exact)
            a0, a1, b0, b1 = jax.lax.stop_gradient((g0, g1, dg0 * w, dg1 * w))

            def hermite_newton(_, s):
                s2, s3 = s * s, s * s * s
                val = ((2 * s3 - 3 * s2 + 1) * a0 + (s3 - 2 * s2 + s) * b0
                       + (-2 * s3 + 3 * s2) * a1 + (s3 - s2) * b1)
                der = ((6 * s2 - 6 * s) * a0 + (3 * s2 - 4 * s + 1) * b0
                       + (-6 * s2 + 6 * s) * a1 + (3 * s2 - 2 * s) * b1)
                return jnp.clip(s - val / jnp.where(der != 0, der, 1.0), 0.0, 1.0)

            s = jnp.clip(a0 / jnp.where(a0 != a1, a0 - a1, 1.0), 0.0, 1.0)
            s = jax.lax.fori_loop(0, 5, hermite_newton, s)
            s = jnp.where(crossed, s, 2.0)
            i = jnp.argmin(s)
            theta = s[i] * w
            # Magnus to the guess, then one Newton step (exact derivative by the IFT form)
            ta, tb, tt = terms_at(tau0 + jnp.stack([_GAUSS, 1 - _GAUSS, 1.0]) * theta, idx)
            xt = flow(x, theta, ta, tb, h, hb)
            gt, dgt = switches(tt, xt[0], xt[1], p, active)
            alpha, gamma, phi = region_coefficients(tt, h, hb, p, elastic)
            step = -gt[i] / jnp.where(dgt[i] != 0, dgt[i], 1.0)
            step = jnp.clip(step, -theta, w - theta)
            theta = theta + step
            xs = xt + step * jnp.stack([xt[1], alpha * xt[0] + gamma * xt[1] + phi])
            rest = w - theta
            ts_, ra, rb = terms_at(tau0 + theta + jnp.stack([0.0, _GAUSS, 1 - _GAUSS]) * rest,
                                   idx)
            gs, dgs = switches(ts_, xs[0], xs[1], p, active)
            new = sides(gs, dgs)
            hn, hbn = new[:n], new[n]
            x2 = flow(xs, rest, ra, rb, hn, hbn)
            g2, _ = switches(end, x2[0], x2[1], p, active)
            again = jnp.any((g2 > 0) != (new > 0.5)).astype(x.dtype)
            stats = jnp.stack([theta * free(h, hb) + rest * free(hn, hbn),
                               theta * hb + rest * hbn, 1.0, again])
            return x2, _plain(stats)

        x_next, st = jax.lax.cond(jnp.any(crossed), split, keep, None)
        return (x_next, acc + st), None

    grid = coef.grid
    m = grid.samples_per_cycle
    fine = (jnp.asarray(grid.start), jnp.asarray(grid.h), coef.gauss, coef.start, coef.end,
            coef.piece, pre.maps)
    # per output interval: its composed map, the terms at its ends, its active slots, whether
    # it is smooth, its width (see the module docstring)
    blocks = (pre.composed, coef.start[:, 0], coef.end[:, -1], coef.active, coef.smooth,
              jnp.sum(jnp.asarray(coef.grid.h), 1))

    def interval(carry, inp):
        """One output interval: its composed map where no switch can occur in it, else the
        substeps one by one (see the module docstring)."""
        x, acc = carry
        bmap, start, end, active, smooth, w, fine_inp = inp
        g0, dg0 = switches(start, x[0], x[1], p, active)
        _, hb, free_, uniform, region = _region(sides(g0, dg0), active, n)
        x1 = _apply(tuple(bmap[region]), x)
        g1, dg1 = switches(end, x1[0], x1[1], p, active)
        quick = smooth & uniform & _clear(g0, dg0, g1, dg1, w, p.r) & pre.whole

        def whole(_):
            return x1, _plain(jnp.stack([w * free_.astype(x.dtype), w * hb, 0.0, 0.0]))

        def substeps(_):
            (xq, stq), _ = jax.lax.scan(substep, (x, jnp.zeros(4, x.dtype)), fine_inp)
            return xq, stq

        x_next, st = jax.lax.cond(quick, whole, substeps, None)
        return (x_next, acc + st), x_next

    def group(carry, inp):
        """``G`` output intervals at once where the region of the first holds through all of
        them with no switch (the states at their ends from the prefix maps, every interval
        tested as in ``interval``), else interval by interval."""
        x, acc = carry
        prefix, per = inp
        _, start, end, active, smooth, w, _ = per
        g0, dg0 = switches(start[0], x[0], x[1], p, active[0])
        region = _region(sides(g0, dg0), active[0], n)[-1]
        ends = _apply(tuple(jnp.moveaxis(prefix[:, region], -1, 0)), x)  # (2, G)
        starts = jnp.concatenate([x[:, None], ends[:, :-1]], 1)
        g0s, dg0s = switches(start, starts[0], starts[1], p, active)
        _, hbs, frees, uniforms, regions = _region(sides(g0s, dg0s), active, n)
        g1s, dg1s = switches(end, ends[0], ends[1], p, active)
        quick = pre.whole & jnp.all(smooth & uniforms & (regions == region)
                        & _clear(g0s, dg0s, g1s, dg1s, w, p.r))

        def whole(_):
            st = _plain(jnp.stack([jnp.sum(w * frees), jnp.sum(w * hbs), 0.0, 0.0]))
            return (ends[:, -1], acc + st), ends.T

        def intervals(_):
            return jax.lax.scan(interval, (x, acc), per)

        return jax.lax.cond(quick, whole, intervals, None)

    g = _group_size(m)
    per = (*blocks, fine)
    grouped = jax.tree_util.tree_map(lambda a: a.reshape((m // g, g) + a.shape[1:]), per)
    acc0 = jnp.zeros(4, dtype=x0.dtype)
    (x1, acc), saved = jax.lax.scan(group, (x0, acc0), (pre.prefix, grouped))
    saved = saved.reshape(m, 2)
    samples = jnp.concatenate([x0[None], saved[:-1]]) if save else None
    return x1, samples, CycleStats(*acc)


compiled_cycle = stored_jit(cycle, label="the nonlinear mesh's cycle map")
""":func:`cycle` compiled (one program for every operating point: the data are inputs)."""

_CLEAR = 1e-3
"""Relative clearance from zero that the control points of a switching function's cubic must
keep for an output interval to be taken whole (the cubic's own error is below ``(r w)^4 / 384``
of its scale, and ``(r w)^4 / 20`` is added for it)."""

_GROUP = 16
"""Output intervals tried at once (:func:`cycle`); the largest divisor of ``M`` up to this."""


def _group_size(m: int) -> int:
    return max(d for d in range(1, min(_GROUP, m) + 1) if m % d == 0)


def _region(side, active, n: int):
    """Drive-side contact per slot, back contact, free flight, whether the region has
    precomputed maps (all active pairs in drive contact, or free flight) and its index there
    (0, 1), from the :func:`~gearjax.dynamics.contact.sides` of a state (batched over leading
    axes)."""
    h, hb = side[..., :n], side[..., n]
    n_on, n_act = jnp.sum(h * active, -1), jnp.sum(active, -1)
    drive = (n_on == n_act) & (hb == 0)
    free_ = (n_on == 0) & (hb == 0)
    return h, hb, free_, drive | free_, jnp.where(drive, 0, 1)


def _clear(g0, dg0, g1, dg1, w, r):
    """No switching function has a root in an interval of width ``w``: the Bernstein control
    points of each one's cubic Hermite (values and rates at both ends) keep one sign, clear of
    zero by more than the cubic's error (batched over leading axes)."""
    w = jnp.asarray(w)[..., None]
    ctrl = jnp.stack([g0, g0 + dg0 * w / 3, g1 - dg1 * w / 3, g1])
    margin = (_CLEAR + (r * w) ** 4 / 20) * jnp.max(jnp.abs(ctrl), 0)
    return jnp.all((jnp.min(ctrl, 0) > margin) | (jnp.max(ctrl, 0) < -margin), -1)


def _prefix(composed, g: int):
    """Maps from the start of each group of ``g`` intervals to the end of each of its
    intervals, per region: ``(M / g, g, 2, 6)`` from the intervals' maps ``(M, 2, 6)``."""
    m = composed.shape[0]
    return _running(composed.reshape((m // g, g) + composed.shape[1:]))


def _running(rows):
    """Along axis 1 of ``rows`` (``(B, L, ..., 6)`` affine maps), the composition of the
    first ``l + 1`` maps for every ``l``: from the start of each row to each map's end."""
    def step(acc, mp):
        acc = _compose(acc, mp)
        return acc, acc

    _, rest = jax.lax.scan(step, rows[:, 0], jnp.moveaxis(rows[:, 1:], 1, 0))
    return jnp.concatenate([rows[:, :1], jnp.moveaxis(rest, 0, 1)], 1)


def _plain(stats):
    """The statistics of a pass carry no derivatives: their tangents are then known zeros,
    which keeps each scan's carry pattern fixed at the first trace (tracing a pass under
    ``jacfwd`` would otherwise repeat every nested body until the patterns settle)."""
    return jax.lax.stop_gradient(stats)


def _compose(first, then):
    """The affine map ``then o first`` (six-component maps on the last axis)."""
    return jnp.stack(matmul_aff(tuple(jnp.moveaxis(then, -1, 0)),
                                tuple(jnp.moveaxis(first, -1, 0))), -1)


def cycle_map(model, coef, p, x0):
    """``P(x0)``: the state one mesh cycle later (normalised)."""
    return cycle(model, coef, p, x0, save=False)[0]


def advance(model, coef, p, x0, cycles):
    """``P^cycles(x0)`` (``cycles`` may be traced)."""
    pre = prepare(model, coef, p)
    return jax.lax.fori_loop(0, cycles, lambda _, x: cycle_map(model, pre, p, x), x0)
