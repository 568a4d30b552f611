"""One line of a run-up or coast-down sweep of the nonlinear mesh: the scan over speeds.

The state is carried from one speed to the next, as on a test rig; at each speed the response
is the linear steady state where that is exact, else Newton shooting from an extrapolation of
the previous orbits, else a march that settles the transient and finds the period
(:mod:`gearjax.sweep_nonlinear` describes the steps). :func:`lines` runs several lines side by
side, one per device.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.sharding import Mesh, PartitionSpec

from .contact import NonlinearModel, Params, sides, split_terms, switches
from .shooting import MAX_PERIOD, POINCARE, Orbit, minimal_period, polished, settle, shoot_sampled
from .switching import CycleStats, cycle, prepare

_JUMP = 0.3  # a shot orbit further than this (relative) from the previous one is re-marched
_SECANT = 0.05
"""Two successive orbits closer than this (relative) lie on one branch: the next point's
Newton starts from the secant through them (the parabola, where the one before is on the
branch too)."""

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
            # would, and shoot from there (find_orbit). Both shots are one Newton loop run
            # once or twice, so the program holds one copy of it.
            def accepted(o):
                near = jnp.max(jnp.abs(o.x0 - start)) <= _JUMP * (1 + jnp.max(jnp.abs(start)))
                return o.converged & o.stable & (near | ~have_prev)

            def attempt(c):
                k, _, samples, n, x, _ = c
                samples, n, x = jax.lax.cond(
                    k == 1, lambda _: settle(model, coef, p, start, settle_cycles),
                    lambda _: (samples, n, x), None)
                o, seen = shoot_sampled(model, coef, p, x, jnp.maximum(n, 1))
                return k + 1, o, samples, n, x, seen

            def again(c):
                return (c[0] == 0) | ((c[0] == 1) & ~accepted(c[1]))

            none = jnp.asarray(False)
            blank = Orbit(x0=start, period=period_prev, multipliers=jnp.zeros(2, complex),
                          stable=none, converged=none)
            k, o, samples, n, x, seen = jax.lax.while_loop(
                again, attempt, (jnp.asarray(0), blank, jnp.zeros((POINCARE, 2), start.dtype),
                                 period_prev, guess,
                                 (lin_samples, CycleStats(zero, zero, zero, zero))))

            def accept(_):
                return o.x0, o.period, o.multipliers, o.stable, jnp.asarray(1)

            def march(_):
                # (the period is reduced below, from the Poincare points taken there)
                f = polished(model, coef, p, samples, n, x, o, minimal=False)
                return (f.orbit.x0, f.orbit.period, f.orbit.multipliers, f.orbit.stable,
                        jnp.asarray(2))

            x0, period, lam, stable, how = jax.lax.cond(k == 2, march, accept, None)
            # a converged period-1 orbit: its samples and counts are those of Newton's last
            # pass (within its step tolerance, relative 1e-11, of the orbit). Else one pass
            # over the orbit's cycles (MAX_PERIOD of them where the period is above 1 or none
            # was found): the Poincare points that reduce the period, and each cycle's
            # extremes and contact counts
            shot = (period == 1) & (o.period == 1) & o.converged
            single = (period == 1) | (period < 0)
            count = jnp.where(shot, 0, jnp.where(single, 1, MAX_PERIOD))

            def body(i, c):  # the first cycle's samples, every cycle's end state and extremes
                x, s0, st0, pts, lo, hi, ff, bc = c
                x1, s, st = cycle(model, coef, p, x)
                first = i == 0
                s0 = jnp.where(first, s, s0)
                st0 = jax.tree_util.tree_map(lambda a, b: jnp.where(first, a, b), st, st0)
                return (x1, s0, st0, pts.at[i].set(x1), lo.at[i].set(s[:, 0].min()),
                        hi.at[i].set(s[:, 0].max()), ff.at[i].set(st.free_flight),
                        bc.at[i].set(st.back_contact))

            flat = jnp.zeros(MAX_PERIOD, zero.dtype)
            init = (x0, *seen, jnp.broadcast_to(x0, (MAX_PERIOD, 2)), flat, flat, flat, flat)
            _, samples, stats, pts, lo, hi, ff, bc = jax.lax.fori_loop(0, count, body, init)
            pts = jnp.where(single, jnp.broadcast_to(x0, (MAX_PERIOD, 2)), pts)
            period = jnp.where(period > 1, minimal_period(pts, x0, period), period)
            n_cycles = jnp.maximum(period, 1)
            use = jnp.arange(MAX_PERIOD) < n_cycles
            many = (jnp.min(jnp.where(use, lo, jnp.inf)), jnp.max(jnp.where(use, hi, -jnp.inf)),
                    jnp.sum(jnp.where(use, ff, 0)) / n_cycles, jnp.sum(jnp.where(use, bc, 0)))
            return x0, period, lam, stable, how, samples, stats, pts, many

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
