"""Time marching of the six-DOF pair in its twelve physical states: a check of the cycle map
(:mod:`gearjax.dynamics.six_dof`), the free-body equations as written, rotations included."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..errors import GearInputError, SolverError
from ..stored import stored_jit
from .march import MarchResult, cycles_dense, sample_grid, steps_per_cycle
from .model import Operating, check_operating, friction_signs
from .six_dof import SixDOFModel


def six_dof_field(model: SixDOFModel):
    """Vector field of the twelve physical states ``(theta_1, theta_2, y_1, y_2, x_1, x_2)``
    and their rates, in seconds: the free-body equations of the module docstring as written,
    rotations included (no reduction to ``delta_t``)."""
    pair, b = model.pair, model.bearings
    rb1, rb2 = pair.base_radii
    j1, j2 = pair.pinion.inertia, pair.gear.inertia
    m1, m2 = b.mass

    def field(t, y, args):
        tc, torque, mu, zeta, speed = args
        terms = model.mesh.slot_terms(t / tc)
        k, s, e, de = terms["k"], terms["s"], terms["e"], terms["de"]
        sigma = friction_signs(model.mesh, terms, speed, torque)  # mu_j sigma_j of the law
        c = 2 * zeta * jnp.sqrt(pair.effective_mass / model.mesh.mean_stiffness) * k
        th1, th2, y1, y2, x1, x2 = y[:6]
        w1, w2, v1, v2, u1, u2 = y[6:]
        delta = rb1 * th1 - rb2 * th2 + y1 - y2
        rate = rb1 * w1 - rb2 * w2 + v1 - v2
        n = k * (delta - e) + c * (rate - de / tc)
        fr = mu * jnp.sum(sigma * n)
        x_1, x_2 = pair.moment_arms(s)
        acc = jnp.stack([
            (torque - rb1 * n.sum() + mu * jnp.sum(sigma * n * x_1)) / j1,
            (-torque * rb2 / rb1 + rb2 * n.sum() - mu * jnp.sum(sigma * n * x_2)) / j2,
            (-n.sum() - b.stiffness_loa[0] * y1 - b.damping_loa[0] * v1) / m1,
            (n.sum() - b.stiffness_loa[1] * y2 - b.damping_loa[1] * v2) / m2,
            (fr - b.stiffness_oloa[0] * x1 - b.damping_oloa[0] * u1) / m1,
            (-fr - b.stiffness_oloa[1] * x2 - b.damping_oloa[1] * u2) / m2,
        ])
        return jnp.concatenate([y[6:], acc])

    return field


def march_6dof(model: SixDOFModel, op: Operating, cycles: int = 80, samples_per_cycle: int = 256,
               *, rtol: float = 1e-10, max_steps: int = 4_000_000) -> tuple[MarchResult, Array]:
    """March the twelve physical states from rest at the static mesh deflection (diffrax
    Dopri8, every stiffness jump and the pitch point a step edge). Returns the DTE record and
    the states at the samples (``(cycles * M + 1, 12)``)."""

    check_operating(op, model.mesh)
    b = model.bearings
    if not np.all(np.isfinite(np.concatenate([np.asarray(b.stiffness_loa),
                                              np.asarray(b.stiffness_oloa)]))):
        raise GearInputError("bearing_stiffness", "inf", "marching needs finite bearing "
                             "stiffnesses (a rigid support has no equation to march)")
    pair = model.pair
    tc = pair.mesh_period(op.speed)
    t0 = model.mesh.slot_terms(jnp.asarray(0.0))
    delta0 = pair.transmitted_load(op.torque) / jnp.sum(t0["k"])
    y0 = jnp.zeros(12).at[0].set(delta0 / pair.base_radii[0])
    ts, jump_ts = (x * float(tc) for x in sample_grid(model.mesh.jump_phases(), cycles,
                                                        samples_per_cycle))
    scale = float(delta0)
    y, ok, steps = _march(model, y0, (tc, op.torque, op.mu, op.zeta, op.speed), cycles,
                          samples_per_cycle, jnp.asarray(jump_ts), rtol,  # (atol an array:
                          # it moves with the load, and one program serves every load)
                          jnp.asarray(rtol * 1e-2 * scale / float(pair.base_radii[0])),
                          max_steps)
    if not bool(ok):
        raise SolverError(f"six-DOF marching failed: a mesh cycle needed more than "
                          f"{steps_per_cycle(max_steps, cycles):,} steps, or a step failed")
    rb1, rb2 = pair.base_radii
    dte = rb1 * y[:, 0] - rb2 * y[:, 1] + y[:, 2] - y[:, 3]
    rate = rb1 * y[:, 6] - rb2 * y[:, 7] + y[:, 8] - y[:, 9]
    return MarchResult(time=jnp.asarray(ts), phase=jnp.asarray(ts) / tc, dte=dte,
                       dte_rate=rate, num_steps=steps), y


@stored_jit(label="the six-DOF time march")
def _march(model, y0, args, cycles: int, samples_per_cycle: int, jump_ts, rtol, atol,
           max_steps: int):
    import diffrax

    return cycles_dense(diffrax.ODETerm(six_dof_field(model)), diffrax.Dopri8(), y0, args,
                        cycles, samples_per_cycle, args[0], jump_ts, rtol, atol, max_steps)


@stored_jit(label="the six-DOF march's histories")
def march_histories(model: SixDOFModel, op: Operating, phase, y) -> dict[str, Array]:
    """The histories of :func:`responses` from marched physical states ``y`` (``(T, 12)``, the
    order of :func:`six_dof_field`) at mesh phases ``phase`` (one compiled program)."""
    from .post import pair_forces

    b = model.bearings
    rb1, rb2 = model.pair.base_radii
    delta = rb1 * y[:, 0] - rb2 * y[:, 1] + y[:, 2] - y[:, 3]
    rate = rb1 * y[:, 6] - rb2 * y[:, 7] + y[:, 8] - y[:, 9]
    forces = pair_forces(model.mesh, op, jnp.mod(jnp.asarray(phase), 1.0), delta, rate)
    k = jnp.concatenate([b.stiffness_loa, b.stiffness_oloa])
    cb = jnp.concatenate([b.damping_loa, b.damping_oloa])
    bearing = -(k * y[:, 2:6] + cb * y[:, 8:12])
    return {"dte_m": delta, "dte_rate_m_per_s": rate, "torsional_te_m": delta - y[:, 2] + y[:, 3],
            "mesh_force_n": forces["normal"].sum(-1),
            "friction_force_n": forces["friction"].sum(-1),
            "pinion_bearing_loa_n": bearing[:, 0], "gear_bearing_loa_n": bearing[:, 1],
            "pinion_bearing_oloa_n": bearing[:, 2], "gear_bearing_oloa_n": bearing[:, 3],
            "normal_load_n": forces["normal"]}
