"""The parts of a gear file (:mod:`gearjax.gearfile`): one value with its units and physical
range, a section and its keys, and the optional data (tooth errors, a measured transmission
error, the lubricant, tip relief), each read and validated into SI units."""

from __future__ import annotations

from pathlib import Path

from .errors import GearInputError
from .reading import check_length
from .units import parse_quantity

_RELIEF_SHAPES = {"linear": 1, "parabolic": 2}
_LUBRICANT_KEYS = {"viscosity": "viscosity", "pressure_viscosity": "inverse_pressure",
                   "roughness": "length", "roughness_pinion": "length",
                   "roughness_gear": "length", "oil_type": None}

_RANGES = {
    "length": (1e-6, 100.0, "m"),
    "inverse_length": (1e-2, 1e6, "1/m"),
    "inertia": (1e-15, 1e8, "kg m^2"),
    "pressure": (1e6, 1e13, "Pa"),
    "mass": (1e-9, 1e7, "kg"),
    "density": (10.0, 1e5, "kg/m^3"),
    "torque": (1e-6, 1e9, "N m"),
    "stiffness": (1e3, 1e16, "N/m"),
    "damping": (1e-6, 1e10, "N s/m"),
}
"""Physically sensible magnitudes of gear-file values (SI): from a watch gear to a mill gear.
Values outside are refused before any work, so a typo cannot ask for terabytes."""


def value(key: str, raw, dimension: str) -> float:
    """One gear-file value: a number or a quantity string of sensible length and magnitude."""
    if isinstance(raw, str):
        check_length(key, raw)
    value = parse_quantity(key, raw, dimension)
    lo, hi, unit = _RANGES.get(dimension, (None, None, ""))
    if lo is not None and value != 0 and not lo <= abs(value) <= hi:
        raise GearInputError(key, raw, f"is outside the physical range {lo:g} ... {hi:g} {unit}")
    return value


def section(data: dict, name: str, required: bool = True) -> dict:
    if name not in data:
        if required:
            raise GearInputError(name, None, f"missing section [{name}]")
        return {}
    section = data[name]
    if not isinstance(section, dict):
        raise GearInputError(name, section, f"must be a table [{name}]")
    return section


def no_unknown(prefix: str, section: dict, allowed: set[str]) -> None:
    for key in section:
        if key not in allowed:
            raise GearInputError(f"{prefix}.{key}", section[key],
                                 f"unknown key; allowed: {', '.join(sorted(allowed))}")


def required(prefix: str, section: dict, key: str):
    if key not in section:
        raise GearInputError(f"{prefix}.{key}", None, "missing required key")
    return section[key]


def tooth_errors(label: str, section: dict, source: str) -> dict:
    """``pitch_errors`` (a list of lengths, or a CSV file with a ``pitch_error_m`` column,
    relative to the gear file), ``runout`` (length) and ``runout_phase`` (angle), in SI."""
    from .reading import numeric_columns, read_table

    out = {}
    raw = section.get("pitch_errors")
    if isinstance(raw, str):
        path = beside(raw, source)
        header, rows = read_table(path, f"{label}.pitch_errors")
        if "pitch_error_m" not in header:
            raise GearInputError(f"{label}.pitch_errors", raw, "the CSV needs a column "
                                 f"pitch_error_m (one row per tooth); it has {','.join(header)}")
        out["pitch_errors"] = numeric_columns(path, header, rows, ["pitch_error_m"])[
            "pitch_error_m"].tolist()
    elif raw is not None:
        if not isinstance(raw, list) or not raw:
            raise GearInputError(f"{label}.pitch_errors", raw, "must be a list with one length "
                                 "per tooth, e.g. [\"2 um\", \"-1 um\", ...], or a CSV file name")
        out["pitch_errors"] = [small_length(f"{label}.pitch_errors[{i}]", v)
                               for i, v in enumerate(raw)]
    if "runout" in section:
        out["runout"] = small_length(f"{label}.runout", section["runout"])
    if "runout_phase" in section:
        out["runout_phase"] = parse_quantity(f"{label}.runout_phase", section["runout_phase"],
                                             "angle")
    return out


