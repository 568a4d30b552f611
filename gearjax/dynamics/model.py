"""The single-DOF DTE equation with sgn-switched sliding friction (docs/physics.md sections 3-4).

    m_e delta'' + sum_j (1 - mu sigma_j beta_j) N_j = W,
    N_j = k_j (delta - e_j) + c_j (delta' - e_j'),   c_j = 2 zeta sqrt(m_e / k_bar) k_j,

with ``sigma_j = sgn(s_P - s_j)`` the friction direction of pair slot ``j`` and ``beta_j`` its
lever factor. The paper's Eq. 9 variant (``friction_on_elastic_only=True``) keeps friction on
the elastic part ``k_j delta`` only.

Everything is solved in mesh-phase time ``tau = t / t_c`` and in units of the static
deflection ``x_s = W / k_bar``: with ``xi = delta / x_s``, ``kappa_j = k_j / k_bar`` and
``r = omega_n t_c`` (``omega_n = sqrt(k_bar / m_e)``)

    xi'' + 2 zeta r a(tau) xi' + r^2 b(tau) xi = r^2 (1 + p(tau)) + 2 zeta r q(tau),
    b = sum_j (1 - mu sigma_j beta_j) kappa_j,     a = b  (or sum_j kappa_j, Eq. 9 variant),

``p, q`` the profile-error terms. Speed enters through ``r`` alone and the phase grid (with
its jumps at the pitch point and at pair entry/exit) is the same at every speed.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .. import xnp
from ..errors import GearInputError
from ..friction import Coulomb, FrictionLaw
from ..stiffness import StiffnessModel, mean_stiffness
from ..stiffness._model import check_positive_mean
from ..stored import stored_jit


class Operating(eqx.Module):
    """An operating point; every field is an array leaf (sweep, fit or differentiate it).

    Attributes:
        speed: pinion speed ``Omega_1`` (rad/s).
        torque: pinion torque ``T_1`` (N m).
        mu: Coulomb friction coefficient; with another friction law of the model, the scale
            factor on that law (1 = the law as published).
        zeta: damping ratio of the mean mesh.
    """

    speed: Float[Array, ...]
    torque: Float[Array, ...]
    mu: Float[Array, ...]
    zeta: Float[Array, ...]

    def __init__(self, speed, torque, mu=0.0, zeta=0.0):
        self.speed = jnp.asarray(speed, dtype=float)
        self.torque = jnp.asarray(torque, dtype=float)
        self.mu = jnp.asarray(mu, dtype=float)
        self.zeta = jnp.asarray(zeta, dtype=float)


def rpm(value: ArrayLike) -> Array:
    """Revolutions per minute to rad/s."""
    return jnp.asarray(value) * (2 * jnp.pi / 60)


class DTEModel(eqx.Module):
    """Gear pair + stiffness model + friction law: everything but the operating point.

    Attributes:
        stiffness: any :class:`~gearjax.stiffness.StiffnessModel` (it carries the pair).
        friction_on_elastic_only: the paper's Eq. 9 variant (friction on ``k_j delta`` only).
        profile_error: optional ``e(u)`` (m), the profile error of a pair at roll ``u`` mesh
            cycles since entry, as a jittable function; ``None`` for perfect involutes.
        friction: the friction law (:mod:`gearjax.friction`), default :class:`Coulomb`: pair
            ``j`` carries ``mu mu_j sigma_j N_j`` with ``mu`` the operating point's.
    """

    stiffness: StiffnessModel
    mean_stiffness: Float[Array, ""]
    friction_on_elastic_only: bool = eqx.field(static=True)
    profile_error: Callable | None = eqx.field(static=True)
    friction: FrictionLaw

    def __init__(self, stiffness: StiffnessModel, friction_on_elastic_only: bool = False,
                 profile_error: Callable | None = None, mean: ArrayLike | None = None,
                 friction: FrictionLaw | None = None):
        """``mean``: the stiffness's mean ``k_bar`` (N/m) if already known (it is computed
        otherwise, which needs the model's jump phases to be concrete)."""
        self.stiffness = stiffness
        if mean is not None:
            check_positive_mean("mean", mean)
        self.mean_stiffness = mean_stiffness(stiffness) if mean is None else jnp.asarray(mean)
        if mean is None:  # (a stiffness of negative or NaN values: refused, not solved)
            check_positive_mean("stiffness", self.mean_stiffness)
        self.friction_on_elastic_only = bool(friction_on_elastic_only)
        self.profile_error = profile_error
        self.friction = Coulomb() if friction is None else friction

    @property
    def pair(self):
        return self.stiffness.pair

    def natural_frequency(self) -> Array:
        """``omega_n = sqrt(k_bar / m_e)`` (rad/s)."""
        return jnp.sqrt(self.mean_stiffness / self.pair.effective_mass)

    def frequency_ratio(self, speed: ArrayLike) -> Array:
        """``r = omega_n t_c``: 2 pi times natural frequency over mesh frequency."""
        return self.natural_frequency() * self.pair.mesh_period(speed)

    def static_deflection(self, torque: ArrayLike) -> Array:
        """``x_s = W / k_bar`` (m)."""
        return self.pair.transmitted_load(torque) / self.mean_stiffness

    def slot_terms(self, tau: ArrayLike) -> dict[str, Array]:
        """Per-slot ``kappa_j``, ``sigma_j beta_j`` and profile error ``e_j``, ``de_j/dtau``
        (one compiled call, also when called eagerly). Called on concrete values, the terms
        come back as NumPy arrays, so that what the caller computes from them runs in NumPy
        too (no small XLA program per operation); traced, they are JAX arrays."""
        terms = _slot_terms_jit(self, jnp.asarray(tau))
        if xnp.eager_namespace(self, tau) is jnp:
            return terms
        return {k: np.asarray(v) for k, v in terms.items()}

    def _slot_terms(self, tau):
        pair = self.pair
        k = self.stiffness.pair_stiffness(tau)
        u = self.stiffness.slot_roll(tau)
        s = pair.s_A + u * pair.base_pitch
        sigma = jnp.sign(pair.pitch_point_roll - u)
        terms = {"kappa": k / self.mean_stiffness, "sigma_beta": sigma * pair.beta(s), "k": k,
                 "sigma": sigma, "s": s}
        if self.profile_error is None:
            terms["e"] = terms["de"] = jnp.zeros_like(u)
        else:
            e, de = jax.jvp(self.profile_error, (u,), (jnp.ones_like(u),))
            terms["e"], terms["de"] = e, de
        if self.stiffness.has_separation:  # the tangent LTCA: its gaps act as errors
            g, dg = jax.jvp(self.stiffness.pair_separation, (tau,), (jnp.ones_like(tau),))
            terms["e"], terms["de"] = terms["e"] + g, terms["de"] + dg
        return terms

    @property
    def has_errors(self) -> bool:
        """Whether any ``e_j`` is non-zero: a profile error or the tangent LTCA's gaps."""
        return self.profile_error is not None or self.stiffness.has_separation

    def jump_phases(self) -> tuple[float, ...]:
        """Phases in [0, 1) with a jump or kink: stiffness entry/exit and the pitch point."""
        jumps = {float(p) % 1.0 for p in self.stiffness.jump_phases()}
        jumps.add(float(self.pair.pitch_point_phase))
        return tuple(sorted(jumps))


