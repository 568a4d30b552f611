"""Time marching of the nonlinear mesh with diffrax, every contact switch located by events.

The normalised equation of :mod:`~gearjax.dynamics.contact` is integrated in mesh-phase time
with ``Dopri8`` and a PID controller whose ``jump_ts`` are every known discontinuity (pair
entry/exit and friction reversal, drive and back side, over all cycles). The contact region
is an argument of the vector field; a :class:`diffrax.Event` on the least of the switching
functions, with a Newton root finder on the dense output, stops the solve where the state
leaves the region.
The loop restarts there with the new region, so no switch is stepped across; it also restarts
at every whole mesh cycle, and each segment's samples at the output phases come from its dense
output (so the program holds no host callback and the compilation cache keeps it). Batches of
operating points go through ``jax.vmap`` of the whole loop (every member runs as many segments
as the one with most switches).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..stored import stored_jit
from .contact import NonlinearModel, Params, params, region_coefficients, sides, switches
from .march import MarchResult, SolverError, sample_grid, step_controller
from .model import Operating, check_operating


def _ALL(n):  # every slot's switch stays continuous in time (no activity mask)
    return jnp.ones(n, dtype=bool)


def _field(model: NonlinearModel):
    n = model.n_slots
    elastic = model.linear.friction_on_elastic_only

    def field(tau, y, args):
        p, side = args
        data = model.slot_data(tau, p.speed, p.torque)
        a, g, f = region_coefficients(data, side[:n], side[n], p, elastic)
        return jnp.stack([y[1], a * y[0] + g * y[1] + f])

    return field


def _events(model: NonlinearModel):
    """One event: the least of the switching functions, each signed > 0 inside the region,
    crosses zero downwards where the state first leaves it. (One scalar condition, not one per
    switch: Newton's root find then solves a 1 x 1 system, where n + 1 conditions made it a
    least-squares one, a LAPACK QR that ``jax.export`` cannot keep.)"""
    import diffrax
    import optimistix as optx  # here, not at the top: 0.15 s of import a periodic run skips

    n = model.n_slots

    def cond(t, y, args, **kwargs):
        p, side = args
        g, _ = switches(model.slot_data(t, p.speed, p.torque), y[0], y[1], p, _ALL(n))
        return jnp.min(jnp.where(side > 0.5, g, -g))  # > 0 inside the region

    return diffrax.Event(cond, root_finder=optx.Newton(rtol=1e-13, atol=ROOT_ATOL),
                         direction=False)


ROOT_ATOL = 1e-10
"""The event root find stops where its last step in phase is below ``ROOT_ATOL + 1e-13 t``
(mesh cycles) and the switching function below ``ROOT_ATOL`` (static deflections), so the
switch is placed to about the square of that step (Newton). The round-off of a switching
function read from the dense output grows with the step's state: at 35-100 static deflections
(contact loss near resonance, from a state off the orbit) it was above 1e-13, the test could
never pass, and the march failed."""


FAILURES = (
    "more segments (contact switches) than the march allows",
    "a mesh cycle needs more than {steps} steps at rtol {rtol} (a low speed: many natural "
    "periods per mesh cycle)",
    "the root find of a contact switch did not converge",
    "a segment made no progress in time",
    "the integration failed (non-finite values or a step-size limit)",
)
"""Why a march failed, by the index :func:`march_segments` returns: 1-4 a segment's failure;
0 where no segment failed (a march that failed then ran out of segments)."""


DT_MIN = 1e-12
"""The smallest step (mesh cycles) of the event march; a step this short is taken as it is."""

MAX_STEPS = 16_384
"""Steps a segment (at most one mesh cycle) may take: its dense output holds this many."""


def march_segments(model: NonlinearModel, p: Params, y0, ts, jump_ts, *, window: int,
                   rtol=1e-10, atol=1e-12, max_segments=100_000, max_steps=MAX_STEPS):
    """March from ``y0`` at ``ts[0]`` to ``ts[-1]``; returns (samples at ``ts``, segments, ok,
    why a segment failed: an index of :data:`FAILURES`, 0 where none did).

    Each segment ends at a switch or at the next whole mesh cycle, whichever comes first, and
    is sampled from its dense output; ``window``: the most of ``ts`` in any interval
    ``(t, t + 1]`` (``samples_per_cycle + 1`` on :func:`time_grid`'s). (Saving at ``ts``
    through ``diffrax.SaveAt(ts=...)`` from a traced segment start would put a host callback,
    diffrax's check of the save times, in the program, which no compilation cache keeps.)
    ``max_steps``: per segment, so at most a mesh cycle. Jittable and vmappable over ``p`` and
    ``y0``.
    """
    import diffrax

    term = diffrax.ODETerm(_field(model))
    event = _events(model)
    # dtmin: a step of 1e-12 of a cycle is taken whatever its error estimate, so a jump of the
    # field a round-off away from its declared phase cannot shrink the steps without end (at
    # low speeds, quasi-static, the pitch point declared 2.6e-15 early did, until the jump
    # phases were declared unrounded: NonlinearModel.jump_phases); normal steps are far
    # larger, and their results are unchanged
    controller = step_controller(rtol, atol, jump_ts, dtmin=DT_MIN)
    t_end = ts[-1]
    out0 = jnp.full(ts.shape + (2,), jnp.nan).at[0].set(y0)
    last = max(ts.shape[0] - window, 0)

    def side_of(t, y):
        g, dg = switches(model.slot_data(t, p.speed, p.torque), y[0], y[1], p,
                         _ALL(model.n_slots))
        return sides(g, dg)

    def body(carry):
        t, y, out, k, ok, _ = carry
        side = side_of(t, y)
        sol = diffrax.diffeqsolve(term, diffrax.Dopri8(), t0=t,
                                  t1=jnp.minimum(jnp.floor(t) + 1.0, t_end), dt0=None, y0=y,
                                  args=(p, side), saveat=diffrax.SaveAt(t1=True, dense=True),
                                  stepsize_controller=controller, event=event,
                                  max_steps=max_steps, throw=False)
        t_new, y_new = sol.ts[0], sol.ys[0]
        good = (sol.result == diffrax.RESULTS.successful) | (
            sol.result == diffrax.RESULTS.event_occurred)
        # the samples in (t, t_new]: inside the window from the first sample after t
        j0 = jnp.minimum(jnp.searchsorted(ts, t, side="right"), last).astype(int)
        zero = jnp.zeros_like(j0)
        tw = jax.lax.dynamic_slice(ts, (j0,), (window,))
        yw = jax.vmap(lambda s: sol.evaluate(jnp.clip(s, t, t_new)))(tw)
        valid = (tw > t) & (tw <= t_new) & jnp.all(jnp.isfinite(yw), -1)
        old = jax.lax.dynamic_slice(out, (j0, zero), (window, 2))
        out = jax.lax.dynamic_update_slice(out, jnp.where(valid[:, None], yw, old), (j0, zero))
        R = diffrax.RESULTS
        why = jnp.select([good & (t_new > t), sol.result == R.max_steps_reached,
                          sol.result == R.nonlinear_max_steps_reached, good], [0, 1, 2, 3], 4)
        return t_new, y_new, out, k + 1, ok & good & (t_new > t), why

    def cond(carry):
        t, _, _, k, ok, _ = carry
        return (t < t_end) & (k < max_segments) & ok

    t, y, out, k, ok, why = jax.lax.while_loop(
        cond, body, (ts[0], y0, out0, jnp.asarray(0), jnp.asarray(True), jnp.asarray(0)))
    return out, k, ok & (t >= t_end), why


_march_jit = stored_jit(march_segments, label="the nonlinear mesh's event march")


def march_nonlinear(model: NonlinearModel, op: Operating, cycles: int = 60,
                    samples_per_cycle: int = 256, initial_state=None, *, rtol: float = 1e-10,
                    atol: float = 1e-12) -> MarchResult:
    """March the nonlinear mesh for ``cycles`` mesh cycles (SI results).

    Args:
        initial_state: ``(delta (m), d delta/dt (m/s))`` at phase 0; default the static
            deflection at phase 0, at rest.

    Raises:
        SolverError: an integration segment failed.
    """
    lin = model.linear
    check_operating(op, lin)
    xs = lin.static_deflection(op.torque)
    tc = lin.pair.mesh_period(op.speed)
    if initial_state is None:
        t = lin.slot_terms(jnp.asarray(0.0))
        y0 = jnp.stack([1.0 / jnp.sum((1 - op.mu * t["sigma_beta"]) * t["kappa"]), 0.0])
    else:
        d0, v0 = (jnp.asarray(x, dtype=float) for x in initial_state)
        y0 = jnp.stack([d0 / xs, v0 * tc / xs])
    ts, jump_ts = time_grid(model, cycles, samples_per_cycle)
    out, segments, ok, why = _march_jit(model, params(model, op), y0, jnp.asarray(ts),
                                        jnp.asarray(jump_ts), window=samples_per_cycle + 1,
                                        rtol=rtol, atol=atol)
    if not bool(ok):
        reason = FAILURES[int(why)].format(steps=f"{MAX_STEPS:,}", rtol=f"{rtol:g}")
        raise SolverError(f"nonlinear time marching failed after {int(segments)} segments: "
                          f"{reason}")
    return MarchResult(time=jnp.asarray(ts) * tc, phase=jnp.asarray(ts), dte=out[:, 0] * xs,
                       dte_rate=out[:, 1] * xs / tc, num_steps=segments)


def time_grid(model: NonlinearModel, cycles: int, samples_per_cycle: int):
    """Output phases and the known jump phases inside ``(0, cycles)`` (drive and back side)."""
    return sample_grid(model.jump_phases(), cycles, samples_per_cycle)


@eqx.filter_jit
def _batch(model, p, y0, ts, jump_ts, window: int, rtol, atol):
    return jax.vmap(lambda q, y: march_segments(model, q, y, ts, jump_ts, window=window,
                                                rtol=rtol, atol=atol))(p, y0)


def march_nonlinear_batch(model: NonlinearModel, op: Operating, cycles: int = 60,
                          samples_per_cycle: int = 256, initial_state=None, *,
                          rtol: float = 1e-10, atol: float = 1e-12, devices=None):
    """:func:`march_nonlinear` for a batch of operating points in one compiled, vmapped solve.

    ``op`` holds 1-D arrays (one entry per point: speed, torque, mu, zeta); the batch is
    sharded across ``devices`` (default all JAX devices) as in :func:`gearjax.sweep.sweep`.
    ``initial_state``: ``(delta, d delta/dt)`` arrays per point, default the static deflection.

    Returns ``(phase (T,), dte (N, T) m, dte_rate (N, T) m/s, ok (N,))``; a point whose
    integration failed has ``ok = False`` and NaN samples.
    """
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    lin = model.linear
    check_operating(op, lin)
    speed, torque, mu, zeta = (jnp.atleast_1d(jnp.asarray(x, dtype=float))
                               for x in (op.speed, op.torque, op.mu, op.zeta))
    n = max(a.size for a in (speed, torque, mu, zeta))
    speed, torque, mu, zeta = (jnp.broadcast_to(a, (n,)) for a in (speed, torque, mu, zeta))
    ops = Operating(speed, torque, mu, zeta)
    xs = lin.static_deflection(torque)
    tc = lin.pair.mesh_period(speed)
    if initial_state is None:
        t = lin.slot_terms(jnp.asarray(0.0))
        xi0 = 1.0 / jnp.sum((1 - mu[:, None] * t["sigma_beta"]) * t["kappa"], -1)
        y0 = jnp.stack([xi0, jnp.zeros(n)], -1)
    else:
        d0, v0 = (jnp.broadcast_to(jnp.asarray(x, dtype=float), (n,)) for x in initial_state)
        y0 = jnp.stack([d0 / xs, v0 * tc / xs], -1)
    devices = list(devices or jax.devices())
    pad = (-n) % len(devices)
    sharding = NamedSharding(Mesh(np.array(devices), ("points",)), PartitionSpec("points"))

    def shard(a):
        a = jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)]) if pad else a
        return jax.device_put(a, sharding)

    p = jax.tree_util.tree_map(shard, params(model, ops))
    ts, jump_ts = time_grid(model, cycles, samples_per_cycle)
    out, _, ok, _ = _batch(model, p, shard(y0), jnp.asarray(ts), jnp.asarray(jump_ts),
                        samples_per_cycle + 1, rtol, atol)
    out, ok = out[:n], ok[:n]
    dte = jnp.where(ok[:, None], out[..., 0] * xs[:, None], jnp.nan)
    rate = jnp.where(ok[:, None], out[..., 1] * (xs / tc)[:, None], jnp.nan)
    return jnp.asarray(ts), dte, rate, ok
