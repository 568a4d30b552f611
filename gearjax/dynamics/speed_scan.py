"""One line of a run-up or coast-down sweep of the nonlinear mesh: the scan over speeds.

The state is carried from one speed to the next, as on a test rig; at each speed the response
is the linear steady state where that is exact, else Newton shooting from an extrapolation of
the previous orbits, else a march that settles the transient and finds the period
(:mod:`gearjax.sweep_nonlinear` describes the steps). The nonlinear steps of a speed are one
loop whose body either shoots or marches one cycle (:class:`_Steps`), so the compiled scan
holds one copy of Newton's differentiated cycle and one of the plain cycle. :func:`lines`
runs several lines side by side, one per device.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.sharding import Mesh, PartitionSpec
from jaxtyping import Array

from .contact import NonlinearModel, Params, sides, split_terms, switches
from .shooting import (
    MAX_PERIOD,
    POINCARE,
    minimal_period,
    polished,
    settle_blocks,
    settled_period,
    shoot_sampled,
)
from .switching import CycleStats, cycle, prepare

_JUMP = 0.3  # a shot orbit further than this (relative) from the previous one is re-marched
_SECANT = 0.05
"""Two successive orbits closer than this (relative) lie on one branch: the next point's
Newton starts from the secant through them (the parabola, where the one before is on the
branch too)."""

_SHOOT_GUESS, _SETTLE, _SHOOT_SETTLED, _FINAL, _DONE = range(5)
"""The phases of a speed's loop (:class:`_Steps`): Newton from the guess; the march that
settles a transient; Newton from the settled response; the pass over the orbit's cycles."""


class _Steps(NamedTuple):
    """The carry of a speed's loop: its ``phase``, the state ``x`` it marches or shoots from,
    the period ``n`` to shoot (the previous one, then the settled one), the settling march's
    Poincare block (``poincare``, ``block`` blocks done, ``j`` samples into this one), the
    verdict ``orbit`` (x0, period, multipliers, stable, how: 1 shot, 2 marched) and the final
    pass (``count`` cycles, ``i`` done; the first cycle's ``samples`` and ``stats``; each
    cycle's end ``pts`` and DTE extremes ``lo``, ``hi``, free flight ``ff`` and back-side
    contact ``bc``)."""

    phase: Array
    x: Array
    n: Array
    poincare: Array
    block: Array
    j: Array
    orbit: tuple
    count: Array
    i: Array
    samples: Array
    stats: CycleStats
    pts: Array
    lo: Array
    hi: Array
    ff: Array
    bc: Array


def _forces(model: NonlinearModel, data_out, samples, p: Params):
    """Total mesh force over ``W`` at the output samples, and the contact sides there."""
    n = model.n_slots
    kap, _, e, de, kapb, _ = split_terms(data_out, n)
    g, dg = switches(data_out, samples[:, 0], samples[:, 1], p)
    side = sides(g, dg)
    h, hb = side[:, :n], side[:, n]
    c = 2 * p.zeta / p.r
    drive = jnp.sum(h * kap * (samples[:, :1] - p.inv_xs * e)
                    + h * c * kap * (samples[:, 1:] - p.inv_xs * de), -1)
    back = hb * jnp.sum(kapb * (samples[:, :1] + p.b_hat) + c * kapb * samples[:, 1:], -1)
    return drive + back, h, hb


