"""The generated tooth: the involute flank and the trochoidal root fillet cut by a rack.

A spur gear is cut by a rack (or a hob, whose axial section is a rack) with the reference
pressure angle ``alpha``, an addendum ``h`` (the cutter's addendum, which cuts the gear's
dedendum, measured from the cutter's datum line) and a tip radius ``rho`` (ISO 53 profile A:
``h = 1.25 m``, ``rho = 0.38 m``). The datum line lies ``x m`` outside the generating pitch
circle of radius ``r = m z / 2`` (profile shift ``x``); we take the generating shift from the
tooth thickness, ``x m = (s - pi m / 2) / (2 tan(alpha))``, so that the involute cut by the
rack is the flank the rest of the code uses. The root circle is ``r_f = r + x m - h``.

Frame: gear centre at the origin, ``y`` along the tooth centre line, the flank of interest at
``x > 0``. At gear rotation ``phi`` the rack has rolled ``r phi`` along its pitch line, which
touches the pitch circle at the instant centre ``I = (0, r)``. The centre of the cutter's tip
circle is, in the fixed frame,

    C(phi) = (X_c - r phi, y_c),   y_c = r_f + rho,
    X_c = pi m / 4 + (h - rho) tan(alpha) + rho / cos(alpha),

and the fillet is the envelope of the tip circle: the point of the circle on the line through
``I`` and ``C``, on the far side from ``I``, ``F = C + rho (C - I) / |C - I|``, turned back into
the gear frame by ``-phi``. The fillet runs from the root circle (``phi = X_c / r``, polar angle
``theta_f = X_c / r`` from the centre line) to the form point where the tip circle meets the
cutter's straight flank (``phi = (X_c + (r - y_c) cot(alpha)) / r``); the straight flank cuts
the involute above it, from the form radius

    r_form^2 = r_b^2 + (r sin(alpha) - d_T / sin(alpha))^2,   d_T = h - x m - rho (1 - sin(alpha)),

``d_T`` the depth of the flank's tangent point below the pitch line. ``r sin(alpha) <
d_T / sin(alpha)`` means the cutter undercuts the involute (few teeth, little shift); the
fillet formulas then still give the trochoid, but the trochoid cuts away part of the involute,
which this module does not model (:func:`undercut` says so and the stiffness warns).

At its lowest point the fillet's radius of curvature is ``rho + a^2 / (r + a)`` with
``a = r - y_c`` (the trochoid of ``C`` has ``a^2 / (r + a)``; the fillet is its offset by
``rho``). Every function is written with :mod:`gearjax.xnp` (NumPy on concrete design data,
``jax.numpy`` on JAX arrays) and is differentiable in the design data.
"""

from __future__ import annotations

import equinox as eqx
from jaxtyping import Array, ArrayLike, Float

from . import xnp
from .geometry import GearPair, involute

CUTTER_ADDENDUM = 1.25
"""Default cutter addendum, in modules (ISO 53 basic rack, profiles A to C)."""
CUTTER_TIP_RADIUS = 0.38
"""Default cutter tip radius, in modules (ISO 53 profile A)."""


class ToothShape(eqx.Module):
    """What the tooth integrals need of one gear's generated tooth (SI units)."""

    base_radius: Float[Array, ""]
    root_radius: Float[Array, ""]
    rim_radius: Float[Array, ""]
    half_angle_base: Float[Array, ""]  # alpha_2: half tooth angle on the base circle
    face_width: Float[Array, ""]
    pitch_radius: Float[Array, ""]  # generating pitch circle, m z / 2
    pressure_angle: Float[Array, ""]  # the cutter's
    module: Float[Array, ""]
    shift: Float[Array, ""]  # x m, the generating profile shift (m)
    cutter_tip_radius: Float[Array, ""]  # rho

    @property
    def cutter_addendum(self) -> Array:
        """``h = r + x m - r_f``: the addendum of the cutter that cut this root circle (m)."""
        return self.pitch_radius + self.shift - self.root_radius


def generating_shift(module, pressure_angle, tooth_thickness) -> Array:
    """``x m`` of the rack that cuts a reference tooth thickness ``s`` (m)."""
    return (tooth_thickness - xnp.pi * module / 2) / (2 * xnp.tan(pressure_angle))


