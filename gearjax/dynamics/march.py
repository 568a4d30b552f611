"""Time marching of the DTE over many mesh cycles with diffrax.

The normalised single-DOF equation (see :mod:`gearjax.dynamics.model`) is integrated in
mesh-phase time from a given state (default: the static deflection at phase 0) with an
adaptive explicit Runge-Kutta method (``Dopri8`` by default) and a PID step-size controller
whose ``jump_ts`` are every known discontinuity over all the cycles (pair entry/exit, friction
reversal at the pitch point, LTCA kinks): the solver steps to each and restarts after it. With
the default ``rtol = 1e-10, atol = 1e-12`` (relative to the static deflection) the marched
steady state matches the periodic solution to about 1e-8 of its peak-to-peak value (tested).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..errors import SolverError, check_count
from .model import (
    DTEModel,
    Operating,
    check_operating,
    equation_coefficients,
    friction_signs,
    law_slot_sums,
)

if TYPE_CHECKING:
    import diffrax


class MarchResult(eqx.Module):
    """A marched DTE trace at ``samples_per_cycle`` samples per mesh cycle (SI units)."""

    time: Array
    phase: Array
    dte: Array
    dte_rate: Array
    num_steps: Array


def _vector_field(model: DTEModel):
    def field(tau, y, args):
        r, mu, zeta, inv_xs, speed, torque = args
        alpha, gamma, forcing = equation_coefficients(
            law_slot_sums(model, tau, speed, torque), r, mu, zeta, inv_xs,
            model.friction_on_elastic_only)
        xi, dxi = y
        return jnp.stack([dxi, alpha * xi + gamma * dxi + forcing])

    return field


def march(model: DTEModel, op: Operating, cycles: int = 60, samples_per_cycle: int = 256,
          initial_state=None, *, rtol: float = 1e-10, atol: float = 1e-12,
          solver: diffrax.AbstractSolver | None = None, max_steps: int = 2_000_000
          ) -> MarchResult:
    """March the DTE for ``cycles`` mesh cycles.

    Args:
        initial_state: ``(delta (m), d delta/dt (m/s))`` at phase 0; default the static
            deflection ``W / sum_j (1 - mu sigma_j beta_j) k_j`` at phase 0, at rest.
        rtol, atol: tolerances of the normalised state (DTE over the static deflection).

    Raises:
        SolverError: the integration failed.
    """
    import diffrax

    check_operating(op, model)
    check_count("cycles", cycles)
    xs = model.static_deflection(op.torque)
    tc = model.pair.mesh_period(op.speed)
    if initial_state is None:
        t = model.slot_terms(jnp.asarray(0.0))
        g = friction_signs(model, t, op.speed, op.torque) * model.pair.beta(t["s"])
        b0 = jnp.sum((1 - op.mu * g) * t["kappa"])
        y0 = jnp.stack([1.0 / b0, 0.0])
    else:
        d0, v0 = (jnp.asarray(x) for x in initial_state)
        y0 = jnp.stack([d0 / xs, v0 * tc / xs])
    jumps = np.array(model.jump_phases())
    jump_ts = np.sort(np.concatenate([k + jumps for k in range(cycles + 1)]))
    jump_ts = jump_ts[(jump_ts > 0) & (jump_ts < cycles)]
    ts = np.arange(cycles * samples_per_cycle + 1) / samples_per_cycle
    args = (model.frequency_ratio(op.speed), op.mu, op.zeta, 1.0 / xs, op.speed, op.torque)
    sol = _solve(model, y0, args, jnp.asarray(ts), jnp.asarray(jump_ts), rtol, atol,
                 solver or diffrax.Dopri8(), max_steps)
    if not bool(sol.result == diffrax.RESULTS.successful):
        raise SolverError(f"time marching failed: {diffrax.RESULTS[sol.result]}")
    ys = sol.ys
    return MarchResult(time=jnp.asarray(ts) * tc, phase=jnp.asarray(ts), dte=ys[:, 0] * xs,
                       dte_rate=ys[:, 1] * xs / tc, num_steps=sol.stats["num_steps"])


@eqx.filter_jit
def _solve(model, y0, args, ts, jump_ts, rtol, atol, solver, max_steps):
    import diffrax

    controller = diffrax.ClipStepSizeController(
        diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.4, icoeff=0.3), jump_ts=jump_ts)
    return diffrax.diffeqsolve(
        diffrax.ODETerm(_vector_field(model)), solver, t0=0.0, t1=ts[-1], dt0=1e-3, y0=y0,
        args=args, saveat=diffrax.SaveAt(ts=ts), stepsize_controller=controller,
        max_steps=max_steps, throw=False)
