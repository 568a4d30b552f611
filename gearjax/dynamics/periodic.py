"""Exact periodic steady state from one mesh cycle, and its Floquet multipliers.

The DTE equation is linear with coefficients periodic in ``tau``, so one cycle maps the state
``X = (xi, xi')`` affinely: ``X(1) = Phi X(0) + c``. The periodic steady state is
``X* = (I - Phi)^-1 c``; the eigenvalues of ``Phi`` are the Floquet multipliers, and a point
with any ``|lambda| > 1`` is parametrically unstable (no steady state exists).

The cycle map is built from substeps of the shared :class:`~gearjax.dynamics.grid.PhaseGrid`
with the fourth-order Magnus integrator (two Gauss points per substep, exact for constant
coefficients), the exponential of each 3x3 augmented Magnus matrix by a degree-8 Taylor
polynomial. Substeps are chosen so that ``r h <= 0.05`` (``r`` = 2 pi natural over mesh
frequency), which keeps the global error far below 1e-6 of the response; the coefficients at the
Gauss points are computed once per stiffness model and shared by every speed, friction and
damping value.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Complex, Float

from .. import chebyshev, xnp
from ..errors import GearInputError, SolverError, UnstableError
from ..stored import stored_jit
from .grid import PhaseGrid, build_grid, min_substeps
from .linear_cycle import substeps_for_rate
from .model import (
    DTEModel,
    Operating,
    check_operating,
    equation_coefficients,
    friction_sums,
    slot_sums,
)

RH_MAX = 0.05
"""Largest ``r h`` (substep times frequency ratio) the automatic substep count allows."""

_TAYLOR_DEGREE = 8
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


def _matmul_aff(a, b):
    """Product of two augmented 3x3 matrices ``[[m11 m12 m13], [m21 m22 m23], [0 0 1]]``.

    Each is a tuple of six arrays ``(m11, m12, m13, m21, m22, m23)``; the last row of ``a`` may
    also be zero (a Magnus matrix): then the ``a13, a23`` terms are the forcing column.
    """
    a11, a12, a13, a21, a22, a23 = a
    b11, b12, b13, b21, b22, b23 = b
    return (a11 * b11 + a12 * b21, a11 * b12 + a12 * b22, a11 * b13 + a12 * b23 + a13,
            a21 * b11 + a22 * b21, a21 * b12 + a22 * b22, a21 * b13 + a22 * b23 + a23)


def _expm_taylor(omega, loop: bool = False):
    """``exp`` of an augmented Magnus matrix ``[[A, w], [0, 0]]`` (``A`` 2x2) by its Taylor
    polynomial of degree :data:`_TAYLOR_DEGREE` (``loop``: its terms summed in a
    ``fori_loop``, not unrolled).

    By Cayley-Hamilton, ``A^2 = t A - d I`` (``t``, ``d`` the trace and determinant), so
    ``A^k = p_k A + q_k I`` with ``p_(k+1) = t p_k + q_k``, ``q_(k+1) = -d p_k``: the polynomial
    is ``c0 I + c1 A`` and the forcing column ``(d0 I + d1 A) w`` with four scalar sums, about
    a third of the arithmetic of Horner's rule on the 3x3 matrix (the same polynomial)."""
    a11, a12, a13, a21, a22, a23 = omega
    t, d = a11 + a22, a11 * a22 - a12 * a21
    one, zero = jnp.ones_like(t), jnp.zeros_like(t)

    def step(k, last, state):  # add A^k / k! to exp, A^k / (k + 1)! to phi_1; then A^(k+1)
        p, q, c0, c1, d0, d1, inv = state  # A^k = p A + q I, inv = 1 / k!
        inv_next = inv / (k + 1)
        w = jnp.where(last, 0.0, inv_next)  # phi_1's terms end at A^(degree - 1)
        return (t * p + q, -d * p, c0 + q * inv, c1 + p * inv, d0 + q * w, d1 + p * w,
                inv_next)

    if loop:  # A^1; exp's and phi_1's I; 1 / 1!
        state = jax.lax.fori_loop(1, _TAYLOR_DEGREE + 1, lambda k, s: step(
            k.astype(one.dtype), k == _TAYLOR_DEGREE, s), (one, zero, one, zero, one, zero, one))
    else:  # (the factorials as constants)
        state = (one, zero, one, zero, one, zero, 1.0)
        for k in range(1, _TAYLOR_DEGREE + 1):
            state = step(float(k), k == _TAYLOR_DEGREE, state)
    _, _, c0, c1, d0, d1, _ = state
    return (c0 + c1 * a11, c1 * a12, d0 * a13 + d1 * (a11 * a13 + a12 * a23),
            c1 * a21, c0 + c1 * a22, d0 * a23 + d1 * (a21 * a13 + a22 * a23))


