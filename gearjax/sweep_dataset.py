"""The dataset of a sweep: its variables with units and long names, its coordinates and the
attributes that record the model, and its netCDF form.

:func:`dataset` lays out the single-DOF (and six-DOF) sweep's results
(:func:`gearjax.sweep.sweep`); the nonlinear sweep builds its own on this one
(:mod:`gearjax.sweep_nonlinear`). Physics never happens here: the numbers arrive computed.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .dynamics.hunting import hunting_period
from .geometry import geometry_summary
from .stiffness.energy import tooth_model_warnings
from .stiffness.factory import class_name, model_name, unwrap


def _per_torque_means(models) -> dict:
    """The mean mesh stiffness and natural frequency: one number, or one per torque (in the
    order of ``torque_n_m``) where they differ (an LTCA stiffness not scaled to a mean)."""
    means = np.array([float(m.mean_stiffness) for m in models])
    hz = np.array([float(m.natural_frequency()) / (2 * np.pi) for m in models])
    if np.ptp(means) <= 1e-12 * means.max():
        means, hz = means[0], hz[0]
    return {"mean_stiffness_n_per_m": means, "natural_frequency_hz": hz}


def dataset(model, out, torques, zetas, mus, speeds, m, orders, groups, n_devices,
            bearings=None, models=None):
    """The sweep dataset; ``groups``: the :class:`~gearjax.sweep.SpeedGroup` s, or one
    substep count; ``models``: the model of each torque (``model`` serves all when None)."""
    from . import __version__

    dims = ["torque_n_m", "damping_ratio", "mu", "speed_rpm"]
    mu_name = ("Coulomb friction coefficient" if model.friction.name == "coulomb"
               else f"scale factor on the {model.friction.name} friction law (1 = as published)")
    dte = out["dte_m"]
    stats = {
        "dte_ptp_m": dte.max(-1) - dte.min(-1),
        "dte_mean_m": dte.mean(-1),
        "dte_rms_m": np.sqrt(np.mean((dte - dte.mean(-1, keepdims=True)) ** 2, -1)),
        "contact_loss": np.nan_to_num(dte.min(-1), nan=1.0) <= 0,
    }
    variables = {
        "dte_m": (dims + ["phase"], dte, "m", "steady-state dynamic transmission error"),
        "order_amplitude_m": (dims + ["order"], out["order_amplitude_m"], "m",
                              "amplitude of mesh order n of the DTE"),
        "dte_ptp_m": (dims, stats["dte_ptp_m"], "m", "peak-to-peak DTE"),
        "dte_mean_m": (dims, stats["dte_mean_m"], "m", "mean DTE"),
        "dte_rms_m": (dims, stats["dte_rms_m"], "m", "RMS of the DTE about its mean"),
        "floquet_multiplier_abs": (dims + ["multiplier"], out["floquet_multiplier_abs"], "1",
                                   "moduli of the Floquet multipliers"),
        # (flags as int8: netCDF has no boolean type)
        "stable": (dims, np.asarray(out["stable"]).astype(np.int8), "1",
                   "no Floquet multiplier outside the unit circle"),
        "solver_failed": (dims, (~np.all(np.isfinite(out["floquet_multiplier_abs"]), -1))
                          .astype(np.int8), "1",
                          "the cycle map overflowed (non-finite multipliers): no verdict"),
        "contact_loss": (dims, stats["contact_loss"].astype(np.int8), "1",
                         "steady-state DTE reaches zero: the teeth would separate"),
    }
    if "mesh_power_loss_w" in out:
        variables["mesh_power_loss_w"] = (dims, out["mesh_power_loss_w"], "W",
                                          "mean mesh friction power loss, sum mu |N_j| v_j")
        variables["efficiency"] = (dims, out["efficiency"], "1",
                                   "mesh efficiency 1 - loss / (T_1 Omega_1)")
    if bearings is not None:
        from .sweep_six_dof import six_dof_variables

        variables.update(six_dof_variables(out, dims))
    n_mult = out["floquet_multiplier_abs"].shape[-1]
    pair = model.pair
    mesh_hz = speeds / 60 * pair.pinion.teeth
    ds = xr.Dataset(
        {k: (d, v, {"units": u, "long_name": ln}) for k, (d, v, u, ln) in variables.items()},
        coords={
            "torque_n_m": ("torque_n_m", torques, {"units": "N m",
                                                   "long_name": "pinion input torque"}),
            "damping_ratio": ("damping_ratio", zetas, {"units": "1",
                                                       "long_name": "mesh damping ratio zeta"}),
            "mu": ("mu", mus, {"units": "1", "long_name": mu_name}),
            "speed_rpm": ("speed_rpm", speeds, {"units": "rpm", "long_name": "pinion speed"}),
            "phase": ("phase", np.arange(m) / m, {"units": "1", "long_name": "mesh phase t/t_c"}),
            "order": ("order", np.arange(1, orders + 1),
                      {"units": "1", "long_name": "mesh order n (frequency n f_m)"}),
            "multiplier": ("multiplier", np.arange(n_mult),
                           {"long_name": "Floquet multiplier index"}),
            "mesh_frequency_hz": ("speed_rpm", mesh_hz, {"units": "Hz",
                                                         "long_name": "mesh frequency f_m"}),
        },
    )
    for dim in ("torque_n_m", "damping_ratio"):
        if ds.sizes[dim] == 1:
            ds = ds.squeeze(dim)
    geom = geometry_summary(pair)
    attrs = {f"geometry_{k}": v for k, v in geom.items()}
    attrs.update({
        "gearjax_version": __version__,
        "stiffness_model": model_name(model.stiffness),
        "stiffness_class": class_name(model.stiffness),
        "stiffness_form": getattr(unwrap(model.stiffness), "form", "secant"),
        "stiffness_load_torque_n_m": (torques if model_name(model.stiffness).startswith("ltca")
                                      else np.asarray([], dtype=float)),
        **_per_torque_means(models or [model]),
        "friction_on_elastic_only": int(model.friction_on_elastic_only),
        "friction_law": model.friction.describe(),
        "mu_meaning": mu_name,
        "damping": "c_j = 2 zeta sqrt(m_e / k_bar) k_j",
        "solver": "exact periodic steady state, Magnus-4 over one mesh cycle",
        "samples_per_cycle": m,
        "substeps_per_sample": (groups if isinstance(groups, int)
                                else max(g.substeps for g in groups)),
        "substeps_by_speed": (f"{speeds[0]:g}-{speeds[-1]:g} rpm: {groups}"
                              if isinstance(groups, int) else "; ".join(
                                  f"{speeds[g.speeds][0]:g}-{speeds[g.speeds][-1]:g} rpm: "
                                  f"{g.substeps}" for g in groups)),
        "devices": n_devices,
        "youngs_modulus_pa": float(pair.youngs_modulus),
        "poisson_ratio": float(pair.poisson_ratio),
        "tooth_elasticity": pair.tooth_elasticity,
        "hunting_period_cycles": hunting_period(pair),
        "tooth_model_warnings": " | ".join(tooth_model_warnings(pair)) or "none",
        "pinion_inertia_kg_m2": float(pair.pinion.inertia),
        "gear_inertia_kg_m2": float(pair.gear.inertia),
    })
    attrs["degrees_of_freedom"] = 1 if bearings is None else 6
    if bearings is not None:
        attrs["solver"] = "exact periodic steady state, Magnus-4 over one mesh cycle, 10 states"
        for i, label in enumerate(("pinion", "gear")):
            attrs[f"{label}_mass_kg"] = float(bearings.mass[i])
            for key, arr in (("bearing_stiffness_loa_n_per_m", bearings.stiffness_loa),
                             ("bearing_stiffness_oloa_n_per_m", bearings.stiffness_oloa),
                             ("bearing_damping_loa_n_s_per_m", bearings.damping_loa),
                             ("bearing_damping_oloa_n_s_per_m", bearings.damping_oloa)):
                attrs[f"{label}_{key}"] = float(arr[i])
    ds.attrs.update({k: (str(v) if isinstance(v, str) else v) for k, v in attrs.items()})
    return ds


def netcdf_bytes(ds: xr.Dataset) -> bytes:
    """A sweep dataset as netCDF-4 bytes (h5netcdf engine), built in memory."""
    return bytes(ds.to_netcdf(engine="h5netcdf"))


def save(ds: xr.Dataset, path) -> None:
    """Write a sweep dataset to netCDF atomically (complete, or not at all)."""
    from .writing import write_bytes

    write_bytes(path, netcdf_bytes(ds))
