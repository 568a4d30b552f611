"""The six-DOF pair: rotations, translations along and off the line of action, bearings.

Free-body diagrams (docs/physics.md section 7; axes: ``n`` along the drive line of action from
``T1`` to ``T2``, ``e = z x n`` off the line of action, ``z`` out of the page). Pair ``j``
pushes on the gear with ``+N_j n`` and on the pinion with ``-N_j n``; the sliding friction
on the pinion is ``+mu sigma_j N_j e`` and on the gear ``-mu sigma_j N_j e`` (``sigma_j =
sgn(s_P - s_j)``), with moment arms ``x_1 = s_j`` about the pinion centre and ``x_2 = T1T2 -
s_j`` about the gear centre. Bearing ``i`` holds gear ``i`` with ``-(k_yi y_i + c_yi y_i') n
- (k_xi x_i + c_xi x_i') e``. Newton and Euler for each body:

    m_1 y_1'' + c_y1 y_1' + k_y1 y_1 = - sum_j N_j
    m_1 x_1'' + c_x1 x_1' + k_x1 x_1 = + mu sum_j sigma_j N_j
    J_1 theta_1''                    = T_1 - r_b1 sum_j N_j + mu sum_j sigma_j N_j s_j
    m_2 y_2'' + c_y2 y_2' + k_y2 y_2 = + sum_j N_j
    m_2 x_2'' + c_x2 x_2' + k_x2 x_2 = - mu sum_j sigma_j N_j
    J_2 theta_2''                    = -T_2 + r_b2 sum_j N_j - mu sum_j sigma_j N_j (T1T2 - s_j)

    N_j = k_j (delta - e_j) + c_j (delta' - e_j'),
    delta = r_b1 theta_1 - r_b2 theta_2 + y_1 - y_2,

with ``T_2 = T_1 r_b2 / r_b1``, ``c_j = 2 zeta sqrt(m_e / k_bar) k_j`` as in the single-DOF model
and the arms at their nominal positions (a linear model, as He, Gunda & Singh 2007). The two
rotations enter only through ``delta_t = r_b1 theta_1 - r_b2 theta_2`` (the rigid rotation of
the pair is free), and ``r_b1 / J_1 (J_1 theta_1'') - r_b2 / J_2 (J_2 theta_2'')`` gives

    m_e delta_t'' = W - sum_j (1 - mu sigma_j beta_j) N_j,

the single-DOF equation with ``delta`` in ``N_j``: five coordinates ``(delta_t, y_1, y_2, x_1,
x_2)``, ten states. With rigid bearings ``y_i = x_i = 0`` and this is exactly the single-DOF
model; with ``mu = 0`` nothing drives ``x_i``; with stiff bearings ``k_xi x_i -> mu sum_j
sigma_j N_j``, so the OLOA bearing force on the pinion tends to ``-mu sum_j sigma_j N_j``.

Outputs: ``dte`` is the mesh deflection ``delta`` along the line of action (what loads the
teeth), ``torsional_te`` is ``delta_t`` (what angular encoders see); forces in newtons, the
bearing forces being those the bearings exert on each gear. Everything is solved in mesh-phase
time and units of the static deflection, as the single-DOF model (``x_s = W / k_bar``).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..errors import GearInputError, SolverError, UnstableError
from ..stored import stored_jit
from .bearings import Bearings
from .efficiency import friction_power
from .grid import PhaseGrid, build_grid
from .linear_cycle import (
    augmented,
    cycle_maps,
    floquet_multipliers,
    steady_from_maps,
    substeps_for_rate,
)
from .model import DTEModel, Operating, check_operating, friction_signs
from .periodic import at_gauss_points, slot_terms_at_gauss_points
from .substeps import check_samples_per_cycle, check_substeps

N_STATES = 10
FORCES = ("mesh_force", "friction_force", "pinion_bearing_loa", "pinion_bearing_oloa",
          "gear_bearing_loa", "gear_bearing_oloa")
"""The force histories of :func:`responses` (each ``<name>_n``, newtons)."""
_L = np.array([1.0, 1.0, -1.0, 0.0, 0.0])  # delta = L . (delta_t, y1, y2, x1, x2)
_STABLE_TOL = 1e-9
RH_MAX = 0.15
"""Largest ``h max|lambda|`` per substep. The Magnus-4 error falls as ``h^4``; at this bound
the NASA-ART steady state at 1000 rpm (max|lambda| = 144 per cycle, 4 substeps per sample)
differs from a 64-substep solution by 3e-8 of the peak-to-peak DTE and 3e-9 of the bearing
forces' (``experiments/benchmarks/bench_six_dof.py`` reruns the check)."""


