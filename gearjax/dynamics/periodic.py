"""Exact periodic steady state from one mesh cycle, and its Floquet multipliers.

The DTE equation is linear with coefficients periodic in ``tau``, so one cycle maps the state
``X = (xi, xi')`` affinely: ``X(1) = Phi X(0) + c``. The periodic steady state is
``X* = (I - Phi)^-1 c``; the eigenvalues of ``Phi`` are the Floquet multipliers, and a point
with any ``|lambda| > 1`` is parametrically unstable (no steady state exists).

The cycle map is built from substeps of the shared :class:`~gearjax.dynamics.grid.PhaseGrid`
(their count from :mod:`~gearjax.dynamics.substeps`: ``h |lambda|_max <= 0.05``, which keeps
the global error far below 1e-6 of the response) with the fourth-order Magnus integrator
(:mod:`~gearjax.dynamics.magnus`: two Gauss points per substep, exact for constant
coefficients). The coefficients at the Gauss points are computed once per stiffness model and
shared by every speed, friction and damping value.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Complex, Float

from .. import chebyshev, xnp
from ..errors import SolverError, UnstableError
from ..stored import stored_jit
from .grid import PhaseGrid
from .magnus import matmul_aff, multipliers_2x2, substep_maps
from .model import (
    DTEModel,
    Operating,
    check_operating,
    equation_coefficients,
    friction_sums,
    slot_sums,
)
from .substeps import make_grid

_STABLE_TOL = 1e-9  # |lambda| above 1 + this is unstable (zeta = 0 gives |lambda| = 1)


class CycleCoefficients(eqx.Module):
    """:func:`~gearjax.dynamics.model.slot_sums` at the Gauss points (shape ``(2, M, q)``),
    independent of speed, friction and damping; with a friction law that depends on the
    operating point also the per-slot terms ``slots`` (``kappa``, ``s``, ``e``, ``de``, each
    ``(2, M, q, slots)``) that :func:`~gearjax.dynamics.model.friction_sums` needs."""

    grid: PhaseGrid
    b0: Array
    b1: Array
    p0: Array
    p1: Array
    q0: Array
    q1: Array
    slots: dict | None = None


def cycle_coefficients(model: DTEModel, grid: PhaseGrid, degree: int | None = 16
                       ) -> CycleCoefficients:
    """Coefficient sums at the grid's Gauss points.

    With ``degree`` (default), each sum is interpolated by a Chebyshev polynomial of that
    degree on every smooth piece of the cycle (between jumps, at most 1/16 cycle long), from
    ``degree + 1`` evaluations of the stiffness model per piece: the cost no longer grows with
    the number of substeps and the error is near round-off for the smooth pieces (tested).
    ``degree=None`` evaluates the model at every Gauss point.
    """
    slots = None
    if degree is None:
        sums = slot_sums(model, grid.gauss)
        if not model.friction.is_constant:
            t = model.slot_terms(grid.gauss)
            slots = {key: t[key] for key in _SLOT_KEYS}
    else:
        sums = at_gauss_points(lambda tau: slot_sums(model, tau), grid, degree)
        if not model.friction.is_constant:
            slots = slot_terms_at_gauss_points(model, grid, degree)
    return CycleCoefficients(grid, *sums, slots=slots)


_SLOT_KEYS = ("kappa", "s", "e", "de")


def at_operating_point(model: DTEModel, coef: CycleCoefficients, speed, torque
                       ) -> CycleCoefficients:
    """``coef`` with the friction law's sums at one speed (rad/s) and torque (N m) folded in,
    so that it serves the Coulomb form of the model (``friction`` left out) at that point.

    A law's coefficient depends on the nominal speed and load only, not on mu, zeta or the
    stiffness scale; a fit at fixed speeds can fold it in once, and its compiled programs are
    then the same for every law."""
    if coef.slots is None:
        return coef
    b1, p1, q1 = friction_sums(model, coef.slots, speed, torque)
    return CycleCoefficients(coef.grid, coef.b0, b1, coef.p0, p1, coef.q0, q1, slots=None)


@eqx.filter_jit
def fold_law(model: DTEModel, coef: CycleCoefficients, speeds, torques):
    """``(coefficients, batched)``: with a friction law that depends on the operating point,
    :func:`at_operating_point` at each of ``speeds`` (rad/s) and ``torques`` (N m), batched on
    a leading axis (``batched`` True); with the constant law ``coef`` itself (False)."""
    if coef.slots is None:
        return coef, False
    return jax.vmap(lambda s, tq: at_operating_point(model, coef, s, tq))(speeds, torques), True


def slot_terms_at_gauss_points(model: DTEModel, grid: PhaseGrid, degree: int = 16) -> dict:
    """The per-slot terms ``kappa_j``, ``s_j``, ``e_j``, ``de_j`` at the grid's Gauss points
    (each ``(2, M, q, slots)``), interpolated as in :func:`at_gauss_points`."""
    t = model.slot_terms(jnp.asarray(chebyshev.nodes(grid.pieces, degree)))  # (S, n, slots)
    out = {}
    for key in _SLOT_KEYS:
        c = chebyshev.coefficients(t[key], degree).swapaxes(1, 2)  # (S, slots, n)
        out[key] = chebyshev.clenshaw(c[grid.piece_index], grid.piece_x[..., None])
    return out


def at_gauss_points(fn, grid: PhaseGrid, degree: int = 16) -> tuple[Array, ...]:
    """A tuple of smooth-piecewise functions of the phase, ``fn(tau) -> (f_1, f_2, ...)``, at
    the grid's Gauss points (each ``(2, M, q)``), by Chebyshev interpolation of ``degree`` on
    every smooth piece from ``degree + 1`` evaluations per piece."""
    values = fn(jnp.asarray(chebyshev.nodes(grid.pieces, degree)))  # each (S, n)
    return tuple(chebyshev.clenshaw(chebyshev.coefficients(f, degree)[grid.piece_index],
                                    grid.piece_x) for f in values)


class SteadyState(eqx.Module):
    """Periodic steady state over one cycle (normalised), batched over operating points.

    ``xi``/``dxi``: DTE and d(DTE)/dtau over the static deflection at the output phases;
    ``multipliers``: Floquet multipliers; ``stable``: all ``|lambda| <= 1``; ``det_expected``:
    ``exp(-int 2 zeta r a dtau)``, which ``det(Phi)`` must equal (Liouville).
    """

    xi: Float[Array, "... M"]
    dxi: Float[Array, "... M"]
    multipliers: Complex[Array, "... 2"]
    stable: Bool[Array, ...]
    det_phi: Float[Array, ...]
    det_expected: Float[Array, ...]


def _steady_from_maps(maps, damping_integral):
    p11, p12, p13, p21, p22, p23 = maps
    f11, f12, f13, f21, f22, f23 = (m[-1] for m in maps)  # the full-cycle map Phi, c
    det_phi = f11 * f22 - f12 * f21
    # X* = (I - Phi)^-1 c
    d = (1 - f11) * (1 - f22) - f12 * f21
    x0 = ((1 - f22) * f13 + f12 * f23) / d
    v0 = (f21 * f13 + (1 - f11) * f23) / d
    xi = p11 * x0 + p12 * v0 + p13
    dxi = p21 * x0 + p22 * v0 + p23
    xi = jnp.concatenate([x0[None], xi[:-1]])
    dxi = jnp.concatenate([v0[None], dxi[:-1]])
    lam = multipliers_2x2(f11, f12, f21, f22)
    stable = jnp.max(jnp.abs(lam), axis=0) <= 1 + _STABLE_TOL  # False for NaN: see solver_failed
    return SteadyState(xi=xi, dxi=dxi, multipliers=lam, stable=stable, det_phi=det_phi,
                       det_expected=jnp.exp(-damping_integral))


def _operating_batch(op: Operating) -> tuple[int, ...]:
    return jnp.broadcast_shapes(*(jnp.shape(x) for x in (op.speed, op.torque, op.mu, op.zeta)))


def per_point(fn, op: Operating, axis: int):
    """``fn(speed, torque)`` (for one point's scalars) at every point of ``op``'s batch, the
    batch on ``axis`` of each result (all of its axes, shape ``b``, in its place); for one
    operating point ``fn`` itself. For the friction laws, written for one point."""
    batch = _operating_batch(op)
    if not batch:
        return fn(op.speed, op.torque)
    speed, torque = (jnp.broadcast_to(x, batch).reshape(-1) for x in (op.speed, op.torque))

    def unflatten(x):
        i = axis % x.ndim
        return x.reshape(x.shape[:i] + batch + x.shape[i + 1:])

    return jax.tree_util.tree_map(unflatten, jax.vmap(fn, out_axes=axis)(speed, torque))


def _equation_at(model: DTEModel, op: Operating, fixed, varying, slots):
    """``(alpha, gamma, phi)`` at the two Gauss points from grid arrays ``(2, ...)``: ``fixed``
    ``(b0, p0, q0)``, and ``varying`` ``(b1, p1, q1)`` or, with a friction law that depends on
    the operating point, that law's per-slot ``slots``. A batch of operating points (shape
    ``b``) is put on trailing axes: each result is ``(...,  *b)``."""
    batch = _operating_batch(op)

    def last(x):
        return jnp.reshape(x, jnp.shape(x) + (1,) * len(batch))

    if slots is None:
        b1, p1, q1 = (last(x) for x in varying)
    else:
        b1, p1, q1 = per_point(lambda sp, tq: friction_sums(model, slots, sp, tq), op, -1)
    b0, p0, q0 = (last(x) for x in fixed)
    sums = (b0, b1, p0, p1, q0, q1)
    r = model.frequency_ratio(op.speed)
    inv_xs = 1.0 / model.static_deflection(op.torque)
    return tuple(equation_coefficients(tuple(x[i] for x in sums), r, op.mu, op.zeta, inv_xs,
                                       model.friction_on_elastic_only) for i in (0, 1))


def gauss_coefficients(model: DTEModel, op: Operating, coef: CycleCoefficients):
    """``(alpha, gamma, phi)`` at the two Gauss points of every substep, each ``(M, q)``, for
    one operating point: what the substep maps are built from."""
    return _equation_at(model, op, (coef.b0, coef.p0, coef.q0), (coef.b1, coef.p1, coef.q1),
                        coef.slots)


def grid_rows(coef: CycleCoefficients) -> tuple:
    """``coef``'s grid arrays by output interval (leading axis ``M``): the ``xs`` of a scan
    over the intervals, each row what :func:`interval_maps` takes."""
    def rows(x):  # (2, M, q, ...) -> (M, 2, q, ...)
        return jnp.moveaxis(x, 1, 0)

    return (coef.grid.h, tuple(rows(x) for x in (coef.b0, coef.p0, coef.q0)),
            tuple(rows(x) for x in (coef.b1, coef.p1, coef.q1)),
            None if coef.slots is None else {k: rows(v) for k, v in coef.slots.items()})


def interval_maps(model: DTEModel, op: Operating, row):
    """``(h, maps, damping)`` of one output interval from its :func:`grid_rows` row: the
    substep widths ``(q, 1...)``, the :func:`substep_maps` (six ``(q, *b)`` arrays for a batch of
    operating points of shape ``b``) and the interval's ``sum 0.5 h (gamma_1 + gamma_2)``."""
    h, fixed, varying, slots = row
    c1, c2 = _equation_at(model, op, fixed, varying, slots)  # each (q, *b)
    h = jnp.reshape(h, h.shape + (1,) * len(_operating_batch(op)))
    return h, substep_maps(h, c1, c2), jnp.sum(0.5 * h * (c1[1] + c2[1]), axis=0)


