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
import jax
import numpy as np
from jaxtyping import Array, ArrayLike

from .. import xnp
from ..geometry import GearPair
from ..tooth import (
    ToothShape,
    fillet_point,
    fillet_range,
    fillet_slope,
    form_radius,
    form_roll,
    root_angle,
    root_chord,
    tooth_shapes,
)
from ._model import StiffnessModel, contact_slots, on_path

_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)

# Sainsot et al. (2004) coefficients: rows L*, M*, P*, Q*; columns A..F (docs/physics.md section 2).
_SAINSOT = np.array([
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
])


FIT_RANGE = {"h_f": (1.4, 7.0), "theta_f": (0.01, 0.12), "L": (6.82, 6.94), "M": (1.08, 3.29),
             "P": (2.56, 13.47), "Q": (0.141, 0.62)}
"""Where Sainsot et al. (2004) fitted their formula: ``h_f``, ``theta_f`` (rad) and the
coefficients ``L*, M*, P*, Q*`` (ranges as quoted with the formula in the open ROSS code)."""


def effective_modulus(pair: GearPair) -> Array:
    """``E`` (plane stress) or ``E / (1 - nu^2)`` (plane strain) for the bending, axial and
    fillet-foundation terms, as ``pair.tooth_elasticity`` says."""
    if pair.tooth_elasticity == "plane-strain":
        return pair.youngs_modulus / (1 - pair.poisson_ratio**2)
    return pair.youngs_modulus


def involute_point(tooth: ToothShape, alpha: ArrayLike) -> tuple[Array, Array]:
    """Half thickness ``h`` and height ``y`` of the involute point of parameter ``alpha``."""
    rb, a2 = tooth.base_radius, tooth.half_angle_base
    h = rb * (xnp.sin(alpha) + (a2 - alpha) * xnp.cos(alpha))
    y = rb * (xnp.cos(alpha) - (a2 - alpha) * xnp.sin(alpha))
    return h, y


def form_alpha(tooth: ToothShape) -> Array:
    """Involute parameter of the form point, where the involute meets the cut fillet."""
    return tooth.half_angle_base - xnp.maximum(form_roll(tooth), 0.0) / tooth.base_radius


def beam_compliances(tooth: ToothShape, roll_length: ArrayLike, youngs, poisson,
                     *, elastic_modulus=None):
    """Bending, shear and axial compliances (m/N) of one tooth loaded at ``roll_length``.

    The beam runs over the generated profile: the involute from the contact point down to the
    form point, then the trochoidal fillet down to the root circle (:mod:`gearjax.tooth`).

    Args:
        tooth: the tooth.
        roll_length: distance along the line of action from this gear's base-circle tangent
            point to the contact point (m); the contact parameter is
            ``alpha_c = alpha_2 - roll_length / r_b``.
        youngs, poisson: material; ``elastic_modulus`` replaces ``youngs`` in the bending and
            axial terms (``E / (1 - nu^2)`` for plane strain), ``G = E / (2 (1 + nu))`` stays.

    Returns:
        ``(1/k_b, 1/k_s, 1/k_a)``, each with the shape of ``roll_length``.
    """
    rb, a2, b = tooth.base_radius, tooth.half_angle_base, tooth.face_width
    e_bend = youngs if elastic_modulus is None else elastic_modulus
    shear_modulus = youngs / (2 * (1 + poisson))
    a_c = a2 - xnp.asarray(roll_length) / rb
    x_c, y_c = involute_point(tooth, a_c)
    s_c, c_c = xnp.sin(a_c), xnp.cos(a_c)

    def integrals(y, h, dy):
        # y, h, dy: (..., n) quadrature points; a_c etc. broadcast with a trailing axis.
        area = 2 * h * b
        inertia = (2 * h) ** 3 * b / 12
        arm = x_c[..., None] * s_c[..., None] + (y_c[..., None] - y) * c_c[..., None]
        bend = xnp.sum(arm**2 / (e_bend * inertia) * dy, -1)
        shear = xnp.sum(1.2 * c_c[..., None] ** 2 / (shear_modulus * area) * dy, -1)
        axial = xnp.sum(s_c[..., None] ** 2 / (e_bend * area) * dy, -1)
        return bend, shear, axial

    # involute part, alpha from alpha_c (contact) to the form point
    a_low = form_alpha(tooth)
    half = 0.5 * (a_low - a_c)[..., None]
    alpha = half * _GL_X + 0.5 * (a_low + a_c)[..., None]
    h, y = involute_point(tooth, alpha)
    dy = half * _GL_W * rb * (a2 - alpha) * xnp.cos(alpha)  # |dy/dalpha| d alpha
    bend, shear, axial = integrals(y, h, dy)

    # the fillet, from the root circle to the form point, in the cutter's roll angle phi
    phi_root, phi_form = fillet_range(tooth)
    phi = 0.5 * (phi_form - phi_root) * (_GL_X + 1) + phi_root
    h_f, y_f = fillet_point(tooth, phi)
    dy_f = xnp.abs(fillet_slope(tooth, phi)[1]) * 0.5 * (phi_form - phi_root) * _GL_W
    b2, s2, ax2 = integrals(y_f, h_f, dy_f)
    return bend + b2, shear + s2, axial + ax2


def sainsot_coefficients(tooth: ToothShape) -> dict[str, Array]:
    """``h_f``, ``theta_f`` and ``L*, M*, P*, Q*`` of Sainsot's formula for this tooth."""
    theta_f = root_angle(tooth)
    h_f = tooth.root_radius / tooth.rim_radius
    A, B, C, D, E, F = (_SAINSOT[:, i] for i in range(6))
    coef = A / theta_f**2 + B * h_f**2 + C * h_f / theta_f + D / theta_f + E * h_f + F
    return {"h_f": h_f, "theta_f": theta_f, **dict(zip("LMPQ", coef, strict=True))}


