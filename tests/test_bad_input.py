"""Bad gear files: each gets a one-line error naming the key, exit status 2, no traceback."""

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import NASA_ART, standard_design, write_pair

import gearjax
from gearjax.errors import GearInputError, GeometryError


def _edit(section, key, value):
    data = copy.deepcopy(NASA_ART)
    if value is None:
        del (data[section] if section else data)[key]
    elif section:
        data[section][key] = value
    else:
        data[key] = value
    return data


BAD = [
    # (file dict, key that must be named, words in the message)
    (_edit("pinion", "colour", "red"), "pinion.colour", "unknown key"),
    (_edit(None, "extras", {"a": 1}), "extras", "unknown key"),
    (_edit("gear", "inertia", None), "gear.inertia", "missing"),
    (_edit(None, "material", None), "material", "missing"),
    (_edit("pinion", "outside_diameter", "3.372 furlongz"), "pinion.outside_diameter", "parse"),
    (_edit("pinion", "outside_diameter", "3 kg"), "pinion.outside_diameter", "dimension"),
    (_edit("pinion", "inertia", "3 kg*m"), "pinion.inertia", "dimension"),
    (_edit("material", "youngs_modulus", "30e6 in"), "material.youngs_modulus", "dimension"),
    (_edit("pinion", "face_width", "-1.25 in"), "pinion.face_width", "greater than zero"),
    (_edit("gear", "rim_diameter", 0), "gear.rim_diameter", "greater than zero"),
    (_edit("pinion", "teeth", 25.5), "pinion.teeth", "whole number"),
    (_edit("pinion", "teeth", "25"), "pinion.teeth", "whole number"),
    (_edit("mesh", "pressure_angle", 25), "mesh.pressure_angle", "radians"),
    (_edit("mesh", "module", "3.175 mm"), "mesh.module", "exactly one"),
    (_edit("material", "poisson_ratio", 0.7), "material.poisson_ratio", "[0, 0.5)"),
    (_edit("pinion", "rim_diameter", "2.9 in"), "pinion.rim_diameter", "root diameter"),
    (_edit("pinion", "root_diameter", "3.5 in"), "pinion.root_diameter", "outside diameter"),
    # tip circle inside the base circle (base diameter of the pinion is 2.832 in)
    ({**_edit("pinion", "outside_diameter", "2.82 in"),
      "pinion": {**NASA_ART["pinion"], "outside_diameter": "2.82 in", "root_diameter": "2.5 in",
                 "rim_diameter": "2 in"}},
     "pinion.outside_diameter", "base circle"),
    # pulled apart: contact ratio below 1
    (_edit("mesh", "center_distance", "3.6 in"), "contact_ratio", "at least 1"),
    # pushed together: teeth of the given thickness no longer fit
    ({**_edit("mesh", "center_distance", "3.49 in"),
      "pinion": {**NASA_ART["pinion"], "tooth_thickness": "0.196 in"}},
     "mesh.center_distance", "cannot mesh"),
    (_edit("mesh", "center_distance", "3.0 in"), "mesh.center_distance", ""),
    # the [lubricant] section of the friction laws
    (_edit(None, "lubricant", {"viscosity": "5 mPa*s", "roughness": "0.4 um", "colour": 1}),
     "lubricant.colour", "unknown key"),
    (_edit(None, "lubricant", {"roughness": "0.4 um"}), "lubricant.viscosity", "missing"),
    (_edit(None, "lubricant", {"viscosity": "5 mm", "roughness": "0.4 um"}),
     "lubricant.viscosity", "dimension"),
    (_edit(None, "lubricant", {"viscosity": "5 mPa*s", "roughness": "40 um"}),
     "lubricant.roughness", "10 um"),
    (_edit(None, "lubricant", {"viscosity": "5 mPa*s", "roughness": "0.4 um",
                               "oil_type": "olive"}), "lubricant.oil_type", "mineral"),
    (_edit(None, "lubricant", {"viscosity": "5 mPa*s", "roughness_pinion": "0.4 um"}),
     "lubricant.roughness_gear", "missing"),
]


