"""Involute spur-pair geometry along the line of action (LOA) and the mesh timing.

Conventions (``docs/physics.md`` section 1): pinion 1 drives gear 2; ``T1``, ``T2`` are the
tangent points of the LOA on the base circles; ``s`` is the distance from ``T1`` along the LOA.
Contact starts at ``A`` (gear tip circle) and ends at ``D`` (pinion tip circle). Pair ``j`` sits
at ``s_j(tau) = s_A + (mod(tau, 1) + j) p_b`` and is in contact while
``0 <= mod(tau, 1) + j <= eps``; ``tau = t / t_c`` is the mesh phase. Pair 0 enters at ``A`` at
phase 0. At most :data:`MAX_PAIRS` pairs are ever in contact (``eps < 3``), so every phase
function returns arrays with a trailing axis of that length, masked by :func:`in_contact`.

All quantities are SI. Every function here is written with :mod:`gearjax.xnp` (``jax.numpy``
for JAX arrays, NumPy on concrete design data) and works under ``jit``, ``vmap`` and
``grad``; :meth:`GearPair.check` validates concrete design data (:mod:`gearjax.design` builds
and checks a pair from design data).
"""

from __future__ import annotations

import math

import equinox as eqx
from jaxtyping import Array, ArrayLike, Float

from . import xnp

MAX_PAIRS = 3
"""Largest number of tooth pairs in contact at once (contact ratio below 3)."""


def involute(alpha: ArrayLike) -> Array:
    """The involute function ``inv(alpha) = tan(alpha) - alpha``."""
    return xnp.tan(alpha) - alpha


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
        c = xnp.cos(self.pressure_angle)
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
        return xnp.pi * self.module * xnp.cos(self.pressure_angle)

    @property
    def operating_pressure_angle(self) -> Array:
        """``phi_w = acos((r_b1 + r_b2) / a)`` (rad); ``phi`` at the standard centre distance."""
        rb1, rb2 = self.base_radii
        return xnp.arccos((rb1 + rb2) / self.center_distance)

    @property
    def operating_pitch_radii(self) -> tuple[Array, Array]:
        """Operating pitch radii ``r_w = r_b / cos(phi_w)`` (m)."""
        rb1, rb2 = self.base_radii
        c = xnp.cos(self.operating_pressure_angle)
        return rb1 / c, rb2 / c

    @property
    def gear_ratio(self) -> float:
        """``z_2 / z_1`` (the gear turns this many times slower than the pinion)."""
        return self.gear.teeth / self.pinion.teeth

    # --- points on the line of action -------------------------------------------------------
    @property
    def line_of_action_length(self) -> Array:
        """``T1T2 = a sin(phi_w)`` (m)."""
        return self.center_distance * xnp.sin(self.operating_pressure_angle)

    @property
    def s_A(self) -> Array:
        """Start of contact A, on the gear tip circle: ``T1T2 - sqrt(r_a2^2 - r_b2^2)`` (m)."""
        _, rb2 = self.base_radii
        _, ra2 = self.tip_radii
        return self.line_of_action_length - xnp.sqrt(ra2**2 - rb2**2)

    @property
    def s_D(self) -> Array:
        """End of contact D, on the pinion tip circle: ``sqrt(r_a1^2 - r_b1^2)`` (m)."""
        rb1, _ = self.base_radii
        ra1, _ = self.tip_radii
        return xnp.sqrt(ra1**2 - rb1**2)

    @property
    def s_P(self) -> Array:
        """Pitch point P: ``r_b1 tan(phi_w)`` (m)."""
        rb1, _ = self.base_radii
        return rb1 * xnp.tan(self.operating_pressure_angle)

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
        return xnp.mod(self.contact_ratio, 1.0)

    @property
    def pitch_point_phase(self) -> Array:
        """Mesh phase at which some pair crosses P, ``mod(AP / p_b, 1)`` (``t_p / t_c``)."""
        return xnp.mod(self.pitch_point_roll, 1.0)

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
        return xnp.asarray(torque) / self.base_radii[0]

    def mesh_period(self, speed: ArrayLike) -> Array:
        """Mesh period ``t_c = p_b / (Omega_1 r_b1) = 2 pi / (z_1 Omega_1)`` (s).

        Args:
            speed: pinion speed ``Omega_1`` (rad/s).
        """
        return 2 * xnp.pi / (self.pinion.teeth * xnp.asarray(speed))

    def mesh_frequency(self, speed: ArrayLike) -> Array:
        """Mesh frequency ``z_1 Omega_1 / (2 pi)`` (Hz) for pinion speed (rad/s)."""
        return 1.0 / self.mesh_period(speed)

    # --- friction geometry ---------------------------------------------------------------------
    def moment_arms(self, s: ArrayLike) -> tuple[Array, Array]:
        """Friction moment arms ``x_1 = s`` (pinion) and ``x_2 = T1T2 - s`` (gear) (m)."""
        s = xnp.asarray(s)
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
        s = xnp.asarray(s)
        rb1, rb2 = self.base_radii
        return xnp.sqrt(rb1**2 + s**2), xnp.sqrt(rb2**2 + (self.line_of_action_length - s) ** 2)

    def check(self) -> GearPair:
        """Validate concrete design data; return ``self`` or raise :class:`GeometryError`."""
        from .design import check_pair  # construction builds on this module

        check_pair(self)
        return self


