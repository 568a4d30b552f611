"""What every command shares: the parser class, option groups, value parsing and output.

Parsing rules (all commands):

* a bare number is SI; a quantity is a string with units, e.g. ``'2000 lbf*in'``; numbers and
  quantities are at most :data:`~gearjax.reading.MAX_FIELD_CHARS` characters;
* lists are comma-separated; a ``START:STOP:STEP`` range includes STOP; a list given
  unsorted or with repeats is sorted and de-duplicated, and stderr says so;
* every error names the option as typed, the value as typed and what is allowed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from ..errors import GearInputError
from ..reading import MAX_MAGNITUDE, check_length

MAX_SWEEP_POINTS = 200_000
"""Largest sweep (speeds x mu x zeta x torque) run without ``--force``."""

MAX_OUTPUT_BYTES = 2 * 2**30
"""Largest estimated output (bytes) written without ``--force``."""

MAX_LIST = 1_000_000
"""Largest list or range accepted at all (a bigger one would not fit in memory)."""

MAX_SPEED_RPM = 1e7
"""Fastest pinion speed any command accepts (rpm); the slowest is set by the substep limit."""
SPEEDS_ALLOWED = f"speeds must lie in (0, {MAX_SPEED_RPM:g}] rpm"


def speed_allowed(rpm: float) -> bool:
    """Whether a pinion speed (rpm) is one a speed list may hold (:data:`SPEEDS_ALLOWED`)."""
    return 0 < rpm <= MAX_SPEED_RPM


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage block
        command = self.prog.split()[-1]
        hint = "gearjax --help" if command == "gearjax" else f"gearjax {command} --help"
        self.exit(2, f"gearjax: error: {message} (see '{hint}')\n")


def warn(message: str) -> None:
    print(f"gearjax: warning: {message}", file=sys.stderr)


LOSS_ABOVE_INPUT = ("the dynamic loads are far outside the range where friction from the "
                    "nominal kinematics at constant speed holds")
"""Why an efficiency outside [0, 1] is no answer (``simulate``'s and ``sweep``'s warnings)."""


def add_pair_options(p: argparse.ArgumentParser, required: bool = True) -> None:
    group = p.add_mutually_exclusive_group(required=required)
    group.add_argument("--preset", metavar="NAME", help="built-in gear pair, e.g. nasa-art"
                       + ("" if required else " (default nasa-art)"))
    group.add_argument("--pair", metavar="FILE.toml", help="gear definition file")
    p.add_argument("--tooth-elasticity", choices=("auto", "plane-strain", "plane-stress"),
                   help="elastic state of the tooth stiffness integrals (default: the gear "
                   "file's material.tooth_elasticity, else auto: plane strain for a face of at "
                   "least 5 modules)")


def load(args):
    """The gear file of ``--preset``/``--pair``, with ``--tooth-elasticity`` applied."""
    import dataclasses

    from ..design import resolve_elasticity
    from ..gearfile import load_pair, load_preset

    pair_file = load_preset(args.preset) if args.preset is not None else load_pair(args.pair)
    choice = getattr(args, "tooth_elasticity", None)
    if choice is not None:
        pair = pair_file.pair
        choice = resolve_elasticity(choice, (pair.pinion, pair.gear), float(pair.module))
        pair_file = dataclasses.replace(pair_file, pair=dataclasses.replace(
            pair, tooth_elasticity=choice))
    return pair_file


def warn_tooth_model(pair) -> None:
    """The tooth model's validity warnings on stderr (after a command's results)."""
    from ..stiffness.energy import tooth_model_warnings

    for line in tooth_model_warnings(pair):
        warn(line)


def quantity(option: str, text, dimension: str):
    """``text`` as an SI float of ``dimension`` (``None`` stays ``None``)."""
    from ..units import parse_quantity

    if text is None:
        return None
    check_length(option, text)
    try:
        value = float(text)  # a bare number is SI
    except ValueError:
        value = text
    number = parse_quantity(option, value, dimension)
    if abs(number) > MAX_MAGNITUDE:
        raise GearInputError(option, text, f"magnitude above {MAX_MAGNITUDE:g} is not physical")
    return number


def number(option: str, text: str, low: float = 0.0, high: float = math.inf,
           open_low: bool = False) -> float:
    """A finite number in ``[low, high]`` (``(low, high]`` with ``open_low``)."""
    check_length(option, text)
    try:
        value = float(text)
    except ValueError:
        raise GearInputError(option, text, "must be a number") from None
    low_ok = value > low if open_low else value >= low
    if not (math.isfinite(value) and low_ok and value <= high):
        bound = f"> {low:g}" if open_low else f">= {low:g}"
        upper = f" and <= {high:g}" if math.isfinite(high) else ""
        raise GearInputError(option, text, f"must be a finite number {bound}{upper}")
    return value


def integer(option: str, value: int, low: int, high: int, why: str = "") -> int:
    if not low <= value <= high:
        raise GearInputError(option, value, f"must be an integer from {low} to {high}{why}")
    return value


def positive_torque(option: str, text) -> float | None:
    torque = quantity(option, text, "torque")
    if torque is not None and not torque > 0:
        raise GearInputError(option, text, "must be greater than zero")
    return torque


def torque(args, pair_file) -> float:
    """``--torque`` (with units), else the gear file's ``[operating] input_torque``."""
    value = positive_torque("--torque", args.torque)
    if value is not None:
        return value
    if pair_file.input_torque is None:
        raise GearInputError("--torque", None, f"is required: {pair_file.source or 'the pair'} "
                             "has no [operating] input_torque")
    return pair_file.input_torque


