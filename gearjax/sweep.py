"""Parameter sweeps: periodic steady states over speed x torque x mu x zeta grids.

The points of a sweep share the stiffness model's phase grid and the coefficients at its
Gauss points (computed once per torque), so a point costs one pass over one mesh cycle of 2x2
affine maps. The substeps a speed needs fall as ``1 / speed``, so a sweep of
:data:`_GROUP_POINTS` points or more cuts its sorted speeds into up to :data:`_MAX_GROUPS`
runs, each with its own grid (:func:`substep_levels`; on the paper grid 3.1x less work);
the six-DOF pair gives every run of speeds that needs the same substeps its own grid
(:mod:`gearjax.sweep_six_dof`). The single-DOF points are solved in chunks that bound
memory, each chunk as one batch with the points on the trailing axis of every intermediate
(:func:`~gearjax.dynamics.periodic.steady_state`; the six-DOF pair ``vmap`` s its points), and
each chunk is sharded across all JAX devices (``jax.sharding``): one code path for
a laptop, a GPU, several GPUs, or several hosts after ``jax.distributed.initialize()``.

The result is an :class:`xarray.Dataset` with labelled dimensions and units (see
:func:`sweep`, laid out by :mod:`gearjax.sweep_dataset`); :func:`save` writes it as netCDF.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .dynamics.efficiency import efficiency, loss_coefficients, steady_state_and_loss
from .dynamics.model import DTEModel, Operating, check_load, check_operating
from .dynamics.periodic import cycle_coefficients
from .dynamics.post import check_orders, order_amplitudes
from .dynamics.substeps import check_samples_per_cycle, make_grid, substeps_by_speed
from .errors import GearInputError, check_count
from .stored import stored_jit
from .sweep_dataset import dataset, netcdf_bytes, save  # noqa: F401 (the public names)


@stored_jit(label="the linear sweep's steady states")
def _batch(model: DTEModel, coef, loss, speed, torque, mu, zeta, orders: int):
    ss, power = steady_state_and_loss(model, Operating(speed, torque, mu, zeta), coef, loss,
                                      skip_frictionless=True)
    xs = model.static_deflection(torque)
    dte = jnp.where(ss.stable[:, None], ss.xi * xs[:, None], jnp.nan)
    power = jnp.where(ss.stable, power, jnp.nan)
    return {
        "dte_m": dte,
        "order_amplitude_m": order_amplitudes(dte, orders),
        "floquet_multiplier_abs": jnp.abs(ss.multipliers),
        "stable": ss.stable,
        "mesh_power_loss_w": power,
        "efficiency": efficiency(model, Operating(speed, torque, mu, zeta), power),
    }


@stored_jit(label="the linear sweep's cycle coefficients")
def _grid_terms(model: DTEModel, grid):
    """A grid's :func:`~gearjax.dynamics.periodic.cycle_coefficients` and the friction loss
    coefficients from them: one program per grid (each speed group has its own grid)."""
    coef = cycle_coefficients(model, grid)
    return coef, loss_coefficients(model, coef)


def grid_values(speed_rpm, mu, damping_ratio, torque):
    """The sweep axes as 1-D float arrays (speeds in rpm), each non-empty, increasing and in
    range."""
    speeds, mus, zetas, torques = (np.atleast_1d(np.asarray(v, dtype=float))
                                   for v in (speed_rpm, mu, damping_ratio, torque))
    for name, arr in (("speed_rpm", speeds), ("mu", mus), ("damping_ratio", zetas),
                      ("torque", torques)):
        if arr.ndim != 1:
            raise GearInputError(name, f"an array of shape {arr.shape}", "must be one value or "
                                 "a flat list of values")
        if arr.size == 0:
            raise GearInputError(name, [], "needs at least one value")
        if np.any(np.diff(arr) <= 0):
            i = int(np.nonzero(np.diff(arr) <= 0)[0][0])
            raise GearInputError(name, float(arr[i + 1]), f"value {i + 2} does not increase "
                                 f"(after {float(arr[i])!r}): sweep axes must be sorted and "
                                 "without repeats (np.unique gives that)")
    check_operating(Operating(speeds * 2 * np.pi / 60, torques, 0.0, 0.0))
    check_operating(Operating(1.0, 1.0, mus, zetas))
    return speeds, mus, zetas, torques


def _sharded(values: np.ndarray, sharding) -> jax.Array:
    return jax.make_array_from_callback(values.shape, sharding, lambda index: values[index])


def sweep(
    model: DTEModel | Callable[[float], DTEModel],
    speed_rpm: Sequence[float],
    mu: Sequence[float] = (0.0,),
    damping_ratio: Sequence[float] = (0.05,),
    torque: Sequence[float] = (),
    *,
    samples_per_cycle: int = 256,
    orders: int = 10,
    chunk_size: int = 1024,
    substeps: int | None = None,
    progress: bool = True,
    devices: Sequence[jax.Device] | None = None,
    bearings=None,
) -> xr.Dataset:
    """Periodic steady-state DTE over a grid of operating points.

    Args:
        model: a :class:`DTEModel`, used for every torque (its stiffness does not depend on
            the load), or a function ``torque (N m) -> DTEModel`` called once per torque (for a
            load-dependent LTCA stiffness).
        speed_rpm: pinion speeds (rpm). mu: friction coefficients. damping_ratio: zeta values.
        torque: pinion torques (N m); at least one.
        samples_per_cycle: DTE samples per mesh cycle (the ``phase`` dimension).
        orders: mesh orders ``1 .. orders`` reported.
        chunk_size: points per batch (bounds memory: about 100 kB per point at the default
            grid); rounded up to a multiple of the device count.
        substeps: substeps per sample at every speed (default: what ``h |lambda|_max <= 0.05``
            asks at the slowest speed, or, for a single-DOF sweep of 2048 points or more, at
            the slowest speed of each of up to three speed groups: :func:`substep_levels`;
            the ``substeps_by_speed`` attribute lists them).
        devices: devices to shard over (default all of ``jax.devices()``).
        bearings: :class:`~gearjax.dynamics.bearings.Bearings` for the six-DOF pair
            (translations along and off the line of action); ``None``: the single-DOF model.

    Returns:
        Dataset with dims ``(torque_n_m, damping_ratio, mu, speed_rpm, phase | order |
        multiplier)``, where the torque and damping dims appear only when more than one value
        is given (otherwise they are scalar coordinates). Variables: ``dte_m``,
        ``order_amplitude_m``, ``dte_ptp_m``, ``dte_mean_m``, ``dte_rms_m``,
        ``floquet_multiplier_abs``, ``stable`` (False: parametrically unstable, DTE NaN) and
        ``contact_loss`` (True: the steady-state DTE reaches zero, so the teeth would separate,
        which this linear model cannot represent: such values are not physical),
        ``mesh_power_loss_w`` and ``efficiency``. With ``bearings`` also ``torsional_te_m``
        and, for each force of :data:`~gearjax.dynamics.six_dof.FORCES`, ``<force>_n``
        (phase), ``<force>_ptp_n`` and ``<force>_order_amplitude_n``.
    """
    speeds, mus, zetas, torques = grid_values(speed_rpm, mu, damping_ratio, torque)
    check_count("chunk_size", chunk_size)
    check_samples_per_cycle(samples_per_cycle)
    check_orders(orders, samples_per_cycle)
    devices = list(devices or jax.devices())
    mesh = Mesh(np.array(devices), ("points",))
    sharding = NamedSharding(mesh, PartitionSpec("points"))
    omega = speeds * 2 * np.pi / 60
    out: dict[str, list[np.ndarray]] = {}
    bar = None
    try:
        models = []
        for t in torques:
            m = model(float(t)) if callable(model) and not isinstance(model, DTEModel) else model
            check_load(m, t)
            models.append(m)
            groups = _groups(m, omega, samples_per_cycle, substeps, mus, zetas, bearings)
            plan = [_chunks(zetas.size * mus.size * (g.speeds.stop - g.speeds.start),
                            chunk_size, len(devices)) for g in groups]
            if bar is None:  # (a load-dependent stiffness may group another torque otherwise)
                total = sum(n for n, _ in plan) * torques.size
                bar = _progress(progress and total > 1, total)
            per_torque: dict[str, list[np.ndarray]] = {}
            for group, (n_chunks, chunk) in zip(groups, plan, strict=True):
                z_g, m_g, s_g = np.meshgrid(zetas, mus, omega[group.speeds], indexing="ij")
                per_group: dict[str, list[np.ndarray]] = {}
                for c in range(n_chunks):
                    sl = slice(c * chunk, (c + 1) * chunk)
                    cols = [a.ravel()[sl] for a in (s_g, m_g, z_g)]
                    pad = chunk - cols[0].size
                    cols = [np.concatenate([a, np.full(pad, a[-1])]) for a in cols]
                    sp, mu_c, ze = (_sharded(a, sharding) for a in cols)
                    tq = _sharded(np.full(chunk, t), sharding)
                    for key, val in group.solve(sp, tq, mu_c, ze, orders).items():
                        per_group.setdefault(key, []).append(np.asarray(val)[:chunk - pad])
                    bar.update(1)
                for key, parts in per_group.items():
                    arr = np.concatenate(parts)
                    per_torque.setdefault(key, []).append(arr.reshape(s_g.shape + arr.shape[1:]))
            for key, parts in per_torque.items():
                out.setdefault(key, []).append(np.concatenate(parts, axis=2))
    finally:  # a closed bar ends its line, so an interrupt message is last
        if bar is not None:
            bar.close()
    return dataset(models[0], {k: np.stack(v) for k, v in out.items()}, torques, zetas, mus,
                   speeds, samples_per_cycle, orders, groups, len(devices), bearings,
                   models=models)


class SpeedGroup(NamedTuple):
    """Consecutive speeds of a sweep that share one phase grid: ``speeds`` (a slice of the
    speed axis), the grid's ``substeps`` per sample, and ``solve(speed, torque, mu, zeta,
    orders) -> dict`` for a chunk of points (NumPy arrays, unstable points NaN)."""

    speeds: slice
    substeps: int
    solve: Callable


_MAX_GROUPS = 3
"""Most phase grids (each its own compiled programs) a single-DOF sweep's speeds are cut into."""

