"""The unit table that reads the common units without pint, checked against pint itself."""

from __future__ import annotations

import pytest

from gearjax import units
from gearjax.errors import GearInputError

# every unit written in the preset, the README, the examples and the tests, and compounds
_TEXTS = [
    ("3.372 in", "length"), ("85.6 mm", "length"), ("0.4 um", "length"), ("2 cm", "length"),
    ("1 ft", "length"), ("8 /in", "inverse_length"), ("25 deg", "angle"), ("0.3 rad", "angle"),
    ("8.48e-3 lbf*s**2*in", "inertia"), ("9.6e-4 kg*m**2", "inertia"),
    ("1.04e-2 lbf*s**2/in", "mass"), ("2.0e-2 lbf*s**2/in**4", "density"),
    ("30e6 psi", "pressure"), ("206 GPa", "pressure"), ("2 ksi", "pressure"),
    ("3 MPa", "pressure"), ("7 kPa", "pressure"), ("1.2 kg", "mass"), ("500 g", "mass"),
    ("2 lb", "mass"), ("7850 kg/m**3", "density"), ("2000 lbf*in", "torque"),
    ("226 N*m", "torque"), ("1412 lbf", "force"), ("3 kN", "force"),
    ("4.56e6 lbf/in", "stiffness"), ("8e8 N/m", "stiffness"), ("500 N*s/m", "damping"),
    ("1000 rpm", "angular_speed"), ("3 rad/s", "angular_speed"), ("0.1 m/s", "velocity"),
    ("10 mPa*s", "viscosity"), ("10 cP", "viscosity"), ("20 /GPa", "inverse_pressure"),
    ("11/GPa", "inverse_pressure"), ("2 ms", "dimensionless"),
    ("-1.5e-3 mm", "length"), (".5 in", "length"), ("  7 N/m  ", "stiffness"),
    ("3", "dimensionless"), ("1 kg*m/s**2/N", "dimensionless"), ("1 min", "dimensionless"),
]


def _dims(quantity) -> tuple[int, int, int]:
    d = quantity.dimensionality
    return (d.get("[mass]", 0), d.get("[length]", 0), d.get("[time]", 0))


@pytest.mark.parametrize("name", sorted(units._FAST))
def test_every_table_unit_equals_pint(name):
    q = units.registry().Quantity(1, name).to_base_units()
    factor, dims = units._FAST[name]
    assert set(q.dimensionality) <= {"[mass]", "[length]", "[time]"}
    assert dims == _dims(q)
    assert factor == pytest.approx(q.magnitude, rel=1e-15)


@pytest.mark.parametrize(("text", "dimension"), _TEXTS)
def test_fast_path_equals_pint(text, dimension):
    fast = units._fast(text, dimension)
    if text.strip() in {"2 ms", "1 min"}:  # time given as dimensionless: pint's error
        assert fast is None
        with pytest.raises(GearInputError, match="has dimension"):
            units.parse_quantity("k", text, dimension)
        return
    assert fast is not None, text
    # equal but for rounding (a few ulp: pint multiplies its factors in another order)
    assert fast == pytest.approx(units._pint("k", text, dimension), rel=1e-15, abs=0)


@pytest.mark.parametrize(("text", "dimension", "si"), [
    ("3 yard", "length", 2.7432),  # not in the table
    ("1e6psi", "pressure", 6.894757293168361e9),  # no space: pint's grammar
    ("2 lbf * in", "torque", 0.2259696580552),  # spaces in the unit
    ("1 (N*m)", "torque", 1.0),
    ("1 inch", "length", 0.0254),
])
def test_other_text_goes_to_pint(text, dimension, si):
    assert units._fast(text, dimension) is None
    assert units.parse_quantity("k", text, dimension) == pytest.approx(si, rel=1e-12)


@pytest.mark.parametrize(("text", "dimension", "words"), [
    ("3 mm", "torque", "has dimension [length], expected torque"),
    ("3 in**2", "length", "has dimension [length] ** 2"),
    ("3 zorks", "length", "cannot parse"),
    ("1e400 mm", "length", "finite"),
])
def test_errors_are_pints_words(text, dimension, words):
    with pytest.raises(GearInputError, match=words.replace("*", r"\*").replace("[", r"\[")
                       .replace("]", r"\]")):
        units.parse_quantity("pinion.face_width", text, dimension)


def test_unit_factor():
    assert units.unit_factor("lbf*in", "torque") == pytest.approx(0.1129848290276167, rel=1e-15)