def add_stiffness_options(p, default_model: str, flag: str) -> None:
    from ..stiffness.factory import MODELS

    p.add_argument(flag, dest="model", default=default_model, choices=MODELS,
                   help=f"stiffness model (default {default_model})")
    p.add_argument("--table", metavar="FILE.csv",
                   help="stiffness table (model table or ltca; default none)")
    p.add_argument("--stiffness-form", choices=("secant", "tangent"), default="secant",
                   help="LTCA stiffness handed to the dynamics: secant N_j/delta (the paper's, "
                   "default) or tangent dN_j/d delta with the unloaded gaps as errors")
    p.add_argument("--mean-stiffness", metavar="Q",
                   help="scale the stiffness to this mean, e.g. '4.56e6 lbf/in' (SI if bare; "
                   "default: no scaling)")


def add_friction_options(p, many: bool = False) -> None:
    """``--friction-law``, ``--friction-table``, ``--slip-velocity``, ``--friction-scale``."""
    p.add_argument("--friction-law", default="coulomb", metavar="LAW",
                   help="coulomb (constant --mu, the paper's), benedict-kelley, xu-kahraman, "
                   "iso-tr-14179-2 (from the gear file's [lubricant]) or table "
                   "(--friction-table) (default coulomb)")
    p.add_argument("--friction-table", metavar="FILE.csv", help="the table law: a CSV with "
                   "columns slide_to_roll,mu or position_mm,mu (position from the pitch point "
                   "along the line of action, negative in the approach)")
    p.add_argument("--slip-velocity", metavar="Q", help="smooth friction reversal "
                   "-tanh(v_s / v_0) with this v_0, e.g. '0.1 m/s' (default: the exact sign)")
    p.add_argument("--friction-scale", metavar="LIST" if many else "X",
                   help="with a law other than coulomb: scale factor" + ("s" if many else "")
                   + " on it (default 1; --mu is then not used)")


def friction_law(args, pair_file):
    """The friction law of ``--friction-law`` and its options."""
    from ..friction import LUBRICATED_LAWS, TableLaw, make_law

    slip = quantity("--slip-velocity", args.slip_velocity, "velocity")
    if slip is not None and not 1e-6 <= slip <= 100:
        raise GearInputError("--slip-velocity", args.slip_velocity, "must lie in 1e-6 ... 100 "
                             "m/s")
    name = args.friction_law
    if args.friction_table and name != "table":
        raise GearInputError("--friction-table", args.friction_table, "needs --friction-law "
                             "table")
    table = lubricant = None
    if name == "table":
        from ..reading import read_friction_table

        if not args.friction_table:
            raise GearInputError("--friction-law", name, "needs --friction-table FILE.csv")
        variable, x, mu = read_friction_table(args.friction_table)
        table = TableLaw(x, mu, variable)
    elif name in LUBRICATED_LAWS:
        lubricant = pair_file.friction_lubricant()
    return make_law(name, lubricant, table, slip, pair_file.pair)


