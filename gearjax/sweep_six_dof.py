"""The six-DOF pair in sweeps: per-chunk solves, speed groups and the force variables.

A point's cost is set by its substeps (:func:`~gearjax.dynamics.six_dof.make_grid`: ``h
max|lambda| <= RH_MAX``), and ``max|lambda|`` per mesh cycle falls as ``1 / speed`` (the
bearing and mesh modes have fixed frequencies in hertz, the cycle gets shorter). One grid for
a whole sweep would give every speed the substeps of the slowest; :func:`speed_groups` cuts the
sorted speeds into runs that need the same substeps and gives each its own (ragged) grid, so a
speed costs what it needs.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .dynamics import six_dof
from .dynamics.efficiency import efficiency
from .dynamics.linear_cycle import substeps_for_rate
from .dynamics.model import Operating
from .dynamics.post import order_amplitudes
from .stored import stored_jit


@stored_jit(label="the six-DOF sweep's steady states")
def _batch_jit(model, coef, speed, torque, mu, zeta, orders: int):
    op = Operating(speed, torque, mu, zeta)
    ss = six_dof.steady_state(model, op, coef)
    hist = six_dof.responses(model, op, coef, ss.x)
    out = {"phi": ss.phi, "dte_m": hist["dte_m"], "torsional_te_m": hist["torsional_te_m"],
           "order_amplitude_m": order_amplitudes(hist["dte_m"], orders),
           "mesh_power_loss_w": hist["mesh_power_loss_w"]}
    for name in six_dof.FORCES:
        out[f"{name}_n"] = hist[f"{name}_n"]
        out[f"{name}_order_amplitude_n"] = order_amplitudes(hist[f"{name}_n"], orders)
    out["efficiency"] = efficiency(model.mesh, op, hist["mesh_power_loss_w"])
    return out


def solve_chunk(model, coef, speed, torque, mu, zeta, orders: int) -> dict[str, np.ndarray]:
    """The six-DOF steady states of a chunk: DTE, forces, their orders, loss, stability (the
    multipliers on the host: :func:`~gearjax.dynamics.six_dof.floquet`); NaN where unstable."""
    out = {k: np.asarray(v) for k, v in
           _batch_jit(model, coef, speed, torque, mu, zeta, orders).items()}
    lam, stable = six_dof.floquet(out.pop("phi"))
    out["floquet_multiplier_abs"] = np.abs(lam)
    out["stable"] = stable
    for key, val in out.items():
        if key not in ("floquet_multiplier_abs", "stable"):
            mask = stable.reshape(stable.shape + (1,) * (val.ndim - 1))
            out[key] = np.where(mask, val, np.nan)
    return out


def speed_groups(mesh, bearings, omega, samples_per_cycle: int, substeps, mus, zetas):
    """:class:`~gearjax.sweep.SpeedGroup` s of the sorted speeds ``omega`` (rad/s): runs of
    speeds that need the same substeps per sample, each with its grid and coefficients (one
    group with every speed where ``substeps`` is given)."""
    from .sweep import SpeedGroup, runs

    model = six_dof.SixDOFModel(mesh, bearings)
    omega = np.asarray(omega, dtype=float)
    if substeps is None:
        # max|lambda| per cycle at the slowest speed, scaled as 1 / speed to the others
        rate = six_dof.eigen_rate(model, omega[:1], mus, zetas) * omega[0] / omega
        need = np.array([substeps_for_rate(r, samples_per_cycle, rh_max=six_dof.RH_MAX)
                         for r in rate])
    else:
        need = np.full(omega.size, int(substeps))
    groups = []
    for lo, hi in runs(need):
        grid = six_dof.make_grid(model, omega[lo:hi], samples_per_cycle, int(need[lo]))
        coef = six_dof.coefficients_jit(model, grid)
        groups.append(SpeedGroup(slice(lo, hi), int(need[lo]),
                                 lambda *a, coef=coef: solve_chunk(model, coef, *a)))
    return groups


_FORCE_NAMES = {
    "mesh_force": "dynamic mesh force sum_j N_j (along the line of action, on the gear)",
    "friction_force": "friction force mu sum_j sigma_j N_j on the pinion (off the line of "
                      "action, +e)",
    "pinion_bearing_loa": "force of its bearing on the pinion along the line of action (+n)",
    "pinion_bearing_oloa": "force of its bearing on the pinion off the line of action (+e)",
    "gear_bearing_loa": "force of its bearing on the gear along the line of action (+n)",
    "gear_bearing_oloa": "force of its bearing on the gear off the line of action (+e)",
}


def six_dof_variables(out, dims):
    """The sweep dataset's six-DOF variables ``(dims, values, units, long_name)``."""
    te = out["torsional_te_m"]
    variables = {"torsional_te_m": (dims + ["phase"], te, "m", "torsional transmission error "
                                    "r_b1 theta_1 - r_b2 theta_2 (what encoders see)"),
                 "torsional_te_ptp_m": (dims, te.max(-1) - te.min(-1), "m",
                                        "peak-to-peak torsional transmission error")}
    for name, long in _FORCE_NAMES.items():
        f = out[f"{name}_n"]
        variables[f"{name}_n"] = (dims + ["phase"], f, "N", long)
        variables[f"{name}_ptp_n"] = (dims, f.max(-1) - f.min(-1), "N", "peak-to-peak " + long)
        variables[f"{name}_order_amplitude_n"] = (dims + ["order"],
                                                  out[f"{name}_order_amplitude_n"], "N",
                                                  "amplitude of mesh order n of the " + long)
    return variables


