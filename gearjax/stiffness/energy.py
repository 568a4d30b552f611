"""Potential-energy (beam) stiffness of one tooth pair along its engagement.

Each tooth is a cantilever of variable section built on the involute (Yang & Lin 1987; Tian
2004; Chaari et al. 2009). With the tooth centre line as the ``y`` axis and the contact point at
``(x_c, y_c)`` on the flank, the involute point of parameter ``alpha`` is

    x(alpha) = r_b [sin(alpha) + (alpha_2 - alpha) cos(alpha)]     (half thickness h)
    y(alpha) = r_b [cos(alpha) - (alpha_2 - alpha) sin(alpha)]

with ``alpha_2`` the half tooth angle on the base circle. The contact force ``F`` acts along the
involute normal at ``alpha_c``; by Castigliano the compliances along it are

    1/k_b = int [x_c sin(a_c) + (y_c - y) cos(a_c)]^2 / (E I(y)) dy,   I = (2h)^3 b / 12
    1/k_s = int 1.2 cos^2(a_c) / (G A(y)) dy,                          A = 2 h b
    1/k_a = int sin^2(a_c) / (E A(y)) dy,                              G = E / (2 (1 + nu))

integrated from the root (root circle, or the base circle plus a constant-thickness part below
it when the root circle is smaller) to the contact height. The fillet-foundation compliance is
that of Sainsot, Velex & Duverger (2004), J. Mech. Des. 126:748, with ``h_f = r_f / r_int`` from
the rim diameter; Hertz line contact ``k_h = pi E b / (4 (1 - nu^2))``. All terms in series.

Every function is pure ``jax.numpy`` (fixed Gauss-Legendre quadrature), so the stiffness is
differentiable in the design data and in the contact position.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ..geometry import GearPair, involute
from ._model import StiffnessModel, contact_slots, path_mask

_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)

# Sainsot et al. (2004) coefficients: rows L*, M*, P*, Q*; columns A..F (docs/physics.md section 2).
_SAINSOT = np.array([
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
])


class ToothShape(eqx.Module):
    """What the beam integrals need of one gear's tooth (SI units)."""

    base_radius: Float[Array, ""]
    root_radius: Float[Array, ""]
    rim_radius: Float[Array, ""]
    half_angle_base: Float[Array, ""]  # alpha_2
    face_width: Float[Array, ""]


def tooth_shapes(pair: GearPair) -> tuple[ToothShape, ToothShape]:
    """The pinion's and the gear's :class:`ToothShape`."""
    shapes = []
    for i, g in enumerate((pair.pinion, pair.gear)):
        r_ref = pair.reference_radii[i]
        alpha2 = g.tooth_thickness / (2 * r_ref) + involute(pair.pressure_angle)
        shapes.append(ToothShape(
            base_radius=pair.base_radii[i], root_radius=g.root_diameter / 2,
            rim_radius=g.rim_diameter / 2, half_angle_base=alpha2, face_width=g.face_width,
        ))
    return shapes[0], shapes[1]


def involute_point(tooth: ToothShape, alpha: ArrayLike) -> tuple[Array, Array]:
    """Half thickness ``h`` and height ``y`` of the involute point of parameter ``alpha``."""
    rb, a2 = tooth.base_radius, tooth.half_angle_base
    h = rb * (jnp.sin(alpha) + (a2 - alpha) * jnp.cos(alpha))
    y = rb * (jnp.cos(alpha) - (a2 - alpha) * jnp.sin(alpha))
    return h, y


def _root_alpha(tooth: ToothShape) -> Array:
    """Involute parameter where the involute leaves the root circle (or the base circle)."""
    ratio = jnp.maximum(tooth.root_radius / tooth.base_radius, 1.0)
    return tooth.half_angle_base - jnp.sqrt(ratio**2 - 1.0)


def beam_compliances(tooth: ToothShape, roll_length: ArrayLike, youngs, poisson):
    """Bending, shear and axial compliances (m/N) of one tooth loaded at ``roll_length``.

    Args:
        tooth: the tooth.
        roll_length: distance along the line of action from this gear's base-circle tangent
            point to the contact point (m); the contact parameter is
            ``alpha_c = alpha_2 - roll_length / r_b``.
        youngs, poisson: material.

    Returns:
        ``(1/k_b, 1/k_s, 1/k_a)``, each with the shape of ``roll_length``.
    """
    rb, a2, b = tooth.base_radius, tooth.half_angle_base, tooth.face_width
    shear_modulus = youngs / (2 * (1 + poisson))
    a_c = a2 - jnp.asarray(roll_length) / rb
    x_c, y_c = involute_point(tooth, a_c)
    s_c, c_c = jnp.sin(a_c), jnp.cos(a_c)

    def integrals(y, h, dy):
        # y, h, dy: (..., n) quadrature points; a_c etc. broadcast with a trailing axis.
        area = 2 * h * b
        inertia = (2 * h) ** 3 * b / 12
        arm = x_c[..., None] * s_c[..., None] + (y_c[..., None] - y) * c_c[..., None]
        bend = jnp.sum(arm**2 / (youngs * inertia) * dy, -1)
        shear = jnp.sum(1.2 * c_c[..., None] ** 2 / (shear_modulus * area) * dy, -1)
        axial = jnp.sum(s_c[..., None] ** 2 / (youngs * area) * dy, -1)
        return bend, shear, axial

    # involute part, alpha from alpha_c (contact) to alpha_low (root or base circle)
    a_low = _root_alpha(tooth)
    half = 0.5 * (a_low - a_c)[..., None]
    alpha = half * _GL_X + 0.5 * (a_low + a_c)[..., None]
    h, y = involute_point(tooth, alpha)
    dy = half * _GL_W * rb * (a2 - alpha) * jnp.cos(alpha)  # |dy/dalpha| d alpha
    bend, shear, axial = integrals(y, h, dy)

    # straight part below the base circle when the root circle is smaller than it
    h_b = rb * jnp.sin(a2)
    y_b = rb * jnp.cos(a2)
    y_root = jnp.sqrt(jnp.maximum(tooth.root_radius**2 - h_b**2, 0.0))
    length = jnp.maximum(y_b - y_root, 0.0)
    ys = y_root + 0.5 * length * (_GL_X + 1)
    dys = jnp.broadcast_to(0.5 * length * _GL_W, ys.shape)
    b2, s2, ax2 = integrals(ys, jnp.full_like(ys, h_b), dys)
    return bend + b2, shear + s2, axial + ax2


