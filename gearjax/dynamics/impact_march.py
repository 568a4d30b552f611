"""Time marching of the nonlinear mesh with diffrax, every contact switch located by events.

The normalised equation of :mod:`~gearjax.dynamics.contact` is integrated in mesh-phase time
with ``Dopri8`` and a PID controller whose ``jump_ts`` are every known discontinuity (pair
entry/exit and friction reversal, drive and back side, over all cycles). The contact region
is an argument of the vector field; a :class:`diffrax.Event` per switching function, with a
Newton root finder on the dense output, stops the solve where the state leaves the region.
The loop restarts there with the new region, so no switch is stepped across. Samples at the
output phases are merged from the segments. Batches of operating points go through
``jax.vmap`` of the whole loop (every member runs as many segments as the one with most
switches).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .contact import NonlinearModel, Params, params, region_coefficients, sides, switches
from .march import MarchResult, SolverError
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
    import diffrax
    import optimistix as optx  # here, not at the top: 0.15 s of import a periodic run skips

    n = model.n_slots

    def make(i):
        def cond(t, y, args, **kwargs):
            p, side = args
            g, _ = switches(model.slot_data(t, p.speed, p.torque), y[0], y[1], p, _ALL(n))
            return jnp.where(side[i] > 0.5, g[i], -g[i])  # > 0 inside the region

        return cond

    conds = tuple(make(i) for i in range(n + 1))
    return diffrax.Event(conds, root_finder=optx.Newton(rtol=1e-13, atol=1e-13),
                         direction=tuple(False for _ in conds))


def march_segments(model: NonlinearModel, p: Params, y0, ts, jump_ts, *, rtol=1e-10,
                   atol=1e-12, max_segments=100_000, max_steps=100_000):
    """March from ``y0`` at ``ts[0]`` to ``ts[-1]``; returns (samples at ``ts``, segments, ok).

    Jittable and vmappable over ``p`` and ``y0``.
    """
    import diffrax

    term = diffrax.ODETerm(_field(model))
    event = _events(model)
    controller = diffrax.ClipStepSizeController(
        diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.4, icoeff=0.3), jump_ts=jump_ts)
    t_end = ts[-1]
    out0 = jnp.full(ts.shape + (2,), jnp.nan).at[0].set(y0)

    def side_of(t, y):
        g, dg = switches(model.slot_data(t, p.speed, p.torque), y[0], y[1], p,
                         _ALL(model.n_slots))
        return sides(g, dg)

    def body(carry):
        t, y, out, k, ok = carry
        side = side_of(t, y)
        saveat = diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=jnp.clip(ts, t, t_end)),
                                      diffrax.SubSaveAt(t1=True)])
        sol = diffrax.diffeqsolve(term, diffrax.Dopri8(), t0=t, t1=t_end, dt0=None, y0=y,
                                  args=(p, side), saveat=saveat, stepsize_controller=controller,
                                  event=event, max_steps=max_steps, throw=False)
        t_new = sol.ts[1][0]
        y_new = sol.ys[1][0]
        good = (sol.result == diffrax.RESULTS.successful) | (
            sol.result == diffrax.RESULTS.event_occurred)
        valid = (ts >= t) & (ts <= t_new) & jnp.all(jnp.isfinite(sol.ys[0]), -1)
        out = jnp.where(valid[:, None], sol.ys[0], out)
        return t_new, y_new, out, k + 1, ok & good & (t_new > t)

    def cond(carry):
        t, _, _, k, ok = carry
        return (t < t_end) & (k < max_segments) & ok

    t, y, out, k, ok = jax.lax.while_loop(
        cond, body, (ts[0], y0, out0, jnp.asarray(0), jnp.asarray(True)))
    return out, k, ok & (t >= t_end)


_march_jit = eqx.filter_jit(march_segments)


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
    out, segments, ok = _march_jit(model, params(model, op), y0, jnp.asarray(ts),
                                   jnp.asarray(jump_ts), rtol=rtol, atol=atol)
    if not bool(ok):
        raise SolverError(f"nonlinear time marching failed after {int(segments)} segments")
    return MarchResult(time=jnp.asarray(ts) * tc, phase=jnp.asarray(ts), dte=out[:, 0] * xs,
                       dte_rate=out[:, 1] * xs / tc, num_steps=segments)


def time_grid(model: NonlinearModel, cycles: int, samples_per_cycle: int):
    """Output phases and the known jump phases inside ``(0, cycles)``."""
    jumps = np.array(model.jump_phases())
    jump_ts = np.sort(np.concatenate([k + jumps for k in range(cycles + 1)]))
    jump_ts = jump_ts[(jump_ts > 0) & (jump_ts < cycles)]
    ts = np.arange(cycles * samples_per_cycle + 1) / samples_per_cycle
    return ts, jump_ts


@eqx.filter_jit
def _batch(model, p, y0, ts, jump_ts, rtol, atol):
    return jax.vmap(lambda q, y: march_segments(model, q, y, ts, jump_ts, rtol=rtol,
                                                atol=atol))(p, y0)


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
    out, _, ok = _batch(model, p, shard(y0), jnp.asarray(ts), jnp.asarray(jump_ts), rtol, atol)
    out, ok = out[:n], ok[:n]
    dte = jnp.where(ok[:, None], out[..., 0] * xs[:, None], jnp.nan)
    rate = jnp.where(ok[:, None], out[..., 1] * (xs / tc)[:, None], jnp.nan)
    return jnp.asarray(ts), dte, rate, ok