class SixDOFModel(eqx.Module):
    """A :class:`~gearjax.dynamics.model.DTEModel` (mesh, stiffness, profile errors) on
    :class:`Bearings`."""

    mesh: DTEModel
    bearings: Bearings

    def __init__(self, mesh: DTEModel, bearings: Bearings):
        if mesh.friction_on_elastic_only:
            raise GearInputError("friction_on_elastic_only", True, "the six-DOF model puts "
                                 "friction on the whole normal load (the physical form)")
        self.mesh = mesh
        self.bearings = bearings

    @property
    def pair(self):
        return self.mesh.pair


class SixDOFCoefficients(eqx.Module):
    """Per-substep sums at the Gauss points (``(2, M, q)`` each) and per-slot terms at the
    output phases (``(M, 3)``), independent of speed, friction, damping and torque."""

    grid: PhaseGrid
    sums: tuple  # b0, b1, g0, p0, p1, pg, q0, q1, qg
    kappa: Array
    sigma: Array
    e: Array
    de: Array
    s: Array
    slots: dict | None = None  # a friction law's per-slot terms at the Gauss points


def _sums(mesh: DTEModel, tau):
    """``sum kappa``, ``sum sigma beta kappa``, ``sum sigma kappa`` and each weighted by the
    profile error ``e_j`` and by ``de_j/dtau``."""
    t = mesh.slot_terms(tau)
    kap, sb, sg, e, de = t["kappa"], t["sigma_beta"], t["sigma"], t["e"], t["de"]
    return tuple(x.sum(-1) for x in (kap, sb * kap, sg * kap, kap * e, sb * kap * e,
                                     sg * kap * e, kap * de, sb * kap * de, sg * kap * de))


def six_dof_coefficients(model: SixDOFModel, grid: PhaseGrid) -> SixDOFCoefficients:
    sums = at_gauss_points(lambda tau: _sums(model.mesh, tau), grid)
    t = model.mesh.slot_terms(jnp.asarray(grid.phase))
    slots = None if model.mesh.friction.is_constant else \
        slot_terms_at_gauss_points(model.mesh, grid)
    return SixDOFCoefficients(grid=grid, sums=sums, kappa=t["kappa"], sigma=t["sigma"],
                              e=t["e"], de=t["de"], s=t["s"], slots=slots)


def _law_sums(model: SixDOFModel, op: Operating, coef: SixDOFCoefficients) -> tuple:
    """:func:`_sums` with the friction law's ``mu_j sigma_j`` in place of ``sigma_j``, at one
    operating point (the constant law: the precomputed sums)."""
    if coef.slots is None:
        return coef.sums
    mesh, t = model.mesh, coef.slots
    g = friction_signs(mesh, t, op.speed, op.torque)
    kap, e, de = t["kappa"], t["e"], t["de"]
    gb = g * mesh.pair.beta(t["s"]) * kap
    gk = g * kap
    b0, _, _, p0, _, _, q0, _, _ = coef.sums
    return (b0, gb.sum(-1), gk.sum(-1), p0, (gb * e).sum(-1), (gk * e).sum(-1), q0,
            (gb * de).sum(-1), (gk * de).sum(-1))


def output_signs(model: SixDOFModel, op: Operating, coef: SixDOFCoefficients) -> Array:
    """Per-slot ``mu_j sigma_j`` at the output phases, ``(B, M, 3)`` for a batch."""
    if coef.slots is None:
        return jnp.broadcast_to(coef.sigma, (jnp.atleast_1d(op.speed).shape[0],)
                                + coef.sigma.shape)
    terms = {"sigma": coef.sigma, "s": coef.s, "kappa": coef.kappa}
    return jax.vmap(lambda s, t: friction_signs(model.mesh, terms, s, t))(
        jnp.atleast_1d(op.speed), jnp.atleast_1d(op.torque))


coefficients_jit = stored_jit(six_dof_coefficients, label="the six-DOF cycle coefficients")


