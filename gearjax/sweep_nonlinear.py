"""Run-up and coast-down sweeps of the nonlinear mesh: what a rig test sees.

For each (torque, zeta, mu) the speeds are visited in order (``up``) or in reverse (``down``)
and the state is carried from one speed to the next, as on a test rig, so that in a bistable
range the run-up and the coast-down land on different orbits and the response jumps where a
branch ends (a fold). At each speed:

1. if the previous speed's response had no contact loss and the linear periodic steady state
   here has none either (and is stable), that linear state is the exact orbit (the nonlinear
   mesh equals the linear one where no flank unloads);
2. otherwise Newton shooting on ``P^n(x) - x`` (same period ``n``) from the parabola through
   the three previous orbits where they lie on one branch (else the secant through two, else
   the previous orbit; the main job's scan runs about 10 % faster than from the secant), accepted
   if it converges to a stable orbit near the previous one (a far one means Newton left the
   branch, as it can with coarse speed steps);
3. if that fails or lands on an unstable orbit, the response is marched from the previous
   state until its transient has died, its period (1..8) read off the Poincare samples, and
   the orbit polished by shooting (:func:`~gearjax.dynamics.shooting.find_orbit`); no period:
   ``period = 0`` (quasi-periodic or chaotic), the settled response's samples are reported.

The scan over the speeds of a line (:mod:`gearjax.dynamics.speed_scan`) is compiled once and
run per (torque, zeta, mu, direction) line, in chunks of speeds for progress output; the
linear states of all points come from one batched solve (:mod:`gearjax.sweep`). The scan's
program, the sweep's longest compile (or, from the caches, its longest load), is made ready in
a thread while those linear states are solved.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .dynamics.contact import Contact, NonlinearModel
from .dynamics.model import DTEModel, Operating, check_load
from .dynamics.periodic import coefficients_jit, steady_state
from .dynamics.post import order_amplitudes
from .dynamics.shooting import (
    MAX_PERIOD,
)
from .dynamics.speed_scan import lines
from .dynamics.substeps import make_grid
from .dynamics.switching_grid import compiled_coefficients, make_switching_grid, substeps_for
from .errors import GearInputError, check_count
from .stored import stored_jit
from .sweep import grid_values

DIRECTIONS = ("up", "down")
_lines_jit = stored_jit(lines, label="the nonlinear sweep's speed scan")
CHUNK = 50  # speeds per compiled call (progress granularity)
_IN_FLIGHT = 3  # chunks dispatched ahead of the one whose results are fetched


@stored_jit(label="the linear states of the nonlinear sweep")
def _linear_states(model: DTEModel, coef, speed, torque, mu, zeta):
    """Normalised linear steady states (x0, samples, multipliers, stable) of a batch."""
    ss = steady_state(model, Operating(speed, torque, mu, zeta), coef)  # (batched)
    return ss.xi, ss.dxi, ss.multipliers, ss.stable


def nonlinear_sweep(
    model: DTEModel | Callable[[float], DTEModel],
    speed_rpm: Sequence[float],
    mu: Sequence[float] = (0.0,),
    damping_ratio: Sequence[float] = (0.05,),
    torque: Sequence[float] = (),
    *,
    backlash: float | None = None,
    back_side_phase: float | None = None,
    direction: str = "both",
    samples_per_cycle: int = 256,
    orders: int = 10,
    settle_cycles: int = 200,
    progress: bool = True,
    devices: Sequence | None = None,
) -> xr.Dataset:
    """Run-up and/or coast-down sweep of the nonlinear mesh (see the module docstring).

    Args:
        model, speed_rpm, mu, damping_ratio, torque: as in :func:`gearjax.sweep.sweep`.
        backlash: along the line of action (m); default from the tooth geometry.
        back_side_phase: ``phi_b`` (mesh cycles); default from the tooth geometry.
        direction: ``up``, ``down`` or ``both``.
        settle_cycles: cycles marched to settle a transient after a jump.
        devices: devices to spread the lines over, one line (a direction, mu and damping
            ratio) on each at a time (default all of ``jax.devices()``); each line is a
            sequential scan over the speeds.

    Returns:
        Dataset with dims ``(direction, [torque_n_m], [damping_ratio], mu, speed_rpm, phase |
        order | multiplier | cycle)``; see :func:`_dataset` for the variables.
    """
    check_count("settle_cycles", settle_cycles)
    if direction not in ("up", "down", "both"):
        raise GearInputError("--direction", direction, "must be up, down or both")
    dirs = DIRECTIONS if direction == "both" else (direction,)
    speeds, mus, zetas, torques = grid_values(speed_rpm, mu, damping_ratio, torque)
    if np.any(np.diff(speeds) <= 0):
        raise GearInputError("--speed-rpm", "list", "speeds of a run-up/coast-down sweep must "
                             "be strictly increasing")
    omega = speeds * math.pi / 30
    m = samples_per_cycle
    devices = list(devices or jax.devices())
    results: dict[str, np.ndarray] = {}
    n_lines = len(dirs) * torques.size * zetas.size * mus.size
    n_chunks = math.ceil(speeds.size / CHUNK)
    bar = None  # (started once the first grid is made: a refused speed range is one line)
    try:
        first, models = None, []
        for it, t in enumerate(torques):
            lin = model(float(t)) if callable(model) and not isinstance(model, DTEModel) else model
            check_load(lin, t)
            models.append(lin)
            contact = Contact.from_pair(lin.pair, backlash, back_side_phase)
            nl = NonlinearModel(lin, contact)
            first = nl if first is None else first
            # one grid for every speed, fine enough for the slowest: a pass over the cycle
            # costs about one step per output interval whatever the substeps (only the few
            # intervals with a switch are taken substep by substep), so one compiled scan
            # serves the whole sweep
            coef = compiled_coefficients(nl, make_switching_grid(
                nl, m, substeps_for(nl, [float(np.min(omega))], zetas, m)))
            if bar is None:
                bar = _progress(progress, n_lines * n_chunks)

            # (the forces read the stiffness and error blocks only: any speed serves a law)
            data_out = nl.slot_data(jnp.arange(m) / m, float(omega[0]), float(t))
            inv_xs = 1.0 / float(lin.static_deflection(t))
            b_hat = float(contact.backlash) * inv_xs
            n = speeds.size
            keys = [(iz, im, idir) for idir in range(len(dirs)) for iz in range(zetas.size)
                    for im in range(mus.size)]
            # independent lines side by side, one per device (each a sequential scan); lines
            # of one direction go together, so a chunk holds the same speeds on every device
            width = min(len(devices), len(keys))
            mesh = Mesh(np.array(devices[:width]), ("line",))
            # every call sees its inputs laid out as its outputs are (the carry comes back
            # sharded by line): one trace and one program for the whole sweep
            by_line = NamedSharding(mesh, PartitionSpec("line"))
            shared, budget = jax.device_put(
                ((nl, coef, data_out), np.asarray(settle_cycles, np.int64)),
                NamedSharding(mesh, PartitionSpec()))
            # the scan's program (its longest compile) is made ready in a thread while the
            # linear states are solved: inputs of the shapes and placement of every chunk's
            ahead = _precompile(*shared, _start(width, by_line),
                                jax.device_put(_blank_chunk(width, m), by_line), budget, mesh)
            lgrid = make_grid(lin, omega, m, None, mus, zetas)
            lcoef = coefficients_jit(lin, lgrid)
            r = np.asarray(lin.frequency_ratio(omega))
            linear = {}
            for iz, z in enumerate(zetas):
                for im, mu_v in enumerate(mus):
                    xi, dxi, lam, ok = (np.asarray(a) for a in _linear_states(
                        lin, lcoef, jnp.asarray(omega), jnp.full(n, t), jnp.full(n, mu_v),
                        jnp.full(n, z)))
                    linear[iz, im] = (xi, np.stack([xi[:, 0], dxi[:, 0]], -1),
                                      np.stack([xi, dxi], -1), ok & (xi.min(-1) > 0), lam)
            ahead.join()
            for g in range(0, len(keys), width):
                real = keys[g:g + width]
                group = real + real[-1:] * (width - len(real))  # padded with the last line
                orders_ = [np.arange(n) if dirs[idir] == "up" else np.arange(n)[::-1]
                           for _, _, idir in group]
                carry = _start(width, by_line)
                parts = []
                flying: deque = deque()  # dispatched chunks not yet fetched (JAX runs them
                # in the background: the next chunks' inputs are built meanwhile)
                for c in range(n_chunks):
                    size = min(CHUNK, n - c * CHUNK)  # the last chunk is padded
                    cols = []
                    for (iz, im, _), order in zip(group, orders_, strict=True):
                        _, lin_x0, lin_samples, lin_ok, lam = linear[iz, im]
                        idx = order[c * CHUNK:c * CHUNK + size]
                        idx = np.concatenate([idx, np.full(CHUNK - size, idx[-1])]).astype(int)
                        cols.append((r[idx], np.full(CHUNK, inv_xs), np.full(CHUNK, b_hat),
                                     np.full(CHUNK, mus[im]), np.full(CHUNK, zetas[iz]),
                                     omega[idx], np.full(CHUNK, t), lin_x0[idx], lin_ok[idx],
                                     lam[idx], lin_samples[idx]))
                    inputs = jax.device_put(tuple(np.stack(a) for a in zip(*cols, strict=True)),
                                            by_line)
                    new_carry, out = _lines_jit(*shared, carry, inputs, budget, mesh)
                    if size == CHUNK:
                        carry = new_carry
                    flying.append((out, size))
                    while len(flying) > (_IN_FLIGHT if c + 1 < n_chunks else 0):
                        out, size = flying.popleft()
                        parts.append({k: np.asarray(v)[:, :size] for k, v in out.items()})
                        bar.update(len(real))
                for j, (iz, im, idir) in enumerate(real):
                    xi = linear[iz, im][0]
                    line = {k: np.concatenate([p_[k][j] for p_ in parts]) for k in parts[0]}
                    back = np.argsort(orders_[j])
                    line = {k: v[back] for k, v in line.items()}
                    line["linear_ptp"] = (xi.max(-1) - xi.min(-1)) / inv_xs
                    line["linear_loss"] = xi.min(-1) <= 0
                    line["xs"] = np.full(n, 1.0 / inv_xs)
                    for k, v in line.items():
                        results.setdefault(k, {})[idir, it, iz, im] = v
    finally:  # a closed bar ends its line, so an interrupt message is last
        if bar is not None:
            bar.close()
    shape = (len(dirs), torques.size, zetas.size, mus.size)
    stacked = {}
    for k, parts in results.items():
        sample = next(iter(parts.values()))
        arr = np.empty(shape + sample.shape, dtype=sample.dtype)
        for key, v in parts.items():
            arr[key] = v
        stacked[k] = arr
    return _dataset(first, stacked, dirs, torques, zetas, mus, speeds, m, orders, models)


def _start(width: int, placement):
    """The scan's carry before the first speed of each line (no previous orbit)."""
    return jax.device_put((np.zeros((width, 2)), np.ones(width, int), np.ones(width, bool),
                           np.zeros(width, bool), np.zeros((width, 2)), np.zeros(width),
                           np.zeros(width), np.zeros(width, bool), np.zeros((width, 2)),
                           np.zeros(width), np.zeros(width, bool)), placement)


