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
the per-slot terms on every smooth piece, as in the linear ``cycle_coefficients``.


"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .. import chebyshev
from .contact import NonlinearModel, Params, region_coefficients, sides, switches
from .grid import PhaseGrid, build_grid, min_substeps
from .periodic import RH_MAX, check_substeps, substep_maps

_GAUSS = 0.5 - math.sqrt(3) / 6
_DEGREE = 16


class SwitchingCoefficients(eqx.Module):
    """Per-slot terms of a nonlinear model on its phase grid (shared by every speed).

    ``gauss`` (M, q, 2, T) at the two Gauss points of each substep, ``start``/``end`` (M, q, T)
    at its edges, ``cheb`` (P, degree + 1, T) Chebyshev coefficients on each smooth piece,
    ``piece`` (M, q) the piece of each substep and ``lo``/``hi`` (P,) the pieces' edges.
    """

    grid: PhaseGrid
    gauss: Array
    start: Array
    end: Array
    cheb: Array
    piece: Array
    lo: Array
    hi: Array
    at_point: bool = eqx.field(static=True, default=False)
    """True once a friction law has been evaluated at one operating point
    (:func:`at_operating_point`)."""


def substeps_for(model: NonlinearModel, speeds, zetas, samples_per_cycle: int) -> int:
    """Substeps per output interval for ``h |lambda|_max <= RH_MAX`` at the slowest speed.

    ``|lambda|_max <= r (sqrt(b_max) + 2 zeta b_max)`` bounds the eigenvalues of the
    coefficient matrix (stiffness and damping), ``b_max`` the largest total stiffness over
    the mean (friction factor included up to mu = 1).
    """
    lin = model.linear
    r = float(lin.frequency_ratio(float(np.min(np.asarray(speeds)))))
    tau = np.linspace(0.0, 1.0, 257)
    from ..stiffness import evaluate

    b_max = 2.0 * float(np.max(np.asarray(evaluate(lin.stiffness, jnp.asarray(tau))).sum(-1))
                        / float(lin.mean_stiffness))
    zeta = float(np.max(np.asarray(zetas)))
    rate = r * (math.sqrt(b_max) + 2 * zeta * b_max)
    need = max(2, math.ceil(rate / (RH_MAX * samples_per_cycle)),
               min_substeps(model.jump_phases(), samples_per_cycle))
    need *= lin.friction.substep_factor  # a law that is not smooth on its pieces
    check_substeps(lin, speeds, samples_per_cycle, need)
    return need


def make_switching_grid(model: NonlinearModel, samples_per_cycle: int, substeps: int):
    return build_grid(model.jump_phases(), samples_per_cycle, substeps)


def switching_coefficients(model: NonlinearModel, grid: PhaseGrid, degree: int = _DEGREE,
                           speed=None, torque=None) -> SwitchingCoefficients:
    """Interpolate the per-slot terms on every smooth piece; evaluate them on the grid (with
    a friction law, at the operating point's ``speed`` and ``torque``:
    :func:`at_operating_point`)."""
    pieces = jnp.asarray(grid.pieces)
    lo, hi = pieces[:-1], pieces[1:]
    data = model.slot_data(jnp.asarray(chebyshev.nodes(grid.pieces, degree)), speed,
                           torque)  # (P, n, T)
    cheb = chebyshev.coefficients(data, degree).swapaxes(1, 2)  # (P, T, K)
    piece = jnp.asarray(grid.piece_index)[0]  # (M, q): piece of each substep's first point
    start = jnp.asarray(grid.start)
    end = start + jnp.asarray(grid.h)
    gauss = jnp.moveaxis(jnp.asarray(grid.gauss), 0, -1)  # (M, q, 2)

    def at(tau, idx):
        return _clenshaw(cheb[idx], (2 * tau - (lo + hi)[idx]) / (hi - lo)[idx])

    g = jnp.stack([at(gauss[..., 0], piece), at(gauss[..., 1], piece)], axis=2)
    return SwitchingCoefficients(grid=grid, gauss=g, start=at(start, piece), end=at(end, piece),
                                 cheb=cheb, piece=piece, lo=lo, hi=hi,
                                 at_point=model.has_law and speed is not None
                                 and torque is not None)