def _magnus_step(h, c1, c2):
    """Augmented fourth-order Magnus matrix of one substep from the Gauss-point coefficients.

    ``c = (alpha, gamma, phi)`` with ``A = [[0, 1, 0], [alpha, gamma, phi], [0, 0, 0]]``.
    """
    a1, g1, f1 = c1
    a2, g2, f2 = c2
    k = math.sqrt(3) / 12 * h**2
    half = 0.5 * h
    return (k * (a1 - a2), h + k * (g1 - g2), k * (f1 - f2),
            half * (a1 + a2) + k * (g2 * a1 - g1 * a2), half * (g1 + g2) + k * (a2 - a1),
            half * (f1 + f2) + k * (g2 * f1 - g1 * f2))


def substep_maps(h, c1, c2, loop: bool = False):
    """The affine map of every substep (six arrays of shape (M, q)).

    Args:
        h: substep widths (M, q); c1, c2: :func:`equation_coefficients` at the two Gauss
            points of every substep.
        loop: the Taylor polynomial's terms summed in a loop, not unrolled (the same
            arithmetic in a smaller program: for a step taken inside a rarely taken branch,
            where compiling it costs more than running it).
    """
    return _expm_taylor(_magnus_step(h, c1, c2), loop)


def cycle_map(steps):
    """Affine maps from phase 0 to each output phase ``(k+1)/M`` (six arrays of shape (M,))
    from the :func:`substep_maps` ``steps`` (six (M, q) arrays). Steps with trailing axes (a
    batch of points, ``(M, q, *b)``) give maps with the same trailing axes."""

    def interval(carry, step_row):
        carry, _ = jax.lax.scan(lambda p, e: (_matmul_aff(e, p), None), carry, step_row)
        return carry, carry

    one = jnp.ones_like(steps[0][0, 0])
    zero = jnp.zeros_like(one)
    _, maps = jax.lax.scan(interval, (one, zero, zero, zero, one, zero), steps)
    return maps


def multipliers_2x2(f11, f12, f21, f22):
    """Eigenvalues (complex, stacked) of the 2x2 one-cycle map ``[[f11, f12], [f21, f22]]``:
    the Floquet multipliers."""
    half_tr = 0.5 * (f11 + f22)
    disc = jnp.sqrt((half_tr**2 - (f11 * f22 - f12 * f21)).astype(complex))
    return jnp.stack([half_tr + disc, half_tr - disc])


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


MAX_SUBSTEPS_PER_CYCLE = 2**21
"""Most substeps in one mesh cycle (samples x substeps per sample): about 2 million, a few
hundred MB of coefficients. Slower speeds or stiffer meshes than that are refused."""


def eigen_rate(model: DTEModel, speeds, mu=0.0, zeta=0.0) -> float:
    """A bound on ``max |lambda|`` of the coefficient matrix ``[[0, 1], [alpha, gamma]]`` over
    the cycle (per mesh cycle), at the slowest speed and the largest mu and zeta given.

    ``|lambda| <= |gamma| + sqrt(|alpha|)`` with ``|alpha| = r^2 |b|``, ``|gamma| = 2 zeta r
    |a|`` and ``|b|, |a| <= max(b0 + mu |b1|)``: stiffness, friction and damping all count, so
    an overdamped point gets the substeps its fast decay needs.
    """
    slowest = float(np.min(np.asarray(speeds)))
    r = float(model.frequency_ratio(slowest))
    # 256 phases of the (periodic) cycle: the shape of the CLI's default output samples, so
    # that one compiled mesh-terms program serves both
    t = model.slot_terms(jnp.arange(256) / 256)
    b0 = np.asarray(t["kappa"]).sum(-1)
    b1 = np.abs(np.asarray(t["sigma_beta"] * t["kappa"]).sum(-1))
    mu_max = float(np.max(np.asarray(mu)))
    if not model.friction.is_constant:  # mu scales the law, bounded by its largest value
        mu_max *= float(model.friction.bound)
    zeta_max = float(np.max(np.asarray(zeta)))
    b = float(np.max(b0 + mu_max * b1))
    return r * (math.sqrt(b) + 2.0 * zeta_max * b)


