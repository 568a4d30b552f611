"""ISO 6336-1 (method B) single stiffness ``c'`` and mesh stiffness ``c_gamma_alpha``.

``q' = C1 + C2/zn1 + C3/zn2 + C4 x1 + C5 x1/zn1 + C6 x2 + C7 x2/zn2 + C8 x1^2 + C9 x2^2``
(mm um / N), ``c'_th = 1/q'``, ``c' = c'_th C_M C_R C_B cos(beta)`` with ``C_M = 0.8``,
``C_R = 1`` (solid gear blanks), ``C_B = [1 + 0.5 (1.2 - h_fP/m)] [1 - 0.02 (20 deg - alpha_P)]``
averaged over the two gears, and ``c_gamma_alpha = c' (0.75 eps_alpha + 0.25)`` (times 0.9 when
``eps_alpha < 1.2``). The load correction for ``F_t/b < 100 N/mm`` is not applied. The profile
shifts ``x`` and the basic-rack dedendum ``h_fP`` follow from the tooth thickness and root
diameter. Values per unit face width are in N/(mm um); the functions return N/m for the face
width ``min(b1, b2)``.
"""

from __future__ import annotations

import math

from ..geometry import GearPair

_C = (0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182)


def profile_shift(pair: GearPair, which: int) -> float:
    """``x = (s/m - pi/2) / (2 tan(alpha))`` from the reference tooth thickness ``s``."""
    g = (pair.pinion, pair.gear)[which]
    m, alpha = float(pair.module), float(pair.pressure_angle)
    return (float(g.tooth_thickness) / m - math.pi / 2) / (2 * math.tan(alpha))


def iso6336_stiffness(pair: GearPair) -> dict[str, float]:
    """ISO 6336-1 stiffnesses of a spur pair: per face width and for the pair's face width."""
    z1, z2 = pair.pinion.teeth, pair.gear.teeth
    x1, x2 = profile_shift(pair, 0), profile_shift(pair, 1)
    c = _C
    q = (c[0] + c[1] / z1 + c[2] / z2 + c[3] * x1 + c[4] * x1 / z1 + c[5] * x2 + c[6] * x2 / z2
         + c[7] * x1**2 + c[8] * x2**2)
    c_th = 1.0 / q
    m = float(pair.module)
    alpha_deg = math.degrees(float(pair.pressure_angle))
    cbs = []
    for i, g in enumerate((pair.pinion, pair.gear)):
        d = m * (z1, z2)[i]
        h_fp = (d - float(g.root_diameter)) / (2 * m) + (x1, x2)[i]
        cbs.append((1 + 0.5 * (1.2 - h_fp)) * (1 - 0.02 * (20 - alpha_deg)))
    c_b = 0.5 * (cbs[0] + cbs[1])
    c_single = c_th * 0.8 * 1.0 * c_b
    eps = float(pair.contact_ratio)
    c_gamma = c_single * (0.75 * eps + 0.25) * (0.9 if eps < 1.2 else 1.0)
    b_mm = 1e3 * min(float(pair.pinion.face_width), float(pair.gear.face_width))
    to_n_per_m = b_mm * 1e6  # N/(mm um) * mm -> N/um -> N/m
    return {
        "q_prime_mm_um_per_n": q,
        "c_th_n_per_mm_um": c_th,
        "c_b": c_b,
        "c_single_n_per_mm_um": c_single,
        "c_gamma_alpha_n_per_mm_um": c_gamma,
        "c_single_n_per_m": c_single * to_n_per_m,
        "c_gamma_alpha_n_per_m": c_gamma * to_n_per_m,
    }