@pytest.mark.parametrize("data, key, words", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_file_api(tmp_path, data, key, words):
    with pytest.raises(GearInputError) as info:
        gearjax.load_pair(write_pair(tmp_path, data))
    assert info.value.key == key
    assert words in str(info.value)


def test_involute_interference(tmp_path):
    # 10-tooth, 20 deg full-depth pinion against a large gear: the gear tip reaches past T1
    data = standard_design(10, 60, 2.0, 20.0)
    with pytest.raises(GeometryError, match="interference"):
        gearjax.load_pair(write_pair(tmp_path, data))


def test_bad_toml_and_missing_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[mesh\nmodule = 3")
    with pytest.raises(GearInputError, match="not valid TOML"):
        gearjax.load_pair(path)
    with pytest.raises(GearInputError, match="cannot be read"):
        gearjax.load_pair(tmp_path / "nope.toml")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "gearjax.cli", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("case", [0, 4, 5, 10, 18, 19])
def test_bad_file_cli(tmp_path, case):
    data, key, _ = BAD[case]
    result = _cli("geometry", "--pair", str(write_pair(tmp_path, data)))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert key in lines[0] and "Traceback" not in result.stderr
    assert result.stdout == ""


def test_cli_usage_errors_are_one_line():
    for args in (["geometry"], ["geometry", "--preset", "nasa-art", "--pair", "x.toml"],
                 ["geometry", "--preset", "no-such-gear"], ["frobnicate"]):
        result = _cli(*args)
        assert result.returncode == 2, args
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr


@pytest.mark.parametrize("name, value, command", [
    ("JAX_NUM_CPU_DEVICES", "abc", "geometry"),  # JAX reads these at import
    ("JAX_ENABLE_X64", "maybe", "geometry"),
    ("JAX_PLATFORMS", "tpuz", "stiffness"),  # and this when it starts a backend
])
def test_bad_jax_environment_is_one_line(name, value, command):
    """A JAX_* variable JAX cannot read: one line naming it and its value, exit status 2
    (the CLI and the console script), and a GearInputError naming it from ``import
    gearjax`` where JAX refuses it at import."""
    env = {**os.environ, name: value}
    args = [command, "--preset", "nasa-art", *(["--model", "ideal"] * (command != "geometry"))]
    for cmd in ([sys.executable, "-m", "gearjax.cli"],
                [str(Path(sys.executable).with_name("gearjax"))]):
        result = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120,
                                env=env)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and f"{name} = {value!r}" in lines[0], result.stderr
        assert "Traceback" not in result.stderr and result.stdout == ""
    if command == "geometry":
        result = subprocess.run([sys.executable, "-c", "import gearjax"], capture_output=True,
                                text=True, timeout=120, env=env)
        assert result.returncode == 1
        assert result.stderr.strip().splitlines()[-1].startswith(
            f"gearjax.errors.GearInputError: {name} = {value!r}: JAX cannot read it")


def test_centre_distance_without_thickness_data_assumes_tight_mesh(tmp_path):
    # no tooth thickness or shift given: the teeth are taken to fit without backlash
    data = _edit("mesh", "center_distance", "3.49 in")
    pair = gearjax.load_pair(write_pair(tmp_path, data)).pair
    s = gearjax.geometry_summary(pair)
    assert abs(s["backlash_m"]) < 1e-12
    assert s["operating_pressure_angle_deg"] < 25


def test_too_slow_a_speed_names_the_slowest_that_fits(pair):
    """A speed whose phase grid would not fit in memory is refused before anything is
    allocated, and the message says which speeds (or sample counts) would do."""
    from gearjax.dynamics import DTEModel, rpm
    from gearjax.dynamics.substeps import MAX_SUBSTEPS_PER_CYCLE, make_grid
    from gearjax.stiffness import EqualSharing

    model = DTEModel(EqualSharing(pair, 2e9))
    with pytest.raises(GearInputError) as err:
        make_grid(model, rpm(0.001), 256, None, 0.1, 0.05)
    text = str(err.value)
    assert err.value.key == "speed" and "0.001" in text
    assert f"at most {MAX_SUBSTEPS_PER_CYCLE:,} are allowed" in text
    slowest = float(text.split("use speeds from about ")[1].split(" rpm up")[0])
    make_grid(model, rpm(1.01 * slowest), 256, None, 0.1, 0.05)  # that speed does fit


@pytest.mark.parametrize("call, key, words", [
    (lambda sweep, m: sweep(m, [1000.0], torque=[200.0], chunk_size=0), "chunk_size", ">= 1"),
    (lambda sweep, m: sweep(m, [1000.0], torque=[200.0], orders=0), "orders", ">= 1"),
    (lambda sweep, m: sweep(m, [1000.0], torque=[200.0], orders=500), "orders",
     "1000 samples per cycle"),
    (lambda sweep, m: sweep(m, [1000.0], torque=[200.0], substeps=0), "substeps", "jumps need"),
], ids=["chunk_size 0", "orders 0", "orders past Nyquist", "substeps 0"])
def test_bad_sweep_arguments_api(pair, call, key, words):
    """Sweep arguments out of range: a GearInputError naming the argument, before anything
    is solved (a ZeroDivisionError, an empty order axis and two plain ValueErrors before)."""
    from gearjax.dynamics import DTEModel
    from gearjax.stiffness import EqualSharing
    from gearjax.sweep import sweep

    with pytest.raises(GearInputError) as info:
        call(sweep, DTEModel(EqualSharing(pair, 2e9)))
    assert info.value.key == key and words in str(info.value)


@pytest.mark.parametrize("mean", [-2e9, float("nan"), 0.0])
def test_a_stiffness_without_a_positive_mean_is_refused(pair, mean):
    """A stiffness whose mean is not a finite number > 0 is refused where it is built (the
    equal-sharing model) and where a model of it is (any stiffness: a scaled equal-sharing
    model here), instead of being solved."""
    from gearjax.dynamics import DTEModel
    from gearjax.stiffness import EqualSharing, Scaled

    with pytest.raises(GearInputError, match="finite number > 0") as info:
        EqualSharing(pair, mean)
    assert info.value.key == "mean_stiffness"
    with pytest.raises(GearInputError, match="finite number > 0") as info:
        DTEModel(Scaled(base=EqualSharing(pair, 2e9), factor=mean / 2e9))
    assert info.value.key == "stiffness"