def _parameters(model: SixDOFModel, op: Operating):
    """Normalised parameters of a batch of operating points (each field (B,)): per-point
    values have a trailing batch axis."""
    mesh, b = model.mesh, model.bearings
    speed = jnp.atleast_1d(op.speed)
    tc = model.pair.mesh_period(speed)
    r = mesh.frequency_ratio(speed)
    masses = jnp.concatenate([b.mass, b.mass])[:, None]  # y1, y2, x1, x2
    k = jnp.concatenate([b.stiffness_loa, b.stiffness_oloa])[:, None]
    c = jnp.concatenate([b.damping_loa, b.damping_oloa])[:, None]
    # an infinite stiffness is a rigid support: the mesh does not act on that coordinate and a
    # unit stiffness and damping (normalised) hold it at zero; their multipliers are dropped
    free = jnp.isfinite(k)
    zero = jnp.zeros_like(r)[None]
    w2 = jnp.concatenate([zero, jnp.where(free, jnp.where(free, k, 0.0) / masses * tc**2, 1.0)])
    cb = jnp.concatenate([zero, jnp.where(free, c / masses * tc, 1.0)])
    return dict(r=r, mu=jnp.atleast_1d(op.mu) + zero[0], d=2 * jnp.atleast_1d(op.zeta) / r,
                inv_xs=1.0 / mesh.static_deflection(jnp.atleast_1d(op.torque)) + zero[0],
                w2=w2, cb=cb, rho=(model.pair.effective_mass / b.mass)[:, None],
                moving=jnp.concatenate([jnp.ones((1, 1)), free * 1.0]))


def system_matrix(sums, p) -> tuple[Array, Array]:
    """``A`` (10 x 10) and ``f`` (10) of ``x' = A x + f`` at one phase, for one point (``p``
    of :func:`_parameters` with a batch of one), from the :func:`_sums` values there; state
    ``x = (q, q')``, ``q = (delta_t, y_1, y_2, x_1, x_2) / x_s``; also the source of the
    substep rule (:func:`eigen_rate`)."""
    p = {key: val[..., 0] for key, val in p.items()}
    b0, b1, g0, p0, p1, pg, q0, q1, qg = sums
    r2, mu, d, inv_xs = p["r"] ** 2, p["mu"], p["d"], p["inv_xs"]
    rho1, rho2 = p["rho"][0], p["rho"][1]
    coupling = jnp.stack([-r2 * (b0 - mu * b1), -r2 * rho1 * b0, r2 * rho2 * b0,
                          r2 * rho1 * mu * g0, -r2 * rho2 * mu * g0])
    e0, e1, eg = (inv_xs * (pp + d * qq) for pp, qq in ((p0, q0), (p1, q1), (pg, qg)))
    force = jnp.stack([r2 * (1 + e0 - mu * e1), r2 * rho1 * e0, -r2 * rho2 * e0,
                       -r2 * rho1 * mu * eg, r2 * rho2 * mu * eg])
    coupling, force = coupling * p["moving"], force * p["moving"]
    lvec = jnp.asarray(_L)
    kq = -jnp.diag(p["w2"]) + jnp.outer(coupling, lvec)
    kv = -jnp.diag(p["cb"]) + d * jnp.outer(coupling, lvec)
    top = jnp.concatenate([jnp.zeros((5, 5)), jnp.eye(5)], axis=1)
    a = jnp.concatenate([top, jnp.concatenate([kq, kv], axis=1)], axis=0)
    return a, jnp.concatenate([jnp.zeros(5), force])


class SixDOFState(eqx.Module):
    """Normalised periodic states (``(B, M, 10)``: ``q = (delta_t, y_1, y_2, x_1, x_2) / x_s``
    then ``dq/dtau``), the cycle maps ``Phi`` (``(B, 10, 10)``: :func:`floquet` gives the
    multipliers) and the Liouville check ``det(Phi)`` against ``exp(int trace A)``."""

    x: Array
    phi: Array
    det_phi: Array
    det_expected: Array


def floquet(phi) -> tuple[np.ndarray, np.ndarray]:
    """Floquet multipliers (``(..., 10)``, complex; those of coordinates held by a rigid
    support set to 0) and the stability verdict of cycle maps ``phi``, on the host."""
    lam = floquet_multipliers(phi)
    held = (np.abs(lam - _HELD) < 1e-9) | (np.abs(lam - np.conj(_HELD)) < 1e-9)
    lam = np.where(held, 0.0, lam)
    with np.errstate(invalid="ignore"):
        stable = np.max(np.abs(lam), -1) <= 1 + _STABLE_TOL  # False for NaN
    return lam, stable


def _det_expected(model, op, coef, p, sums=None):
    """Liouville: ``det(Phi) = exp(int trace A dtau)``, ``trace A = -sum c_b - d (L . c)``."""
    sums = coef.sums if sums is None else sums
    b0, b1 = sums[0][..., None], sums[1][..., None]
    mv = p["moving"]
    lc = -p["r"] ** 2 * ((b0 - p["mu"] * b1) + mv[1] * p["rho"][0] * b0
                         + mv[2] * p["rho"][1] * b0)
    trace = -jnp.sum(p["cb"], 0) + p["d"] * lc  # (2, M, q, B)
    return jnp.exp(jnp.sum(0.5 * coef.grid.h[..., None] * (trace[0] + trace[1]), (0, 1)))


