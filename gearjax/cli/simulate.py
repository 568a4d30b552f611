"""``gearjax simulate``: the dynamic transmission error at one operating point.

Everything is computed and checked (finite values, stability) before anything is written.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from .common import (
    LOSS_ABOVE_INPUT,
    MAX_SPEED_RPM,
    add_friction_options,
    add_output_options,
    add_pair_options,
    add_stiffness_options,
    build_stiffness,
    check_outputs,
    finite_columns,
    friction_label,
    friction_law,
    friction_summary,
    friction_values,
    integer,
    load,
    number,
    print_summary,
    save_figure,
    slot_labels,
    torque,
    warn,
    write_csv,
)
from .contact import add_contact_options, contact_for, start_state
from .six_dof import add_dof_options, bearings_for, resolve_contact

MAX_SAMPLES = 65536
MAX_MARCH_SAMPLES = 20_000_000
"""Most samples (cycles x samples per cycle) a march writes without ``--force``."""


def add_parser(sub) -> None:
    p = sub.add_parser("simulate", help="dynamic transmission error at one operating point")
    add_pair_options(p)
    p.add_argument("--speed-rpm", required=True, metavar="X", help="pinion speed (rpm)")
    p.add_argument("--torque", metavar="Q", help="pinion torque, e.g. '2000 lbf*in' "
                   "(default: the gear file's input_torque)")
    p.add_argument("--mu", metavar="M", help="Coulomb friction coefficient (default 0)")
    p.add_argument("--damping-ratio", default="0.05", metavar="Z",
                   help="mesh damping ratio zeta (default 0.05)")
    add_stiffness_options(p, "ltca", "--stiffness")
    add_friction_options(p)
    add_contact_options(p)
    add_dof_options(p)
    p.add_argument("--method", choices=("periodic", "shooting", "march"), default="periodic",
                   help="periodic steady state (shooting for the nonlinear mesh; 'shooting' is "
                   "a synonym) or time marching (default periodic)")
    p.add_argument("--start-dte", metavar="Q", help="nonlinear: start DTE at phase 0, e.g. "
                   "'5 um' (default: the linear steady state)")
    p.add_argument("--start-rate", metavar="Q", help="nonlinear: start DTE rate, e.g. '0 m/s' "
                   "(default: the linear steady state)")
    p.add_argument("--cycles", type=int, default=60, metavar="N",
                   help="mesh cycles to march (default 60)")
    p.add_argument("--samples-per-cycle", type=int, default=256, metavar="N",
                   help=f"output samples per mesh cycle, 8 to {MAX_SAMPLES} (default 256)")
    p.add_argument("--friction-on-elastic-only", action="store_true",
                   help="the paper's Eq. 9 variant: friction on k_i delta only (default off)")
    p.add_argument("--force", action="store_true",
                   help=f"run a march above {MAX_MARCH_SAMPLES:,} samples (default: refuse)")
    add_output_options(p, json_help="print the summary as one JSON object in SI units "
                       "(without --out: the summary alone)")
    p.set_defaults(func=run)


def _operating(args, torque_value, law):
    from ..dynamics import Operating, rpm

    speed = number("--speed-rpm", args.speed_rpm, 0.0, MAX_SPEED_RPM, open_low=True)
    option, text = friction_values(args, law, "0")
    return Operating(rpm(speed), torque_value, number(option, text, 0.0, 10.0),
                     number("--damping-ratio", args.damping_ratio, 0.0, 100.0))


def _check_march(args, n) -> None:
    if args.method != "march":
        return
    cycles = integer("--cycles", args.cycles, 1, 10**7)
    samples = cycles * n
    if samples > MAX_MARCH_SAMPLES and not args.force:
        from ..errors import GearInputError

        raise GearInputError("--cycles", args.cycles, f"gives {samples:,} samples (about "
                             f"{samples * 150 / 1e6:,.0f} MB of CSV); at most "
                             f"{MAX_MARCH_SAMPLES:,} without --force (at most "
                             f"{MAX_MARCH_SAMPLES // n:,} cycles at --samples-per-cycle {n})")
    if samples > 200_000:
        print(f"gearjax: marching {cycles:,} mesh cycles: {samples:,} samples, about "
              f"{samples * 150 / 1e6:,.0f} MB of CSV", file=sys.stderr)


def run(args) -> None:
    from ..dynamics import DTEModel
    from ..dynamics.efficiency import efficiency
    from ..dynamics.hunting import hunting_period
    from ..dynamics.post import dte_statistics, order_amplitudes
    from ..dynamics.shooting import MAX_PERIOD

    check_outputs(args)
    resolve_contact(args)
    n = integer("--samples-per-cycle", args.samples_per_cycle, 8, MAX_SAMPLES)
    _check_march(args, n)
    pair_file = load(args)
    torque_value = torque(args, pair_file)
    law = friction_law(args, pair_file)
    op = _operating(args, torque_value, law)
    model = DTEModel(build_stiffness(args, pair_file, torque_value),
                     friction_on_elastic_only=args.friction_on_elastic_only, friction=law)
    bearings = bearings_for(args, pair_file)
    errors = pair_file.tooth_errors()
    if errors is not None:
        _check_hunting(args, bearings)
        columns, cycle, extra = _hunting(model, op, errors, n)
    elif bearings is not None:
        from .simulate_six_dof import six_dof_point

        columns, cycle, extra = six_dof_point(args, model, bearings, op, n)
    elif args.contact == "nonlinear":
        columns, cycle, extra = _nonlinear(args, pair_file, model, op, n)
    else:
        columns, cycle, extra = _linear(args, model, op, n)
    finite_columns(columns, "simulate")
    power = extra.pop("_power")
    stats = dte_statistics(cycle)
    summary = {
        "method": "periodic" if args.method == "shooting" else args.method,
        "dof": int(args.dof),
        "stiffness": args.model,
        "tooth_elasticity": model.pair.tooth_elasticity,
        "friction_on_elastic_only": args.friction_on_elastic_only,
        "speed_rpm": float(args.speed_rpm),
        "torque_n_m": float(torque_value),
        "mu": float(op.mu),
        "damping_ratio": float(op.zeta),
        "mesh_frequency_hz": float(model.pair.mesh_frequency(op.speed)),
        "natural_frequency_hz": float(model.natural_frequency()) / (2 * math.pi),
        "mean_stiffness_n_per_m": float(model.mean_stiffness),
        "dte_ptp_m": float(stats["ptp"]),
        "dte_mean_m": float(stats["mean"]),
        "dte_min_m": float(np.min(cycle)),
        "dte_rms_m": float(stats["rms"]),
        "order_amplitude_m": {str(k + 1): float(a) for k, a in enumerate(
            extra.pop("_orders") if "_orders" in extra
            else order_amplitudes(cycle, min(10, n // 2 - 1)))},
        "mesh_power_loss_w": power,
        "efficiency": float(efficiency(model, op, power)),
    }
    summary["hunting_period_cycles"] = hunting_period(model.pair)
    summary.update(extra)
    summary.update(friction_summary(model, op))
    if extra.get("contact_loss") and extra.get("contact") == "linear":
        warn("the linear steady state has a tooth pair pulling (DTE <= 0): the teeth "
             "separate; use --contact nonlinear")
    if extra.get("period_cycles") == 0:
        warn(f"no periodic response of up to {MAX_PERIOD} mesh cycles here (chaotic, or of a "
             "longer period): the summary and the samples are one mesh cycle of the settled "
             "march, not a steady state")
    if not 0.0 <= summary["efficiency"] <= 1.0:
        warn(f"the mesh power loss, {power:.4g} W, is more than the input power "
             f"{float(op.torque) * float(op.speed):.4g} W (efficiency "
             f"{summary['efficiency']:.4g}): {LOSS_ABOVE_INPUT}")
    if args.out:
        write_csv(args.out, columns)
    if args.plot:
        from .. import plotting

        ax = plotting.dte_history(columns["time_s"] * 1e3, columns["dte_m"], xlabel="time (ms)")
        ax.set_title(f"{model.pair.name}: {float(args.speed_rpm):g} rpm, "
                     f"{torque_value:.4g} N m, {friction_label(model, op)}, "
                     f"zeta = {float(op.zeta):g}, "
                     f"{args.model}, {args.contact}"
                     + (", 6 DOF" if args.dof == "6" else ""), fontsize=9)
        save_figure(ax, args.plot)
    print_summary(summary, args.json)


def _force_columns(labels, time, phase, dte, rate, normal, friction, back=None):
    columns = {"time_s": time, "phase": phase, "dte_m": dte, "dte_rate_m_per_s": rate}
    if back is not None:
        columns["mesh_force_n"] = normal.sum(-1) + back
        columns["back_force_n"] = back
    for i, lab in enumerate(labels):
        columns[f"{lab}_normal_n"] = normal[:, i]
        columns[f"{lab}_friction_n"] = friction[:, i]
    return columns


def _check_hunting(args, bearings) -> None:
    """Tooth errors are solved by the linear single-DOF periodic path only."""
    from ..errors import GearInputError

    for bad, option, value in ((args.contact != "linear", "--contact", args.contact),
                               (bearings is not None, "--dof", args.dof),
                               (args.method == "march", "--method", args.method)):
        if bad:
            raise GearInputError(option, value, "the gear file has tooth errors (pitch_errors, "
                                 "runout), which the linear single-DOF periodic solution over "
                                 "the hunting period solves: use --contact linear, --dof 1, "
                                 "--method periodic")


def _hunting(model, op, errors, n):
    """The steady state over the hunting period: every sample of it, and its spectrum."""
    from ..dynamics.efficiency import sampled_power_loss
    from ..dynamics.hunting import hunting_forces, hunting_response, spectrum

    res = hunting_response(model, op, errors, n)
    forces = {k: np.asarray(v) for k, v in hunting_forces(model, op, errors, res).items()}
    time, phase, dte, rate = (np.asarray(x) for x in (res.time, res.phase, res.dte,
                                                      res.dte_rate))
    columns = _force_columns(slot_labels(model.stiffness), time, phase, dte, rate,
                             forces["normal"], forces["friction"])
    orders, amp = spectrum(res)
    top = np.argsort(amp[1:])[::-1][:12] + 1
    extra = {"contact": "linear", "solution": "periodic over the hunting period",
             "_power": sampled_power_loss(model, op, np.mod(phase, 1.0), forces["normal"]),
             "floquet_multipliers_abs": [float(a) for a in np.abs(np.asarray(res.multipliers))],
             "stable": bool(res.stable), "contact_loss": bool(np.min(dte) <= 0),
             "spectrum_lines": [{"mesh_order": float(orders[i]),
                                 "pinion_order": float(orders[i] * model.pair.pinion.teeth),
                                 "amplitude_m": float(amp[i])} for i in top],
             "_orders": amp[res.cycles * np.arange(1, min(10, n // 2 - 1) + 1)]}
    return columns, dte, extra


def _linear(args, model, op, n):
    from ..dynamics import march, pair_forces, periodic_response
    from ..dynamics.efficiency import mesh_power_loss
    from ..dynamics.substeps import make_grid

    grid = make_grid(model, op.speed, n, None, op.mu, op.zeta)  # one grid for both solves
    periodic = periodic_response(model, op, n, grid=grid)
    if args.method == "march":
        res = march(model, op, cycles=args.cycles, samples_per_cycle=n)
        cycle = np.asarray(res.dte)[-n - 1:-1]
    else:
        res = periodic
        cycle = np.asarray(res.dte)
    time, phase, dte, rate = (np.asarray(x) for x in (res.time, res.phase, res.dte,
                                                      res.dte_rate))
    forces = pair_forces(model, op, np.mod(phase, 1.0), dte, rate)
    columns = _force_columns(slot_labels(model.stiffness), time, phase, dte, rate,
                             np.asarray(forces["normal"]), np.asarray(forces["friction"]))
    mags = np.abs(np.asarray(periodic.multipliers))
    extra = {"contact": "linear", "_power": mesh_power_loss(model, op, grid=grid)[0],
             "floquet_multipliers_abs": [float(a) for a in mags],
             "stable": bool(periodic.stable),
             "contact_loss": bool(np.min(np.asarray(periodic.dte)) <= 0)}
    return columns, cycle, extra


def _nonlinear(args, pair_file, model, op, n):
    from ..dynamics.contact import NonlinearModel, mesh_force
    from ..dynamics.impact_march import march_nonlinear
    from ..dynamics.nonlinear import nonlinear_response
    from ..dynamics.periodic import periodic_response

    contact = contact_for(args, pair_file)
    start = start_state(args)
    nl = NonlinearModel(model, contact)
    extra = {"contact": "nonlinear", "backlash_m": float(contact.backlash),
             "back_side_phase": contact.back_side_phase}
    if args.method == "march":
        if start is None:
            lin = periodic_response(model, op, n, allow_unstable=True)
            if bool(lin.stable):
                start = (float(lin.dte[0]), float(lin.dte_rate[0]))
        res = march_nonlinear(nl, op, cycles=args.cycles, samples_per_cycle=n,
                              initial_state=start)
        cycle = np.asarray(res.dte)[-n - 1:-1]
        extra["segments"] = int(res.num_steps)
    else:
        res = nonlinear_response(model, contact, op, n, start=start)
        cycle = np.asarray(res.dte)
        extra.update({
            "solution": res.method,
            "period_cycles": res.period,
            "floquet_multipliers_abs": [float(a) for a in np.abs(np.asarray(res.multipliers))],
            "stable": res.stable,
            "free_flight_fraction": res.free_flight_fraction,
            "back_contact": res.back_contact,
            "dynamic_factor": res.dynamic_factor,
        })
    time, phase, dte, rate = (np.asarray(x) for x in (res.time, res.phase, res.dte,
                                                      res.dte_rate))
    drive, back = (np.asarray(f) for f in mesh_force(nl, op, np.mod(phase, 1.0), dte, rate))
    from ..dynamics.efficiency import sampled_power_loss

    last = slice(-n - 1, -1) if args.method == "march" else slice(None)  # whole periods
    tau = np.mod(phase, 1.0)[last]
    extra["_power"] = sampled_power_loss(model, op, tau, drive[last], back[last],
                                         np.asarray(nl.mirrored_phase(tau)))
    sigma = np.asarray(model.slot_terms(np.mod(phase, 1.0))["sigma"])
    columns = _force_columns(slot_labels(model.stiffness), time, phase, dte, rate, drive,
                             float(op.mu) * sigma * drive, back.sum(-1))
    return columns, cycle, extra