def steady_points_last(model: DTEModel, op: Operating, coef: CycleCoefficients
                       ) -> SteadyState:
    """The steady state of one operating point or of a batch (operating values of shape
    ``b``, on the trailing axes of every array of the result).

    One scan over the output intervals forms each interval's substep maps from its row of the
    grid and composes them: no array of every substep's maps is held (for a batch of 2000
    points at 512 substeps per cycle that array is 50 MB, written and read back), and the
    batch is the trailing axis of every intermediate, which XLA's CPU loops read
    contiguously."""
    batch = _operating_batch(op)

    def interval(carry, row):
        p, damping = carry
        _, steps, d = interval_maps(model, op, row)
        p, _ = jax.lax.scan(lambda p, e: (matmul_aff(e, p), None), p, steps)
        return (p, damping + d), p

    one, zero = jnp.ones(batch), jnp.zeros(batch)
    (_, damping), maps = jax.lax.scan(interval, ((one, zero, zero, zero, one, zero), zero),
                                      grid_rows(coef))
    # -damping = int 2 zeta r a dtau (gamma = -2 zeta r a)
    return _steady_from_maps(maps, -damping)


def batch_first(ss: SteadyState) -> SteadyState:
    """A steady state computed with the batch on the trailing axes, laid out as ``jax.vmap``
    of the one-point solve lays it out (batch first)."""
    return jax.tree_util.tree_map(lambda x: jnp.moveaxis(x, 0, -1) if x.ndim > ss.stable.ndim
                                  else x, ss)