def fillet_compliance(tooth: ToothShape, roll_length: ArrayLike, youngs) -> Array:
    """Fillet-foundation compliance of Sainsot et al. (2004) (m/N).

    ``1/k_f = cos^2(a_c) / (E b) [L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2(a_c))]``,
    with Sainsot's conventions on the generated tooth: ``theta_f`` the half tooth angle where
    the cut fillet meets the root circle (:func:`gearjax.tooth.root_angle`), ``S_f = 2 r_f
    theta_f`` the root thickness on that circle, ``u_f`` the distance from the root chord to
    where the load line meets the centre line, ``h_f = r_f / r_int``. ``youngs`` is ``E`` (plane
    stress) or ``E / (1 - nu^2)`` (plane strain).
    """
    rb, b = tooth.base_radius, tooth.face_width
    a_c = tooth.half_angle_base - xnp.asarray(roll_length) / rb
    x_c, y_c = involute_point(tooth, a_c)
    c = sainsot_coefficients(tooth)
    r_f, theta_f = tooth.root_radius, c["theta_f"]
    u_f = y_c + x_c * xnp.tan(a_c) - r_f * xnp.cos(theta_f)
    ratio = u_f / root_chord(tooth)
    return xnp.cos(a_c) ** 2 / (youngs * b) * (c["L"] * ratio**2 + c["M"] * ratio
                                                + c["P"] * (1 + c["Q"] * xnp.tan(a_c) ** 2))


def tooth_fit_report(pair: GearPair) -> dict[str, float | bool | str]:
    """Concrete values of the tooth model for reports and ``--json``: per gear the cutter, the
    form diameter, the root thickness, Sainsot's ``h_f``, ``theta_f`` and coefficients, and
    whether each lies inside the fit's published range; the elasticity."""
    out: dict[str, float | bool | str] = {"tooth_elasticity": pair.tooth_elasticity}
    for label, values in zip(("pinion", "gear"), _tooth_values(pair), strict=True):
        values = jax.tree_util.tree_map(float, values)
        out[f"{label}_cutter_addendum_m"] = values.pop("cutter_addendum")
        out[f"{label}_cutter_tip_radius_m"] = values.pop("cutter_tip_radius")
        out[f"{label}_form_diameter_m"] = values.pop("form_diameter")
        out[f"{label}_root_thickness_m"] = values.pop("root_thickness")
        out[f"{label}_undercut"] = values.pop("form_roll") < 0
        for key, value in values.items():
            low, high = FIT_RANGE[key]
            out[f"{label}_sainsot_{key}"] = value
            out[f"{label}_sainsot_{key}_in_range"] = bool(low <= value <= high)
    return out


def _tooth_values(pair: GearPair):
    """The numbers of :func:`tooth_fit_report` (in NumPy for a concrete pair)."""
    return [dict(cutter_addendum=t.cutter_addendum, cutter_tip_radius=t.cutter_tip_radius,
                 form_diameter=2 * form_radius(t), root_thickness=root_chord(t),
                 form_roll=form_roll(t), **sainsot_coefficients(t))
            for t in tooth_shapes(pair)]


def tooth_model_warnings(pair: GearPair) -> list[str]:
    """One line per gear whose tooth model leaves its validity (empty when none)."""
    report, lines = tooth_fit_report(pair), []
    for label in ("pinion", "gear"):
        if report[f"{label}_undercut"]:
            lines.append(f"the {label} is undercut by its cutter: the stiffness integrates the "
                         "involute to the base circle and the whole trochoid (no undercut shape)")
        out = [f"{key} = {report[f'{label}_sainsot_{key}']:.4g} (fitted {low:g} ... {high:g})"
               for key, (low, high) in FIT_RANGE.items()
               if not report[f"{label}_sainsot_{key}_in_range"]]
        if out:
            lines.append(f"{label}: Sainsot's fillet-foundation formula is used outside the "
                         f"range it was fitted on: {', '.join(out)}")
    return lines


def hertz_compliance(pair: GearPair) -> Array:
    """Linearised Hertzian line-contact compliance ``4 (1 - nu^2) / (pi E b)`` (m/N)."""
    b = xnp.minimum(pair.pinion.face_width, pair.gear.face_width)
    return 4 * (1 - pair.poisson_ratio**2) / (xnp.pi * pair.youngs_modulus * b)


def compliance_terms(pair: GearPair, s: ArrayLike) -> dict[str, Array]:
    """Every compliance term (m/N) of the pair in contact at LOA position ``s`` (m)."""
    s = xnp.asarray(s)
    p, g = tooth_shapes(pair)
    e, nu, e_star = pair.youngs_modulus, pair.poisson_ratio, effective_modulus(pair)
    roll = (s, pair.line_of_action_length - s)
    terms = {"hertz": xnp.broadcast_to(hertz_compliance(pair), s.shape)}
    for label, tooth, lam in (("pinion", p, roll[0]), ("gear", g, roll[1])):
        bend, shear, axial = beam_compliances(tooth, lam, e, nu, elastic_modulus=e_star)
        terms[f"{label}_bending"] = bend
        terms[f"{label}_shear"] = shear
        terms[f"{label}_axial"] = axial
        terms[f"{label}_fillet"] = fillet_compliance(tooth, lam, e_star)
    return terms


def single_pair_stiffness(pair: GearPair, u: ArrayLike) -> Array:
    """Series stiffness of one pair at roll ``u`` mesh cycles after entry (N/m), not masked."""
    s = pair.s_A + xnp.asarray(u) * pair.base_pitch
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
        return on_path(self, tau)

    def jump_phases(self):
        return (0.0, float(self.pair.lpstc_phase))