_GROUP_POINTS = 2048
"""Fewest points a single-DOF sweep needs before its speeds get more than one grid. Each grid
compiles its own programs (about 1.3 s on a 2-core CPU, once per machine with the compilation
cache) and loads them in every new process; on the paper grid (2802 points) the three grids
make each further sweep in a process 2.7x faster (0.28 s against 0.80 s), and a fresh CLI run
about as fast as one grid (``experiments/benchmarks/RESULTS.md``)."""

_CANDIDATES = 64
"""Most levels :func:`substep_levels` tries (geometrically spaced where the needs take more
values), which bounds its search to a few thousand combinations."""


def _groups(model, omega, samples_per_cycle, substeps, mus, zetas, bearings):
    if bearings is not None:
        from .sweep_six_dof import speed_groups

        return speed_groups(model, bearings, omega, samples_per_cycle, substeps, mus, zetas)
    if substeps is None:
        need = substeps_by_speed(model, omega, samples_per_cycle, mus, zetas)
        many = omega.size * mus.size * zetas.size >= _GROUP_POINTS
        levels = substep_levels(need, _MAX_GROUPS if many else 1)
    else:
        levels = np.full(omega.size, int(substeps))
    groups = []
    for lo, hi in runs(levels):
        grid = make_grid(model, omega[lo:hi], samples_per_cycle, int(levels[lo]), mus, zetas)
        coef, loss = _grid_terms(model, grid)
        groups.append(SpeedGroup(slice(lo, hi), grid.substeps,
                                 lambda *a, coef=coef, loss=loss: _batch(model, coef, loss, *a)))
    return groups


