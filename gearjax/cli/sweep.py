"""``gearjax sweep``: the main job, a speed sweep that writes netCDF results and figures.

Before any work the size of the request is estimated (points, bytes of output, a rough time)
and printed when large; above :data:`~gearjax.cli.common.MAX_SWEEP_POINTS` points or
:data:`~gearjax.cli.common.MAX_OUTPUT_BYTES` bytes it is refused unless ``--force``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from ..errors import GearInputError
from .common import (
    LOSS_ABOVE_INPUT,
    MAX_OUTPUT_BYTES,
    MAX_SWEEP_POINTS,
    SPEEDS_ALLOWED,
    add_friction_options,
    add_pair_options,
    add_stiffness_options,
    friction_law,
    friction_values,
    integer,
    load,
    number_list,
    quantity,
    range_or_list,
    speed_allowed,
    warn,
)
from .contact import add_contact_options, contact_for
from .six_dof import add_dof_options, bearings_for, resolve_contact

MAX_SAMPLES = 4096

_SECONDS_PER_POINT = {"linear": 2e-4, "nonlinear": 3e-2, "six_dof": 6e-3}
"""Rough cost per point on a 2-core CPU, warm (RESULTS.md), for the estimate printed."""


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="speed sweep (the main job): netCDF results and figures",
                       description="With no arguments: the paper's study on NASA-ART "
                       "(1000-15000 rpm in 10 rpm steps, mu = 0 and 0.1, 2000 lbf in, mean "
                       "stiffness 4.56e6 lbf/in) plus its torque study at 2000 rpm.")
    add_pair_options(p, required=False)
    p.add_argument("--speed-rpm", default="1000:15000:10", metavar="START:STOP:STEP",
                   help="speeds in rpm, STOP included, or a comma list (default 1000:15000:10)")
    p.add_argument("--torque", metavar="Q[,Q...]",
                   help="pinion torque(s), e.g. '2000 lbf*in' (default: the gear file's)")
    p.add_argument("--mu", metavar="LIST", help="Coulomb friction coefficients "
                   "(default 0,0.1)")
    p.add_argument("--damping-ratio", default="0.05", metavar="LIST",
                   help="damping ratios (default 0.05)")
    add_stiffness_options(p, "ltca", "--stiffness")
    add_friction_options(p, many=True)
    p.add_argument("--friction-on-elastic-only", action="store_true",
                   help="the paper's Eq. 9 variant (default off)")
    p.add_argument("--samples-per-cycle", type=int, default=256, metavar="N",
                   help=f"DTE samples per mesh cycle, 8 to {MAX_SAMPLES} (default 256)")
    add_contact_options(p)
    add_dof_options(p)
    p.add_argument("--direction", choices=("up", "down", "both"), default="both",
                   help="nonlinear: run-up, coast-down or both (default both)")
    p.add_argument("--out", default="gearjax-sweep", metavar="DIR",
                   help="output folder (default gearjax-sweep)")
    p.add_argument("--force", action="store_true", help=f"run sweeps above "
                   f"{MAX_SWEEP_POINTS:,} points or {MAX_OUTPUT_BYTES / 2**30:.0f} GiB "
                   "(default: refuse)")
    p.add_argument("--quiet", action="store_true", help="no progress output (default: shown)")
    p.set_defaults(func=run)


_POSITIVE = {"valid": lambda v: v > 0, "allowed": "values must be greater than zero"}


def _within(high: float) -> dict:
    return {"valid": lambda v: 0 <= v <= high, "allowed": f"values must lie in [0, {high:g}]"}


def _estimate(args, points: int, n: int, quiet: bool) -> None:
    directions = 2 if args.contact == "nonlinear" and args.direction == "both" else 1
    points *= directions
    per_point = {"nonlinear": 2, "linear": 1}[args.contact] if args.dof == "1" else 8
    size = points * (n * 8 * per_point + 400)
    seconds = points * _SECONDS_PER_POINT["six_dof" if args.dof == "6" else args.contact]
    if (points > MAX_SWEEP_POINTS or size > MAX_OUTPUT_BYTES) and not args.force:
        raise GearInputError("--speed-rpm", args.speed_rpm, f"with the other lists gives "
                             f"{points:,} points, about {size / 2**30:.2f} GiB and "
                             f"{seconds / 60:,.0f} min; at most {MAX_SWEEP_POINTS:,} points "
                             f"and {MAX_OUTPUT_BYTES / 2**30:.0f} GiB without --force")
    if points > 20_000 or size > 100e6:
        print(f"gearjax: sweep of {points:,} points: about {size / 1e6:,.0f} MB of netCDF and "
              f"{seconds / 60:.1f} min on 2 CPU cores (rough)", file=sys.stderr)


def _warn_efficiency(name: str, ds) -> None:
    """Warn (stderr) where a point's mesh power loss exceeds its input power: an efficiency
    outside [0, 1] is no physical steady state of this model (absurd friction)."""
    if ds is None or "efficiency" not in ds:
        return
    eff = np.asarray(ds["efficiency"], dtype=float)
    bad = np.isfinite(eff) & ((eff < 0) | (eff > 1))
    if bad.any():
        warn(f"{name}: at {int(bad.sum())} of {eff.size} points the mesh power loss is more "
             f"than the input power (efficiency outside [0, 1], from {eff[bad].min():.4g} to "
             f"{eff[bad].max():.4g}): {LOSS_ABOVE_INPUT}")


def run(args) -> None:
    from ..study import StudySettings, paper_mean_stiffness, run_study

    start = time.perf_counter()
    if args.preset is None and args.pair is None:  # ('' is refused, not taken as unset)
        args.preset = "nasa-art"
    explicit_contact = args.contact
    resolve_contact(args)
    n = integer("--samples-per-cycle", args.samples_per_cycle, 8, MAX_SAMPLES)
    speeds = range_or_list("--speed-rpm", args.speed_rpm, valid=speed_allowed,
                           allowed=SPEEDS_ALLOWED)
    pair_file = load(args)
    law = friction_law(args, pair_file)
    mu_option, mu_text = friction_values(args, law, "0,0.1")
    mus = number_list(mu_option, mu_text, **_within(10.0))
    zetas = number_list("--damping-ratio", args.damping_ratio, **_within(100.0))
    torques = (number_list("--torque", args.torque, "torque", **_POSITIVE)
               if args.torque is not None else None)
    cases = (len(args.bearing_stiffness.split(","))
             if args.dof == "6" and args.bearing_stiffness else 1)
    _estimate(args, len(speeds) * len(mus) * len(zetas) * len(torques or (1,)) * cases, n,
              args.quiet)
    if torques is None:
        if pair_file.input_torque is None:
            raise GearInputError("--torque", None, f"is required: {pair_file.source} has no "
                                 "[operating] input_torque")
        torques = (pair_file.input_torque,)
    if args.mean_stiffness is None:
        mean = paper_mean_stiffness() if (args.preset or "").lower() == "nasa-art" else None
    elif args.mean_stiffness.lower() == "none":
        mean = None
    else:
        mean = quantity("--mean-stiffness", args.mean_stiffness, "stiffness")
        if not 1e3 <= mean <= 1e13:
            raise GearInputError("--mean-stiffness", args.mean_stiffness, "must lie in the "
                                 "physical range 1e3 ... 1e13 N/m")
    if pair_file.errors:
        from .sweep_hunting import run_hunting

        files = run_hunting(args, pair_file, speeds, mus, zetas, torques, mean, n,
                            explicit_contact, (lambda *a: None) if args.quiet else print)
        for path in files:
            print(path)
        return
    default_study = args.torque is None
    settings = StudySettings(
        speed_rpm=speeds, mu=mus, damping_ratio=zetas, torque=torques,
        stiffness=args.model, stiffness_form=args.stiffness_form, table=args.table,
        mean_stiffness=mean,
        friction_on_elastic_only=args.friction_on_elastic_only,
        torque_study=tuple(torques[0] * np.linspace(0.25, 1.5, 11)) if default_study else (),
        samples_per_cycle=n, contact=args.contact, direction=args.direction,
        bearings=bearings_for(args, pair_file, many=True), friction=law,
    )
    if args.contact == "nonlinear":
        contact = contact_for(args, pair_file)
        settings.backlash = float(contact.backlash)
        settings.back_side_phase = contact.back_side_phase
    results = run_study(pair_file, settings, args.out, progress=not args.quiet,
                        log=(lambda *a: None) if args.quiet else print)
    for path in results["files"]:
        print(path)
    for name in ("sweep", "torque_study"):
        _warn_efficiency(f"{name}.nc", results.get(name))
    if not args.quiet:
        print(f"done in {time.perf_counter() - start:.1f} s")