_HELD = complex(math.exp(-0.5) * math.cos(math.sqrt(3) / 2),
                math.exp(-0.5) * math.sin(math.sqrt(3) / 2))  # exp of [[0, 1], [-1, -1]]


def _steady_one(model: SixDOFModel, op: Operating, coef: SixDOFCoefficients) -> SixDOFState:
    """One point by the ``n``-state core (:mod:`~gearjax.dynamics.linear_cycle`)."""
    p = _parameters(model, op)
    sums = _law_sums(model, op, coef)

    def build(i, k):
        return tuple(augmented(*system_matrix(tuple(s[g, i, k] for s in sums), p))
                     for g in (0, 1))

    maps = cycle_maps(coef.grid.h, build, N_STATES + 1, coef.grid.count)
    x, phi = steady_from_maps(maps)
    return SixDOFState(x=x, phi=phi, det_phi=jnp.linalg.det(phi),
                       det_expected=_det_expected(model, op, coef, p, sums)[0])


def steady_state(model: SixDOFModel, op: Operating, coef: SixDOFCoefficients) -> SixDOFState:
    """Periodic steady states of a batch of operating points (fields of shape (B,), or
    scalars for one), vmapped; jittable and differentiable."""
    fields = [jnp.atleast_1d(f) for f in (op.speed, op.torque, op.mu, op.zeta)]
    fields = jnp.broadcast_arrays(*fields)
    return jax.vmap(lambda s, t, m, z: _steady_one(model, Operating(s, t, m, z), coef))(*fields)


def responses(model: SixDOFModel, op: Operating, coef: SixDOFCoefficients, x: Array
              ) -> dict[str, Array]:
    """Physical time histories over one cycle (``(B, M)`` each) from the normalised states
    ``x`` (``(B, M, 10)``) of a batch."""
    p = _parameters(model, op)
    torque, speed = jnp.atleast_1d(op.torque), jnp.atleast_1d(op.speed)
    xs = model.mesh.static_deflection(torque)[:, None]
    w = model.pair.transmitted_load(torque)[:, None, None]
    tc = model.pair.mesh_period(speed)[:, None]
    d, inv_xs = p["d"][:, None], p["inv_xs"][:, None, None]
    q, v = x[..., :5], x[..., 5:]
    lvec = jnp.asarray(_L)
    rel, rel_rate = q @ lvec, v @ lvec  # (B, M)
    normal = w * (coef.kappa * (rel + d * rel_rate)[..., None]
                  - inv_xs * coef.kappa * (coef.e + d[..., None] * coef.de))  # (B, M, 3)
    b = model.bearings
    disp, vel = q[..., 1:] * xs[..., None], v[..., 1:] * (xs / tc)[..., None]  # y1 y2 x1 x2
    k = jnp.concatenate([b.stiffness_loa, b.stiffness_oloa])
    c = jnp.concatenate([b.damping_loa, b.damping_oloa])
    mesh_force = normal.sum(-1)
    mu = jnp.atleast_1d(op.mu)[:, None]
    signs = output_signs(model, op, coef)  # (B, M, 3)
    friction = mu * jnp.sum(signs * normal, -1)
    # a rigid support carries what the mesh puts on its gear
    reaction = jnp.stack([mesh_force, -mesh_force, -friction, friction], axis=-1)
    free = jnp.isfinite(k)
    bearing = jnp.where(free, -(jnp.where(free, k, 0.0) * disp + c * vel), reaction)
    loss = jnp.mean(friction_power(model.pair, mu, speed[:, None], jnp.abs(signs) * normal,
                                   coef.s), -1)
    return {
        "dte_m": rel * xs,
        "dte_rate_m_per_s": rel_rate * xs / tc,
        "torsional_te_m": q[..., 0] * xs,
        "mesh_force_n": mesh_force,
        "friction_force_n": friction,
        "pinion_bearing_loa_n": bearing[..., 0],
        "gear_bearing_loa_n": bearing[..., 1],
        "pinion_bearing_oloa_n": bearing[..., 2],
        "gear_bearing_oloa_n": bearing[..., 3],
        "normal_load_n": normal,
        "mesh_power_loss_w": loss,
    }