# --- functions of the mesh phase ----------------------------------------------------------


def pair_roll(tau: ArrayLike) -> Float[Array, "... 3"]:
    """Mesh cycles since each pair entered at A: ``u_j = mod(tau, 1) + j``, ``j = 0, 1, 2``."""
    tau = xnp.asarray(tau)
    return xnp.mod(tau, 1.0)[..., None] + xnp.arange(MAX_PAIRS, dtype=tau.dtype)


def in_contact(pair: GearPair, tau: ArrayLike) -> Float[Array, "... 3"]:
    """Which pairs are in contact at phase ``tau`` (boolean, trailing axis: pair index)."""
    u = pair_roll(tau)
    return (u >= 0) & (u <= pair.contact_ratio)


def pair_positions(pair: GearPair, tau: ArrayLike) -> Float[Array, "... 3"]:
    """Contact positions ``s_j = s_A + u_j p_b`` of the pairs along the LOA (m)."""
    return pair.s_A + pair_roll(tau) * pair.base_pitch


def friction_sign(pair: GearPair, tau: ArrayLike) -> Float[Array, "... 3"]:
    """``sigma_j = sgn(s_P - s_j)``: +1 in approach (before P), -1 in recess."""
    return xnp.sign(pair.pitch_point_roll - pair_roll(tau))


def n_pairs(pair: GearPair) -> int:
    """Number of pair slots that are ever in contact, ``ceil(eps)`` (concrete pairs only)."""
    return int(math.ceil(float(pair.contact_ratio) - 1e-12))


def tooth_thickness_at(pair: GearPair, which: int, radius: float) -> float:
    """Circular tooth thickness of pinion (0) or gear (1) at ``radius`` (m), by the involute.

    ``s_r = 2 r (s / (2 r_ref) + inv(phi) - inv(alpha_r))`` with ``cos(alpha_r) = r_b / r``.
    """
    g = (pair.pinion, pair.gear)[which]
    r_ref = pair.reference_radii[which]
    r_b = pair.base_radii[which]
    alpha = xnp.arccos(r_b / radius)
    return 2 * radius * (g.tooth_thickness / (2 * r_ref) + involute(pair.pressure_angle)
                         - involute(alpha))


def backlash(pair: GearPair) -> Array:
    """Circular backlash on the operating pitch circle (m); negative: the teeth cannot fit."""
    rw1, rw2 = pair.operating_pitch_radii
    pitch = 2 * xnp.pi * rw1 / pair.pinion.teeth
    return pitch - tooth_thickness_at(pair, 0, rw1) - tooth_thickness_at(pair, 1, rw2)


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
