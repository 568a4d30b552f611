"""Involute spur-pair geometry along the line of action (LOA) and the mesh timing.

Conventions (``docs/physics.md`` section 1): pinion 1 drives gear 2; ``T1``, ``T2`` are the
tangent points of the LOA on the base circles; ``s`` is the distance from ``T1`` along the LOA.
Contact starts at ``A`` (gear tip circle) and ends at ``D`` (pinion tip circle). Pair ``j`` sits
at ``s_j(tau) = s_A + (mod(tau, 1) + j) p_b`` and is in contact while
``0 <= mod(tau, 1) + j <= eps``; ``tau = t / t_c`` is the mesh phase. Pair 0 enters at ``A`` at
phase 0. At most :data:`MAX_PAIRS` pairs are ever in contact (``eps < 3``), so every phase
function returns arrays with a trailing axis of that length, masked by :func:`in_contact`.

All quantities are SI. Every function here is pure ``jax.numpy`` and works under ``jit``,
``vmap`` and ``grad``; :meth:`GearPair.check` validates concrete design data.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .errors import GearInputError, GeometryError

MAX_PAIRS = 3
CUTTER_ADDENDUM = 1.25
"""Default cutter addendum, in modules (ISO 53 basic rack, profiles A to C)."""
CUTTER_TIP_RADIUS = 0.38
"""Default cutter tip radius, in modules (ISO 53 profile A)."""
"""Largest number of tooth pairs in contact at once (contact ratio below 3)."""


def involute(alpha: ArrayLike) -> Array:
    """The involute function ``inv(alpha) = tan(alpha) - alpha``."""
    return jnp.tan(alpha) - alpha


class Gear(eqx.Module):
    """Design data of one gear of the pair (SI units).

    Attributes:
        teeth: number of teeth (static: it fixes shapes and the tooth count is never swept).
        outside_diameter: tip circle diameter ``d_a`` (m).
        root_diameter: root circle diameter ``d_f`` (m).
        face_width: ``b`` (m).
        rim_diameter: inner rim (or bore) diameter, below the root circle (m).
        inertia: polar moment of inertia ``J`` (kg m^2).
        tooth_thickness: circular tooth thickness on the reference circle (m).
        cutter_tip_radius: tip radius ``rho`` of the rack (hob) that cut the root fillet (m);
            the cutter's addendum is the one that reaches the root circle
            (:mod:`gearjax.tooth`).
    """

    teeth: int = eqx.field(static=True)
    outside_diameter: Float[Array, ""]
    root_diameter: Float[Array, ""]
    face_width: Float[Array, ""]
    rim_diameter: Float[Array, ""]
    inertia: Float[Array, ""]
    tooth_thickness: Float[Array, ""]
    cutter_tip_radius: Float[Array, ""]


class GearPair(eqx.Module):
    """A spur gear pair: the two gears, the mesh data and the material (SI units).

    Construct it with :func:`make_pair` (which converts numbers to arrays and validates them)
    or from a gear file (:func:`gearjax.gearfile.load_pair`).
    """

    pinion: Gear
    gear: Gear
    module: Float[Array, ""]
    pressure_angle: Float[Array, ""]
    center_distance: Float[Array, ""]
    youngs_modulus: Float[Array, ""]
    poisson_ratio: Float[Array, ""]
    name: str = eqx.field(static=True, default="gear pair")
    tooth_elasticity: str = eqx.field(static=True, default="plane-strain")
    """``plane-strain`` or ``plane-stress``: the elastic state of the tooth integrals
    (:func:`tooth_elasticity`)."""

    # --- radii and pitches -------------------------------------------------------------------
    @property
    def reference_radii(self) -> tuple[Array, Array]:
        """Reference (standard pitch) radii ``r = m z / 2`` of pinion and gear (m)."""
        return self.module * self.pinion.teeth / 2, self.module * self.gear.teeth / 2

    @property
    def base_radii(self) -> tuple[Array, Array]:
        """Base radii ``r_b = r cos(phi)`` (m)."""
        r1, r2 = self.reference_radii
        c = jnp.cos(self.pressure_angle)
        return r1 * c, r2 * c

    @property
    def tip_radii(self) -> tuple[Array, Array]:
        return self.pinion.outside_diameter / 2, self.gear.outside_diameter / 2

    @property
    def root_radii(self) -> tuple[Array, Array]:
        return self.pinion.root_diameter / 2, self.gear.root_diameter / 2

    @property
    def base_pitch(self) -> Array:
        """Base pitch ``p_b = 2 pi r_b1 / z_1 = pi m cos(phi)`` (m)."""
        return jnp.pi * self.module * jnp.cos(self.pressure_angle)

    @property
    def operating_pressure_angle(self) -> Array:
        """``phi_w = acos((r_b1 + r_b2) / a)`` (rad); ``phi`` at the standard centre distance."""
        rb1, rb2 = self.base_radii
        return jnp.arccos((rb1 + rb2) / self.center_distance)

    @property
    def operating_pitch_radii(self) -> tuple[Array, Array]:
        """Operating pitch radii ``r_w = r_b / cos(phi_w)`` (m)."""
        rb1, rb2 = self.base_radii
        c = jnp.cos(self.operating_pressure_angle)
        return rb1 / c, rb2 / c

    @property
    def gear_ratio(self) -> float:
        """``z_2 / z_1`` (the gear turns this many times slower than the pinion)."""
        return self.gear.teeth / self.pinion.teeth

    # --- points on the line of action -------------------------------------------------------
    @property
    def line_of_action_length(self) -> Array:
        """``T1T2 = a sin(phi_w)`` (m)."""
        return self.center_distance * jnp.sin(self.operating_pressure_angle)

    @property
    def s_A(self) -> Array:
        """Start of contact A, on the gear tip circle: ``T1T2 - sqrt(r_a2^2 - r_b2^2)`` (m)."""
        _, rb2 = self.base_radii
        _, ra2 = self.tip_radii
        return self.line_of_action_length - jnp.sqrt(ra2**2 - rb2**2)

    @property
    def s_D(self) -> Array:
        """End of contact D, on the pinion tip circle: ``sqrt(r_a1^2 - r_b1^2)`` (m)."""
        rb1, _ = self.base_radii
        ra1, _ = self.tip_radii
        return jnp.sqrt(ra1**2 - rb1**2)

    @property
    def s_P(self) -> Array:
        """Pitch point P: ``r_b1 tan(phi_w)`` (m)."""
        rb1, _ = self.base_radii
        return rb1 * jnp.tan(self.operating_pressure_angle)

    @property
    def s_B(self) -> Array:
        """``s_D - p_b``: the paper's LPSTC B for ``eps < 2`` (m)."""
        return self.s_D - self.base_pitch

    @property
    def s_C(self) -> Array:
        """``s_A + p_b``: the paper's HPSTC C for ``eps < 2`` (m)."""
        return self.s_A + self.base_pitch

    @property
    def contact_ratio(self) -> Array:
        """Profile contact ratio ``eps = (s_D - s_A) / p_b``."""
        return (self.s_D - self.s_A) / self.base_pitch

    @property
    def lpstc_phase(self) -> Array:
        """Mesh phase at which a pair leaves contact, ``mod(eps, 1)``.

        For ``eps < 2`` this is the paper's ``t_b / t_c = AB / p_b = eps - 1`` (pair 0 at B).
        """
        return jnp.mod(self.contact_ratio, 1.0)

    @property
    def pitch_point_phase(self) -> Array:
        """Mesh phase at which some pair crosses P, ``mod(AP / p_b, 1)`` (``t_p / t_c``)."""
        return jnp.mod(self.pitch_point_roll, 1.0)

    @property
    def pitch_point_roll(self) -> Array:
        """Mesh cycles from entry at A to the pitch point, ``AP / p_b`` (not wrapped)."""
        return (self.s_P - self.s_A) / self.base_pitch

    # --- inertia and load ---------------------------------------------------------------------
    @property
    def effective_mass(self) -> Array:
        """``m_e = J_1 J_2 / (J_2 r_b1^2 + J_1 r_b2^2)`` (kg), the mass of the DTE coordinate."""
        rb1, rb2 = self.base_radii
        j1, j2 = self.pinion.inertia, self.gear.inertia
        return j1 * j2 / (j2 * rb1**2 + j1 * rb2**2)

    def transmitted_load(self, torque: ArrayLike) -> Array:
        """Static normal load along the LOA ``W = T_1 / r_b1`` (N) for pinion torque (N m)."""
        return jnp.asarray(torque) / self.base_radii[0]

    def mesh_period(self, speed: ArrayLike) -> Array:
        """Mesh period ``t_c = p_b / (Omega_1 r_b1) = 2 pi / (z_1 Omega_1)`` (s).

        Args:
            speed: pinion speed ``Omega_1`` (rad/s).
        """
        return 2 * jnp.pi / (self.pinion.teeth * jnp.asarray(speed))

    def mesh_frequency(self, speed: ArrayLike) -> Array:
        """Mesh frequency ``z_1 Omega_1 / (2 pi)`` (Hz) for pinion speed (rad/s)."""
        return 1.0 / self.mesh_period(speed)

    # --- friction geometry ---------------------------------------------------------------------
    def moment_arms(self, s: ArrayLike) -> tuple[Array, Array]:
        """Friction moment arms ``x_1 = s`` (pinion) and ``x_2 = T1T2 - s`` (gear) (m)."""
        s = jnp.asarray(s)
        return s, self.line_of_action_length - s

    def beta(self, s: ArrayLike) -> Array:
        """Friction lever factor of docs/physics.md section 4 (dimensionless).

        ``beta(s) = (r_b1 x_1 J_2 + r_b2 x_2 J_1) / (J_2 r_b1^2 + J_1 r_b2^2)``; it equals
        ``tan(phi_w)`` at the pitch point.
        """
        rb1, rb2 = self.base_radii
        j1, j2 = self.pinion.inertia, self.gear.inertia
        x1, x2 = self.moment_arms(s)
        return (rb1 * x1 * j2 + rb2 * x2 * j1) / (j2 * rb1**2 + j1 * rb2**2)

    # --- radii of a contact point ---------------------------------------------------------
    def contact_radii(self, s: ArrayLike) -> tuple[Array, Array]:
        """Radius of the contact point at ``s`` on the pinion and on the gear (m)."""
        s = jnp.asarray(s)
        rb1, rb2 = self.base_radii
        return jnp.sqrt(rb1**2 + s**2), jnp.sqrt(rb2**2 + (self.line_of_action_length - s) ** 2)

    def check(self) -> GearPair:
        """Validate concrete design data; return ``self`` or raise :class:`GeometryError`."""
        _check_pair(self)
        return self