@stored_jit(label="the six-DOF system matrices")
def _system_matrices(model: SixDOFModel, taus, op: Operating):
    """``A(tau)`` (``(n, 10, 10)``) at the phases ``taus``, one operating point: one compiled
    program (op by op it was some hundred small ones in every six-DOF command)."""
    p = _parameters(model, op)
    return jax.vmap(lambda *s: system_matrix(s, p)[0])(*_sums(model.mesh, taus))


def eigen_rate(model: SixDOFModel, speeds, mu=0.0, zeta=0.0) -> float:
    """``max |lambda(A(tau))|`` per mesh cycle over the cycle, at the slowest speed and the
    extremes of mu and zeta (numerically, on 129 phases)."""
    slowest = float(np.min(np.asarray(speeds)))
    taus = np.linspace(0.0, 1.0, 129)
    rate = 0.0
    bound = 1.0 if model.mesh.friction.is_constant else float(model.mesh.friction.bound)
    for m in {float(np.min(mu)) * bound, float(np.max(mu)) * bound}:
        for z in {float(np.min(zeta)), float(np.max(zeta))}:
            a = np.asarray(_system_matrices(model, taus, Operating(slowest, 1.0, m, z)))
            rate = max(rate, float(np.max(np.abs(np.linalg.eigvals(a)))))
    return rate


def make_grid(model: SixDOFModel, speeds, samples_per_cycle: int = 256,
              substeps: int | None = None, mu=0.0, zeta=0.0) -> PhaseGrid:
    """The phase grid at the given (concrete) speeds, mu and zeta values."""
    check_samples_per_cycle(samples_per_cycle)
    jumps = model.mesh.jump_phases()
    if substeps is None:
        substeps = substeps_for_rate(eigen_rate(model, speeds, mu, zeta), samples_per_cycle,
                                     rh_max=RH_MAX)
    check_substeps(model.mesh, speeds, samples_per_cycle, substeps)
    return build_grid(jumps, samples_per_cycle, substeps, ragged=True)


class SixDOFResponse(eqx.Module):
    """Periodic steady state of the six-DOF pair at one operating point (SI units).

    ``phase`` (M,), ``time`` (s), ``histories``: the time histories of :func:`responses`
    (``dte_m``, ``torsional_te_m``, ``mesh_force_n``, ``friction_force_n``, the four bearing
    forces, ``normal_load_n`` per slot (M, 3)); ``mesh_power_loss_w``; ``multipliers`` (10).
    """

    phase: Array
    time: Array
    histories: dict
    multipliers: Array
    stable: Array
    det_phi: Array
    det_expected: Array


@stored_jit(label="the six-DOF steady-state solver")
def _solve_jit(model, op, coef):
    ss = steady_state(model, op, coef)
    return ss, responses(model, op, coef, ss.x)


def periodic_response_6dof(model: SixDOFModel, op: Operating, samples_per_cycle: int = 256,
                           substeps: int | None = None, *, allow_unstable: bool = False,
                           grid: PhaseGrid | None = None) -> SixDOFResponse:
    """The exact periodic steady state of the six-DOF pair at one operating point.

    Raises:
        GearInputError: bad operating values. SolverError: the cycle map overflowed.
        UnstableError: a Floquet multiplier outside the unit circle (unless ``allow_unstable``).
    """
    check_operating(op, model.mesh)
    if grid is None:
        grid = make_grid(model, op.speed, samples_per_cycle, substeps, op.mu, op.zeta)
    coef = coefficients_jit(model, grid)
    ss, hist = _solve_jit(model, op, coef)
    ss = jax.tree_util.tree_map(lambda a: a[0], ss)
    lam, stable = floquet(ss.phi)
    rpm = float(op.speed) * 30 / math.pi
    if not np.all(np.isfinite(lam)) or not np.all(np.isfinite(np.asarray(ss.x))):
        raise SolverError(f"the six-DOF cycle map overflowed at {rpm:.6g} rpm, mu = "
                          f"{float(op.mu):g}: not converged; no verdict on stability")
    if not stable and not allow_unstable:
        raise UnstableError(f"parametrically unstable at {rpm:.6g} rpm, mu = {float(op.mu):g}, "
                            f"zeta = {float(op.zeta):g}: largest Floquet multiplier |lambda| = "
                            f"{float(np.max(np.abs(lam))):.6g} (> 1); no steady state exists")
    nan = 1.0 if stable else float("nan")
    hist = {k: v[0] * nan for k, v in hist.items()}
    phase = jnp.asarray(grid.phase)
    return SixDOFResponse(phase=phase, time=phase * model.pair.mesh_period(op.speed),
                          histories=hist, multipliers=lam, stable=bool(stable),
                          det_phi=ss.det_phi, det_expected=ss.det_expected)