def friction_values(args, law, default_mu: str) -> tuple[str, str]:
    """``(option, text)`` of the friction values: ``--mu`` for the Coulomb law, else
    ``--friction-scale`` (default 1); the other one must not be given."""
    if law.name == "coulomb":
        if args.friction_scale is not None:
            raise GearInputError("--friction-scale", args.friction_scale, "scales a friction "
                                 "law; with --friction-law coulomb give --mu")
        return "--mu", default_mu if args.mu is None else args.mu
    if args.mu is not None:
        raise GearInputError("--mu", args.mu, f"is the Coulomb coefficient; with "
                             f"--friction-law {law.name} give --friction-scale (default 1)")
    return "--friction-scale", "1" if args.friction_scale is None else args.friction_scale


def friction_label(model, op) -> str:
    """``mu = 0.1`` or ``xu-kahraman x 1`` for titles."""
    if model.friction.name == "coulomb":
        return f"mu = {float(op.mu):g}"
    return f"{model.friction.name} friction x {float(op.mu):g}"


def friction_summary(model, op) -> dict:
    """The friction law and, for a law, its scale and the range of ``mu mu_j`` over the pairs
    in contact during one cycle (at this speed and torque)."""
    import jax.numpy as jnp

    from ..dynamics.model import friction_signs

    out = {"friction_law": model.friction.describe()}
    if model.friction.name == "coulomb" and model.friction.is_constant:
        return out
    t = model.slot_terms(jnp.linspace(0.0, 1.0, 513)[:-1])
    g = np.abs(np.asarray(friction_signs(model, t, op.speed, op.torque))) * float(op.mu)
    on = np.asarray(t["kappa"]) > 0
    out["friction_scale"] = float(op.mu)
    out["friction_coefficient_min"] = float(g[on].min())
    out["friction_coefficient_max"] = float(g[on].max())
    out["friction_coefficient_mean"] = float(g[on].mean())
    return out


def build_stiffness(args, pair_file, torque_value):
    from ..stiffness.factory import build_stiffness as build

    mean = quantity("--mean-stiffness", args.mean_stiffness, "stiffness")
    if mean is not None and not 1e3 <= mean <= 1e13:
        raise GearInputError("--mean-stiffness", args.mean_stiffness, "must lie in the physical "
                             "range 1e3 ... 1e13 N/m (steel spur gears: 1e8 ... 1e10)")
    return build(pair_file, args.model, table=args.table, torque=torque_value, mean=mean,
                 form=args.stiffness_form)


def add_output_options(p, out_required: bool = False, json_help: str = "") -> None:
    p.add_argument("--out", required=out_required, metavar="FILE.csv",
                   help="write the samples as CSV" + ("" if out_required else " (default: none)"))
    p.add_argument("--plot", metavar="FILE.png", help="write a figure; the suffix picks the "
                   "format (.png, .pdf, .svg, ...; default: none)")
    p.add_argument("--json", action="store_true",
                   help=json_help or "print the summary as one JSON object in SI units")


def check_outputs(args) -> None:
    """Validate ``--out`` and ``--plot`` before any work is done."""
    from ..writing import FIGURE_FORMATS, check_output_path

    if getattr(args, "out", None) is not None:
        check_output_path("--out", args.out)
    if getattr(args, "plot", None) is not None:
        check_output_path("--plot", args.plot, FIGURE_FORMATS)


def finite_columns(columns: dict, what: str) -> None:
    """Refuse to write or report non-finite results: the solve failed somewhere."""
    from ..errors import SolverError

    for name, col in columns.items():
        arr = np.asarray(col, dtype=float)
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.nonzero(bad.ravel())[0][0])
            raise SolverError(f"{what}: {name} is not finite (row {row + 1} = {arr.ravel()[row]}) "
                              "- not converged; nothing was written")


def write_csv(path: str, columns: dict) -> None:
    from ..writing import write_text

    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    rows = "\n".join(",".join(f"{v:.12g}" for v in row) for row in data)
    write_text(path, ",".join(names) + "\n" + rows + "\n", "--out")