def line(model: NonlinearModel, coef_grid, data_out, carry, inputs, settle_cycles):
    """Scan over one chunk of speeds of one line (:mod:`gearjax.sweep_nonlinear` describes
    the steps at each speed)."""

    def point(carry, inp):
        (x_prev, period_prev, on_linear, have_prev, x_prev2, r_prev, r_prev2, have_two,
         x_prev3, r_prev3, have_three) = carry
        r, inv_xs, b_hat, mu, zeta, speed, torque, lin_x0, lin_ok, lin_lam, lin_samples = inp
        p = Params(r=r, mu=mu, zeta=zeta, inv_xs=inv_xs, b_hat=b_hat, speed=speed,
                   torque=torque)
        use_linear = lin_ok & (on_linear | ~have_prev)
        start = jnp.where(have_prev, x_prev, lin_x0)
        # Newton's first guess: the parabola through the three previous orbits of this
        # branch (same period, no jump between them), extrapolated in r; else the secant
        # through two; else the previous orbit
        step = r_prev - r_prev2
        t = (r - r_prev) / jnp.where(step != 0, step, 1.0)
        secant = have_prev & have_two & (step != 0) & (t > 0) & (t <= 2)
        d12, d13, d23 = r_prev - r_prev2, r_prev - r_prev3, r_prev2 - r_prev3
        quad = secant & have_three & (d13 != 0) & (d23 != 0)
        d13, d23 = jnp.where(quad, d13, 1.0), jnp.where(quad, d23, 1.0)
        d12 = jnp.where(quad, d12, 1.0)
        w1 = (r - r_prev2) * (r - r_prev3) / (d12 * d13)
        w2 = -(r - r_prev) * (r - r_prev3) / (d12 * d23)
        w3 = (r - r_prev) * (r - r_prev2) / (d13 * d23)
        guess = jnp.where(quad, w1 * x_prev + w2 * x_prev2 + w3 * x_prev3,
                          jnp.where(secant, x_prev + t * (x_prev - x_prev2), start))
        zero = jnp.zeros((), lin_x0.dtype)

        def linear(_):  # exact already: no contact switch on this orbit
            return (lin_x0, jnp.asarray(1), lin_lam, jnp.asarray(True), jnp.asarray(0),
                    lin_samples, CycleStats(zero, zero, zero, zero),
                    jnp.broadcast_to(lin_x0, (MAX_PERIOD, 2)), (zero, zero, zero, zero))

        def nonlinear(_):
            coef = prepare(model, coef_grid, p)  # a friction law and the maps at this speed
            # Newton from the previous orbit; if it fails, or lands far from the previous orbit
            # (it left its branch: big speed steps), march from the previous state, as a rig
            # would, until the transient has settled, and shoot from there (find_orbit); then
            # one pass over the orbit's cycles. All of it is one loop (:class:`_Steps`) whose
            # body either shoots or marches one cycle, so the program holds one copy of the
            # Newton pass and one of the cycle (the march to settle and the final pass share
            # it: a copy fewer to compile, about 1.7 s on a 2-core CPU)
            def accepted(o):
                near = jnp.max(jnp.abs(o.x0 - start)) <= _JUMP * (1 + jnp.max(jnp.abs(start)))
                return o.converged & o.stable & (near | ~have_prev)

            blocks = settle_blocks(settle_cycles)

            def shot(c: _Steps) -> _Steps:
                o, seen = shoot_sampled(model, coef, p, c.x, jnp.maximum(c.n, 1))
                first = c.phase == _SHOOT_GUESS
                to_settle = first & ~accepted(o)
                # the first shot accepted, or the verdict on the orbit shot from the settled
                # response (a period above 1 is reduced below, from the final pass's points)
                f = polished(model, coef, p, c.poincare, c.n, c.x, o, minimal=False).orbit
                v = jax.tree_util.tree_map(lambda a, b: jnp.where(first, a, b),
                                           (o.x0, o.period, o.multipliers, o.stable),
                                           (f.x0, f.period, f.multipliers, f.stable))
                x0, period = v[0], v[1]
                # a converged period-1 orbit: its samples and counts are those of Newton's
                # last pass (within its step tolerance, relative 1e-11, of the orbit). Else
                # the pass over the orbit's cycles (MAX_PERIOD of them where the period is
                # above 1 or none was found): the Poincare points that reduce the period, and
                # each cycle's extremes and contact counts
                single = (period == 1) | (period < 0)
                count = jnp.where((period == 1) & (o.period == 1) & o.converged, 0,
                                  jnp.where(single, 1, MAX_PERIOD))
                phase = jnp.where(to_settle, _SETTLE, jnp.where(count == 0, _DONE, _FINAL))
                return c._replace(
                    phase=phase, x=jnp.where(to_settle, start, x0),
                    poincare=jnp.where(to_settle, jnp.broadcast_to(start, (POINCARE, 2)),
                                       c.poincare),
                    orbit=(*v, jnp.where(first, 1, 2)), count=count, samples=seen[0],
                    stats=seen[1], pts=jnp.broadcast_to(x0, (MAX_PERIOD, 2)))

            def march(c: _Steps) -> _Steps:
                x1, s, st = cycle(model, coef, p, c.x)

                def settling(c):  # the next of POINCARE samples; at a block's end, settled?
                    pc = c.poincare.at[c.j].set(x1)
                    full = c.j + 1 == POINCARE
                    block = c.block + full
                    period = settled_period(pc)
                    done = full & ~((block <= blocks) & (period == 0))
                    return c._replace(phase=jnp.where(done, _SHOOT_SETTLED, _SETTLE), x=x1,
                                      n=jnp.where(done, period, c.n), poincare=pc,
                                      block=block, j=jnp.where(full, 0, c.j + 1))

                def final(c):  # the first cycle's samples, every cycle's end and extremes
                    first = c.i == 0
                    return c._replace(
                        phase=jnp.where(c.i + 1 == c.count, _DONE, _FINAL), x=x1,
                        samples=jnp.where(first, s, c.samples),
                        stats=jax.tree_util.tree_map(lambda a, b: jnp.where(first, a, b),
                                                     st, c.stats),
                        pts=c.pts.at[c.i].set(x1), lo=c.lo.at[c.i].set(s[:, 0].min()),
                        hi=c.hi.at[c.i].set(s[:, 0].max()),
                        ff=c.ff.at[c.i].set(st.free_flight),
                        bc=c.bc.at[c.i].set(st.back_contact), i=c.i + 1)

                return jax.lax.cond(c.phase == _SETTLE, settling, final, c)

            def step(c):
                shooting = (c.phase == _SHOOT_GUESS) | (c.phase == _SHOOT_SETTLED)
                return jax.lax.cond(shooting, shot, march, c)

            none, k0 = jnp.asarray(False), jnp.asarray(0)
            flat = jnp.zeros(MAX_PERIOD, zero.dtype)
            init = _Steps(phase=jnp.asarray(_SHOOT_GUESS), x=guess, n=period_prev,
                          poincare=jnp.broadcast_to(start, (POINCARE, 2)), block=k0, j=k0,
                          orbit=(start, period_prev, jnp.zeros(2, complex), none, k0),
                          count=k0, i=k0, samples=lin_samples,
                          stats=CycleStats(zero, zero, zero, zero),
                          pts=jnp.broadcast_to(start, (MAX_PERIOD, 2)), lo=flat, hi=flat,
                          ff=flat, bc=flat)
            c = jax.lax.while_loop(lambda c: c.phase != _DONE, step, init)
            x0, period, lam, stable, how = c.orbit
            single = (period == 1) | (period < 0)
            pts = jnp.where(single, jnp.broadcast_to(x0, (MAX_PERIOD, 2)), c.pts)
            period = jnp.where(period > 1, minimal_period(pts, x0, period), period)
            n_cycles = jnp.maximum(period, 1)
            use = jnp.arange(MAX_PERIOD) < n_cycles
            many = (jnp.min(jnp.where(use, c.lo, jnp.inf)),
                    jnp.max(jnp.where(use, c.hi, -jnp.inf)),
                    jnp.sum(jnp.where(use, c.ff, 0)) / n_cycles,
                    jnp.sum(jnp.where(use, c.bc, 0)))
            return x0, period, lam, stable, how, c.samples, c.stats, pts, many

        x0, period, lam, stable, how, samples, stats, pts, many = jax.lax.cond(
            use_linear, linear, nonlinear, None)
        force, _, hb = _forces(model, data_out, samples, p)
        single = (samples[:, 0].min(), samples[:, 0].max(), stats.free_flight,
                  stats.back_contact + jnp.sum(hb))
        lo, hi, ff, bc = (jnp.where(period == 1, a, b) for a, b in zip(single, many,
                                                                       strict=True))
        pts = pts[:, 0]
        found = period > 0
        bounded = period >= 0
        contact_loss = (ff > 0) | (lo <= 0)
        out = {"xi": samples[:, 0], "lo": lo, "hi": hi, "period": period, "ff": ff,
               "back": bc > 0, "force_max": jnp.max(jnp.abs(force)), "lam": jnp.abs(lam),
               "stable": stable, "how": how, "unresolved": stats.unresolved, "poincare": pts}
        # after an unbounded response, the next speed starts afresh (as if from rest)
        x_next = jnp.where(found, x0, start)
        # the secant's two points: this orbit and the previous one, on one branch
        near = jnp.max(jnp.abs(x_next - x_prev)) <= _SECANT * (1 + jnp.max(jnp.abs(x_prev)))
        two = have_prev & found & (period == period_prev) & near
        new_carry = (x_next, jnp.where(found, period, 1), ~contact_loss & found, bounded,
                     x_prev, r, r_prev, two, x_prev2, r_prev2, two & have_two)
        return new_carry, out

    return jax.lax.scan(point, carry, inputs)


def lines(model: NonlinearModel, coef_grid, data_out, carry, inputs, settle_cycles,
           mesh: Mesh):
    """:func:`line` for several lines at once, one per device of ``mesh`` (leading axis);
    ``settle_cycles`` may be an array (then one program serves every budget)."""
    shared, static = eqx.partition((model, coef_grid, data_out, settle_cycles), eqx.is_array)

    def local(shared, carry, inputs):
        model, coef_grid, data_out, settle_cycles = eqx.combine(shared, static)
        carry, inputs = jax.tree_util.tree_map(lambda a: a[0], (carry, inputs))
        res = line(model, coef_grid, data_out, carry, inputs, settle_cycles)
        return jax.tree_util.tree_map(lambda a: a[None], res)

    by_line = PartitionSpec("line")
    return jax.shard_map(local, mesh=mesh, in_specs=(PartitionSpec(), by_line, by_line),
                         out_specs=by_line, check_vma=False)(shared, carry, inputs)