_slot_terms_jit = stored_jit(lambda model, tau: model._slot_terms(tau), label="the mesh terms")


MAX_DEFLECTION = 0.1
"""Largest static deflection of the mesh that a torque may cause, as a fraction of the module
(:func:`check_load`). At the nominal load of a steel gear it is a few tenths of a percent
(NASA-ART at 2000 lbf in with the paper's mean stiffness, 7.99e8 N/m: 7.9 um, 0.25 % of its
3.175 mm module); the limit is about 40 times that load, far past any tooth's strength."""


def check_load(model: DTEModel, torque, name: str = "torque") -> None:
    """Refuse concrete torques whose static deflection of the mesh ``x_s = W / k_bar`` is more
    than :data:`MAX_DEFLECTION` of the module: the model (contact on the theoretical line of
    action, linear elastic teeth, the stiffness of the unloaded geometry) holds only for
    deflections well below the teeth's size, and above it every result is meaningless, not
    merely inaccurate. Traced values are not checked."""
    try:
        torques = np.atleast_1d(np.asarray(torque, dtype=float))
        module = float(model.pair.module)
        kbar = float(model.mean_stiffness)
        # static_deflection's W / k_bar, in NumPy (no XLA program where k_bar is a JAX array)
        xs = np.asarray(model.pair.transmitted_load(torques), dtype=float) / kbar
    except Exception:  # traced (inside jit, grad or vmap): cannot be checked here
        return
    bad = np.nonzero(xs > MAX_DEFLECTION * module)[0]
    if bad.size:
        i = int(bad[0])
        x = float(xs[i])
        raise GearInputError(name, float(torques[i]), f"deflects the mesh statically by "
                             f"{x * 1e3:.4g} mm (W / k_bar, with mean stiffness {kbar:.4g} "
                             f"N/m), {x / module:.3g} times the module ({module * 1e3:.4g} mm); "
                             f"the model holds for deflections well below the module (at most "
                             f"{MAX_DEFLECTION:.0%} of it): lower the torque, or check the "
                             "stiffness")