# --- functions of the mesh phase ----------------------------------------------------------


def pair_roll(tau: ArrayLike) -> Float[Array, "... 3"]:
    """Mesh cycles since each pair entered at A: ``u_j = mod(tau, 1) + j``, ``j = 0, 1, 2``."""
    tau = jnp.asarray(tau)
    return jnp.mod(tau, 1.0)[..., None] + jnp.arange(MAX_PAIRS, dtype=tau.dtype)


def in_contact(pair: GearPair, tau: ArrayLike) -> Float[Array, "... 3"]:
    """Which pairs are in contact at phase ``tau`` (boolean, trailing axis: pair index)."""
    u = pair_roll(tau)
    return (u >= 0) & (u <= pair.contact_ratio)


def pair_positions(pair: GearPair, tau: ArrayLike) -> Float[Array, "... 3"]:
    """Contact positions ``s_j = s_A + u_j p_b`` of the pairs along the LOA (m)."""
    return pair.s_A + pair_roll(tau) * pair.base_pitch


def friction_sign(pair: GearPair, tau: ArrayLike) -> Float[Array, "... 3"]:
    """``sigma_j = sgn(s_P - s_j)``: +1 in approach (before P), -1 in recess."""
    return jnp.sign(pair.pitch_point_roll - pair_roll(tau))