def _clenshaw(c, x):
    """``sum_k c[..., :, k] T_k(x)`` for coefficients ``c`` (..., T, K) and points ``x`` (...)."""
    return chebyshev.clenshaw(c, jnp.asarray(x)[..., None])


compiled_coefficients = eqx.filter_jit(switching_coefficients)


def at_operating_point(model: NonlinearModel, coef: SwitchingCoefficients,
                       p: Params) -> SwitchingCoefficients:
    """``coef`` with a friction law's ``mu_j`` at the operating point of ``p`` (the law is
    evaluated at the Chebyshev nodes, as the stiffness is, and interpolated on the same
    pieces); ``coef`` itself where the friction does not depend on the operating point or
    ``coef`` is already at its point. :func:`cycle` calls it, so every solver carries the
    law; the solvers that run many cycles at one point call it once first."""
    if not model.has_law or coef.at_point:
        return coef
    return switching_coefficients(model, coef.grid, coef.cheb.shape[-1] - 1, p.speed,
                                  p.torque)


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


def cycle(model: NonlinearModel, coef: SwitchingCoefficients, p: Params, x0: Array,
          save: bool = True):
    """One mesh cycle of the nonlinear mesh from the normalised state ``x0 = (xi, xi')``.

    Returns ``(x1, samples, stats)``: the state after the cycle, the states at the output
    phases ``k / M`` (``(M, 2)``, ``samples[0] = x0``; ``None`` unless ``save``) and
    :class:`CycleStats`.
    """
    n = model.n_slots
    elastic = model.linear.friction_on_elastic_only
    coef = at_operating_point(model, coef, p)
    cheb, lo, hi = coef.cheb, coef.lo, coef.hi

    def terms_at(tau, idx):
        return _clenshaw(cheb[idx], (2 * tau - (lo[idx] + hi[idx])) / (hi[idx] - lo[idx]))

    def flow(x, w, t1, t2, h, hb):
        c1 = region_coefficients(t1, h, hb, p, elastic)
        c2 = region_coefficients(t2, h, hb, p, elastic)
        return _apply(substep_maps(w, c1, c2), x)

    def substep(carry, inp):
        x, acc = carry
        tau0, w, gauss, start, end, idx, maps = inp
        active = (gauss[0, :n] > 0) | (gauss[1, :n] > 0)
        g0, dg0 = switches(start, x[0], x[1], p, active)
        side = sides(g0, dg0)
        h, hb = side[:n], side[n]
        n_on, n_act = jnp.sum(h * active), jnp.sum(active)
        drive = (n_on == n_act) & (hb == 0)
        free_ = (n_on == 0) & (hb == 0)
        back = (n_on == 0) & (hb == 1)
        region = jnp.where(drive, 0, jnp.where(free_, 1, 2))
        # a uniform region uses its precomputed map; a mixed one (profile errors) is built here
        x1 = jax.lax.cond(drive | free_ | back, lambda: _apply(tuple(maps[region]), x),
                          lambda: flow(x, w, gauss[0], gauss[1], h, hb))
        g1, dg1 = switches(end, x1[0], x1[1], p, active)
        crossed = (g1 > 0) != (side > 0.5)

        def free(hh, hhb):
            return ((jnp.sum(hh * active) == 0) & (hhb == 0)).astype(x.dtype)

        def keep(_):
            return x1, jnp.stack([w * free(h, hb), w * hb, 0.0, 0.0])

        def split(_):
            # cubic Hermite of each g on [0, 1] along the old region's flow; its root
            a0, a1, b0, b1 = g0, g1, dg0 * w, dg1 * w
            s = jnp.clip(a0 / jnp.where(a0 != a1, a0 - a1, 1.0), 0.0, 1.0)
            for _ in range(5):
                s2, s3 = s * s, s * s * s
                val = ((2 * s3 - 3 * s2 + 1) * a0 + (s3 - 2 * s2 + s) * b0
                       + (-2 * s3 + 3 * s2) * a1 + (s3 - s2) * b1)
                der = ((6 * s2 - 6 * s) * a0 + (3 * s2 - 4 * s + 1) * b0
                       + (-6 * s2 + 6 * s) * a1 + (3 * s2 - 2 * s) * b1)
                s = jnp.clip(s - val / jnp.where(der != 0, der, 1.0), 0.0, 1.0)
            s = jnp.where(crossed, s, 2.0)
            i = jnp.argmin(s)
            theta = jax.lax.stop_gradient(s[i]) * w
            # Magnus to the guess, then one Newton step (exact derivative by the IFT form)
            ta = terms_at(tau0 + _GAUSS * theta, idx)
            tb = terms_at(tau0 + (1 - _GAUSS) * theta, idx)
            xt = flow(x, theta, ta, tb, h, hb)
            tt = terms_at(tau0 + theta, idx)
            gt, dgt = switches(tt, xt[0], xt[1], p, active)
            alpha, gamma, phi = region_coefficients(tt, h, hb, p, elastic)
            step = -gt[i] / jnp.where(dgt[i] != 0, dgt[i], 1.0)
            step = jnp.clip(step, -theta, w - theta)
            theta = theta + step
            xs = xt + step * jnp.stack([xt[1], alpha * xt[0] + gamma * xt[1] + phi])
            ts_ = terms_at(tau0 + theta, idx)
            gs, dgs = switches(ts_, xs[0], xs[1], p, active)
            new = sides(gs, dgs)
            hn, hbn = new[:n], new[n]
            rest = w - theta
            ra = terms_at(tau0 + theta + _GAUSS * rest, idx)
            rb = terms_at(tau0 + theta + (1 - _GAUSS) * rest, idx)
            x2 = flow(xs, rest, ra, rb, hn, hbn)
            g2, _ = switches(end, x2[0], x2[1], p, active)
            again = jnp.any((g2 > 0) != (new > 0.5)).astype(x.dtype)
            stats = jnp.stack([theta * free(h, hb) + rest * free(hn, hbn),
                               theta * hb + rest * hbn, 1.0, again])
            return x2, stats

        x_next, st = jax.lax.cond(jnp.any(crossed), split, keep, None)
        return (x_next, acc + st), None

    grid = coef.grid
    m, q = grid.samples_per_cycle, grid.substeps
    widths = jnp.asarray(grid.h).reshape(-1)
    gauss_flat = coef.gauss.reshape((m * q,) + coef.gauss.shape[2:])

    def uniform(h, hb):  # the maps of every substep in one region, all at once
        c1 = region_coefficients(gauss_flat[:, 0], h, hb, p, elastic)
        c2 = region_coefficients(gauss_flat[:, 1], h, hb, p, elastic)
        return jnp.stack(substep_maps(widths, c1, c2), -1)  # (m q, 6)

    ones, zeros = jnp.ones(n, x0.dtype), jnp.zeros(n, x0.dtype)
    maps = jnp.stack([uniform(ones, 0.0), uniform(zeros, 0.0), uniform(zeros, 1.0)], 1)
    flat = (jnp.asarray(grid.start).reshape(-1), widths, gauss_flat,
            coef.start.reshape(m * q, -1), coef.end.reshape(m * q, -1), coef.piece.reshape(-1),
            maps)

    def step_and_save(carry, inp):
        carry, _ = substep(carry, inp)
        return carry, (carry[0] if save else None)

    acc0 = jnp.zeros(4, dtype=x0.dtype)
    (x1, acc), saved = jax.lax.scan(step_and_save, (x0, acc0), flat)
    samples = jnp.concatenate([x0[None], saved[q - 1::q][:-1]]) if save else None
    return x1, samples, CycleStats(*acc)


def cycle_map(model, coef, p, x0):
    """``P(x0)``: the state one mesh cycle later (normalised)."""
    return cycle(model, coef, p, x0, save=False)[0]


def advance(model, coef, p, x0, cycles):
    """``P^cycles(x0)`` (``cycles`` may be traced)."""
    return jax.lax.fori_loop(0, cycles, lambda _, x: cycle_map(model, coef, p, x), x0)