def substep_levels(need, most: int) -> np.ndarray:
    """Each speed's substeps ``need`` (per speed, largest first: speeds sorted up) raised to
    one of at most ``most`` values, the largest ``max(need)``, chosen to make the sum (the
    sweep's work) least."""
    need = np.asarray(need, dtype=int)
    values = np.unique(need)  # increasing
    if values.size > _CANDIDATES:  # (very slow speeds: thousands of distinct needs)
        values = np.unique(np.geomspace(values[0], values[-1], _CANDIDATES).round()
                           .astype(int).clip(values[0], values[-1]))
    best, best_work = np.full_like(need, values[-1]), need.size * values[-1]
    for k in range(1, min(most, values.size)):
        for lower in itertools.combinations(values[:-1], k):
            levels = np.append(lower, values[-1])
            rounded = levels[np.searchsorted(levels, need)]
            if rounded.sum() < best_work:
                best, best_work = rounded, rounded.sum()
    return best


def runs(values) -> list[tuple[int, int]]:
    """``(start, stop)`` of each run of equal consecutive ``values``."""
    values = np.asarray(values)
    cuts = [0, *(np.nonzero(values[1:] != values[:-1])[0] + 1), values.size]
    return [(int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def _chunks(n_points: int, chunk_size: int, n_devices: int) -> tuple[int, int]:
    """``(number of chunks, points per chunk)``: the fewest chunks of at most about
    ``chunk_size`` points, equal in size (a multiple of the device count)."""
    n_chunks = math.ceil(n_points / chunk_size)
    chunk = math.ceil(math.ceil(n_points / n_chunks) / n_devices) * n_devices
    return n_chunks, chunk


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress(enabled: bool, total: int):
    if not enabled:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="sweep", unit="chunk")

