"""Friction laws: the coefficient ``mu_j`` of each tooth pair from its nominal kinematics.

A law gives ``mu_j(s_j, Omega_1, w_j, lubricant)`` for a pair at ``s_j`` along the line of action
(m from the pinion's tangency point T1), the pinion speed ``Omega_1`` (rad/s) and its static load
per unit face width ``w_j`` (N/m). The model multiplies it by the operating point's ``mu``:
for :class:`Coulomb` that *is* the friction coefficient (the paper's constant mu); for every
other law it is a scale factor on the law (1 = the law as published), which is what a fit of
``friction_scale`` identifies.

The laws read the nominal kinematics of :mod:`gearjax.contact_kinematics` (sliding and
entraining velocities, radii of curvature, static loads, Hertz pressure).

The friction direction is ``sigma_j = sgn(s_P - s_j) = -sgn(v_s)`` (exact, the default), or,
with ``slip_velocity = v_0`` (m/s), the smooth reversal ``-tanh(v_s / v_0)`` that multibody
codes use: it makes the response differentiable with respect to the pitch point and speed.

Every function here is pure and jittable; the law's numbers (viscosity, roughness, table values)
are array leaves, so they can be differentiated or swept.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from . import xnp
from .contact_kinematics import (  # noqa: F401  (re-exported: gearjax.friction.Kinematics ...)
    Kinematics,
    contact_width,
    kinematics,
    slot_kinematics,
    static_loads,
)
from .errors import GearInputError

OIL_FACTORS = {"mineral": 1.0, "pao": 0.8, "polyglycol": 0.7, "polyglycol-water-soluble": 0.6}
"""Lubricant factor ``X_L`` of ISO/TR 14179-2 by oil type: mineral oil, polyalphaolefin,
non-water-soluble and water-soluble polyglycol."""


class Lubricant(eqx.Module):
    """Oil and surface data of a lubricated mesh (SI units).

    Attributes:
        viscosity: dynamic viscosity at the operating (oil inlet) temperature and ambient
            pressure (Pa s); 10 mPa s is a typical gear oil near 90 C.
        pressure_viscosity: Barus pressure-viscosity coefficient (1/Pa), recorded with the
            results; none of the built-in regressions takes it (each was fitted to one oil).
        roughness: arithmetic-mean roughness Ra of the (pinion, gear) flanks (m); the laws
            use their mean, ``S = (Ra_1 + Ra_2) / 2``.
        oil_type: one of :data:`OIL_FACTORS` (ISO/TR 14179-2's ``X_L``).
    """

    viscosity: Array
    pressure_viscosity: Array
    roughness: Array
    oil_type: str = eqx.field(static=True, default="mineral")

    def __init__(self, viscosity=0.01, pressure_viscosity=2e-8, roughness=(0.4e-6, 0.4e-6),
                 oil_type: str = "mineral"):
        checks = (("lubricant.viscosity", viscosity, 1e-5, 100.0, "Pa s"),
                  ("lubricant.pressure_viscosity", pressure_viscosity, 0.0, 1e-6, "1/Pa"))
        for key, value, lo, hi, unit in checks:
            if not isinstance(value, jnp.ndarray) and not lo <= float(value) <= hi:
                raise GearInputError(key, value, f"must lie in {lo:g} ... {hi:g} {unit}")
        rough = np.broadcast_to(np.asarray(roughness, dtype=float), (2,)) \
            if not isinstance(roughness, jnp.ndarray) else roughness
        if isinstance(rough, np.ndarray) and not ((rough >= 0) & (rough <= 10e-6)).all():
            raise GearInputError("lubricant.roughness", roughness, "must lie in 0 ... 10 um")
        if oil_type not in OIL_FACTORS:
            raise GearInputError("lubricant.oil_type", oil_type,
                                 f"must be one of {', '.join(OIL_FACTORS)}")
        # NumPy leaves for concrete values (as a made pair's): reading a gear file starts no
        # XLA backend; JAX arrays (traced ones too) stay JAX arrays
        self.viscosity = xnp.asarray(viscosity, dtype=float)
        self.pressure_viscosity = xnp.asarray(pressure_viscosity, dtype=float)
        self.roughness = xnp.asarray(rough, dtype=float)
        self.oil_type = oil_type

    @property
    def mean_roughness(self) -> Array:
        return jnp.mean(self.roughness)


class FrictionLaw(eqx.Module):
    """Base of the friction laws: ``coefficient`` (>= 0, per pair) and the direction.

    Attributes:
        slip_velocity: ``v_0`` (m/s) of the smooth reversal ``-tanh(v_s / v_0)``; ``None``
            (default) for the exact sign ``sgn(s_P - s)``.
    """

    slip_velocity: float | None = eqx.field(static=True, default=None, kw_only=True)

    name = "law"
    bound = 0.2
    """An upper bound of the coefficient (sets the substep count of the periodic solver)."""
    substep_factor = 1
    """More substeps for a law that is not smooth between the jump phases."""

    def coefficient(self, pair, kin: Kinematics) -> Array:
        raise NotImplementedError

    def direction(self, pair, kin: Kinematics) -> Array:
        if self.slip_velocity is None:
            return jnp.sign(pair.s_P - kin.s)
        return -jnp.tanh(kin.sliding / self.slip_velocity)

    def signed(self, pair, s, k, speed, torque) -> Array:
        """``mu_j sigma_j`` (before the operating point's scale) of slots at ``s`` with
        stiffnesses ``k`` (slots on the last axis), at pinion speed and torque."""
        return self.signed_kinematics(pair, slot_kinematics(pair, s, k, speed, torque))

    def signed_kinematics(self, pair, kin: Kinematics) -> Array:
        return self.coefficient(pair, kin) * self.direction(pair, kin)

    @property
    def is_constant(self) -> bool:
        """True for the constant coefficient with the exact sign (the fast paths)."""
        return False

    def describe(self) -> str:
        smooth = "" if self.slip_velocity is None else \
            f", smooth reversal tanh(v_s / {self.slip_velocity:g} m/s)"
        return f"{self.name}{smooth}"


class Coulomb(FrictionLaw):
    """The paper's constant coefficient: ``mu_j = mu`` (the operating point's ``mu``)."""

    name = "coulomb"

    def coefficient(self, pair, kin):
        return jnp.ones_like(kin.s)

    @property
    def is_constant(self) -> bool:
        return self.slip_velocity is None

    def describe(self) -> str:
        base = "Coulomb, mu N_j, direction sgn(s_P - s_j), nominal kinematics"
        return base if self.slip_velocity is None else \
            f"Coulomb, mu N_j, direction -tanh(v_s / {self.slip_velocity:g} m/s)"


class BenedictKelley(FrictionLaw):
    """Benedict & Kelley (1961), "Instantaneous coefficients of gear tooth friction", ASLE
    Trans. 4, 59-70, from disc-machine tests with mineral oils.

    In its original units (load per face width ``W'`` in lb/in, absolute viscosity ``eta`` in
    cP, sliding and sum velocity ``V_s``, ``V_t`` in in/s, roughness in micro-inches)

        mu = 0.0127 C_R log10(3.17e8 W' / (eta V_s V_t^2)),   C_R = 50 / (50 - S),

    which in SI (``W'`` N/m, ``eta`` mPa s, velocities m/s) is
    ``0.0127 C_R log10(29.66 W' / (eta |v_s| U^2))``. Validity: the tests' conditions, roughly
    ``S < 50`` micro-inches (1.27 um; ``C_R`` diverges there and a larger ``S`` is refused) and
    moderate sliding; the logarithm grows without bound as ``v_s -> 0`` at the pitch point and
    turns negative at high speeds, so the coefficient is clipped to ``[0, maximum]``
    (``maximum`` 0.2 by default).
    """

    lubricant: Lubricant
    maximum: float = eqx.field(static=True, default=0.2)
    name = "benedict-kelley"
    substep_factor = 6  # log |v_s| at the pitch point: 1.5e-6 of the DTE at 1x, 1e-7 at 6x

    def __check_init__(self):
        if not isinstance(self.lubricant.roughness, jax.core.Tracer) and \
                not float(self.lubricant.mean_roughness) < 1.27e-6:
            raise GearInputError("lubricant.roughness", float(self.lubricant.mean_roughness),
                                 "Benedict-Kelley needs a mean roughness below 1.27 um "
                                 "(50 micro-inches)")

    @property
    def bound(self):
        return self.maximum

    def coefficient(self, pair, kin):
        s_uin = self.lubricant.mean_roughness / 0.0254e-6
        c_r = 50.0 / (50.0 - s_uin)
        eta = self.lubricant.viscosity * 1e3
        vs = jnp.maximum(jnp.abs(kin.sliding), 1e-12)
        arg = 29.66 * jnp.maximum(kin.load, 1e-12) / (eta * vs * kin.sum_velocity**2)
        return jnp.clip(0.0127 * c_r * jnp.log10(arg), 0.0, self.maximum)


XU_KAHRAMAN_B = (-8.916465, 1.03303, 1.036077, -0.354068, 2.812084, -0.100601, 0.752755,
                 -0.390958, 0.620305)
"""``b_1 .. b_9`` of Xu, Kahraman, Anderson & Maddock (2007)."""


class XuKahraman(FrictionLaw):
    """Xu, Kahraman, Anderson & Maddock (2007), "A friction coefficient formula for gear
    contacts based on EHL predictions", J. Mech. Des. 129, 58-68: a regression of non-Newtonian
    thermal EHL traction for one 75W90 gear oil,

        mu = exp(f) p_h^b2 |SR|^b3 V_e^b6 nu_0^b7 R^b8,
        f = b1 + b4 |SR| p_h log10(nu_0) + b5 exp(-|SR| p_h log10(nu_0)) + b9 exp(S),

    with ``p_h`` in GPa, ``V_e`` in m/s, ``nu_0`` the inlet dynamic viscosity in mPa s, ``R`` in
    m and ``S`` the roughness in um (:data:`XU_KAHRAMAN_B`). It vanishes at the pitch point
    (``SR = 0``), so it reverses smoothly by itself. Validity: the conditions of the EHL runs it
    was fitted to (gear-like contacts: about 0.5-2.5 GPa, entraining speeds of metres to tens of
    metres per second, ``|SR|`` up to about 1); other oils need their own coefficients.
    """

    lubricant: Lubricant
    name = "xu-kahraman"

    def coefficient(self, pair, kin):
        b1, b2, b3, b4, b5, b6, b7, b8, b9 = XU_KAHRAMAN_B
        ph = kin.pressure * 1e-9
        sr = jnp.abs(kin.slide_to_roll)
        nu = self.lubricant.viscosity * 1e3
        s_um = self.lubricant.mean_roughness * 1e6
        x = sr * ph * jnp.log10(nu)
        f = b1 + b4 * x + b5 * jnp.exp(-x) + b9 * jnp.exp(s_um)
        tiny = 1e-30
        return jnp.exp(f) * jnp.maximum(ph, tiny) ** b2 * jnp.maximum(sr, tiny) ** b3 \
            * kin.entraining**b6 * nu**b7 * kin.radius**b8 * (ph > 0)


class ISO14179(FrictionLaw):
    """ISO/TR 14179-2 (Schlenk's mean coefficient, as in DIN 3990 / Niemann & Winter):

        mu_mz = 0.048 (F_bt / b / (v_SigmaC rho_redC))^0.2 eta_oil^-0.05 Ra^0.25 X_L,

    ``F_bt / b`` the transmitted load per face width (N/mm), ``v_SigmaC = 2 Omega_1 s_P`` the
    sum velocity at the pitch point (m/s), ``rho_redC`` the reduced radius of curvature at the
    pitch point (mm), ``eta_oil`` in mPa s, ``Ra`` the mean flank roughness (um) and ``X_L`` the
    oil factor (:data:`OIL_FACTORS`). One mean value for the whole mesh, the same for every pair
    and phase. Validity: the standard's, a mean for industrial gears at sum velocities above
    about 1 m/s (it grows without bound as the speed goes to zero).
    """

    lubricant: Lubricant
    name = "iso-tr-14179-2"

    def coefficient(self, pair, kin):
        sp, length = pair.s_P, pair.line_of_action_length
        v_sum = 2 * kin.speed * sp
        rho_mm = sp * (length - sp) / length * 1e3
        ra_um = self.lubricant.mean_roughness * 1e6
        mu = 0.048 * (kin.mesh_load * 1e-3 / (v_sum * rho_mm)) ** 0.2 \
            * (self.lubricant.viscosity * 1e3) ** -0.05 * ra_um**0.25 \
            * OIL_FACTORS[self.lubricant.oil_type]
        return mu * jnp.ones_like(kin.s)


TABLE_VARIABLES = {"slide_to_roll": "signed slide-to-roll ratio SR = v_s / V_e (negative in "
                                    "the approach)",
                   "position_mm": "position along the line of action from the pitch point, "
                                  "s - s_P (mm, negative in the approach)"}


class TableLaw(FrictionLaw):
    """A measured or computed coefficient against the slide-to-roll ratio or the position along
    the path, linearly interpolated (``jnp.interp``; constant beyond the ends, which
    :func:`check_table_covers` refuses for the path of contact).

    Attributes:
        x: abscissae, increasing (:data:`TABLE_VARIABLES` gives their meaning and units).
        mu: coefficients at ``x`` (>= 0).
        variable: ``"slide_to_roll"`` or ``"position_mm"``.
    """

    x: Array
    mu: Array
    variable: str = eqx.field(static=True, default="slide_to_roll")
    name = "table"

    def __check_init__(self):
        if self.variable not in TABLE_VARIABLES:
            raise GearInputError("friction table variable", self.variable,
                                 f"must be one of {', '.join(TABLE_VARIABLES)}")
        x, mu = np.asarray(self.x), np.asarray(self.mu)
        if x.ndim != 1 or x.shape != mu.shape or x.size < 2:
            raise GearInputError("friction table", x.shape, "needs two columns of equal length, "
                                 "at least two rows")
        if not (np.isfinite(x).all() and (np.diff(x) > 0).all()):
            raise GearInputError(f"friction table {self.variable}", x.tolist()[:4],
                                 "must be finite and strictly increasing")
        if not (np.isfinite(mu).all() and (mu >= 0).all() and (mu <= 1).all()):
            raise GearInputError("friction table mu", mu.tolist()[:4], "must lie in 0 ... 1")

    @property
    def bound(self):
        return float(np.max(np.asarray(self.mu)))

    def abscissa(self, pair, kin):
        if self.variable == "slide_to_roll":
            return kin.slide_to_roll
        return (kin.s - pair.s_P) * 1e3

    def coefficient(self, pair, kin):
        return jnp.interp(self.abscissa(pair, kin), self.x, self.mu)


def check_table_covers(law: TableLaw, pair) -> None:
    """Refuse a table that does not cover the path of contact ``s_A .. s_D`` (the slide-to-roll
    ratio depends on the position alone, not on the speed)."""
    s = np.linspace(float(pair.s_A), float(pair.s_D), 5)
    kin = kinematics(pair, s, 1.0, np.ones_like(s))
    need = np.asarray(law.abscissa(pair, kin))
    lo, hi = float(np.asarray(law.x)[0]), float(np.asarray(law.x)[-1])
    if need.min() < lo - 1e-9 or need.max() > hi + 1e-9:
        raise GearInputError(f"friction table {law.variable}", f"{lo:g} ... {hi:g}",
                             f"must cover the path of contact, {need.min():.4g} ... "
                             f"{need.max():.4g}")


FRICTION_LAWS = ("coulomb", "benedict-kelley", "xu-kahraman", "iso-tr-14179-2", "table")
LUBRICATED_LAWS = {"benedict-kelley": BenedictKelley, "xu-kahraman": XuKahraman,
                   "iso-tr-14179-2": ISO14179}
"""The laws that take a :class:`Lubricant`, by name."""


def make_law(name: str, lubricant: Lubricant | None = None, table: TableLaw | None = None,
             slip_velocity: float | None = None, pair=None) -> FrictionLaw:
    """The friction law called ``name`` (:data:`FRICTION_LAWS`); the lubricated laws need a
    ``lubricant``, ``table`` a :class:`TableLaw` (its ``slip_velocity`` is replaced); ``pair``
    (optional) checks that a table covers its path of contact."""
    if slip_velocity is not None and not (math.isfinite(slip_velocity) and
                                          1e-6 <= slip_velocity <= 100):
        raise GearInputError("slip_velocity", slip_velocity, "must lie in 1e-6 ... 100 m/s")
    if name == "coulomb":
        return Coulomb(slip_velocity=slip_velocity)
    if name == "table":
        if table is None:
            raise GearInputError("friction_law", name, "needs a table (--friction-table FILE)")
        law = TableLaw(table.x, table.mu, table.variable, slip_velocity=slip_velocity)
        if pair is not None:
            check_table_covers(law, pair)
        return law
    if name not in LUBRICATED_LAWS:
        raise GearInputError("friction_law", name, f"must be one of {', '.join(FRICTION_LAWS)}")
    return LUBRICATED_LAWS[name](lubricant if lubricant is not None else Lubricant(),
                                 slip_velocity=slip_velocity)
