"""Sweeps over the hunting period: pitch errors and runout at every operating point.

Every point is the exact periodic steady state over ``N = z_1 z_2 / gcd(z_1, z_2)`` mesh cycles
(:mod:`gearjax.dynamics.hunting`), all points on one phase grid (the slowest speed and the
largest mu and zeta set its substeps) and solved in batches by one compiled program. Per point
the dataset keeps what a measured DTE spectrum shows: the peak-to-peak, mean and RMS over the
hunting period, the mesh orders, the first shaft orders of each gear and their sidebands
around the first mesh orders.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from .dynamics.hunting import ToothErrors, hunting_period, hunting_states, line_amplitudes
from .dynamics.model import DTEModel, Operating, check_load, require_coulomb
from .dynamics.periodic import coefficients_jit
from .dynamics.substeps import make_grid
from .stored import stored_jit
from .sweep import grid_values

SHAFT_ORDERS = 5
"""Shaft orders ``1 .. 5`` of each gear kept per point."""
SIDEBAND_MESH_ORDERS = 3
"""Sidebands ``n +- 1/z`` kept around mesh orders ``1 .. 3``."""


def _spectrum_lines(xi, n_cycles: int, z1: int, z2: int, orders: int):
    """Amplitudes (normalised) at the mesh orders, shaft orders and sidebands of one record."""
    amp = line_amplitudes(xi)
    mesh = amp[n_cycles * jnp.arange(1, orders + 1)]
    shaft = [amp[(n_cycles // z) * jnp.arange(1, SHAFT_ORDERS + 1)] for z in (z1, z2)]
    side = []
    for z in (z1, z2):
        k = n_cycles * jnp.arange(1, SIDEBAND_MESH_ORDERS + 1)
        side.append(jnp.stack([amp[k - n_cycles // z], amp[k + n_cycles // z]], -1))
    return mesh, shaft[0], shaft[1], side[0], side[1]


@stored_jit(label="the hunting-period sweep")
def _batch(model, coef, errors, speed, torque, mu, zeta, orders: int):
    def one(s, t, m, z):
        op = Operating(s, t, m, z)
        states, lam = hunting_states(model, op, coef, errors)
        xi = states[:, 0]
        lines = _spectrum_lines(xi, xi.shape[0], model.pair.pinion.teeth,
                                model.pair.gear.teeth, orders)
        return (jnp.ptp(xi), jnp.mean(xi), jnp.sqrt(jnp.mean(xi**2)), jnp.min(xi),
                jnp.max(jnp.abs(lam)), *lines)

    return jax.vmap(one)(speed, torque, mu, zeta)


def hunting_sweep(model: DTEModel, errors: ToothErrors, speed_rpm: Sequence[float],
                  mu: Sequence[float] = (0.0,), damping_ratio: Sequence[float] = (0.05,),
                  torque: Sequence[float] = (), *, samples_per_cycle: int = 32,
                  orders: int = 10, chunk_size: int = 32, progress: bool = True
                  ) -> xr.Dataset:
    """Steady states over the hunting period on a grid (torque x zeta x mu x speed).

    Linear mesh, one DOF, Coulomb friction, a stiffness that does not depend on the torque
    (give the LTCA of one torque). Unstable points are flagged (``stable = 0``, values NaN).
    """
    require_coulomb(model, "the hunting-period sweep")
    speeds, mus, zetas, torques = grid_values(speed_rpm, mu, damping_ratio, torque)
    check_load(model, torques)
    n_cycles = hunting_period(model.pair)
    orders = max(1, min(orders, samples_per_cycle // 2 - 1))
    grid = make_grid(model, speeds * math.pi / 30, samples_per_cycle, None, mus, zetas)
    coef = coefficients_jit(model, grid)
    axes = np.meshgrid(torques, zetas, mus, speeds, indexing="ij")
    flat = [a.ravel() for a in axes]
    total = flat[0].size
    chunk = max(1, min(chunk_size, total))
    results = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, desc="hunting sweep", unit="pt")
    for start in range(0, total, chunk):
        idx = np.arange(start, min(start + chunk, total))
        idx = np.concatenate([idx, np.full(chunk - idx.size, idx[-1])])  # one shape: one compile
        t, z, m, s = (jnp.asarray(a[idx]) for a in flat)
        out = _batch(model, coef, errors, s * math.pi / 30, t, m, z, orders)
        results.append([np.asarray(o)[: min(chunk, total - start)] for o in out])
        if bar is not None:
            bar.update(min(chunk, total - start))
    if bar is not None:
        bar.close()
    cols = [np.concatenate([r[i] for r in results]) for i in range(len(results[0]))]
    ptp, mean, rms, low, lam, mesh, shaft1, shaft2, side1, side2 = cols
    stable = lam <= 1 + 1e-9
    xs = np.asarray(jax.vmap(model.static_deflection)(jnp.asarray(flat[0])))
    scale = np.where(stable, xs, np.nan)
    dims = ("torque", "damping_ratio", "mu", "speed_rpm")
    grid_shape = axes[0].shape

    def field(x):
        return x.reshape(grid_shape + x.shape[1:]) * scale.reshape(
            grid_shape + (1,) * (x.ndim - 1))

    ds = xr.Dataset(
        {"dte_ptp_m": (dims, field(ptp)), "dte_mean_m": (dims, field(mean)),
         "dte_rms_m": (dims, field(rms)), "dte_min_m": (dims, field(low)),
         "stable": (dims, stable.reshape(grid_shape).astype(np.int8)),
         "contact_loss": (dims, (np.where(stable, low, 1.0) <= 0).reshape(grid_shape)
                          .astype(np.int8)),
         "order_amplitude_m": (dims + ("order",), field(mesh)),
         "pinion_order_amplitude_m": (dims + ("shaft_order",), field(shaft1)),
         "gear_order_amplitude_m": (dims + ("shaft_order",), field(shaft2)),
         "pinion_sideband_m": (dims + ("mesh_order", "side"), field(side1)),
         "gear_sideband_m": (dims + ("mesh_order", "side"), field(side2))},
        coords={"torque": torques, "damping_ratio": zetas, "mu": mus, "speed_rpm": speeds,
                "order": np.arange(1, orders + 1),
                "shaft_order": np.arange(1, SHAFT_ORDERS + 1),
                "mesh_order": np.arange(1, SIDEBAND_MESH_ORDERS + 1),
                "side": ["lower", "upper"]})
    for name, unit in (("dte_ptp_m", "m"), ("dte_mean_m", "m"), ("dte_rms_m", "m"),
                       ("dte_min_m", "m"), ("order_amplitude_m", "m"),
                       ("pinion_order_amplitude_m", "m"), ("gear_order_amplitude_m", "m"),
                       ("pinion_sideband_m", "m"), ("gear_sideband_m", "m"),
                       ("torque", "N m"), ("speed_rpm", "rpm")):
        ds[name].attrs["units"] = unit
    ds.attrs.update({
        "solver": "exact periodic steady state over the hunting period (product of one-cycle "
                  "Magnus maps)",
        "hunting_period_cycles": n_cycles, "pinion_teeth": model.pair.pinion.teeth,
        "gear_teeth": model.pair.gear.teeth, "samples_per_cycle": samples_per_cycle,
        "sidebands": "amplitudes at mesh order n -+ 1/z (lower, upper) of each gear's shaft",
        "tooth_elasticity": model.pair.tooth_elasticity,
    })
    return ds
