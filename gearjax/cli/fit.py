"""``gearjax fit``: fit mu, the damping ratio (and a stiffness scale) to measured DTE traces."""

from __future__ import annotations

import json
import math
import sys

from ..errors import GearInputError
from .common import (
    SPEEDS_ALLOWED,
    add_friction_options,
    add_pair_options,
    add_stiffness_options,
    build_stiffness,
    check_outputs,
    friction_law,
    integer,
    load,
    number,
    number_list,
    save_figure,
    speed_allowed,
    torque,
)

MAX_SAMPLES = 4096


def add_parser(sub) -> None:
    p = sub.add_parser("fit", help="fit mu, damping ratio (and a stiffness scale) to DTE traces "
                       "or to the order amplitudes of a run-up")
    p.add_argument("--trace", action="append", metavar="FILE.csv",
                   help="measured DTE: a CSV with columns time_s and dte_m (others ignored; "
                   "repeat --trace for several traces)")
    p.add_argument("--runup", metavar="FILE.csv", help="instead of --trace: order amplitudes "
                   "against speed, a CSV with columns speed_rpm, order, amplitude_m (m; the "
                   "A_n of A_n cos(2 pi n tau + p)), at --torque")
    add_pair_options(p)
    p.add_argument("--speed-rpm", metavar="X[,X...]",
                   help="pinion speed of each trace (rpm), in the order of --trace")
    p.add_argument("--torque", metavar="Q", help="pinion torque, e.g. '2000 lbf*in' "
                   "(default: the gear file's input_torque)")
    p.add_argument("--fit",
                   help="parameters to fit: mu (Coulomb) or friction_scale (another "
                   "--friction-law), or mu_per_trace (one per trace, the rest shared), "
                   "damping_ratio, stiffness_scale (default mu,damping_ratio; "
                   "friction_scale,damping_ratio with a law)")
    add_stiffness_options(p, "ltca", "--stiffness")
    add_friction_options(p)
    p.add_argument("--mu0", default="0.05", help="starting value of mu (default 0.05); with "
                   "another law --friction-scale is the start (default 1)")
    p.add_argument("--damping-ratio", default="0.05",
                   help="zeta: fixed if not fitted, else the starting value (default 0.05)")
    p.add_argument("--friction-on-elastic-only", action="store_true",
                   help="the paper's Eq. 9 variant (default off)")
    p.add_argument("--samples-per-cycle", type=int, metavar="N",
                   help=f"model samples per mesh cycle, 8 to {MAX_SAMPLES} (default 256; 64 "
                   "with --runup)")
    p.add_argument("--loss", default="l2", choices=("l2", "huber"),
                   help="l2: least squares; huber: robust to outliers and dropouts (residuals "
                   "in noise levels, threshold 1.345) (default l2)")
    p.add_argument("--optimizer", choices=("lm", "lbfgs", "adam"),
                   help="lm: Levenberg-Marquardt (gearjax's own, one compiled program; least "
                   "squares only); lbfgs, "
                   "adam: optax (default lm for l2, lbfgs for huber)")
    p.add_argument("--plot", metavar="FILE.png", help="measured and fitted traces (or order "
                   "amplitudes) (default: none)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args) -> None:
    import warnings

    from ..fit import PER_TRACE, IdentifiabilityWarning, fit
    from ..traces import Trace, load_trace_csv

    check_outputs(args)
    if (args.trace is None) == (args.runup is None):
        raise GearInputError("--trace", args.trace, "give --trace FILE.csv (repeatable, with "
                             "--speed-rpm) or --runup FILE.csv")
    if args.runup is not None and args.speed_rpm is not None:
        raise GearInputError("--speed-rpm", args.speed_rpm, "is not used with --runup (the "
                             "file has a speed_rpm column)")
    if args.runup is None and args.speed_rpm is None:
        raise GearInputError("--speed-rpm", None, "is required with --trace")
    n = integer("--samples-per-cycle", args.samples_per_cycle or (64 if args.runup else 256),
                8, MAX_SAMPLES)
    if args.runup is not None:
        from .fit_runup import run_runup

        return run_runup(args, n, _setup(args, (PER_TRACE,)))
    speeds = number_list("--speed-rpm", args.speed_rpm, sort=False)
    if len(speeds) != len(args.trace):
        raise GearInputError("--speed-rpm", args.speed_rpm,
                             f"give one speed per --trace ({len(args.trace)} traces)")
    if not all(speed_allowed(v) for v in speeds):
        raise GearInputError("--speed-rpm", args.speed_rpm, SPEEDS_ALLOWED)
    names, mu0, zeta, scale0, law, pair_file, torque_value, model = _setup(args)
    traces = []
    for path, rpm_value in zip(args.trace, speeds, strict=True):
        t, d = load_trace_csv(path)
        traces.append(Trace(t, d, rpm_value * math.pi / 30, torque_value, name=path))
    print(f"gearjax: fitting {', '.join(names)} to {len(traces)} trace(s) "
          "(compiling the steady-state solver first) ...", file=sys.stderr)
    from ..fitting import progress_line

    with warnings.catch_warnings(record=True) as caught, progress_line("fit"):
        warnings.simplefilter("always", IdentifiabilityWarning)
        result = fit(model, traces, names, mu=mu0, damping_ratio=zeta, samples_per_cycle=n,
                     loss=args.loss, optimizer=args.optimizer, friction_scale=scale0,
                     max_steps=2000 if args.optimizer == "adam" else 200)
    report_warnings(caught, result)
    if args.plot:
        from .. import plotting

        ax = None
        for k, tr in enumerate(traces):
            label = f"{tr.name} ({speeds[k]:g} rpm)"
            ax = plotting.dte_history(tr.time_s * 1e3, tr.dte_m, ax=ax, xlabel="time (ms)",
                                      ls="", marker=".", ms=2, label=f"measured {label}")
            ax = plotting.dte_history(tr.time_s * 1e3, result.model_traces[k], ax=ax,
                                      xlabel="time (ms)", label=f"fitted {label}")
        ax.set_title(f"{model.pair.name}, {torque_value:.4g} N m, {args.model}: "
                     + fitted_label(result, law), fontsize=9)
        save_figure(ax, args.plot)
    print_result(args, result, names, law, args.trace)


def _setup(args, refused: tuple[str, ...] = ()):
    """The fitted names, start values, friction law, pair file, torque and model of a fit."""
    from ..dynamics import DTEModel
    from ..fit import PARAMETERS, PER_TRACE

    if args.fit is None:
        args.fit = "mu,damping_ratio" if args.friction_law == "coulomb" else \
            "friction_scale,damping_ratio"
    names = tuple(x.strip() for x in args.fit.split(","))
    allowed = tuple(x for x in PARAMETERS + ("friction_scale", PER_TRACE) if x not in refused)
    for x in names:
        if x not in allowed:
            raise GearInputError("--fit", args.fit, f"names must be among {', '.join(allowed)}")
    if len(set(names)) != len(names):
        raise GearInputError("--fit", args.fit, "name each parameter once")
    mu0 = number("--mu0", args.mu0, 0.0, 10.0, open_low="mu" in names or PER_TRACE in names)
    zeta = number("--damping-ratio", args.damping_ratio, 0.0, 100.0,
                  open_low="damping_ratio" in names)
    if args.optimizer == "lm" and args.loss != "l2":
        raise GearInputError("--optimizer", "lm", f"solves least squares only; --loss "
                             f"{args.loss} needs lbfgs or adam")
    pair_file = load(args)
    torque_value = torque(args, pair_file)
    law = friction_law(args, pair_file)
    if law.name == "coulomb" and "friction_scale" in names:
        raise GearInputError("--fit", args.fit, "friction_scale scales a friction law: give "
                             "--friction-law (with coulomb fit mu)")
    if law.name != "coulomb" and "mu" in names:
        raise GearInputError("--fit", args.fit, f"with --friction-law {law.name} fit "
                             "friction_scale (mu is the Coulomb coefficient)")
    scale0 = number("--friction-scale", args.friction_scale or "1", 0.0, 100.0, open_low=True)
    model = DTEModel(build_stiffness(args, pair_file, torque_value),
                     friction_on_elastic_only=args.friction_on_elastic_only, friction=law)
    return names, mu0, zeta, scale0, law, pair_file, torque_value, model


def report_warnings(caught, result) -> None:
    """Identifiability warnings on stderr; a fit that did not converge is an error."""
    from ..dynamics import SolverError

    for w in caught:
        print(f"gearjax: warning: {w.message}", file=sys.stderr)
    if not result.converged:
        raise SolverError(f"the fit did not converge after {result.iterations} iterations: "
                          f"{result.reason}")


def fitted_label(result, law) -> str:
    """``mu = 0.08, zeta = 0.05`` (or the law's scale, or per trace) for plot titles."""
    if result.mu_per_trace is not None:
        what = ("mu" if law.name == "coulomb" else f"{law.name} x") + " per trace " + \
            ", ".join(f"{v:.4g}" for v in result.mu_per_trace) + ", "
    elif law.name == "coulomb":
        what = f"mu = {result.estimates['mu']:.4g}, "
    else:
        what = f"{law.name} x {result.estimates['friction_scale']:.4g}, "
    return what + f"zeta = {result.estimates['damping_ratio']:.4g}"


def print_result(args, result, names, law, traces=()) -> None:
    """The fit's summary: JSON, or one line per parameter."""
    from ..fit import PARAMETERS

    summary = result.as_dict()
    summary["fitted"] = list(names)
    if args.json:
        print(json.dumps(summary, indent=2))
        return
    shown = PARAMETERS if law.name == "coulomb" else \
        ("friction_scale",) + PARAMETERS[1:]
    if result.mu_per_trace is not None:
        shown = PARAMETERS[1:]
        for path, v, s in zip(traces, result.mu_per_trace, result.mu_per_trace_std,
                              strict=True):
            print(f"{'mu ' + path:18s} {v:.5g} +- {s:.3g}")
    for x in shown:
        fitted = x in names
        print(f"{x:18s} {summary[x]:.5g}" + (f" +- {summary[x + '_std']:.3g}" if fitted
                                               else " (fixed)"))
    print(f"{'rms residual':18s} {summary['rms_residual_m']:.4g} m"
          + (f" (log amplitude {result.rms_log_residual:.3g})"
             if result.rms_log_residual is not None else ""))
    print(f"{'iterations':18s} {summary['iterations']} (converged; {summary['optimizer']}, "
          f"{summary['loss']} loss)")
