"""Building and validating a gear pair from design data (SI): :func:`make_pair`.

The cutter (:mod:`gearjax.tooth`), the elastic state of the tooth integrals and every check
that design data can form a working involute mesh live here; :mod:`gearjax.geometry` holds the
pair itself and what follows from it.
"""

from __future__ import annotations

import math

import jax
import numpy as np

from .errors import GearInputError, GeometryError
from .geometry import Gear, GearPair, backlash, tooth_thickness_at
from .tooth import CUTTER_ADDENDUM, CUTTER_TIP_RADIUS, form_radius, tooth_shapes


def standard_tooth_thickness(module: float, pressure_angle: float, shift: float = 0.0) -> float:
    """Circular tooth thickness on the reference circle, ``m (pi/2 + 2 x tan(phi))`` (m)."""
    return module * (math.pi / 2 + 2 * shift * math.tan(pressure_angle))


def make_pair(
    *,
    pinion: dict,
    gear: dict,
    module: float,
    pressure_angle: float,
    youngs_modulus: float,
    poisson_ratio: float,
    center_distance: float | None = None,
    name: str = "gear pair",
    tooth_elasticity: str = "auto",
) -> GearPair:
    """Build and validate a :class:`GearPair` from SI numbers.

    Args:
        pinion, gear: dicts with keys ``teeth``, ``outside_diameter``, ``root_diameter``,
            ``face_width``, ``rim_diameter``, ``inertia`` and optionally ``tooth_thickness``
            or ``profile_shift`` ``x``. Without either for both gears, the teeth are taken to
            mesh without backlash at the centre distance, the shift split equally (standard
            teeth ``pi m / 2`` at the standard centre distance). Optional cutter data
            (:mod:`gearjax.tooth`): ``cutter_tip_radius`` (default 0.38 m) and
            ``cutter_addendum``; ``root_diameter`` may then be left out (the cutter's
            addendum, default 1.25 m, cuts it), and when both are given they must agree.
        module: ``m`` (m). pressure_angle: reference pressure angle ``phi`` (rad).
        center_distance: ``a`` (m); default the standard ``m (z_1 + z_2) / 2``.
        tooth_elasticity: ``plane-strain``, ``plane-stress`` or ``auto`` (by the face width,
            :func:`tooth_elasticity`).

    Raises:
        GearInputError / GeometryError naming the parameter at fault.
    """
    _positive("mesh.module", module)
    if not 0 < pressure_angle < math.radians(45):
        raise GearInputError(
            "mesh.pressure_angle", pressure_angle,
            "must lie between 0 and 45 deg (a bare number is radians; write e.g. '20 deg')",
        )
    thickness_given = any(k in d for d in (pinion, gear) for k in ("tooth_thickness",
                                                                    "profile_shift"))
    default_shift = 0.0
    if not thickness_given and center_distance is not None:
        # no tooth-thickness data: assume the shifts that mesh without backlash at this centre
        # distance, split equally (zero at the standard centre distance)
        z_sum = int(pinion["teeth"]) + int(gear["teeth"]) if all(
            isinstance(d["teeth"], (int, np.integer)) and not isinstance(d["teeth"], bool)
            for d in (pinion, gear)) else 0
        ratio = module * z_sum / 2 * math.cos(pressure_angle) / float(center_distance)
        if z_sum and 0 < ratio < 1:
            phi_w = math.acos(ratio)
            inv = lambda a: math.tan(a) - a  # noqa: E731
            x_sum = (inv(phi_w) - inv(pressure_angle)) * z_sum / (2 * math.tan(pressure_angle))
            default_shift = x_sum / 2
    gears = []
    for label, data in (("pinion", pinion), ("gear", gear)):
        teeth = data["teeth"]
        if isinstance(teeth, bool) or not isinstance(teeth, (int, np.integer)):
            raise GearInputError(f"{label}.teeth", teeth, "must be a whole number of teeth")
        if not 5 <= teeth <= 10_000:
            raise GearInputError(f"{label}.teeth", teeth, "must be from 5 to 10000")
        values = {}
        for key in ("outside_diameter", "face_width", "rim_diameter", "inertia"):
            values[key] = _positive(f"{label}.{key}", data[key])
        if "tooth_thickness" in data and "profile_shift" in data:
            raise GearInputError(
                f"{label}.profile_shift", data["profile_shift"],
                "give either tooth_thickness or profile_shift, not both",
            )
        if "tooth_thickness" in data:
            thickness = _positive(f"{label}.tooth_thickness", data["tooth_thickness"])
        else:
            shift = float(data.get("profile_shift", default_shift))
            thickness = standard_tooth_thickness(module, pressure_angle, shift)
            if thickness <= 0:
                raise GearInputError(f"{label}.profile_shift", shift,
                                     "gives a tooth of no thickness")
        values["root_diameter"], values["cutter_tip_radius"] = _cutter(
            label, data, int(teeth), module, pressure_angle, thickness)
        gears.append(Gear(teeth=int(teeth), tooth_thickness=np.asarray(thickness, dtype=float),
                          **{k: np.asarray(v, dtype=float) for k, v in values.items()}))
    if center_distance is None:
        center_distance = module * (gears[0].teeth + gears[1].teeth) / 2
    _positive("mesh.center_distance", center_distance)
    _positive("material.youngs_modulus", youngs_modulus)
    if not 0 <= poisson_ratio < 0.5:
        raise GearInputError("material.poisson_ratio", poisson_ratio, "must lie in [0, 0.5)")
    pair = GearPair(
        pinion=gears[0], gear=gears[1], module=np.asarray(float(module)),
        pressure_angle=np.asarray(float(pressure_angle)),
        center_distance=np.asarray(float(center_distance)),
        youngs_modulus=np.asarray(float(youngs_modulus)),
        poisson_ratio=np.asarray(float(poisson_ratio)), name=name,
        tooth_elasticity=resolve_elasticity(tooth_elasticity, gears, module),
    )
    return pair.check()


