"""Shared test helpers: writing gear files of arbitrary design."""

from __future__ import annotations

import math
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp

from gearjax.geometry import GearPair
from gearjax.stiffness import StiffnessModel

NASA_ART = {
    "name": "NASA-ART",
    "mesh": {"diametral_pitch": "8 /in", "pressure_angle": "25 deg", "center_distance": "3.5 in"},
    "pinion": {"teeth": 25, "outside_diameter": "3.372 in", "root_diameter": "2.811 in",
               "face_width": "1.25 in", "rim_diameter": "2.250 in",
               "inertia": "8.48e-3 lbf*s**2*in"},
    "gear": {"teeth": 31, "outside_diameter": "4.117 in", "root_diameter": "3.561 in",
             "face_width": "1.25 in", "rim_diameter": "3.005 in",
             "inertia": "2.00e-2 lbf*s**2*in"},
    "material": {"youngs_modulus": "30e6 psi", "poisson_ratio": 0.3},
}


def _toml_value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v)


def to_toml(data: dict) -> str:
    lines = []
    for k, v in data.items():
        if not isinstance(v, dict):
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def write_pair(tmp_path: Path, data: dict, name: str = "pair.toml") -> Path:
    path = tmp_path / name
    path.write_text(to_toml(data))
    return path


def standard_design(z1, z2, m_mm, phi_deg, addendum=1.0, dedendum=1.25, x1=0.0, x2=0.0,
                    a_mm=None, face_mm=20.0):
    """A gear file dict for a standard full-depth pair with profile shifts, in mm."""
    def gear(z, x):
        d = m_mm * z
        return {"teeth": z, "outside_diameter": f"{d + 2 * m_mm * (addendum + x)} mm",
                "root_diameter": f"{d - 2 * m_mm * (dedendum - x)} mm",
                "face_width": f"{face_mm} mm", "rim_diameter": f"{0.6 * d} mm",
                "inertia": f"{1e-6 * z**4 * m_mm**4 * 1e-6} kg*m**2",
                "profile_shift": x}
    mesh = {"module": f"{m_mm} mm", "pressure_angle": f"{phi_deg} deg"}
    if a_mm is not None:
        mesh["center_distance"] = f"{a_mm} mm"
    return {"name": "test", "mesh": mesh, "pinion": gear(z1, x1), "gear": gear(z2, x2),
            "material": {"youngs_modulus": "206 GPa", "poisson_ratio": 0.3}}


def inv(a):
    return math.tan(a) - a


def operating_angle(z1, z2, x1, x2, phi):
    """Solve inv(phi_w) = inv(phi) + 2 tan(phi) (x1 + x2) / (z1 + z2) by bisection."""
    target = inv(phi) + 2 * math.tan(phi) * (x1 + x2) / (z1 + z2)
    lo, hi = 1e-6, 1.4
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inv(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


class Harmonic(StiffnessModel):
    """One slot, ``k(tau) = k0 (1 + a cos(2 pi tau))``: constant when a = 0, Mathieu otherwise."""

    pair: GearPair
    k0: jax.Array
    a: jax.Array
    slots: tuple[int, ...] = eqx.field(static=True)

    def __init__(self, pair, k0, a):
        self.pair, self.k0, self.a, self.slots = pair, jnp.asarray(k0), jnp.asarray(a), (0,)

    def pair_stiffness(self, tau):
        tau = jnp.asarray(tau)
        return (self.k0 * (1 + self.a * jnp.cos(2 * jnp.pi * tau)))[..., None]

    def jump_phases(self):
        return (0.0,)
