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
                   "(default: the gear file's bearing_stiffness_loa/_oloa)")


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


def bearings_for(args, pair_file):
    """The :class:`~gearjax.dynamics.six_dof.Bearings` for ``--dof 6`` (None for one DOF)."""
    if args.dof != "6":
        return None
    stiffness = None
    if args.bearing_stiffness is not None:
        text = args.bearing_stiffness.strip().lower()
        stiffness = math.inf if text in ("inf", "rigid") else quantity(
            "--bearing-stiffness", args.bearing_stiffness, "stiffness")
        if not stiffness >= 1e3:
            raise GearInputError("--bearing-stiffness", args.bearing_stiffness,
                                 "must be at least 1e3 N/m, or 'inf' (rigid)")
    return pair_file.bearings(stiffness)