def _blank_chunk(width: int, m: int) -> tuple:
    """Zeros of the types and shapes of one chunk's inputs (``width`` lines): r, 1 / x_s,
    b_hat, mu, zeta, speed, torque, and the linear x0, stable, multipliers and samples."""
    real = np.zeros((width, CHUNK), jnp.result_type(float))
    return (real,) * 7 + (np.zeros((width, CHUNK, 2), real.dtype),
                          np.zeros((width, CHUNK), bool),
                          np.zeros((width, CHUNK, 2), jnp.result_type(complex)),
                          np.zeros((width, CHUNK, m, 2), real.dtype))


def _precompile(*args):
    """:func:`_lines_jit`'s program for ``args`` made ready in a started thread (join it
    before the first call). A failure there is left to the call, which reports it."""
    def work():
        try:
            _lines_jit.precompile(*args)
        except Exception:
            pass

    thread = threading.Thread(target=work, name="gearjax-precompile", daemon=True)
    thread.start()
    return thread


def _progress(enabled, total):
    from .sweep import _progress as progress

    return progress(enabled and total > 1, total)


def _dataset(nl: NonlinearModel, out, dirs, torques, zetas, mus, speeds, m, orders,
             models=None):
    from .sweep_dataset import dataset as linear_dataset

    xs = out["xs"][..., None]
    stable = out["stable"].astype(bool) & (out["period"] > 0)
    shown = stable | (out["period"] == 0)  # stable orbits and settled non-periodic responses
    dte = np.where(shown[..., None], out["xi"] * xs, np.nan)
    per_dir = []
    for i, _ in enumerate(dirs):
        base = linear_dataset(
            nl.linear, {"dte_m": dte[i], "order_amplitude_m": np.asarray(
                order_amplitudes(np.nan_to_num(dte[i]), orders)),
                "floquet_multiplier_abs": out["lam"][i], "stable": stable[i]},
            torques, zetas, mus, speeds, m, orders, 0, 1, models=models)
        per_dir.append(base)
    ds = xr.concat(per_dir, dim=xr.DataArray(list(dirs), dims="direction", name="direction"))
    dims = list(ds["dte_ptp_m"].dims)
    sq = [i for i, n in (("torque_n_m", torques.size), ("damping_ratio", zetas.size)) if n == 1]

    def arr(v):
        v = np.asarray(v)
        axes = tuple(1 + ["torque_n_m", "damping_ratio"].index(a) for a in sq)
        return np.squeeze(v, axis=axes) if axes else v

    ptp = (out["hi"] - out["lo"]) * out["xs"]
    extra = {
        "dte_ptp_m": (dims, arr(np.where(shown, ptp, np.nan)), "m",
                      "peak-to-peak DTE over all cycles of the orbit"),
        "period": (dims, arr(out["period"]).astype(np.int8), "1",
                   "period of the response in mesh cycles (1..8; 0: none found within the settling "
                   "budget: quasi-periodic, chaotic or still settling; -1: unbounded)"),
        "free_flight_fraction": (dims, arr(np.where(shown, out["ff"], np.nan)), "1",
                                 "fraction of the period with no flank in contact"),
        "back_contact": (dims, arr(out["back"]).astype(np.int8), "1",
                         "back flanks meet (impacts across the backlash)"),
        "dynamic_factor": (dims, arr(np.where(shown, out["force_max"], np.nan)), "1",
                           "largest total mesh force over W (at the output samples)"),
        "poincare_dte_m": (dims + ["cycle"],
                           arr(np.where(shown[..., None], out["poincare"] * xs, np.nan)), "m",
                           "DTE at phase 0 of successive cycles (Poincare section)"),
        "solution_method": (dims, arr(out["how"]).astype(np.int8), "1",
                            "0 linear steady state, 1 shooting, 2 marched then shooting"),
        "unresolved_switches": (dims, arr(out["unresolved"]).astype(np.int16), "1",
                                "substeps with two switches (0 expected)"),
        "dte_ptp_linear_m": (dims, arr(out["linear_ptp"]), "m",
                             "peak-to-peak DTE of the linear mesh (no contact loss modelled)"),
        "contact_loss": (dims, arr((out["ff"] > 0) | (out["lo"] <= 0)).astype(np.int8), "1",
                         "a flank unloads during the orbit"),
        "linear_contact_loss": (dims, arr(out["linear_loss"]).astype(np.int8), "1",
                                "the linear steady state reaches zero DTE"),
    }
    for k, (d, v, u, ln) in extra.items():
        ds[k] = (d, v, {"units": u, "long_name": ln})
    ds = ds.assign_coords(cycle=("cycle", np.arange(MAX_PERIOD), {
        "long_name": "mesh cycle of the orbit (Poincare samples at phase 0)"}))
    ds.attrs.update({
        "contact": "nonlinear: contact loss, free flight, back-side contact",
        "backlash_m": float(nl.contact.backlash),
        "back_side_phase": float(nl.contact.back_side_phase),
        "solver": "run-up/coast-down: linear state where exact, else Newton shooting on the "
                  "one-cycle map with located switches (Magnus-4 substeps), marching after jumps",
    })
    ds["direction"].attrs["long_name"] = "speed sweep direction (up: run-up, down: coast-down)"
    return ds
