"""``gearjax simulate --dof 6``: the six-DOF pair at one operating point."""

from __future__ import annotations

import numpy as np

from .common import slot_labels

_COLUMNS = ("dte_m", "dte_rate_m_per_s", "torsional_te_m", "mesh_force_n", "friction_force_n",
            "pinion_bearing_loa_n", "pinion_bearing_oloa_n", "gear_bearing_loa_n",
            "gear_bearing_oloa_n")


def six_dof_point(args, model, bearings, op, n):
    """Columns, the DTE of one steady cycle and the summary extras of one six-DOF point."""
    from ..dynamics.post import order_amplitudes
    from ..dynamics.six_dof import (
        FORCES,
        SixDOFModel,
        make_grid,
        periodic_response_6dof,
    )
    from ..dynamics.six_dof_march import march_6dof, march_histories

    m6 = SixDOFModel(model, bearings)
    grid = make_grid(m6, op.speed, n, None, op.mu, op.zeta)
    periodic = periodic_response_6dof(m6, op, n, grid=grid)
    steady = {k: np.asarray(v) for k, v in periodic.histories.items()}
    if args.method == "march":
        res, y = march_6dof(m6, op, cycles=args.cycles, samples_per_cycle=n)
        time, phase = np.asarray(res.time), np.asarray(res.phase)
        hist = {k: np.asarray(v) for k, v in march_histories(m6, op, phase, y).items()}
        cycle = hist["dte_m"][-n - 1:-1]
    else:
        time, phase, hist = np.asarray(periodic.time), np.asarray(periodic.phase), steady
        cycle = hist["dte_m"]
    from ..dynamics.model import friction_signs

    sigma = np.asarray(friction_signs(model, model.slot_terms(np.mod(phase, 1.0)), op.speed,
                                      op.torque))  # mu_j sigma_j of the friction law
    columns = {"time_s": time, "phase": phase}
    columns.update({k: hist[k] for k in _COLUMNS})
    for i, lab in enumerate(slot_labels(model.stiffness)):
        columns[f"{lab}_normal_n"] = hist["normal_load_n"][:, i]
        columns[f"{lab}_friction_n"] = float(op.mu) * sigma[:, i] * hist["normal_load_n"][:, i]
    orders = min(10, n // 2 - 1)
    forces = {}
    for name in FORCES:
        f = steady[f"{name}_n"]
        forces[name] = {"ptp_n": float(f.max() - f.min()), "mean_n": float(f.mean()),
                        "order_amplitude_n": {str(k + 1): float(a) for k, a in
                                              enumerate(order_amplitudes(f, orders))}}
    freqs = np.asarray(bearings.natural_frequencies())
    extra = {
        "contact": "linear",
        "_power": float(steady["mesh_power_loss_w"]),
        "floquet_multipliers_abs": [float(a) for a in np.abs(periodic.multipliers)],
        "stable": bool(periodic.stable),
        "contact_loss": bool(np.min(steady["dte_m"]) <= 0),
        "torsional_te_ptp_m": float(np.ptp(steady["torsional_te_m"])),
        "forces": forces,
        "bearings": {
            f"{g}_{key}": float(np.asarray(arr)[i]) for i, g in enumerate(("pinion", "gear"))
            for key, arr in (("mass_kg", bearings.mass),
                             ("bearing_stiffness_loa_n_per_m", bearings.stiffness_loa),
                             ("bearing_stiffness_oloa_n_per_m", bearings.stiffness_oloa),
                             ("bearing_damping_loa_n_s_per_m", bearings.damping_loa),
                             ("bearing_damping_oloa_n_s_per_m", bearings.damping_oloa))},
        "bearing_frequencies_hz": {"pinion_loa": float(freqs[0, 0]),
                                   "gear_loa": float(freqs[0, 1]),
                                   "pinion_oloa": float(freqs[1, 0]),
                                   "gear_oloa": float(freqs[1, 1])},
    }
    return columns, cycle, extra