ELASTICITY = ("auto", "plane-strain", "plane-stress")
PLANE_STRAIN_FACE_MODULES = 5.0
"""Face widths of at least this many modules count as wide (plane strain) under ``auto``."""


def tooth_elasticity(face_width: float, module: float) -> str:
    """The elastic state ``auto`` picks: ``plane-strain`` for a face of at least
    ``PLANE_STRAIN_FACE_MODULES`` modules (a wide tooth, whose sections cannot expand across
    the face), else ``plane-stress``. Plane strain replaces ``E`` by ``E / (1 - nu^2)`` in the
    bending, axial and fillet-foundation terms (docs/physics.md section 2)."""
    return "plane-strain" if face_width >= PLANE_STRAIN_FACE_MODULES * module else "plane-stress"


def resolve_elasticity(choice: str, gears, module: float) -> str:
    """``plane-strain`` or ``plane-stress`` for ``choice`` (``auto``: by the narrower face of
    ``gears``, :func:`tooth_elasticity`)."""
    if choice not in ELASTICITY:
        raise GearInputError("material.tooth_elasticity", choice,
                             f"must be one of {', '.join(ELASTICITY)}")
    if choice != "auto":
        return choice
    width = min(float(g.face_width) for g in gears)
    return tooth_elasticity(width, module)


def max_cutter_tip_radius(module: float, pressure_angle: float, cutter_addendum: float) -> float:
    """Largest cutter tip radius for which the two tip rounds of one rack tooth do not overlap
    (a full-round tip): ``(pi m / 4 - h tan(alpha)) cos(alpha) / (1 - sin(alpha))`` (m)."""
    a = pressure_angle
    return (math.pi * module / 4 - cutter_addendum * math.tan(a)) * math.cos(a) / (1 - math.sin(a))


def _cutter(label: str, data: dict, teeth: int, module: float, pressure_angle: float,
            thickness: float) -> tuple[float, float]:
    """Root diameter and cutter tip radius from the gear's data (module docstring of
    :mod:`gearjax.tooth`): the cutter's addendum reaches the root circle."""
    r = module * teeth / 2
    shift = (thickness - math.pi * module / 2) / (2 * math.tan(pressure_angle))
    root = data.get("root_diameter")
    addendum = data.get("cutter_addendum")
    if root is not None:
        root = _positive(f"{label}.root_diameter", root)
    if addendum is not None:
        addendum = _positive(f"{label}.cutter_addendum", addendum)
        implied = 2 * (r + shift - addendum)
        if root is None:
            root = implied
        elif abs(root - implied) > 0.01 * module:
            raise GearInputError(
                f"{label}.cutter_addendum", addendum,
                f"cuts a root diameter of {implied:.6g} m, not the given root_diameter "
                f"{root:.6g} m; give one of them, or values that agree to 0.01 module")
    elif root is None:
        root = 2 * (r + shift - CUTTER_ADDENDUM * module)
    if root <= 0:
        raise GearInputError(f"{label}.cutter_addendum", addendum,
                             f"cuts through the gear centre (root diameter {root:.6g} m)")
    h = r + shift - root / 2
    rho = data.get("cutter_tip_radius")
    if rho is None:  # ISO 53 profile A, or the full round where 0.38 m does not fit
        return root, min(CUTTER_TIP_RADIUS * module, max_cutter_tip_radius(module, pressure_angle,
                                                                           h), h)
    return root, _positive(f"{label}.cutter_tip_radius", rho)


