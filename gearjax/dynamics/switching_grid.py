"""The nonlinear mesh's phase grid and its per-slot coefficients, shared by every speed.

A pass over the cycle (:mod:`gearjax.dynamics.switching`) needs the per-slot terms at the
two Gauss points and the edges of every substep, and anywhere inside a substep (a located
switch): Chebyshev interpolants on each smooth piece give both. What does not depend on the
operating point is formed here once; a friction law that depends on the point is evaluated at
it by :func:`at_operating_point`.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .. import chebyshev
from ..stored import stored_jit
from .contact import NonlinearModel, Params, drive_sums
from .grid import PhaseGrid, build_grid, min_substeps
from .linear_cycle import substeps_for_rate
from .substeps import RH_MAX, check_substeps

_DEGREE = 16


class SwitchingCoefficients(eqx.Module):
    """Per-slot terms of a nonlinear model on its phase grid (shared by every speed).

    ``gauss`` (M, q, 2, T) at the two Gauss points of each substep, ``start``/``end`` (M, q, T)
    at its edges, ``cheb`` (P, degree + 1, T) Chebyshev coefficients on each smooth piece,
    ``piece`` (M, q) the piece of each substep and ``lo``/``hi`` (P,) the pieces' edges.

    What does not depend on the operating point is formed here once, not in every
    :func:`prepare`: ``drive`` (M, q, 2, 6), the slot sums of drive contact
    (:func:`~gearjax.dynamics.contact.drive_sums`) at the Gauss points; ``active`` (M, n),
    the slots with stiffness in each output interval, and ``smooth`` (M,), whether the interval
    has no jump inside (then a pass may take it in one step: the module docstring).
    """

    grid: PhaseGrid
    gauss: Array
    start: Array
    end: Array
    cheb: Array
    piece: Array
    lo: Array
    hi: Array
    drive: Array
    active: Array
    smooth: Array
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
    from ..stiffness import evaluate_chunked

    # one period in one compiled call of evaluate_chunked's size, which the study's stiffness
    # figure also uses
    tau = np.arange(256) / 256
    b_max = 2.0 * float(np.max(evaluate_chunked(lin.stiffness, tau).sum(-1))
                        / float(lin.mean_stiffness))
    zeta = float(np.max(np.asarray(zetas)))
    rate = r * (math.sqrt(b_max) + 2 * zeta * b_max)
    need = substeps_for_rate(rate, samples_per_cycle,
                             max(2, min_substeps(model.jump_phases(), samples_per_cycle)), RH_MAX)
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
        return clenshaw_terms(cheb[idx], (2 * tau - (lo + hi)[idx]) / (hi - lo)[idx])

    g = jnp.stack([at(gauss[..., 0], piece), at(gauss[..., 1], piece)], axis=2)
    start, end = at(start, piece), at(end, piece)
    n = model.n_slots
    active = (g[..., 0, :n] > 0) | (g[..., 1, :n] > 0)  # (M, q, n)
    same = jnp.all(active == active[:, :1], axis=(1, 2))
    scale = jnp.max(jnp.abs(start), axis=(0, 1)) + jnp.finfo(start.dtype).tiny
    jump = jnp.abs(end[:, :-1] - start[:, 1:]) / scale  # (M, q - 1, T)
    smooth = same & (jnp.max(jump, axis=(1, 2), initial=0.0) <= 1e-9)
    return SwitchingCoefficients(grid=grid, gauss=g, start=start, end=end,
                                 cheb=cheb, piece=piece, lo=lo, hi=hi,
                                 drive=drive_sums(g, n), active=active[:, 0], smooth=smooth,
                                 at_point=model.has_law and speed is not None
                                 and torque is not None)


def clenshaw_terms(c, x, loop: bool = False):
    """``sum_k c[..., :, k] T_k(x)`` for coefficients ``c`` (..., T, K) and points ``x`` (...)."""
    return chebyshev.clenshaw(c, jnp.asarray(x)[..., None], loop)


compiled_coefficients = stored_jit(switching_coefficients,
                                   label="the nonlinear mesh's cycle coefficients")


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
