"""Gear definition files (TOML) and the built-in presets.

Layout (``README.md`` gives the full key list)::

    name = "NASA-ART"
    [mesh]      diametral_pitch | module, pressure_angle, center_distance (optional),
                transmission_error (optional: a CSV pinion_angle_deg,te_m over one
                pinion revolution, a single-flank measurement),
                backlash (optional: normal backlash along the line of action, for the
                nonlinear mesh; default from the tooth thicknesses and centre distance)
    [pinion]    teeth, outside_diameter, face_width, rim_diameter, inertia, root_diameter
                and/or cutter_addendum (default 1.25 m), cutter_tip_radius (default 0.38 m),
                tooth_thickness | profile_shift (optional), mass and bearing_stiffness_loa,
                bearing_stiffness_oloa, bearing_damping_ratio | bearing_damping_loa,
                bearing_damping_oloa (optional: the six-DOF model, --dof 6), pitch_errors
                (one length per tooth, or a CSV with pitch_error_m), runout, runout_phase
                (optional: tooth errors over the hunting period)
    [gear]      same keys as [pinion]
    [material]  youngs_modulus, poisson_ratio, density (optional, not used),
                tooth_elasticity (optional: auto, plane-strain, plane-stress)
    [operating] input_torque (optional default torque)
    [lubricant] viscosity, pressure_viscosity (optional), roughness | roughness_pinion and
                roughness_gear (Ra), oil_type (optional: mineral, pao, polyglycol,
                polyglycol-water-soluble): the lubricated friction laws (--friction-law)

Each dimensional value is a string with units (:mod:`gearjax.units`), or a bare number in SI
units. This module holds the layout, the loaders and :class:`PairFile`;
:mod:`gearjax.gearfile_sections` reads one value, one section and each optional part.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import jax.numpy as jnp

from . import gearfile_sections as sections
from .design import make_pair
from .errors import GearInputError
from .geometry import GearPair
from .reading import read_text

_GEAR_KEYS = {
    "teeth": None,
    "outside_diameter": "length",
    "face_width": "length",
    "rim_diameter": "length",
    "inertia": "inertia",
}
_GEAR_OPTIONAL = {"root_diameter": "length", "cutter_addendum": "length",
                  "cutter_tip_radius": "length", "tooth_thickness": "length",
                  "profile_shift": "dimensionless", "mass": "mass",
                  "tip_relief": "length", "tip_relief_start_diameter": "length",
                  "tip_relief_shape": None}
_BEARING_KEYS = {"bearing_stiffness_loa": "stiffness", "bearing_stiffness_oloa": "stiffness",
                 "bearing_damping_ratio": "dimensionless", "bearing_damping_loa": "damping",
                 "bearing_damping_oloa": "damping"}
"""Optional per-gear keys of the six-DOF model (with ``mass``)."""
_ERROR_KEYS = ("pitch_errors", "runout", "runout_phase")
"""Optional per-gear keys of the tooth errors (:mod:`gearjax.dynamics.hunting`)."""
_SECTIONS = {"name", "mesh", "pinion", "gear", "material", "operating", "lubricant"}


@dataclass(frozen=True)
class PairFile:
    """A loaded gear file: the validated pair and the optional operating data (SI)."""

    pair: GearPair
    input_torque: float | None = None
    source: str = ""
    relief: dict | None = None  # per gear: {"amount", "start_diameter", "exponent"} (SI)
    backlash: float | None = None  # normal backlash along the line of action (m), if given
    supports: dict | None = None  # per gear: mass and the bearing keys given (SI)
    lubricant: dict | None = None  # the [lubricant] keys given (SI), if any
    errors: dict | None = None  # per gear: pitch deviations, runout and its phase (SI), if any

    def tooth_errors(self):
        """The :class:`~gearjax.dynamics.hunting.ToothErrors` of the ``pitch_errors``,
        ``runout`` and ``runout_phase`` keys, or ``None`` where the file gives none."""
        if not self.errors:
            return None
        from .dynamics.hunting import make_tooth_errors

        kw = {"transmission_error": self.errors.get("mesh", {}).get("transmission_error")}
        for label, e in self.errors.items():
            if label == "mesh":
                continue
            kw[f"{label}_pitch"] = e.get("pitch_errors")
            kw[f"{label}_runout"] = e.get("runout", 0.0)
            kw[f"{label}_runout_phase"] = e.get("runout_phase", 0.0)
        return make_tooth_errors(self.pair, **kw)

    def friction_lubricant(self):
        """The :class:`~gearjax.friction.Lubricant` of the ``[lubricant]`` section."""
        from .friction import Lubricant

        if self.lubricant is None:
            raise GearInputError("lubricant", None, "the lubricated friction laws need a "
                                 "[lubricant] section in the gear file (viscosity, roughness, "
                                 "oil_type)")
        lub = self.lubricant
        return Lubricant(viscosity=lub["viscosity"],
                         pressure_viscosity=lub.get("pressure_viscosity", 2e-8),
                         roughness=lub["roughness"], oil_type=lub.get("oil_type", "mineral"))

    def bearings(self, stiffness: float | None = None):
        """The six-DOF :class:`~gearjax.dynamics.bearings.Bearings` from the file's ``mass`` and
        ``bearing_*`` keys; ``stiffness`` (N/m) overrides both directions of both bearings.

        Per gear: ``bearing_stiffness_oloa`` defaults to ``bearing_stiffness_loa``; damping is
        ``bearing_damping_ratio`` or explicit ``bearing_damping_loa`` (default 0) and
        ``bearing_damping_oloa`` (default the LOA value).
        """
        from .dynamics.bearings import make_bearings

        need = ("mass",) + (() if stiffness is not None else ("bearing_stiffness_loa",))
        sup = {g: (self.supports or {}).get(g, {}) for g in ("pinion", "gear")}
        for label in sup:
            for key in need:
                if key not in sup[label]:
                    hint = " (or give --bearing-stiffness)" if key != "mass" else ""
                    raise GearInputError(f"{label}.{key}", None, "is needed by the six-DOF "
                                         f"model (--dof 6): add it to the gear file{hint}")
        cols = {key: [] for key in ("m", "ky", "kx", "ratio", "cy", "cx")}
        for v in sup.values():
            ky = stiffness if stiffness is not None else v["bearing_stiffness_loa"]
            kx = stiffness if stiffness is not None else v.get("bearing_stiffness_oloa", ky)
            cy = v.get("bearing_damping_loa", 0.0)
            for key, val in (("m", v["mass"]), ("ky", ky), ("kx", kx),
                             ("ratio", v.get("bearing_damping_ratio")), ("cy", cy),
                             ("cx", v.get("bearing_damping_oloa", cy))):
                cols[key].append(val)
        if any(r is not None for r in cols["ratio"]):
            return make_bearings(cols["m"], cols["ky"], cols["kx"],
                                 damping_ratio=[r or 0.0 for r in cols["ratio"]])
        return make_bearings(cols["m"], cols["ky"], cols["kx"], damping_loa=cols["cy"],
                             damping_oloa=cols["cx"])

    def tip_relief(self):
        """(pinion, gear) :class:`~gearjax.stiffness.TipRelief` (none where not given)."""
        from .stiffness.ltca import TipRelief, no_relief

        out = []
        for i, label in enumerate(("pinion", "gear")):
            r = (self.relief or {}).get(label)
            out.append(no_relief(self.pair, i) if r is None else TipRelief(
                amount=jnp.asarray(r["amount"]), start_radius=jnp.asarray(r["start_diameter"] / 2),
                exponent=r["exponent"]))
        return tuple(out)


def preset_names() -> list[str]:
    """Names of the built-in presets (``nasa-art``, ...)."""
    folder = resources.files("gearjax") / "presets"
    files = (p.name for p in folder.iterdir())
    return sorted(n.removesuffix(".toml") for n in files if n.endswith(".toml"))


def load_preset(name: str) -> PairFile:
    """Load a built-in preset by name (case-insensitive)."""
    names = preset_names()
    key = name.lower()
    if key not in names:
        raise GearInputError("preset", name, f"unknown preset; choose one of {', '.join(names)}")
    text = (resources.files("gearjax") / "presets" / f"{key}.toml").read_text()
    return parse_pair(tomllib.loads(text), source=f"preset {key}")


def load_pair(path: str | Path) -> PairFile:
    """Load and validate a gear file."""
    if not str(path).strip():  # (Path('') is the current folder)
        raise GearInputError("--pair", str(path), "is empty: give a gear file (FILE.toml)")
    path = Path(path)
    text = read_text(path, "--pair")
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError) as err:  # ValueError: a 5000-digit integer
        raise GearInputError("--pair", str(path), f"is not valid TOML ({err})") from None
    try:
        return parse_pair(data, source=str(path), default_name=path.stem)
    except GearInputError as err:  # name the file too; the key stays the key
        err.args = (f"{path.name}: {err}",)
        raise


def parse_pair(data: dict, source: str = "", default_name: str = "gear pair") -> PairFile:
    """Build a validated pair from the parsed TOML dict of a gear file."""
    for key in data:
        if key not in _SECTIONS:
            raise GearInputError(key, data[key],
                                 f"unknown key; allowed: {', '.join(sorted(_SECTIONS))}")
    name = data.get("name", default_name)
    if not isinstance(name, str):
        raise GearInputError("name", name, "must be a string")

    mesh = sections.section(data, "mesh")
    sections.no_unknown("mesh", mesh, {"diametral_pitch", "module", "pressure_angle",
                                        "center_distance", "backlash", "transmission_error"})
    if ("module" in mesh) == ("diametral_pitch" in mesh):
        raise GearInputError("mesh.module", mesh.get("module"),
                             "give exactly one of mesh.module or mesh.diametral_pitch")
    if "module" in mesh:
        module = sections.value("mesh.module", mesh["module"], "length")
    else:
        pitch = sections.value("mesh.diametral_pitch", mesh["diametral_pitch"], "inverse_length")
        if pitch <= 0:
            raise GearInputError("mesh.diametral_pitch", mesh["diametral_pitch"],
                                 "must be greater than zero")
        module = 1.0 / pitch
    pressure_angle = sections.value("mesh.pressure_angle",
                                    sections.required("mesh", mesh, "pressure_angle"), "angle")
    center_distance = None
    if "center_distance" in mesh:
        center_distance = sections.value("mesh.center_distance", mesh["center_distance"], "length")

    backlash_loa = None
    if "backlash" in mesh:
        backlash_loa = sections.value("mesh.backlash", mesh["backlash"], "length")
        if not backlash_loa >= 0:
            raise GearInputError("mesh.backlash", mesh["backlash"], "must be >= 0 (normal "
                                 "backlash along the line of action)")

    gears, relief, supports, errors = {}, {}, {}, {}
    for label in ("pinion", "gear"):
        section = sections.section(data, label)
        sections.no_unknown(label, section, set(_GEAR_KEYS) | set(_GEAR_OPTIONAL)
                            | set(_BEARING_KEYS) | set(_ERROR_KEYS))
        tooth_errors = sections.tooth_errors(label, section, source)
        if tooth_errors:
            errors[label] = tooth_errors
        values = {}
        for key, dim in _GEAR_KEYS.items():
            raw = sections.required(label, section, key)
            if dim is None and (isinstance(raw, bool) or not isinstance(raw, (int, float, str))):
                raise GearInputError(f"{label}.{key}", raw, "must be a whole number, e.g. 25")
            values[key] = raw if dim is None else sections.value(f"{label}.{key}", raw, dim)
        for key, dim in _GEAR_OPTIONAL.items():
            if key in section and dim is not None:
                values[key] = sections.value(f"{label}.{key}", section[key], dim)
        sup = {key: sections.value(f"{label}.{key}", section[key], dim)
               for key, dim in _BEARING_KEYS.items() if key in section}
        if "bearing_damping_ratio" in sup and not 0 <= sup["bearing_damping_ratio"] <= 10:
            raise GearInputError(f"{label}.bearing_damping_ratio", section[
                "bearing_damping_ratio"], "must lie in 0 ... 10")
        if "bearing_damping_ratio" in sup and ("bearing_damping_loa" in sup
                                               or "bearing_damping_oloa" in sup):
            raise GearInputError(f"{label}.bearing_damping_ratio", section[
                "bearing_damping_ratio"], "give either bearing_damping_ratio or "
                "bearing_damping_loa/_oloa, not both")
        if "mass" in values:  # the torsional model uses the inertia; the six-DOF one the mass
            sup["mass"] = values.pop("mass")
        supports[label] = sup
        relief[label] = sections.relief(label, section, values)
        gears[label] = values

    material = sections.section(data, "material")
    sections.no_unknown("material", material, {"youngs_modulus", "poisson_ratio", "density",
                                       "tooth_elasticity"})
    elasticity = material.get("tooth_elasticity", "auto")
    youngs = sections.value("material.youngs_modulus",
                            sections.required("material", material, "youngs_modulus"),
                            "pressure")
    poisson = sections.value("material.poisson_ratio",
                             sections.required("material", material, "poisson_ratio"),
                             "dimensionless")
    if "density" in material:
        sections.value("material.density", material["density"], "density")

    operating = sections.section(data, "operating", required=False)
    sections.no_unknown("operating", operating, {"input_torque"})
    torque = None
    if "input_torque" in operating:
        torque = sections.value("operating.input_torque", operating["input_torque"], "torque")
        if not torque > 0:
            raise GearInputError("operating.input_torque", operating["input_torque"],
                                 "must be greater than zero (the pinion drives)")

    lubricant = sections.lubricant(data)

    pair = make_pair(
        pinion=gears["pinion"], gear=gears["gear"], module=module, pressure_angle=pressure_angle,
        center_distance=center_distance, youngs_modulus=youngs, poisson_ratio=poisson, name=name,
        tooth_elasticity=elasticity,
    )
    for i, label in enumerate(("pinion", "gear")):
        r = relief[label]
        if r is not None:
            rb, ra = float(pair.base_radii[i]), float(pair.tip_radii[i])
            if not 2 * rb <= r["start_diameter"] < 2 * ra:
                raise GearInputError(f"{label}.tip_relief_start_diameter", r["start_diameter"],
                                     f"must lie between the base diameter {2 * rb:.6g} m and the "
                                     f"outside diameter {2 * ra:.6g} m")
    if "transmission_error" in mesh:
        errors["mesh"] = {"transmission_error": sections.te_table(mesh["transmission_error"],
                                                                   source)}
    pair_file = PairFile(pair=pair, input_torque=torque, source=source, relief=relief,
                         backlash=backlash_loa, supports=supports, lubricant=lubricant,
                         errors=errors or None)
    pair_file.tooth_errors()  # validated now: one deviation per tooth, closing the circle
    return pair_file