def tooth_shapes(pair: GearPair) -> tuple[ToothShape, ToothShape]:
    """The pinion's and the gear's generated :class:`ToothShape`."""
    shapes = []
    for i, g in enumerate((pair.pinion, pair.gear)):
        r_ref = pair.reference_radii[i]
        alpha2 = g.tooth_thickness / (2 * r_ref) + involute(pair.pressure_angle)
        shapes.append(ToothShape(
            base_radius=pair.base_radii[i], root_radius=g.root_diameter / 2,
            rim_radius=g.rim_diameter / 2, half_angle_base=alpha2, face_width=g.face_width,
            pitch_radius=r_ref, pressure_angle=pair.pressure_angle, module=pair.module,
            shift=generating_shift(pair.module, pair.pressure_angle, g.tooth_thickness),
            cutter_tip_radius=g.cutter_tip_radius,
        ))
    return shapes[0], shapes[1]


def tip_centre(tooth: ToothShape) -> tuple[Array, Array]:
    """``(X_c, y_c)``: the cutter tip circle's centre at ``phi = 0`` (m)."""
    m, a, rho = tooth.module, tooth.pressure_angle, tooth.cutter_tip_radius
    x_c = xnp.pi * m / 4 + (tooth.cutter_addendum - rho) * xnp.tan(a) + rho / xnp.cos(a)
    return x_c, tooth.root_radius + rho


def root_angle(tooth: ToothShape) -> Array:
    """``theta_f``: polar angle from the centre line where the fillet meets the root circle."""
    return tip_centre(tooth)[0] / tooth.pitch_radius


def fillet_range(tooth: ToothShape) -> tuple[Array, Array]:
    """Gear rotations ``phi`` at the fillet's root point and at its form point."""
    x_c, y_c = tip_centre(tooth)
    r = tooth.pitch_radius
    return x_c / r, (x_c + (r - y_c) / xnp.tan(tooth.pressure_angle)) / r


def _rack_frame(tooth: ToothShape, phi):
    """In the rack's frame at cutter roll ``phi``: the fillet point ``F = C + rho (C - I) /
    |C - I|`` (``C`` the tip round's centre, ``I`` the pitch point), its derivative in
    ``phi`` and ``cos phi``, ``sin phi``, which turn both into the gear's frame."""
    x_c, y_c = tip_centre(tooth)
    r, rho = tooth.pitch_radius, tooth.cutter_tip_radius
    cx, dy = x_c - r * phi, y_c - r  # C - I
    norm = xnp.hypot(cx, dy)
    point = (cx + rho * cx / norm, y_c + rho * dy / norm)
    slope = (-r - rho * r * dy**2 / norm**3, rho * r * cx * dy / norm**3)
    return point, slope, xnp.cos(phi), xnp.sin(phi)


def fillet_point(tooth: ToothShape, phi: ArrayLike) -> tuple[Array, Array]:
    """Half thickness ``x`` and height ``y`` (gear frame) of the fillet point cut at ``phi``."""
    (fx, fy), _, c, s = _rack_frame(tooth, xnp.asarray(phi))
    return fx * c + fy * s, -fx * s + fy * c


def fillet_slope(tooth: ToothShape, phi: ArrayLike) -> tuple[Array, Array]:
    """``(dx/dphi, dy/dphi)`` along the fillet: :func:`fillet_point` differentiated by hand
    (``C - I = (x_c - r phi, y_c - r)`` moves with ``phi``, and the frame turns by it; equal
    to its forward-mode derivative to round-off, ``tests/test_tooth.py``), so that it runs in
    NumPy too."""
    (fx, fy), (dfx, dfy), c, s = _rack_frame(tooth, xnp.asarray(phi))
    return dfx * c + dfy * s - fx * s + fy * c, -dfx * s + dfy * c - fx * c - fy * s


def form_roll(tooth: ToothShape) -> Array:
    """Roll length from the base-circle tangent point to the form point (m); negative when the
    cutter undercuts."""
    a = tooth.pressure_angle
    depth = tooth.cutter_addendum - tooth.shift - tooth.cutter_tip_radius * (1 - xnp.sin(a))
    return tooth.pitch_radius * xnp.sin(a) - depth / xnp.sin(a)


def form_radius(tooth: ToothShape) -> Array:
    """Radius of the form circle, where the fillet joins the involute (m)."""
    return xnp.hypot(tooth.base_radius, xnp.maximum(form_roll(tooth), 0.0))


def undercut(tooth: ToothShape) -> Array:
    """Whether the cutter undercuts the involute (boolean)."""
    return form_roll(tooth) < 0


def root_chord(tooth: ToothShape) -> Array:
    """``S_f = 2 r_f theta_f``: the tooth's width on the root circle between the fillets (m)."""
    return 2 * tooth.root_radius * root_angle(tooth)