def n_pairs(pair: GearPair) -> int:
    """Number of pair slots that are ever in contact, ``ceil(eps)`` (concrete pairs only)."""
    return int(math.ceil(float(pair.contact_ratio) - 1e-12))


# --- construction and validation ------------------------------------------------------------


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
        gears.append(Gear(teeth=int(teeth), tooth_thickness=jnp.asarray(thickness),
                          **{k: jnp.asarray(v) for k, v in values.items()}))
    if center_distance is None:
        center_distance = module * (gears[0].teeth + gears[1].teeth) / 2
    _positive("mesh.center_distance", center_distance)
    _positive("material.youngs_modulus", youngs_modulus)
    if not 0 <= poisson_ratio < 0.5:
        raise GearInputError("material.poisson_ratio", poisson_ratio, "must lie in [0, 0.5)")
    pair = GearPair(
        pinion=gears[0], gear=gears[1], module=jnp.asarray(float(module)),
        pressure_angle=jnp.asarray(float(pressure_angle)),
        center_distance=jnp.asarray(float(center_distance)),
        youngs_modulus=jnp.asarray(float(youngs_modulus)),
        poisson_ratio=jnp.asarray(float(poisson_ratio)), name=name,
        tooth_elasticity=_elasticity(tooth_elasticity, gears, module),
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


def _elasticity(choice: str, gears, module: float) -> str:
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


def tooth_thickness_at(pair: GearPair, which: int, radius: float) -> float:
    """Circular tooth thickness of pinion (0) or gear (1) at ``radius`` (m), by the involute.

    ``s_r = 2 r (s / (2 r_ref) + inv(phi) - inv(alpha_r))`` with ``cos(alpha_r) = r_b / r``.
    """
    g = (pair.pinion, pair.gear)[which]
    r_ref = pair.reference_radii[which]
    r_b = pair.base_radii[which]
    alpha = jnp.arccos(r_b / radius)
    return 2 * radius * (g.tooth_thickness / (2 * r_ref) + involute(pair.pressure_angle)
                         - involute(alpha))


def backlash(pair: GearPair) -> Array:
    """Circular backlash on the operating pitch circle (m); negative: the teeth cannot fit."""
    rw1, rw2 = pair.operating_pitch_radii
    pitch = 2 * jnp.pi * rw1 / pair.pinion.teeth
    return pitch - tooth_thickness_at(pair, 0, rw1) - tooth_thickness_at(pair, 1, rw2)


def _check_pair(p: GearPair) -> None:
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
    from .tooth import tooth_shapes  # the generated tooth builds on this module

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
    from .tooth import form_radius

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


def geometry_summary(pair: GearPair) -> dict[str, float | int | str]:
    """Derived quantities of a concrete pair, SI units, for reports and ``--json``."""
    f = float
    rb1, rb2 = pair.base_radii
    r1, r2 = pair.reference_radii
    rw1, rw2 = pair.operating_pitch_radii
    s_p = f(pair.s_P)
    return {
        "name": pair.name,
        "pinion_teeth": pair.pinion.teeth,
        "gear_teeth": pair.gear.teeth,
        "module_m": f(pair.module),
        "pressure_angle_deg": math.degrees(f(pair.pressure_angle)),
        "operating_pressure_angle_deg": math.degrees(f(pair.operating_pressure_angle)),
        "center_distance_m": f(pair.center_distance),
        "pinion_pitch_radius_m": f(r1),
        "gear_pitch_radius_m": f(r2),
        "pinion_operating_pitch_radius_m": f(rw1),
        "gear_operating_pitch_radius_m": f(rw2),
        "pinion_base_radius_m": f(rb1),
        "gear_base_radius_m": f(rb2),
        "base_pitch_m": f(pair.base_pitch),
        "line_of_action_length_m": f(pair.line_of_action_length),
        "s_A_m": f(pair.s_A),
        "s_B_m": f(pair.s_B),
        "s_P_m": s_p,
        "s_C_m": f(pair.s_C),
        "s_D_m": f(pair.s_D),
        "contact_ratio": f(pair.contact_ratio),
        "n_pairs": n_pairs(pair),
        "lpstc_phase": f(pair.lpstc_phase),
        "pitch_point_phase": f(pair.pitch_point_phase),
        "backlash_m": f(backlash(pair)),
        "effective_mass_kg": f(pair.effective_mass),
        "beta_at_pitch_point": f(pair.beta(s_p)),
        "pinion_mesh_cycles_per_rev": pair.pinion.teeth,
    }