def fillet_compliance(tooth: ToothShape, roll_length: ArrayLike, youngs) -> Array:
    """Fillet-foundation compliance of Sainsot et al. (2004) (m/N).

    ``1/k_f = cos^2(a_c) / (E b) [L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2(a_c))]``,
    ``u_f`` the distance from the root chord to where the load line meets the centre line,
    ``S_f = 2 r_f theta_f`` the root thickness, ``theta_f`` the half tooth angle at the root,
    ``h_f = r_f / r_int``.
    """
    rb, a2, b = tooth.base_radius, tooth.half_angle_base, tooth.face_width
    a_c = tooth.half_angle_base - jnp.asarray(roll_length) / rb
    x_c, y_c = involute_point(tooth, a_c)
    below = tooth.root_radius < rb
    h_low, y_low = involute_point(tooth, _root_alpha(tooth))
    theta_f = jnp.where(below, jnp.arcsin(rb * jnp.sin(a2) / tooth.root_radius),
                        jnp.arctan2(h_low, y_low))
    r_f = tooth.root_radius
    u_f = y_c + x_c * jnp.tan(a_c) - r_f * jnp.cos(theta_f)
    s_f = 2 * r_f * theta_f
    h_f = r_f / tooth.rim_radius
    A, B, C, D, E, F = (_SAINSOT[:, i] for i in range(6))
    L, M, P, Q = (A / theta_f**2 + B * h_f**2 + C * h_f / theta_f + D / theta_f + E * h_f + F)
    ratio = u_f / s_f
    return jnp.cos(a_c) ** 2 / (youngs * b) * (L * ratio**2 + M * ratio
                                                + P * (1 + Q * jnp.tan(a_c) ** 2))


def hertz_compliance(pair: GearPair) -> Array:
    """Linearised Hertzian line-contact compliance ``4 (1 - nu^2) / (pi E b)`` (m/N)."""
    b = jnp.minimum(pair.pinion.face_width, pair.gear.face_width)
    return 4 * (1 - pair.poisson_ratio**2) / (jnp.pi * pair.youngs_modulus * b)


def compliance_terms(pair: GearPair, s: ArrayLike) -> dict[str, Array]:
    """Every compliance term (m/N) of the pair in contact at LOA position ``s`` (m)."""
    s = jnp.asarray(s)
    p, g = tooth_shapes(pair)
    e, nu = pair.youngs_modulus, pair.poisson_ratio
    roll = (s, pair.line_of_action_length - s)
    terms = {"hertz": jnp.broadcast_to(hertz_compliance(pair), s.shape)}
    for label, tooth, lam in (("pinion", p, roll[0]), ("gear", g, roll[1])):
        bend, shear, axial = beam_compliances(tooth, lam, e, nu)
        terms[f"{label}_bending"] = bend
        terms[f"{label}_shear"] = shear
        terms[f"{label}_axial"] = axial
        terms[f"{label}_fillet"] = fillet_compliance(tooth, lam, e)
    return terms


def single_pair_stiffness(pair: GearPair, u: ArrayLike) -> Array:
    """Series stiffness of one pair at roll ``u`` mesh cycles after entry (N/m), not masked."""
    s = pair.s_A + jnp.asarray(u) * pair.base_pitch
    return 1.0 / sum(compliance_terms(pair, s).values())


class PotentialEnergy(StiffnessModel):
    """Realistic single-pair stiffness from the potential-energy method, springs in parallel.

    The pairs share the load in proportion to their stiffnesses (no gaps, no early contact);
    the total therefore jumps where a pair enters or leaves. See :class:`LoadedContact` for
    the loaded tooth contact analysis with early contact outside the path.
    """

    pair: GearPair
    slots: tuple[int, ...] = eqx.field(static=True)

    def __init__(self, pair: GearPair):
        self.pair = pair
        self.slots = contact_slots(pair)

    def curve(self, u: ArrayLike) -> Array:
        """Single-pair stiffness at roll ``u`` in [0, eps] (N/m)."""
        return single_pair_stiffness(self.pair, u)

    def pair_stiffness(self, tau):
        u = self.slot_roll(tau)
        k = self.curve(jnp.clip(u, 0.0, self.pair.contact_ratio))
        return jnp.where(path_mask(self.pair, u), k, 0.0)

    def jump_phases(self):
        return (0.0, float(self.pair.lpstc_phase))
