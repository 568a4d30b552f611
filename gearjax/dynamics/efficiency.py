"""Mesh friction power loss and mesh efficiency of the periodic steady state.

The friction of pair ``j`` dissipates ``mu mu_j |sigma_j N_j| v_j`` (``mu_j sigma_j`` of the
model's friction law, 1 and ``sgn(s_P - s_j)`` for the Coulomb law), with the sliding velocity
from the nominal kinematics (docs/physics.md section 3)

    v_j = |Omega_1 s_j - Omega_2 (T1T2 - s_j)| = (Omega_1 + Omega_2) |s_j - s_P|,

``Omega_2 = Omega_1 z_1 / z_2``. The mesh power loss is its sum over the pairs, averaged over
one mesh cycle, and the mesh efficiency is ``1 - mean loss / (T_1 Omega_1)``.

Accuracy: the steady state is carried to every Magnus substep edge by the substep maps, from
the periodic state at phase 0; inside a substep the DTE is the cubic Hermite interpolant of
its end values and slopes, and the loss is integrated by two-point Gauss quadrature per
substep. Every jump of the stiffness, the friction direction and the sliding velocity's kink
lie on substep edges, so the quadrature error is ``O(h^4)`` (about 1e-8 relative at the
default grids; tested against an independent SciPy integration of ``sum mu |N| v``).

Under quasi-static loads with equal load sharing this reproduces the loss factor of
ISO/TR 14179-2 (Ohlendorf): ``mean loss = mu T_1 Omega_1 H_V``,
``H_V = pi (u + 1) / (z_1 u) (1 - eps + eps_1^2 + eps_2^2)`` (spur gears), ``eps_1``,
``eps_2`` the parts of the path of contact after and before the pitch point in base pitches.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .. import xnp
from ..stored import stored_jit
from .grid import PhaseGrid
from .model import DTEModel, Operating, friction_signs
from .periodic import (
    CycleCoefficients,
    batch_first,
    grid_rows,
    interval_maps,
    per_point,
    steady_points_last,
)

_GAUSS = (0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6)


class LossCoefficients(eqx.Module):
    """Per-slot terms at the two Gauss points of every substep (shape ``(2, M q, slots)``),
    independent of the operating point: stiffness ``k`` (N/m), profile error ``e`` (m) and its
    rate ``de`` (m per mesh cycle), the position ``s_j`` and the distance ``|s_j - s_P|`` (m)."""

    k: Array
    e: Array
    de: Array
    arm: Array
    s: Array


def loss_coefficients(model: DTEModel, coef: CycleCoefficients) -> LossCoefficients:
    grid = coef.grid
    start, h = grid.start.reshape(-1), grid.h.reshape(-1)
    tau = jnp.stack([start + g * h for g in _GAUSS])
    t = model.slot_terms(tau)
    return LossCoefficients(k=t["k"], e=t["e"], de=t["de"], arm=jnp.abs(t["s"] - model.pair.s_P),
                            s=t["s"])


def sliding_rate(pair, speed):
    """``Omega_1 + Omega_2`` (rad/s): the sliding velocity is this times ``|s - s_P|``."""
    return speed * (1 + pair.pinion.teeth / pair.gear.teeth)


def friction_power(pair, mu, speed, loads, s):
    """Instantaneous friction power ``sum_j mu |N_j| v_j`` (W) of per-slot loads ``N_j`` at
    positions ``s_j`` along the line of action (the slots on the last axis)."""
    return mu * sliding_rate(pair, speed) * xnp.sum(xnp.abs(loads) * xnp.abs(s - pair.s_P), -1)


def _loss_integral(model: DTEModel, op: Operating, h, xe, ve, terms: LossCoefficients):
    """``sum 0.5 h (P(g_1) + P(g_2))`` over substeps of widths ``h`` (``(n, 1...)``, phase),
    ``P`` the friction power (W) at each substep's two Gauss points ``g``, from the normalised
    states ``xe, ve`` (``(xi, dxi/dtau)``, ``(n + 1, *b)``) at the substep edges, for one
    operating point or a batch of shape ``b``; ``terms``: :class:`LossCoefficients` arrays
    ``(2, n, slots)``."""
    nb = xe.ndim - 1

    def mid(x):  # (n, slots) -> (n, 1..., slots), against (n, *b, slots)
        return x.reshape(x.shape[:1] + (1,) * nb + x.shape[1:])

    def col(x):  # a point's scalar -> (*b, 1), against (n, *b, slots)
        return jnp.expand_dims(jnp.asarray(x), -1)

    xs = model.static_deflection(op.torque)
    tc = model.pair.mesh_period(op.speed)
    xa, xb, va, vb = xe[:-1], xe[1:], ve[:-1] * h, ve[1:] * h
    damping = 2 * op.zeta * jnp.sqrt(model.pair.effective_mass / model.mean_stiffness)
    omega_sum = sliding_rate(model.pair, op.speed)
    total = 0.0
    for i, s in enumerate(_GAUSS):
        x = (2 * s**3 - 3 * s**2 + 1) * xa + (s**3 - 2 * s**2 + s) * va \
            + (-2 * s**3 + 3 * s**2) * xb + (s**3 - s**2) * vb
        dx = ((6 * s**2 - 6 * s) * xa + (3 * s**2 - 4 * s + 1) * va
              + (-6 * s**2 + 6 * s) * xb + (3 * s**2 - 2 * s) * vb) / h
        delta, rate = x * xs, dx * xs / tc
        k, arm = mid(terms.k[i]), mid(terms.arm[i])
        if not model.friction.is_constant:  # |mu_j sigma_j| of the law weights each pair
            arm = arm * jnp.abs(per_point(lambda sp, tq, i=i: model.friction.signed(
                model.pair, terms.s[i], terms.k[i], sp, tq), op, 1))
        if not model.has_errors:
            # e_j = 0 and k_j >= 0: sum_j |N_j| arm_j = |delta + c delta'| sum_j k_j arm_j
            moment = jnp.abs(delta + damping * rate) * jnp.sum(k * arm, -1)
        else:
            normal = k * (delta[..., None] - mid(terms.e[i])) + col(damping) * k * (
                rate[..., None] - mid(terms.de[i]) / col(tc))
            moment = jnp.sum(jnp.abs(normal) * arm, -1)
        power = op.mu * moment * omega_sum
        total = total + 0.5 * jnp.sum(h * power, axis=0)
    return total


def steady_state_and_loss(model: DTEModel, op: Operating, coef: CycleCoefficients,
                          loss: LossCoefficients, skip_frictionless: bool = False):
    """The periodic steady state (:func:`~gearjax.dynamics.periodic.steady_state`) and its mean
    mesh friction power loss (W) over one cycle, for one operating point or a batch; jittable
    and differentiable.

    A second scan over the output intervals carries the steady state from phase 0 through
    every substep (its maps formed again from the grid, not held) and integrates the loss on
    the way. With ``skip_frictionless`` that scan is skipped where every point of the batch is
    frictionless (``mu = 0``: the loss is zero; a ``lax.cond``, and under ``vmap`` both
    branches run), for callers that do not differentiate: the skipped loss's derivative with
    respect to ``mu`` would be zero, not the loss's. The sweep skips it (on the paper grid its
    chunk of the fastest speeds at ``mu = 0`` is such a batch)."""
    ss = steady_points_last(model, op, coef)
    m, q = coef.grid.h.shape
    rows = jax.tree_util.tree_map(  # (2, M q, slots) -> (M, 2, q, slots)
        lambda x: jnp.moveaxis(x.reshape((2, m, q) + x.shape[2:]), 1, 0), loss)

    def interval(carry, row):
        start, total = carry
        grid_row, terms = row
        h, steps, _ = interval_maps(model, op, grid_row)

        def substep(state, e):
            x, v = state
            state = (e[0] * x + e[1] * v + e[2], e[3] * x + e[4] * v + e[5])
            return state, state

        end, (xs, vs) = jax.lax.scan(substep, start, steps)
        xe = jnp.concatenate([start[0][None], xs])
        ve = jnp.concatenate([start[1][None], vs])
        return (end, total + _loss_integral(model, op, h, xe, ve, terms)), None

    def loss_scan():
        start = (ss.xi[0], ss.dxi[0])
        (_, total), _ = jax.lax.scan(interval, (start, jnp.zeros_like(ss.xi[0])),
                                     (grid_rows(coef), rows))
        return total

    if not skip_frictionless:
        return batch_first(ss), loss_scan()
    total = jax.lax.cond(jnp.any(op.mu != 0), loss_scan, lambda: jnp.zeros_like(ss.xi[0]))
    return batch_first(ss), total


def efficiency(model: DTEModel, op: Operating, loss_w) -> Array:
    """``1 - loss / (T_1 Omega_1)``."""
    return 1.0 - loss_w / (op.torque * op.speed)


def iso_loss_factor(pair) -> float:
    """ISO/TR 14179-2 tooth loss factor ``H_V`` of a spur pair (Ohlendorf's expression)."""
    u = pair.gear.teeth / pair.pinion.teeth
    pb = float(pair.base_pitch)
    eps1 = (float(pair.s_D) - float(pair.s_P)) / pb
    eps2 = (float(pair.s_P) - float(pair.s_A)) / pb
    eps = float(pair.contact_ratio)
    return math.pi * (u + 1) / (pair.pinion.teeth * u) * (1 - eps + eps1**2 + eps2**2)


_loss_jit = stored_jit(loss_coefficients, label="the friction loss coefficients")


@stored_jit(label="the mesh power loss")
def _solve_loss(model, op, coef, loss):
    return steady_state_and_loss(model, op, coef, loss)[1]


def mesh_power_loss(model: DTEModel, op: Operating, samples_per_cycle: int = 256,
                    substeps: int | None = None, grid: PhaseGrid | None = None
                    ) -> tuple[float, float]:
    """``(mean mesh friction power loss (W), mesh efficiency)`` of the linear periodic steady
    state at one operating point (the module docstring gives the method and its accuracy);
    ``grid``: the phase grid a caller already built for this point."""
    from .periodic import coefficients_jit
    from .substeps import make_grid

    if grid is None:
        grid = make_grid(model, op.speed, samples_per_cycle, substeps, op.mu, op.zeta)
    coef = coefficients_jit(model, grid)
    power = float(_solve_loss(model, op, coef, _loss_jit(model, coef)))
    return power, float(efficiency(model, op, power))


def sampled_power_loss(model: DTEModel, op: Operating, tau, drive, back=None,
                       back_tau=None) -> float:
    """Mean of ``sum mu |N_j| v_j`` over equally spaced samples of whole periods (W): the
    rectangle rule, for responses known only at samples (the nonlinear mesh). For continuous
    loads (LTCA stiffness) it agrees with :func:`mesh_power_loss` to about 2e-6 at 256 samples
    per cycle (NASA-ART, 3000 rpm); where loads jump (ideal stiffness) the error is of the
    order of one sample interval's share of the loss.

    ``drive``: per-slot drive-side loads at phases ``tau``; ``back``: back-side loads at the
    mirrored phases ``back_tau``. A friction law's ``mu_j`` is taken at each pair's position
    (on the back side as in :meth:`~gearjax.dynamics.contact.NonlinearModel.slot_data`).
    """
    xp = xnp.eager_namespace(model, op, tau, drive, back, back_tau)  # NumPy when concrete

    def power(loads, phases):
        t = model.slot_terms(xp.asarray(phases))  # (NumPy for concrete phases)
        scale = xp.abs(xp.asarray(friction_signs(model, t, op.speed, op.torque)))  # Coulomb: 1
        return friction_power(model.pair, xp.asarray(op.mu), xp.asarray(op.speed),
                              scale * xp.asarray(loads), t["s"])

    total = power(drive, tau)
    if back is not None:
        total = total + power(back, back_tau)
    return float(xp.mean(total))