def check_operating(op: Operating, model: DTEModel | None = None) -> None:
    """Raise GearInputError for concrete operating values outside the model's range (with
    ``model``: also a torque that deflects the mesh too far, :func:`check_load`)."""
    checks = (("speed", op.speed, lambda v: v > 0, "must be greater than zero (rad/s)"),
              ("torque", op.torque, lambda v: v > 0, "must be greater than zero (N m)"),
              ("mu", op.mu, lambda v: v >= 0, "must be >= 0"),
              ("damping_ratio", op.zeta, lambda v: v >= 0, "must be >= 0"))
    for name, value, ok, allowed in checks:
        try:
            arr = np.asarray(value)
        except Exception:  # traced: cannot be checked here
            continue
        bad = ~(np.isfinite(arr) & ok(arr))
        if bad.any():
            raise GearInputError(name, float(arr[bad][0]) if arr.ndim else float(arr), allowed)
    if model is not None:
        check_load(model, op.torque)


def require_coulomb(model: DTEModel, what: str) -> None:
    """Refuse a friction law other than the constant exact-sign one where ``what`` (a solver)
    does not carry it yet."""
    if not model.friction.is_constant:
        raise GearInputError("friction_law", model.friction.describe(),
                             f"{what} supports only the Coulomb law with the exact sign so far; "
                             "use the linear single-DOF model (--contact linear --dof 1)")


def friction_signs(model: DTEModel, terms: dict, speed, torque) -> Array:
    """Per-slot ``mu_j sigma_j`` of the model's friction law (before the operating point's
    ``mu``), from :meth:`DTEModel.slot_terms` ``terms``, at a scalar speed (rad/s) and torque
    (N m). For the constant law with the exact sign this is ``sigma_j``."""
    if model.friction.is_constant:
        return terms["sigma"]
    return model.friction.signed(model.pair, terms["s"], terms["kappa"], speed, torque)


def friction_sums(model: DTEModel, terms: dict, speed, torque) -> tuple[Array, Array, Array]:
    """``(b1, p1, q1)`` of :func:`slot_sums` with the friction law's ``mu_j sigma_j`` in place
    of ``sigma_j``: what a speed- or load-dependent law changes in the equation."""
    g = friction_signs(model, terms, speed, torque) * model.pair.beta(terms["s"]) * terms["kappa"]
    return g.sum(-1), (g * terms["e"]).sum(-1), (g * terms["de"]).sum(-1)


def law_slot_sums(model: DTEModel, tau: ArrayLike, speed, torque) -> tuple[Array, ...]:
    """:func:`slot_sums` at one operating point's speed and torque, the friction law applied."""
    if model.friction.is_constant:
        return slot_sums(model, tau)
    t = model.slot_terms(tau)
    b1, p1, q1 = friction_sums(model, t, speed, torque)
    kap = t["kappa"]
    return (kap.sum(-1), b1, (kap * t["e"]).sum(-1), p1, (kap * t["de"]).sum(-1), q1)


def slot_sums(model: DTEModel, tau: ArrayLike) -> tuple[Array, ...]:
    """Sums over slots at ``tau``: ``(b0, b1, p0, p1, q0, q1)``.

    ``b0 = sum kappa_j``, ``b1 = sum sigma_j beta_j kappa_j``; ``p0, p1`` the same sums
    weighted by the profile error ``e_j`` (m), ``q0, q1`` by ``de_j/dtau`` (m per cycle).
    Together with mu they give every coefficient of the equation.
    """
    t = model.slot_terms(tau)
    kap, sb, e, de = t["kappa"], t["sigma_beta"], t["e"], t["de"]
    return tuple(x.sum(-1) for x in (kap, sb * kap, kap * e, sb * kap * e, kap * de,
                                     sb * kap * de))


def equation_coefficients(sums, r, mu, zeta, inv_xs, elastic_only: bool):
    """``(alpha, gamma, phi)`` of ``xi'' = alpha xi + gamma xi' + phi`` from :func:`slot_sums`.

    ``alpha = -r^2 b``, ``gamma = -2 zeta r a``, ``phi = r^2 (1 + p) + 2 zeta r q`` with
    ``b = b0 - mu b1``, ``a = b`` (or ``b0``, Eq. 9 variant), ``p = (p0 - mu p1) / x_s``,
    ``q = (q0 - mu q1) / x_s`` (or ``q0 / x_s``); ``inv_xs = 1 / x_s``.
    """
    b0, b1, p0, p1, q0, q1 = sums
    b = b0 - mu * b1
    a = b0 if elastic_only else b
    qd = q0 if elastic_only else q0 - mu * q1
    forcing = r**2 * (1 + inv_xs * (p0 - mu * p1)) + 2 * zeta * r * inv_xs * qd
    return -(r**2) * b, -2 * zeta * r * a, forcing
