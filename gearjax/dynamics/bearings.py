"""The bearing supports of the six-DOF pair: masses, stiffnesses and damping per direction."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..errors import GearInputError


class Bearings(eqx.Module):
    """Masses and bearing supports of pinion (index 0) and gear (index 1), SI units.

    Attributes:
        mass: ``m_1, m_2`` (kg). stiffness_loa / stiffness_oloa: ``k_y, k_x`` (N/m).
        damping_loa / damping_oloa: ``c_y, c_x`` (N s/m).
    """

    mass: Float[Array, " 2"]
    stiffness_loa: Float[Array, " 2"]
    stiffness_oloa: Float[Array, " 2"]
    damping_loa: Float[Array, " 2"]
    damping_oloa: Float[Array, " 2"]

    def natural_frequencies(self) -> Array:
        """Uncoupled bearing frequencies ``sqrt(k / m)`` (Hz): rows LOA, OLOA; columns
        pinion, gear."""
        return jnp.sqrt(jnp.stack([self.stiffness_loa, self.stiffness_oloa]) / self.mass) / (
            2 * jnp.pi)


def make_bearings(mass, stiffness_loa, stiffness_oloa=None, damping_ratio=None,
                  damping_loa=None, damping_oloa=None) -> Bearings:
    """Bearings from per-gear values (pairs ``(pinion, gear)`` or one value for both).

    A stiffness of ``inf`` is a rigid support (that translation is held at zero). Damping is
    either ``damping_ratio`` (``c = 2 zeta_b sqrt(k m)`` per direction) or explicit
    ``damping_loa`` / ``damping_oloa`` (N s/m); with neither, the bearings are undamped.
    """
    def pair(name, value, allow_zero=False, allow_inf=False):
        arr = np.broadcast_to(np.asarray(value, dtype=float), (2,)).copy()
        for i, label in enumerate(("pinion", "gear")):
            v = arr[i]
            ok = (np.isfinite(v) or (allow_inf and v == np.inf)) and (
                v >= 0 if allow_zero else v > 0)
            if not ok:
                raise GearInputError(f"{label}.{name}", v, ("must be > 0 (inf: rigid)" if
                                     allow_inf else "must be finite and " +
                                     (">= 0" if allow_zero else "greater than zero")))
        return arr

    m = pair("mass", mass)
    ky = pair("bearing_stiffness_loa", stiffness_loa, allow_inf=True)
    kx = pair("bearing_stiffness_oloa", ky if stiffness_oloa is None else stiffness_oloa,
              allow_inf=True)
    if damping_ratio is not None and (damping_loa is not None or damping_oloa is not None):
        raise GearInputError("bearing_damping_ratio", damping_ratio,
                             "give either a damping ratio or explicit bearing damping, not both")
    if damping_ratio is not None:
        zb = pair("bearing_damping_ratio", damping_ratio, allow_zero=True)
        with np.errstate(invalid="ignore"):
            cy, cx = (np.where(np.isfinite(k), 2 * zb * np.sqrt(k * m), 0.0) for k in (ky, kx))
    else:
        cy = pair("bearing_damping_loa", 0.0 if damping_loa is None else damping_loa, True)
        cx = pair("bearing_damping_oloa", cy if damping_oloa is None else damping_oloa, True)
    return Bearings(*(jnp.asarray(a) for a in (m, ky, kx, cy, cx)))