def steady_state(model: DTEModel, op: Operating, coef: CycleCoefficients) -> SteadyState:
    """Normalised periodic steady state; jittable.

    For one (scalar) operating point, or for a batch: operating values that are arrays of
    one shape ``b`` (broadcast), the result then batched on leading axes as ``jax.vmap`` of the
    scalar call gives it, but computed with the points on the trailing axis of every
    intermediate (:func:`steady_points_last`): on a CPU the paper grid's chunks ran about 3x
    faster than under ``jax.vmap`` (``experiments/benchmarks/RESULTS.md``, session 20)."""
    return batch_first(steady_points_last(model, op, coef))


class PeriodicResponse(eqx.Module):
    """Periodic steady-state DTE of one operating point, in SI units.

    Attributes:
        phase: output phases ``k / M`` (M,).
        time: ``phase * t_c`` (s).
        dte: dynamic transmission error ``delta`` (m).
        dte_rate: ``d delta / dt`` (m/s).
        multipliers: Floquet multipliers (complex, 2).
        stable: no multiplier outside the unit circle.
    """

    phase: Array
    time: Array
    dte: Array
    dte_rate: Array
    multipliers: Array
    stable: Array
    det_phi: Array
    det_expected: Array


def periodic_response(model: DTEModel, op: Operating, samples_per_cycle: int = 256,
                      substeps: int | None = None, *, allow_unstable: bool = False,
                      grid: PhaseGrid | None = None) -> PeriodicResponse:
    """The exact periodic steady state of the DTE at one operating point.

    Raises:
        GearInputError: bad operating values.
        UnstableError: a Floquet multiplier lies outside the unit circle (unless
            ``allow_unstable``; then the result has ``stable=False`` and NaN DTE).
    """
    check_operating(op, model)
    if grid is None:
        grid = make_grid(model, op.speed, samples_per_cycle, substeps, op.mu, op.zeta)
    coef = coefficients_jit(model, grid)
    ss = _solve_jit(model, op, coef)
    if not np.all(np.isfinite(np.asarray(ss.multipliers))) or not np.all(
            np.isfinite(np.asarray(ss.xi))):
        raise SolverError(
            f"the cycle map overflowed (non-finite Floquet multipliers or DTE) at speed "
            f"{float(op.speed) * 30 / math.pi:.6g} rpm, mu = {float(op.mu):g}, zeta = "
            f"{float(op.zeta):g}: not converged; no verdict on stability")
    if not bool(ss.stable) and not allow_unstable:
        mags = np.abs(np.asarray(ss.multipliers))
        raise UnstableError(
            f"parametrically unstable at {float(op.speed) * 30 / math.pi:.6g} rpm, mu = "
            f"{float(op.mu):g}, zeta = {float(op.zeta):g}: Floquet "
            f"multipliers |lambda| = {mags[0]:.6g}, {mags[1]:.6g} (> 1); no steady state exists")
    return to_physical(model, op, grid, ss)


