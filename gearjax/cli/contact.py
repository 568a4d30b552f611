"""Options of the nonlinear mesh, shared by ``simulate`` and ``sweep``."""

from __future__ import annotations

import math

from ..errors import GearInputError
from .common import number, quantity


def add_contact_options(p) -> None:
    p.add_argument("--contact", choices=("nonlinear", "linear"), default=None,
                   help="nonlinear mesh (contact loss, backlash, back-side impacts) or the "
                   "linear mesh (default nonlinear; linear with --dof 6)")
    p.add_argument("--backlash", metavar="Q", help="nonlinear: normal backlash along the line of "
                   "action, e.g. '0.1 mm' (default: the gear file's, else the tooth geometry)")
    p.add_argument("--back-side-phase", metavar="X", help="nonlinear: back-side mesh phase "
                   "phi_b in mesh cycles, [0, 1) (default: from the tooth geometry)")


def contact_for(args, pair_file):
    """The :class:`~gearjax.dynamics.contact.Contact` from ``--backlash``, ``--back-side-phase``
    and the gear file (``[mesh] backlash``), else from the tooth geometry."""
    from ..dynamics.contact import Contact

    backlash = pair_file.backlash
    if args.backlash is not None:
        backlash = quantity("--backlash", args.backlash, "length")
        if not (backlash >= 0 and math.isfinite(backlash)):
            raise GearInputError("--backlash", args.backlash,
                                 "must be a finite length >= 0 (along the line of action)")
    phase = None
    if args.back_side_phase is not None:
        try:
            phase = number("--back-side-phase", args.back_side_phase, 0.0, 1.0)
        except GearInputError:
            phase = 1.0
        if phase >= 1:
            raise GearInputError("--back-side-phase", args.back_side_phase,
                                 "must lie in [0, 1) mesh cycles")
    return Contact.from_pair(pair_file.pair, backlash, phase)


def start_state(args):
    """``--start-dte`` and ``--start-rate`` (both or neither), SI."""
    if (args.start_dte is None) != (args.start_rate is None):
        missing = "--start-rate" if args.start_rate is None else "--start-dte"
        raise GearInputError(missing, None, "give both --start-dte and --start-rate, or neither")
    if args.start_dte is None:
        return None
    return (quantity("--start-dte", args.start_dte, "length"),
            quantity("--start-rate", args.start_rate, "velocity"))
