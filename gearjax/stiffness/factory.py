"""Build a stiffness model by name, as the CLI and the sweeps do."""

from __future__ import annotations

from pathlib import Path

from ..errors import GearInputError
from ..gearfile import PairFile
from ._model import Scaled, StiffnessModel, mean_stiffness, scale_to_mean
from .energy import PotentialEnergy
from .ideal import EqualSharing
from .ltca import LoadedContact
from .tables import PairCurve, load_pair_curve, load_static_analysis
from .tabulated import CurveInterpolant, Tabulated

MODELS = ("ideal", "analytical", "ltca", "table")


def unwrap(stiffness):
    """The model under any :class:`Scaled` and :class:`Tabulated` wrappers."""
    while isinstance(stiffness, (Scaled, Tabulated)):
        stiffness = stiffness.base if isinstance(stiffness, Scaled) else stiffness.source
    return stiffness


def class_name(stiffness) -> str:
    """The model's class with its wrappers, e.g. ``Scaled(Tabulated(LoadedContact))``."""
    inner = (stiffness.base if isinstance(stiffness, Scaled) else
             stiffness.source if isinstance(stiffness, Tabulated) else None)
    name = type(stiffness).__name__
    return f"{name}({class_name(inner)})" if inner is not None else name


def model_name(stiffness) -> str:
    """The CLI name of a stiffness model (``ideal``, ``analytical``, ``ltca``, ``table``),
    with ``(scaled to a mean)`` when it is scaled."""
    base = unwrap(stiffness)
    if isinstance(stiffness, EqualSharing):
        name = "ideal"
    elif isinstance(base, LoadedContact):
        name = "ltca"
    elif isinstance(base, PairCurve):
        name = "table"
    elif isinstance(base, PotentialEnergy):
        name = "analytical"
    else:
        name = type(base).__name__
    return name + (" (scaled to a mean)" if isinstance(stiffness, Scaled) else "")


def load_table(pair, path: str | Path):
    """A :class:`PairCurve` from either table layout, chosen by the CSV header."""
    from ..reading import read_table

    path = Path(path)
    header, _ = read_table(path, "--table")
    header = ",".join(header)
    if header.split(",")[0].strip() == "phase":
        return load_static_analysis(pair, path)
    return load_pair_curve(pair, path)


def build_stiffness(
    pair_file: PairFile,
    model: str = "ltca",
    *,
    table: str | Path | None = None,
    torque: float | None = None,
    mean: float | None = None,
    tabulate: bool = True,
    form: str = "secant",
) -> StiffnessModel:
    """Make a stiffness model.

    Args:
        pair_file: the loaded gear file (pair, default torque, tip relief).
        model: ``ideal`` (equal load sharing), ``analytical`` (potential energy, springs in
            parallel), ``ltca`` (loaded tooth contact on the potential-energy or the tabulated
            pair stiffness) or ``table``.
        table: CSV for ``table`` (or the base curve of ``ltca``).
        torque: pinion torque (N m) for ``ltca``; default the file's ``operating.input_torque``.
        mean: scale the model to this mean mesh stiffness (N/m). For ``ideal`` the default is
            the mean of the potential-energy model.
        tabulate: hand the ``ltca`` model over as its :class:`Tabulated` interpolant (one
            contact analysis at build time instead of one per call; agrees to about 1e-12,
            but is not differentiable with respect to the contact analysis's own inputs),
            and run that analysis on the potential-energy curve's :class:`CurveInterpolant`
            (3e-15 of the curve; a smaller compiled program).
        form: ``secant`` (the paper's ``N_j / delta``) or ``tangent`` (``k_j`` with the gaps
            as errors ``e_j``) for ``ltca``.
    """
    pair = pair_file.pair
    if model not in MODELS:
        raise GearInputError("--model", model, f"must be one of {', '.join(MODELS)}")
    if mean is not None and not mean > 0:
        raise GearInputError("--mean-stiffness", mean, "must be greater than zero")
    if model == "table" and table is None:
        raise GearInputError("--table", None, "is required by the table stiffness model")
    if table is not None and model not in ("table", "ltca"):
        raise GearInputError("--table", str(table), "is used only by --model table or ltca")
    if form != "secant" and model != "ltca":
        raise GearInputError("--stiffness-form", form, "applies to --model ltca only (the "
                             "other models have no loaded state to take a tangent at)")
    if model == "ideal":
        k = mean if mean is not None else float(mean_stiffness(PotentialEnergy(pair)))
        return EqualSharing(pair, k)
    base = load_table(pair, table) if table is not None else PotentialEnergy(pair)
    if model == "ltca":
        torque = torque if torque is not None else pair_file.input_torque
        if torque is None:
            raise GearInputError("--torque", None, "is required by the ltca model (no "
                                 "operating.input_torque in the gear file)")
        if tabulate and isinstance(base, PotentialEnergy):
            base = CurveInterpolant(base)  # a smaller compiled contact analysis
        base = LoadedContact(pair, base, torque, relief=pair_file.tip_relief(), form=form)
        if tabulate:
            base = Tabulated(base)
    return scale_to_mean(base, mean) if mean is not None else base
