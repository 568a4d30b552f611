"""An independent reference for the nonlinear mesh: SciPy ``solve_ivp`` with events.

Physical units, equal load sharing in closed form (square-wave stiffness ``k_bar / eps`` per
pair), friction factor ``1 - mu sigma beta`` (drive) and ``1 + mu sigma' beta'`` (back side),
damping only in contact, back-side pairs at ``u' = eps - (mod(tau + phi_b, 1) + j)``. Written
from docs/physics.md alone (it shares only the geometry and ``phi_b`` with gearjax). Used by the
tests and, as the loop a user would write, by ``experiments/benchmarks/bench_nonlinear.py``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from gearjax.dynamics.contact import back_side_phase


def reference_cycles(pair, k_bar, torque, backlash, speed_rpm, mu, zeta, x0_phys, cycles=1,
                     samples_per_cycle=128, rtol=1e-12, mu_of_position=None):
    """SciPy DOP853 over ``cycles`` mesh cycles from ``(delta, delta')`` (m, m/s), every
    contact switch located by solve_ivp events, every known jump a segment end.

    ``mu_of_position``: the coefficient of a pair at ``s - s_P`` (m), times ``mu`` (default 1:
    Coulomb); a back-side pair at its own position ``s'``.

    Returns the samples ``(cycles * M, 2)`` at ``k t_c / M``, the final state, ``t_c``."""
    M = samples_per_cycle
    KBAR, TORQUE = k_bar, torque
    eps = float(pair.contact_ratio)
    u_p = float(pair.pitch_point_roll)
    s_a, p_b = float(pair.s_A), float(pair.base_pitch)
    rb1, rb2 = (float(r) for r in pair.base_radii)
    j1, j2 = float(pair.pinion.inertia), float(pair.gear.inertia)
    t12 = float(pair.line_of_action_length)
    m_e = j1 * j2 / (j2 * rb1**2 + j1 * rb2**2)
    w = TORQUE / rb1
    k_pair = KBAR / eps
    c_pair = 2 * zeta * math.sqrt(m_e / KBAR) * k_pair
    phi_b = back_side_phase(pair)
    tc = 2 * math.pi / (pair.pinion.teeth * speed_rpm * math.pi / 30)

    s_p = s_a + u_p * p_b

    def coefficient(s):
        return mu * (1.0 if mu_of_position is None else mu_of_position(s - s_p))

    def beta(s):
        return (rb1 * s * j2 + rb2 * (t12 - s) * j1) / (j2 * rb1**2 + j1 * rb2**2)

    def rhs(t, y, region):
        tau = t / tc
        d, v = y
        force = 0.0
        if region == "drive":
            for j in (0, 1):
                u = tau % 1.0 + j
                if 0 <= u <= eps:
                    sig = math.copysign(1.0, u_p - u)
                    s = s_a + u * p_b
                    force += (1 - coefficient(s) * sig * beta(s)) * (k_pair * d + c_pair * v)
        elif region == "back":
            for j in (0, 1, 2):
                u = eps - ((tau + phi_b) % 1.0 + j)
                if 0 <= u <= eps:
                    sig = math.copysign(1.0, u_p - u)
                    s = s_a + u * p_b
                    force += (1 + coefficient(s) * sig * beta(s)) * (
                        k_pair * (d + backlash) + c_pair * v)
        return [v, (w - force) / m_e]

    # known jumps: entry/exit (phase 0 and eps-1), pitch point, and their back-side images
    jumps = {0.0, eps % 1.0, u_p % 1.0}
    jumps |= {(eps - phi_b - j) % 1.0 for j in list(jumps)}
    edges = sorted({k + j for k in range(cycles) for j in jumps} | {float(cycles)})
    y = np.array(x0_phys, dtype=float)
    t = 0.0
    def region_of(d):
        return "drive" if d > 0 else ("back" if d < -backlash else "free")

    def surface(offset, direction):
        def event(t, y, *args):
            return y[0] + offset
        event.terminal = True
        event.direction = direction
        return event

    # leaving each region: through delta = 0 or delta = -b, in the direction that leaves it
    exits = {"drive": [(surface(0.0, -1), "free")],
             "free": [(surface(0.0, +1), "drive"), (surface(backlash, -1), "back")],
             "back": [(surface(backlash, +1), "free")]}
    samples_t = np.arange(cycles * M) / M * tc
    out = np.full((samples_t.size, 2), np.nan)
    out[0] = y
    region = region_of(y[0])
    for edge in edges[1:]:
        t_end = edge * tc
        while t < t_end * (1 - 1e-15):
            events = [e for e, _ in exits[region]]
            sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", args=(region,), events=events,
                            rtol=rtol, atol=1e-22, dense_output=True)
            t_new = sol.t[-1]
            keep = (samples_t > t) & (samples_t <= t_new)
            if keep.any():
                out[keep] = sol.sol(samples_t[keep]).T
            y, t = sol.y[:, -1], t_new
            if sol.status == 1:  # an event: continue in the region on the other side
                fired = [i for i, te in enumerate(sol.t_events) if len(te)][0]
                region = exits[region][fired][1]
    return out, y, tc
