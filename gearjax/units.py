"""Units at the edges: parse quantities given as strings with units, or bare SI numbers.

Inside gearjax everything is SI (m, kg, s, N, rad). A value read from a file or the command line
is either a string such as ``"3.372 in"`` or ``"30e6 psi"`` parsed by pint, or a bare number
taken to be in SI units already (so a bare angle is in radians). The common units (those of
the gear files, presets and examples: mm, in, lbf, psi, GPa, rpm, deg, ...) are converted by a
table checked against pint; pint reads the rest.
"""

from __future__ import annotations

import functools
import math
import re

from .errors import GearInputError

# Dimension names used by callers, mapped to pint dimensionality strings.
DIMENSIONS = {
    "length": "[length]",
    "inverse_length": "1/[length]",
    "angle": "",  # radians are dimensionless in pint
    "inertia": "[mass]*[length]**2",
    "pressure": "[mass]/[length]/[time]**2",
    "mass": "[mass]",
    "density": "[mass]/[length]**3",
    "torque": "[mass]*[length]**2/[time]**2",
    "force": "[mass]*[length]/[time]**2",
    "stiffness": "[mass]/[time]**2",
    "damping": "[mass]/[time]",
    "angular_speed": "1/[time]",
    "velocity": "[length]/[time]",
    "viscosity": "[mass]/[length]/[time]",
    "inverse_pressure": "[length]*[time]**2/[mass]",
    "dimensionless": "",
}

SI_UNITS = {
    "length": "m",
    "inverse_length": "1/m",
    "angle": "rad",
    "inertia": "kg*m**2",
    "pressure": "Pa",
    "mass": "kg",
    "density": "kg/m**3",
    "torque": "N*m",
    "force": "N",
    "stiffness": "N/m",
    "damping": "N*s/m",
    "angular_speed": "rad/s",
    "velocity": "m/s",
    "viscosity": "Pa*s",
    "inverse_pressure": "1/Pa",
    "dimensionless": "",
}

EXAMPLES = {
    "length": "'85.6 mm' or '3.372 in'",
    "inverse_length": "'8 /in'",
    "angle": "'25 deg'",
    "inertia": "'8.48e-3 lbf*s**2*in' or '9.6e-4 kg*m**2'",
    "pressure": "'30e6 psi' or '206 GPa'",
    "mass": "'1.2 kg'",
    "density": "'7850 kg/m**3'",
    "torque": "'2000 lbf*in' or '226 N*m'",
    "force": "'1412 lbf'",
    "stiffness": "'4.56e6 lbf/in' or '8e8 N/m'",
    "damping": "'500 N*s/m'",
    "angular_speed": "'1000 rpm'",
    "velocity": "'0.1 m/s'",
    "viscosity": "'10 mPa*s' or '10 cP'",
    "inverse_pressure": "'20 /GPa'",
    "dimensionless": "a number",
}


# The units of the gear files, presets and examples, with their SI factor and their exponents
# of (kilogram, metre, second). A value written in them is converted here without pint (whose
# import and registry cost about 0.3 s of every command); anything else goes to pint.
# tests/test_units.py checks every entry, and a set of compound units, against pint.
_G0 = 9.80665  # standard gravity (m/s**2), as pint and NIST define the pound-force
_LB = 0.45359237  # the international avoirdupois pound (kg)
_LBF = _LB * _G0
_FAST = {
    "m": (1.0, (0, 1, 0)), "cm": (1e-2, (0, 1, 0)), "mm": (1e-3, (0, 1, 0)),
    "um": (1e-6, (0, 1, 0)), "in": (0.0254, (0, 1, 0)), "ft": (0.3048, (0, 1, 0)),
    "kg": (1.0, (1, 0, 0)), "g": (1e-3, (1, 0, 0)), "lb": (_LB, (1, 0, 0)),
    "s": (1.0, (0, 0, 1)), "ms": (1e-3, (0, 0, 1)), "min": (60.0, (0, 0, 1)),
    "N": (1.0, (1, 1, -2)), "kN": (1e3, (1, 1, -2)), "lbf": (_LBF, (1, 1, -2)),
    "Pa": (1.0, (1, -1, -2)), "mPa": (1e-3, (1, -1, -2)), "kPa": (1e3, (1, -1, -2)),
    "MPa": (1e6, (1, -1, -2)), "GPa": (1e9, (1, -1, -2)),
    "psi": (_LBF / 0.0254**2, (1, -1, -2)), "ksi": (1e3 * _LBF / 0.0254**2, (1, -1, -2)),
    "cP": (1e-3, (1, -1, -1)), "rad": (1.0, (0, 0, 0)), "deg": (math.pi / 180, (0, 0, 0)),
    "rpm": (2 * math.pi / 60, (0, 0, -1)),
}
_SI_DIMENSIONS = {  # the exponents of (kg, m, s) of each dimension of SI_UNITS
    "length": (0, 1, 0), "inverse_length": (0, -1, 0), "angle": (0, 0, 0),
    "inertia": (1, 2, 0), "pressure": (1, -1, -2), "mass": (1, 0, 0),
    "density": (1, -3, 0), "torque": (1, 2, -2), "force": (1, 1, -2),
    "stiffness": (1, 0, -2), "damping": (1, 0, -1), "angular_speed": (0, 0, -1),
    "velocity": (0, 1, -1), "viscosity": (1, -1, -1), "inverse_pressure": (-1, 1, 2),
    "dimensionless": (0, 0, 0),
}
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_TERM = r"[A-Za-z]+(?:\*\*[+-]?\d)?"
_TEXT = re.compile(rf"\s*({_NUMBER})(?:(?:\s+|\s*(?=/))(/?{_TERM}(?:[*/]{_TERM})*))?\s*")
_PIECE = re.compile(r"([*/]?)([A-Za-z]+)(?:\*\*([+-]?\d))?")


