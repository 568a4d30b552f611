"""Options of the six-DOF pair (``--dof 6``), shared by ``simulate`` and ``sweep``."""

from __future__ import annotations

import math

from ..errors import GearInputError
from .common import quantity


def add_dof_options(p) -> None:
    p.add_argument("--dof", choices=("1", "6"), default="1",
                   help="1: the torsional single-DOF model; 6: rotations and translations "
                   "along and off the line of action on bearings, linear mesh (default 1)")
    p.add_argument("--bearing-stiffness", metavar="Q", help="--dof 6: bearing stiffness of "
                   "both gears in both directions, e.g. '1e8 N/m' or 'inf' for rigid "
                   "(default: the gear file's bearing_stiffness_loa/_oloa); sweep: a comma "
                   "list sweeps it, e.g. '5e7,1e8,2e8,inf'")


def resolve_contact(args) -> None:
    """``--contact`` defaults to nonlinear for one DOF and linear for six (the only mesh the
    six-DOF model has); an explicit nonlinear with ``--dof 6`` is refused."""
    if args.dof == "6":
        if args.contact == "nonlinear":
            raise GearInputError("--contact", "nonlinear", "the six-DOF model (--dof 6) has "
                                 "the linear mesh only: use --contact linear or --dof 1")
        args.contact = "linear"
    elif args.contact is None:
        args.contact = "nonlinear"
    if args.dof == "1" and args.bearing_stiffness is not None:
        raise GearInputError("--bearing-stiffness", args.bearing_stiffness,
                             "is used only with --dof 6")


def bearings_for(args, pair_file, many: bool = False):
    """The :class:`~gearjax.dynamics.bearings.Bearings` for ``--dof 6`` (None for one DOF).

    ``--bearing-stiffness`` may be a comma list where ``many`` (the sweep): with more than one
    value the result is a list of ``(stiffness, Bearings)`` cases in increasing stiffness."""
    if args.dof != "6":
        return None
    if args.bearing_stiffness is None:
        return pair_file.bearings(None)
    values = [_stiffness(args.bearing_stiffness, text)
              for text in args.bearing_stiffness.split(",")]
    if len(values) > 1 and not many:
        raise GearInputError("--bearing-stiffness", args.bearing_stiffness,
                             "takes one value here (a list sweeps: gearjax sweep)")
    if any(b <= a for a, b in zip(values, values[1:], strict=False)):
        raise GearInputError("--bearing-stiffness", args.bearing_stiffness,
                             "values must increase and not repeat ('inf' last)")
    if len(values) == 1:
        return pair_file.bearings(values[0])
    return [(k, pair_file.bearings(k)) for k in values]


def _stiffness(option_text: str, text: str) -> float:
    text = text.strip()
    if text.lower() in ("inf", "rigid"):
        return math.inf
    k = quantity("--bearing-stiffness", text, "stiffness")
    if not k >= 1e3:
        raise GearInputError("--bearing-stiffness", option_text,
                             "must be at least 1e3 N/m, or 'inf' (rigid)")
    return k