BEARING_DIM = "bearing_stiffness_n_per_m"
_CASE_KEYS = ("mass_kg", "bearing_stiffness_loa_n_per_m", "bearing_stiffness_oloa_n_per_m",
              "bearing_damping_loa_n_s_per_m", "bearing_damping_oloa_n_s_per_m")


def bearing_sweep(model, cases, speed_rpm, mu=(0.0,), damping_ratio=(0.05,), torque=(),
                  **kwargs) -> xr.Dataset:
    """Six-DOF sweeps over bearing cases in one dataset, with the dimension
    ``bearing_stiffness_n_per_m`` beside the others of :func:`~gearjax.sweep.sweep`.

    Args:
        model, speed_rpm, mu, damping_ratio, torque, kwargs: as :func:`~gearjax.sweep.sweep`.
        cases: ``(stiffness, Bearings)`` pairs in increasing stiffness (N/m; ``inf`` for rigid
            supports), the stiffness labelling each case: typically
            ``[(k, pair_file.bearings(k)) for k in values]``, which puts ``k`` in both
            directions of both bearings and keeps the gear file's masses and damping ratios.
            Each case's stiffness and damping per gear and direction are variables along the
            new dimension (``pinion_bearing_stiffness_loa_n_per_m`` ...).
    """
    from .errors import GearInputError
    from .sweep import sweep

    cases = list(cases)
    labels = np.array([float(k) for k, _ in cases])
    if labels.size == 0:
        raise GearInputError("bearing stiffness", [], "needs at least one value")
    if np.any(np.diff(labels) <= 0) or np.any(np.isnan(labels)):
        raise GearInputError("bearing stiffness", labels.tolist(), "values must increase and "
                             "not repeat")
    parts = []
    for k, b in cases:
        ds = sweep(model, speed_rpm, mu, damping_ratio, torque, bearings=b, **kwargs)
        case = {f"{g}_{key}": ds.attrs.pop(f"{g}_{key}") for g in ("pinion", "gear")
                for key in _CASE_KEYS}
        ds = ds.expand_dims({BEARING_DIM: [float(k)]})
        for name, value in case.items():
            ds[name] = (BEARING_DIM, [value], {"units": _unit(name),
                                               "long_name": name.replace("_", " ")})
        parts.append(ds)
    out = xr.concat(parts, BEARING_DIM, combine_attrs="drop_conflicts")
    out[BEARING_DIM].attrs.update(units="N/m", long_name="bearing stiffness of both gears "
                                  "in both directions (inf: rigid)")
    out.attrs["substeps_by_speed"] = " | ".join(
        f"{k:g} N/m: {p.attrs['substeps_by_speed']}" for (k, _), p in zip(cases, parts,
                                                                         strict=True))
    out.attrs["substeps_per_sample"] = max(p.attrs["substeps_per_sample"] for p in parts)
    return out


def _unit(name: str) -> str:
    for suffix, unit in (("_kg", "kg"), ("_n_per_m", "N/m"), ("_n_s_per_m", "N s/m")):
        if name.endswith(suffix):
            return unit
    return "1"