coefficients_jit = stored_jit(cycle_coefficients, label="the cycle coefficients")
""":func:`cycle_coefficients`, compiled (shared by single solves and sweeps)."""


@stored_jit(label="the periodic steady-state solver")
def _solve_jit(model, op, coef):
    return steady_state(model, op, coef)


def to_physical(model: DTEModel, op: Operating, grid: PhaseGrid, ss: SteadyState):
    # NumPy for a concrete solve (a single point's results), jax.numpy when traced
    xp = xnp.eager_namespace(model, op, grid, ss)
    ss = jax.tree_util.tree_map(xp.asarray, ss)
    xs = xp.asarray(model.static_deflection(xp.asarray(op.torque)))
    tc = xp.asarray(model.pair.mesh_period(xp.asarray(op.speed)))
    nan = xp.where(ss.stable, 1.0, xp.nan)
    phase = xp.asarray(grid.phase)
    return PeriodicResponse(
        phase=phase, time=phase * tc[..., None] if xp.ndim(tc) else phase * tc,
        dte=ss.xi * (xs * nan)[..., None] if xp.ndim(xs * nan) else ss.xi * xs * nan,
        dte_rate=ss.dxi * (xs / tc * nan)[..., None] if xp.ndim(xs) else ss.dxi * xs / tc * nan,
        multipliers=ss.multipliers, stable=ss.stable, det_phi=ss.det_phi,
        det_expected=ss.det_expected)
