"""Shared test helpers: writing gear files of arbitrary design."""

from __future__ import annotations

import math
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.interpolate import CubicSpline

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


def _reference_setup(pair, u_k, speed, zeta):
    """What the SciPy references share: the pair stiffness spline over its roll, the contact
    ratio, radii, inertias, path positions, the damping ratio ``c_j / k_j`` and the period."""
    u_knots, k_knots = u_k
    spline = CubicSpline(u_knots, k_knots, bc_type="not-a-knot")
    eps = u_knots[-1]
    f = float
    rb1, rb2 = f(pair.base_radii[0]), f(pair.base_radii[1])
    j1, j2 = f(pair.pinion.inertia), f(pair.gear.inertia)
    s_a, pb, t1t2 = f(pair.s_A), f(pair.base_pitch), f(pair.line_of_action_length)
    u_p = f(pair.pitch_point_roll)
    kbar = quad(spline, 0, eps, limit=200, epsabs=0, epsrel=1e-13)[0]
    me = j1 * j2 / (j2 * rb1**2 + j1 * rb2**2)
    c_ratio = 2 * zeta * math.sqrt(me / kbar)
    tc = 2 * math.pi / (pair.pinion.teeth * speed)
    return spline, eps, rb1, rb2, j1, j2, s_a, pb, t1t2, u_p, c_ratio, tc


def two_dof_reference(pair, u_k, speed, torque, mu, zeta, cycles, samples, with_loss=False):
    """Independent 2-DOF pinion/gear integration (SciPy DOP853, piecewise between jumps).

    Returns the DTE of the last cycle at ``samples`` phases; ``with_loss``: also the mean
    friction power ``sum mu |N_j| |Omega_1 s_j - Omega_2 (T1T2 - s_j)|`` over the last cycle,
    integrated as a fifth state.
    """
    (spline, eps, rb1, rb2, j1, j2, s_a, pb, t1t2, u_p, c_ratio,
     tc) = _reference_setup(pair, u_k, speed, zeta)
    t1 = torque
    t2 = torque * rb2 / rb1

    omega2 = speed * pair.pinion.teeth / pair.gear.teeth

    def rhs(t, y):
        th1, w1, th2, w2 = y[:4]
        tau = (t / tc) % 1.0
        d, dd = rb1 * th1 - rb2 * th2, rb1 * w1 - rb2 * w2
        m1, m2 = t1, -t2
        power = 0.0
        for j in (0, 1, 2):
            u = tau + j
            if u > eps:
                continue
            k = float(spline(u))
            n = k * d + c_ratio * k * dd
            s = s_a + u * pb
            sig = math.copysign(1.0, u_p - u)
            m1 += -rb1 * n + mu * sig * n * s
            m2 += rb2 * n - mu * sig * n * (t1t2 - s)
            power += mu * abs(n) * abs(speed * s - omega2 * (t1t2 - s))
        return [w1, m1 / j1, w2, m2 / j2, power]

    jumps = sorted({0.0, eps % 1.0, u_p % 1.0, 1.0})
    y = np.zeros(5)
    # start from the static deflection at phase 0 (all of it on the pinion angle)
    k0 = [float(spline(j)) for j in (0, 1, 2) if j <= eps]
    y[0] = torque / rb1 / sum(k0) / rb1
    out = []
    energy = 0.0
    for c in range(cycles):
        if c == cycles - 1:
            energy = y[4]
        for a, b in zip(jumps[:-1], jumps[1:], strict=True):
            grid = np.arange(samples) / samples
            # the samples in [a, b) and the interval's end, whose state starts the next one
            ts = np.append((c + grid[(grid >= a) & (grid < b)]) * tc, (c + b) * tc)
            sol = solve_ivp(rhs, ((c + a) * tc, (c + b) * tc), y, method="DOP853", rtol=1e-12,
                            atol=1e-16, t_eval=ts)
            y = sol.y[:, -1]
            if c == cycles - 1:
                out.append((rb1 * sol.y[0] - rb2 * sol.y[2])[:-1])
    dte = np.concatenate(out)
    return (dte, (y[4] - energy) / tc) if with_loss else dte


