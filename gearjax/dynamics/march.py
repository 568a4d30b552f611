"""Time marching of the DTE over many mesh cycles with diffrax.

The normalised single-DOF equation (see :mod:`gearjax.dynamics.model`) is integrated in
mesh-phase time from a given state (default: the static deflection at phase 0) with an
adaptive explicit Runge-Kutta method (``Dopri8`` by default) and a PID step-size controller
whose ``jump_ts`` are every known discontinuity over all the cycles (pair entry/exit, friction
reversal at the pitch point, LTCA kinks): the solver steps to each and restarts after it. Each
mesh cycle is one solve, sampled from its dense output (:func:`cycles_dense`). With
the default ``rtol = 1e-10, atol = 1e-12`` (relative to the static deflection) the marched
steady state matches the periodic solution to about 1e-8 of its peak-to-peak value (tested).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..errors import SolverError, check_count
from ..stored import stored_jit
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
        max_steps: the step budget of the whole march; one cycle may take twice its share, at
            most :data:`MAX_CYCLE_STEPS`.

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
    ts, jump_ts = sample_grid(model.jump_phases(), cycles, samples_per_cycle)
    args = (model.frequency_ratio(op.speed), op.mu, op.zeta, 1.0 / xs, op.speed, op.torque)
    ys, ok, steps = _solve(model, y0, args, cycles, samples_per_cycle, jnp.asarray(jump_ts),
                           rtol, atol, solver or diffrax.Dopri8(), max_steps)
    if not bool(ok):
        raise SolverError(f"time marching failed: a mesh cycle needed more than "
                          f"{steps_per_cycle(max_steps, cycles):,} steps, or a step failed")
    return MarchResult(time=jnp.asarray(ts) * tc, phase=jnp.asarray(ts), dte=ys[:, 0] * xs,
                       dte_rate=ys[:, 1] * xs / tc, num_steps=steps)


def sample_grid(jumps, cycles: int, samples_per_cycle: int):
    """``(ts, jump_ts)``: the output phases ``k / M`` over ``cycles`` mesh cycles and the known
    jump phases (``jumps`` within one cycle) inside ``(0, cycles)``."""
    jumps = np.asarray(jumps, dtype=float)
    jump_ts = np.sort(np.concatenate([k + jumps for k in range(cycles + 1)]))
    jump_ts = jump_ts[(jump_ts > 0) & (jump_ts < cycles)]
    return np.arange(cycles * samples_per_cycle + 1) / samples_per_cycle, jump_ts


def cycles_dense(term, solver, y0, args, cycles: int, samples_per_cycle: int, period, jump_ts,
                 rtol, atol, max_steps: int):
    """Integrate ``cycles`` cycles of length ``period`` (may be traced), one
    ``diffrax.diffeqsolve`` per cycle with a PID controller stepping to every ``jump_ts``,
    each cycle sampled at ``samples_per_cycle`` points from its dense output:
    ``(states (cycles * samples_per_cycle + 1, n), all cycles succeeded, steps)``.

    (``diffrax.SaveAt(ts=...)`` checks its save times at run time, a host callback, because
    they are traced: no compilation cache keeps such a program, so each run compiled it anew.)
    ``max_steps``: the whole march's budget (:func:`steps_per_cycle`). Jittable; ``cycles``,
    ``samples_per_cycle`` and ``max_steps`` static. (The controller is built here, inside the
    caller's program: its norm, a function, has no stable text for the program store's key.)"""
    import diffrax

    controller = step_controller(rtol, atol, jump_ts)
    cycle_steps = steps_per_cycle(max_steps, cycles)
    frac = jnp.arange(1, samples_per_cycle + 1) / samples_per_cycle
    out0 = jnp.zeros((cycles * samples_per_cycle + 1,) + jnp.shape(y0)).at[0].set(y0)

    def one(k, carry):
        y, out, ok, steps = carry
        t0 = k * period
        sol = diffrax.diffeqsolve(term, solver, t0=t0, t1=(k + 1) * period, dt0=None, y0=y,
                                  args=args, saveat=diffrax.SaveAt(t1=True, dense=True),
                                  stepsize_controller=controller, max_steps=cycle_steps,
                                  throw=False)
        end = sol.ys[0]
        ys = jax.vmap(sol.evaluate)(t0 + frac[:-1] * period)
        ys = jnp.concatenate([ys, end[None]])
        k0 = jnp.zeros((), int)
        out = jax.lax.dynamic_update_slice(out, ys, (1 + k * samples_per_cycle,)
                                           + (k0,) * (ys.ndim - 1))
        good = sol.result == diffrax.RESULTS.successful
        return end, out, ok & good, steps + sol.stats["num_steps"]

    _, out, ok, steps = jax.lax.fori_loop(
        0, cycles, one, (y0, out0, jnp.asarray(True), jnp.zeros((), int)))
    return out, ok, steps


def step_controller(rtol, atol, jump_ts, dtmin=None):
    """The marches' step-size controller: PID (``pcoeff`` 0.4, ``icoeff`` 0.3) on ``rtol`` and
    ``atol``, stepping to just before and after every ``jump_ts``; ``dtmin``: the smallest step,
    taken whatever its error estimate (None: none)."""
    import diffrax

    return diffrax.ClipStepSizeController(
        diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.4, icoeff=0.3, dtmin=dtmin),
        jump_ts=jump_ts)


MAX_CYCLE_STEPS = 32_768
"""The most steps one mesh cycle of a march may take: each cycle's dense output holds this many
steps (about 7 MB for the single-DOF state, 44 MB for the six-DOF one). NASA-ART takes about
120 steps a cycle at 3000 rpm and 900 at 300 rpm; a march from rest at a few rpm needs more."""


def steps_per_cycle(max_steps: int, cycles: int) -> int:
    """The per-cycle step limit of a march allowed ``max_steps`` in all: twice the mean, at most
    :data:`MAX_CYCLE_STEPS`."""
    return min(max(1000, -(-2 * max_steps // cycles)), MAX_CYCLE_STEPS)


@stored_jit(label="the time march")
def _solve(model, y0, args, cycles: int, samples_per_cycle: int, jump_ts, rtol, atol, solver,
           max_steps: int):
    import diffrax

    return cycles_dense(diffrax.ODETerm(_vector_field(model)), solver, y0, args, cycles,
                        samples_per_cycle, 1.0, jump_ts, rtol, atol, max_steps)