def _fast(text: str, dimension: str) -> float | None:
    """``text`` in SI units of ``dimension`` where it is a number and units of :data:`_FAST`
    joined by ``*``, ``/`` and ``**n``, evaluated left to right as pint does; else None."""
    match = _TEXT.fullmatch(text)
    if match is None:
        return None
    number, units = match.groups()
    units = units or ""
    factor, dims = 1.0, (0, 0, 0)
    for op, name, power in _PIECE.findall(units):
        if name not in _FAST:
            return None
        f, d = _FAST[name]
        p = int(power or 1) * (-1 if op == "/" else 1)
        factor *= f**p
        dims = tuple(a + p * b for a, b in zip(dims, d, strict=True))
    if dims != _SI_DIMENSIONS[dimension]:
        return None  # pint words the error
    return float(number) * factor


@functools.cache
def registry():
    """The one pint registry of the package (``pint.UnitRegistry``), made on first use. Its
    parsed unit definitions are kept in the user cache folder (``GEARJAX_CACHE_DIR/units``
    when that is set), which makes building it about three times faster; without a writable
    cache folder it is built from scratch."""
    import pint

    from .cache_dirs import cache_dir

    try:
        return pint.UnitRegistry(cache_folder=cache_dir("units"))
    except Exception:  # an unwritable or damaged cache: the registry without it
        return pint.UnitRegistry()


def parse_quantity(key: str, value: object, dimension: str) -> float:
    """Convert ``value`` to a float in SI units of ``dimension``.

    Args:
        key: parameter name used in error messages.
        value: a string with units, or a bare int/float already in SI units.
        dimension: one of :data:`DIMENSIONS`.

    Raises:
        GearInputError: unparseable text, wrong dimension, or a non-finite number.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise GearInputError(
            key, value, f"expected a number in SI units or a string with units, e.g. "
            f"{EXAMPLES[dimension]}"
        )
    if isinstance(value, str):
        number = _fast(value, dimension)
        if number is None:
            number = _pint(key, value, dimension)
    else:
        number = float(value)
    if not math.isfinite(number):
        raise GearInputError(key, value, "must be a finite number")
    return number


def _pint(key: str, value: str, dimension: str) -> float:
    import pint

    ureg = registry()
    try:
        quantity = ureg.Quantity(value.strip())
    except Exception:  # pint raises many types for bad text
        raise GearInputError(
            key, value, f"cannot parse as a quantity; write e.g. {EXAMPLES[dimension]}"
        ) from None
    if not isinstance(quantity, pint.Quantity):  # e.g. "3" parses to a bare number
        quantity = ureg.Quantity(float(quantity), "")
    if quantity.dimensionality != ureg.Quantity(1, SI_UNITS[dimension] or "").dimensionality:
        raise GearInputError(
            key, value, f"has dimension {quantity.dimensionality}, expected {dimension} "
            f"(e.g. {EXAMPLES[dimension]})"
        )
    try:
        return float(quantity.to(SI_UNITS[dimension] or "").magnitude)
    except Exception:
        raise GearInputError(key, value, f"cannot convert to {SI_UNITS[dimension]}") from None


def unit_factor(unit: str, dimension: str) -> float:
    """SI value of one ``unit`` of ``dimension``: ``values_si / unit_factor("lbf*in",
    "torque")`` are the values in lbf in."""
    return parse_quantity("unit", f"1 {unit}", dimension)


def format_quantity(value_si: float, dimension: str, unit: str) -> str:
    """Format an SI value in another unit, e.g. ``format_quantity(0.0254, "length", "in")``."""
    q = registry().Quantity(value_si, SI_UNITS[dimension] or "")
    return f"{q.to(unit).magnitude:.6g} {unit}"