def save_figure(ax, path: str) -> None:
    from ..writing import save_figure as save

    save(ax.figure if hasattr(ax, "figure") else ax, path, "--plot")


def fmt(value) -> str:
    """A value for a human summary: 5 significant digits, no ``-0``, lists shortened, a dict
    as ``key: value`` pairs."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        if value == 0 or not math.isfinite(value):
            return "0" if value == 0 else str(value)
        text = f"{value:.5g}"
        return text
    if isinstance(value, (list, tuple)):
        items = [fmt(v) for v in value[:8]]
        return "[" + ", ".join(items) + (", ..." if len(value) > 8 else "") + "]"
    if isinstance(value, dict):  # e.g. order -> amplitude
        return ", ".join(f"{k}: {fmt(v)}" for k, v in value.items())
    return str(value)


def print_summary(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:{width}s}  {fmt(value)}")


def _float(option: str, text: str) -> float | None:
    try:
        return float(check_length(option, text))
    except ValueError:
        return None


def range_or_list(option: str, text: str, valid=None, allowed: str = "") -> np.ndarray:
    """``START:STOP:STEP`` (STOP included) or a comma list, as floats; sorted, unique; every
    value ``valid`` (where given; else refused, ``allowed`` saying what is)."""
    if ":" not in text:
        return np.asarray(number_list(option, text, valid=valid, allowed=allowed))
    parts = [_float(option, x) for x in text.split(":")]
    if len(parts) != 3 or None in parts:
        raise GearInputError(option, text, "must be START:STOP:STEP (STOP included, STEP > 0) "
                             "or a comma-separated list")
    start, stop, step = parts
    if not all(math.isfinite(v) for v in parts):
        raise GearInputError(option, text, "START, STOP and STEP must be finite")
    if not step > 0 or stop < start:
        raise GearInputError(option, text, "needs STEP > 0 and STOP >= START")
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > MAX_LIST:
        raise GearInputError(option, text, f"gives {count:.4g} values; at most {MAX_LIST:,} "
                             f"(STEP at least {(stop - start) / (MAX_LIST - 1):.4g})")
    values = start + step * np.arange(count)
    if valid is not None and not all(valid(v) for v in values):
        raise GearInputError(option, text, allowed)
    return values


def number_list(option: str, text: str, dimension: str | None = None, sort: bool = True,
                valid=None, allowed: str = "") -> tuple[float, ...]:
    """A comma-separated list of numbers (or quantities of ``dimension``); sorted and unique
    unless ``sort`` is false (then in the order given). Where ``valid`` is given, a value for
    which it is false is refused (``allowed`` says what is), before any note on the order: a
    refused list gets its one error line alone."""
    if not text.strip():
        raise GearInputError(option, text, "is empty: give a value or a comma-separated list")
    items = text.split(",")
    if len(items) > MAX_LIST:
        raise GearInputError(option, f"{len(items)} values", f"at most {MAX_LIST:,} values")
    values = []
    for item in items:
        item = item.strip()
        if not item:
            raise GearInputError(option, text, "has an empty item; write e.g. '0,0.1'")
        value = _float(option, item)
        if value is None:
            if dimension is None:
                raise GearInputError(option, item, "is not a number (the list is "
                                     "comma-separated)")
            value = quantity(option, item, dimension)
        if not math.isfinite(value):
            raise GearInputError(option, item, "must be finite")
        values.append(value)
    if valid is not None and not all(valid(v) for v in values):
        raise GearInputError(option, text, allowed)
    if not sort:
        return tuple(values)
    unique = sorted(set(values))
    if unique != values:
        notes = (["sorted"] if values != sorted(values) else []) + (
            ["repeats removed"] if len(unique) < len(values) else [])
        what = ", ".join(notes)
        warn(f"{option}: {what}; using {', '.join(f'{v:g}' for v in unique[:6])}"
             + (" ..." if len(unique) > 6 else ""))
    return tuple(unique)


def slot_labels(model) -> list[str]:
    return [f"pair{j}" if j >= 0 else "pair_next" for j in model.slots]


def mm(x: float) -> str:
    x = 0.0 if abs(x) < 1e-12 else x  # no '-1.04e-14 mm'
    return f"{x * 1e3:.6g} mm ({x / 0.0254:.6g} in)"