def check_substeps(model, speeds, samples_per_cycle: int, substeps: int) -> None:
    """Refuse a phase grid too fine to allocate, naming the speed that would fit."""
    total = samples_per_cycle * substeps
    if total <= MAX_SUBSTEPS_PER_CYCLE:
        return
    slowest_rpm = float(np.min(np.asarray(speeds))) * 30 / math.pi
    ratio = float(model.natural_frequency()) / float(model.pair.mesh_frequency(
        float(np.min(np.asarray(speeds)))) * 2 * math.pi)
    raise GearInputError(
        "speed", f"{slowest_rpm:.6g}",
        f"(rpm) needs {total:,} substeps per mesh cycle (the natural frequency is "
        f"{ratio:.4g} times the mesh frequency there), and at most "
        f"{MAX_SUBSTEPS_PER_CYCLE:,} are allowed: use speeds from about "
        f"{slowest_rpm * total / MAX_SUBSTEPS_PER_CYCLE:.4g} rpm up, or fewer samples per cycle")


def auto_substeps(model: DTEModel, speeds, samples_per_cycle: int, mu=0.0, zeta=0.0) -> int:
    """Substeps per output interval for ``h |lambda|_max <= RH_MAX`` (:func:`eigen_rate`) at
    the slowest of ``speeds``."""
    need = int(substeps_by_speed(model, np.min(np.asarray(speeds)), samples_per_cycle, mu,
                                 zeta)[0])
    check_substeps(model, speeds, samples_per_cycle, need)
    return need


def substeps_by_speed(model: DTEModel, speeds, samples_per_cycle: int, mu=0.0, zeta=0.0):
    """:func:`auto_substeps` of each speed alone (an integer array like ``speeds``): the rate
    :func:`eigen_rate` bounds is ``r`` times a factor of the cycle, and ``r`` falls as
    ``1 / speed``."""
    check_samples_per_cycle(samples_per_cycle)
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    slowest = float(np.min(speeds))
    rate = eigen_rate(model, slowest, mu, zeta) * slowest / speeds
    floor = max(2, min_substeps(model.jump_phases(), samples_per_cycle))
    need = np.array([substeps_for_rate(float(r), samples_per_cycle, floor, RH_MAX)
                     for r in rate])
    return need * model.friction.substep_factor  # a law that is not smooth on its pieces


def check_samples_per_cycle(samples_per_cycle) -> None:
    """Refuse a number of output samples per cycle that is not an integer >= 8."""
    if isinstance(samples_per_cycle, bool) or not isinstance(samples_per_cycle, int) or \
            samples_per_cycle < 8:
        raise GearInputError("samples_per_cycle", samples_per_cycle, "must be an integer >= 8")


def make_grid(model: DTEModel, speeds, samples_per_cycle: int = 256,
              substeps: int | None = None, mu=0.0, zeta=0.0) -> PhaseGrid:
    """The phase grid for ``model`` at the given (concrete) speeds, friction coefficients and
    damping ratios (the largest of each sets the substeps)."""
    check_samples_per_cycle(samples_per_cycle)
    if substeps is None:
        substeps = auto_substeps(model, speeds, samples_per_cycle, mu, zeta)
    check_substeps(model, speeds, samples_per_cycle, substeps)
    return build_grid(model.jump_phases(), samples_per_cycle, substeps)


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
        p, _ = jax.lax.scan(lambda p, e: (_matmul_aff(e, p), None), p, steps)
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
