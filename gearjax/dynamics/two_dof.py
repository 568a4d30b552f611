"""The two-DOF pinion/gear equations, integrated on their own: a check of the single-DOF form.

    J_1 theta_1'' = T_1 - r_b1 sum_j N_j + mu sum_j sigma_j N_j x_1j
    J_2 theta_2'' = -T_2 + r_b2 sum_j N_j - mu sum_j sigma_j N_j x_2j

with ``T_2 = T_1 r_b2 / r_b1``, ``delta = r_b1 theta_1 - r_b2 theta_2``, ``N_j = k_j delta +
c_j delta'`` and the moment arms ``x_1j = s_j``, ``x_2j = T1T2 - s_j`` (docs/physics.md section 4).
The rigid-body rotation is free, so only marching applies (no periodic shooting); the DTE it
gives must equal the single-DOF solution, which eliminates the angles analytically.
Friction on the whole normal load only (the physical form).
"""

from __future__ import annotations

import jax.numpy as jnp

from ..stored import stored_jit
from .march import MarchResult, SolverError, cycles_dense, sample_grid, steps_per_cycle
from .model import DTEModel, Operating, check_operating, require_coulomb


def two_dof_field(model: DTEModel):
    """Vector field of ``y = (theta_1, omega_1, theta_2, omega_2)`` in physical time (s)."""
    pair = model.pair
    rb1, rb2 = pair.base_radii
    j1, j2 = pair.pinion.inertia, pair.gear.inertia

    def field(t, y, args):
        tc, torque, mu, zeta = args
        terms = model.slot_terms(t / tc)
        k, sigma, s = terms["k"], terms["sigma"], terms["s"]
        c = 2 * zeta * jnp.sqrt(pair.effective_mass / model.mean_stiffness) * k
        th1, w1, th2, w2 = y
        n = k * (rb1 * th1 - rb2 * th2) + c * (rb1 * w1 - rb2 * w2)
        x1, x2 = pair.moment_arms(s)
        dw1 = (torque - rb1 * n.sum() + mu * (sigma * n * x1).sum()) / j1
        dw2 = (-torque * rb2 / rb1 + rb2 * n.sum() - mu * (sigma * n * x2).sum()) / j2
        return jnp.stack([w1, dw1, w2, dw2])

    return field


def march_two_dof(model: DTEModel, op: Operating, cycles: int = 60,
                  samples_per_cycle: int = 256, *, rtol: float = 1e-10,
                  max_steps: int = 2_000_000) -> MarchResult:
    """March the two-DOF equations from the static deflection (on the pinion angle)."""

    check_operating(op, model)
    if model.friction_on_elastic_only or model.has_errors:
        raise ValueError("the two-DOF check covers friction on the whole load, no profile error")
    require_coulomb(model, "the two-DOF check")
    pair = model.pair
    tc = pair.mesh_period(op.speed)
    t0 = model.slot_terms(jnp.asarray(0.0))
    delta0 = pair.transmitted_load(op.torque) / jnp.sum(
        (1 - op.mu * t0["sigma_beta"]) * t0["k"])
    y0 = jnp.stack([delta0 / pair.base_radii[0], 0.0, 0.0, 0.0])
    ts, jump_ts = (x * float(tc) for x in sample_grid(model.jump_phases(), cycles,
                                                        samples_per_cycle))
    scale = float(delta0 / pair.base_radii[0])
    ys, ok, steps = _solve(model, y0, (tc, op.torque, op.mu, op.zeta), cycles,
                           samples_per_cycle, jnp.asarray(jump_ts), rtol,
                           jnp.asarray(rtol * 1e-2 * scale), max_steps)
    if not bool(ok):
        raise SolverError(f"two-DOF marching failed: a mesh cycle needed more than "
                          f"{steps_per_cycle(max_steps, cycles):,} steps, or a step failed")
    rb1, rb2 = pair.base_radii
    dte = rb1 * ys[:, 0] - rb2 * ys[:, 2]
    rate = rb1 * ys[:, 1] - rb2 * ys[:, 3]
    return MarchResult(time=jnp.asarray(ts), phase=jnp.asarray(ts) / tc, dte=dte,
                       dte_rate=rate, num_steps=steps)


@stored_jit(label="the two-DOF time march")
def _solve(model, y0, args, cycles: int, samples_per_cycle: int, jump_ts, rtol, atol,
           max_steps: int):
    import diffrax

    return cycles_dense(diffrax.ODETerm(two_dof_field(model)), diffrax.Dopri8(), y0, args,
                        cycles, samples_per_cycle, args[0], jump_ts, rtol, atol, max_steps)