def six_dof_reference(pair, u_k, bearings, speed, torque, mu, zeta, cycles, samples):
    """Independent six-DOF integration (SciPy DOP853 on the twelve physical states, piecewise
    between jumps), written from docs/physics.md section 7.

    ``bearings``: dict of per-gear lists ``m``, ``ky``, ``kx``, ``cy``, ``cx`` (SI). Returns the
    last cycle at ``samples`` phases: DTE ``delta``, the pinion's LOA and OLOA bearing forces
    and the friction force ``mu sum sigma_j N_j``.
    """
    (spline, eps, rb1, rb2, j1, j2, s_a, pb, t1t2, u_p, c_ratio,
     tc) = _reference_setup(pair, u_k, speed, zeta)
    t2 = torque * rb2 / rb1
    m, ky, kx, cy, cx = (bearings[key] for key in ("m", "ky", "kx", "cy", "cx"))

    def mesh(t, y):
        tau = (t / tc) % 1.0
        d = rb1 * y[0] - rb2 * y[1] + y[2] - y[3]
        dd = rb1 * y[6] - rb2 * y[7] + y[8] - y[9]
        total = friction = m1 = m2 = 0.0
        for j in (0, 1, 2):
            u = tau + j
            if u > eps:
                continue
            k = float(spline(u))
            n = k * d + c_ratio * k * dd
            s = s_a + u * pb
            sig = math.copysign(1.0, u_p - u)
            total += n
            friction += mu * sig * n
            m1 += mu * sig * n * s
            m2 += mu * sig * n * (t1t2 - s)
        return total, friction, m1, m2

    def rhs(t, y):
        total, friction, m1, m2 = mesh(t, y)
        acc = [(torque - rb1 * total + m1) / j1, (-t2 + rb2 * total - m2) / j2,
               (-total - ky[0] * y[2] - cy[0] * y[8]) / m[0],
               (total - ky[1] * y[3] - cy[1] * y[9]) / m[1],
               (friction - kx[0] * y[4] - cx[0] * y[10]) / m[0],
               (-friction - kx[1] * y[5] - cx[1] * y[11]) / m[1]]
        return list(y[6:]) + acc

    jumps = sorted({0.0, eps % 1.0, u_p % 1.0, 1.0})
    y = np.zeros(12)
    k0 = [float(spline(j)) for j in (0, 1, 2) if j <= eps]
    y[0] = torque / rb1 / sum(k0) / rb1
    out = []
    for c in range(cycles):
        for a, b in zip(jumps[:-1], jumps[1:], strict=True):
            grid = np.arange(samples) / samples
            ts = (c + grid[(grid >= a) & (grid < b)]) * tc
            sol = solve_ivp(rhs, ((c + a) * tc, (c + b) * tc), y, method="DOP853", rtol=1e-11,
                            atol=1e-18, t_eval=ts, dense_output=True)
            y = sol.sol((c + b) * tc)
            if c == cycles - 1:
                for t, state in zip(sol.t, sol.y.T, strict=True):
                    _, friction, _, _ = mesh(t, state)
                    out.append([rb1 * state[0] - rb2 * state[1] + state[2] - state[3],
                                -(ky[0] * state[2] + cy[0] * state[8]),
                                -(kx[0] * state[4] + cx[0] * state[10]), friction])
    return np.asarray(out).T


def two_dof_reference_with_errors(pair, u_k, speed, torque, mu, zeta, cycles, samples,
                                  pair_error, common_error):
    """:func:`two_dof_reference` with tooth errors: the pair that entered at cycle ``n``
    carries ``pair_error(n)`` (m) and every pair ``common_error(t) -> (e, de/dt)`` (m, m/s),
    as ``N_j = k_j (d - e_j) + c_j (d' - e_j')``. Returns the DTE at ``samples`` phases of
    every cycle, shape ``(cycles, samples)``."""
    (spline, eps, rb1, rb2, j1, j2, s_a, pb, t1t2, u_p, c_ratio,
     tc) = _reference_setup(pair, u_k, speed, zeta)
    t2 = torque * rb2 / rb1

    def rhs(t, y, c):
        th1, w1, th2, w2 = y
        tau = t / tc - c
        d, dd = rb1 * th1 - rb2 * th2, rb1 * w1 - rb2 * w2
        e0, de0 = common_error(t)
        m1, m2 = torque, -t2
        for j in (0, 1, 2):
            u = tau + j
            if u > eps:
                continue
            k = float(spline(u))
            n = k * (d - e0 - pair_error(c - j)) + c_ratio * k * (dd - de0)
            s = s_a + u * pb
            sig = math.copysign(1.0, u_p - u)
            m1 += -rb1 * n + mu * sig * n * s
            m2 += rb2 * n - mu * sig * n * (t1t2 - s)
        return [w1, m1 / j1, w2, m2 / j2]

    jumps = sorted({0.0, eps % 1.0, u_p % 1.0, 1.0})
    y = np.zeros(4)
    y[0] = torque / rb1 / sum(float(spline(j)) for j in (0, 1, 2) if j <= eps) / rb1
    out = np.zeros((cycles, samples))
    grid = np.arange(samples) / samples
    for c in range(cycles):
        for a, b in zip(jumps[:-1], jumps[1:], strict=True):
            pick = (grid >= a) & (grid < b)
            sol = solve_ivp(rhs, ((c + a) * tc, (c + b) * tc), y, method="DOP853", rtol=1e-11,
                            atol=1e-16, t_eval=np.append((c + grid[pick]) * tc, (c + b) * tc),
                            args=(c,))
            out[c, pick] = (rb1 * sol.y[0] - rb2 * sol.y[2])[:-1]
            y = sol.y[:, -1]
    return out