def beside(raw: str, source: str) -> Path:
    """A file named in a gear file: relative to the gear file's folder."""
    relative = not Path(raw).is_absolute() and source and not source.startswith("preset")
    return Path(source).parent / raw if relative else Path(raw)


def te_table(raw, source: str) -> tuple[list[float], list[float]]:
    """``mesh.transmission_error``: a CSV with ``pinion_angle_deg,te_m`` over one pinion
    revolution (angles in degrees from 0, equally spaced; TE in m along the line of action)."""
    import math

    from .reading import numeric_columns, read_table

    if not isinstance(raw, str):
        raise GearInputError("mesh.transmission_error", raw, "must name a CSV file with the "
                             "columns pinion_angle_deg,te_m")
    path = beside(raw, source)
    header, rows = read_table(path, "mesh.transmission_error")
    if not {"pinion_angle_deg", "te_m"} <= set(header):
        raise GearInputError("mesh.transmission_error", raw, "the CSV needs the columns "
                             f"pinion_angle_deg,te_m; it has {','.join(header)}")
    cols = numeric_columns(path, header, rows, ["pinion_angle_deg", "te_m"])
    return [math.radians(a) for a in cols["pinion_angle_deg"]], cols["te_m"].tolist()


def small_length(key: str, raw) -> float:
    """A length that may be below the gear-file range (micrometre errors; 0 allowed)."""
    if isinstance(raw, str):
        check_length(key, raw)
    return parse_quantity(key, raw, "length")


def lubricant(data: dict) -> dict | None:
    """The ``[lubricant]`` section in SI (validated by :class:`~gearjax.friction.Lubricant`)."""
    from .friction import OIL_FACTORS, Lubricant

    part = section(data, "lubricant", required=False)
    if not part:
        return None
    no_unknown("lubricant", part, set(_LUBRICANT_KEYS))
    out = {}
    for key, dim in _LUBRICANT_KEYS.items():
        if dim is None or key not in part:
            continue
        if key.startswith("roughness"):  # below the length range; Lubricant checks 0 ... 10 um
            raw = part[key]
            if isinstance(raw, str):
                check_length(f"lubricant.{key}", raw)
            out[key] = parse_quantity(f"lubricant.{key}", raw, dim)
        else:
            out[key] = value(f"lubricant.{key}", part[key], dim)
    required("lubricant", part, "viscosity")
    if "roughness" in out and ("roughness_pinion" in out or "roughness_gear" in out):
        raise GearInputError("lubricant.roughness", part["roughness"], "give roughness or "
                             "roughness_pinion and roughness_gear, not both")
    if "roughness" in out:
        out["roughness"] = (out["roughness"], out["roughness"])
    else:
        for key in ("roughness_pinion", "roughness_gear"):
            required("lubricant", part, key)
        out["roughness"] = (out.pop("roughness_pinion"), out.pop("roughness_gear"))
    oil = part.get("oil_type", "mineral")
    if not isinstance(oil, str) or oil not in OIL_FACTORS:
        raise GearInputError("lubricant.oil_type", oil, f"must be one of {', '.join(OIL_FACTORS)}")
    out["oil_type"] = oil
    Lubricant(out["viscosity"], out.get("pressure_viscosity", 2e-8), out["roughness"], oil)
    return out


def relief(label: str, section: dict, values: dict) -> dict | None:
    amount = values.pop("tip_relief", None)
    start = values.pop("tip_relief_start_diameter", None)
    shape = section.get("tip_relief_shape", "linear")
    if not isinstance(shape, str) or shape not in _RELIEF_SHAPES:
        raise GearInputError(f"{label}.tip_relief_shape", shape,
                             f"must be one of {', '.join(_RELIEF_SHAPES)}")
    if amount is None and start is None:
        return None
    if amount is None or start is None:
        raise GearInputError(f"{label}.tip_relief", amount,
                             "give both tip_relief and tip_relief_start_diameter")
    if amount < 0:
        raise GearInputError(f"{label}.tip_relief", amount, "must be >= 0")
    return {"amount": amount, "start_diameter": start, "exponent": _RELIEF_SHAPES[shape]}