def _positive(key: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise GearInputError(key, value, "must be a number")
    if not (math.isfinite(value) and value > 0):
        raise GearInputError(key, value, "must be a finite number greater than zero")
    return float(value)


def check_pair(p: GearPair) -> None:
    """Raise GeometryError for design data that cannot form a working involute mesh."""
    if any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(p)):
        return  # traced values cannot be checked; concrete construction already was
    f = float
    rb = [f(x) for x in p.base_radii]
    ra = [f(x) for x in p.tip_radii]
    rf = [f(x) for x in p.root_radii]
    for i, label in enumerate(("pinion", "gear")):
        g = (p.pinion, p.gear)[i]
        if rf[i] >= ra[i]:
            raise GeometryError(f"{label}.root_diameter", f(g.root_diameter),
                                f"must be smaller than the outside diameter {2 * ra[i]:.6g} m")
        if f(g.rim_diameter) >= 2 * rf[i]:
            raise GeometryError(f"{label}.rim_diameter", f(g.rim_diameter),
                                f"must be smaller than the root diameter {2 * rf[i]:.6g} m")
        if ra[i] <= rb[i]:
            raise GeometryError(
                f"{label}.outside_diameter", 2 * ra[i],
                f"tip circle lies inside the base circle (diameter {2 * rb[i]:.6g} m): no involute",
            )
        tip_thickness = f(tooth_thickness_at(p, i, ra[i]))
        if tip_thickness <= 0:
            raise GeometryError(
                f"{label}.outside_diameter", 2 * ra[i],
                "the tooth comes to a point below this tip circle (tip thickness "
                f"{tip_thickness:.3g} m); reduce the outside diameter or the tooth thickness",
            )
    teeth = tooth_shapes(p)
    for label, tooth in zip(("pinion", "gear"), teeth, strict=True):
        h, rho = f(tooth.cutter_addendum), f(tooth.cutter_tip_radius)
        if h <= 0:
            raise GeometryError(
                f"{label}.root_diameter", 2 * f(tooth.root_radius),
                "lies outside the generating pitch circle plus the profile shift "
                f"({2 * f(tooth.pitch_radius + tooth.shift):.6g} m): no rack can cut that root")
        limit = max_cutter_tip_radius(f(p.module), f(p.pressure_angle), h)
        if limit <= 0:
            raise GeometryError(
                f"{label}.root_diameter", 2 * f(tooth.root_radius),
                "is too deep for a rack of this pressure angle: its teeth come to a point "
                f"before a depth of {h:.6g} m below the datum line (the cutter addendum)")
        if not 0 < rho <= min(limit, h) * (1 + 1e-12):
            raise GearInputError(
                f"{label}.cutter_tip_radius", rho,
                f"must be at most {min(limit, h):.6g} m for a cutter addendum of {h:.6g} m (the "
                "two tip rounds of one rack tooth would overlap, or the round would pass the "
                "datum line)")
    a = f(p.center_distance)
    if a <= rb[0] + rb[1]:
        raise GeometryError("mesh.center_distance", a,
                            f"must exceed the sum of the base radii {rb[0] + rb[1]:.6g} m")
    for i, label in enumerate(("pinion", "gear")):
        if ra[i] + rf[1 - i] > a:
            raise GeometryError(
                "mesh.center_distance", a,
                f"the {label} tip would cut into the mating root circle: need at least "
                f"{ra[i] + rf[1 - i]:.6g} m (tip radius + mating root radius)",
            )
    bl = f(backlash(p))
    if bl < -1e-12 * f(p.module):
        raise GeometryError(
            "mesh.center_distance", a,
            f"the teeth cannot mesh here: their thicknesses exceed the operating circular pitch by "
            f"{-bl:.3g} m; increase the centre distance or reduce the tooth thicknesses",
        )
    t1t2, s_a, s_d = f(p.line_of_action_length), f(p.s_A), f(p.s_D)
    if s_a < 0:
        raise GeometryError(
            "gear.outside_diameter", 2 * ra[1],
            f"involute interference: contact would start {-s_a:.3g} m before the pinion's base "
            "circle tangent point T1; reduce the gear outside diameter or use more pinion teeth",
        )
    if s_d > t1t2:
        raise GeometryError(
            "pinion.outside_diameter", 2 * ra[0],
            f"involute interference: contact would end {s_d - t1t2:.3g} m beyond the gear's base "
            "circle tangent point T2; reduce the pinion outside diameter",
        )
    r1_low, _ = p.contact_radii(s_a)
    _, r2_low = p.contact_radii(s_d)
    for label, r_low, tooth in (("pinion", f(r1_low), teeth[0]), ("gear", f(r2_low), teeth[1])):
        r_form = f(form_radius(tooth))
        if r_low < r_form * (1 - 1e-9):
            raise GeometryError(
                f"{label}.root_diameter", f(2 * tooth.root_radius),
                f"contact reaches radius {r_low:.6g} m, below the form circle {r_form:.6g} m "
                "where the cut fillet meets the involute: the mating tip would dig into the "
                "fillet; reduce the mating outside diameter, or the cutter addendum or tip "
                "radius (cutter_addendum, cutter_tip_radius)",
            )
    eps = f(p.contact_ratio)
    if eps < 1:
        raise GeometryError("contact_ratio", round(eps, 6),
                            "must be at least 1 for continuous contact; raise the outside "
                            "diameters or reduce the centre distance")
    if eps >= 3:
        raise GeometryError("contact_ratio", round(eps, 6), "must be below 3 (at most 3 pairs)")
