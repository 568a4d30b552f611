"""Command-line interface: ``gearjax <command> ...``.

The CLI only parses, calls the library and writes files. Bad input ends with one line on
stderr naming the parameter, the value and what is allowed, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import GearInputError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage block
        self.exit(2, f"gearjax: error: {message} (see 'gearjax {self.prog.split()[-1]} --help')\n")


def _add_pair_options(p: argparse.ArgumentParser) -> None:
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--preset", metavar="NAME", help="built-in gear pair, e.g. nasa-art")
    group.add_argument("--pair", metavar="FILE.toml", help="gear definition file")


def _load(args):
    from .gearfile import load_pair, load_preset

    return load_preset(args.preset) if args.preset else load_pair(args.pair)


def _cmd_geometry(args) -> None:
    from .geometry import geometry_summary

    summary = geometry_summary(_load(args).pair)
    if args.json:
        print(json.dumps(summary, indent=2))
        return
    rows = [
        ("teeth (pinion / gear)", f"{summary['pinion_teeth']} / {summary['gear_teeth']}"),
        ("module", _mm(summary["module_m"])),
        ("pressure angle (reference / operating)",
         f"{summary['pressure_angle_deg']:.4f} / "
         f"{summary['operating_pressure_angle_deg']:.4f} deg"),
        ("centre distance", _mm(summary["center_distance_m"])),
        ("base radii (pinion / gear)",
         f"{_mm(summary['pinion_base_radius_m'])} / {_mm(summary['gear_base_radius_m'])}"),
        ("base pitch p_b", _mm(summary["base_pitch_m"])),
        ("line of action T1T2", _mm(summary["line_of_action_length_m"])),
    ]
    rows += [(f"  s_{k} (from T1)", _mm(summary[f"s_{k}_m"])) for k in "ABPCD"]
    rows += [
        ("contact ratio", f"{summary['contact_ratio']:.4f} ({summary['n_pairs']} pair slots)"),
        ("pair-exit phase t_b/t_c", f"{summary['lpstc_phase']:.4f}"),
        ("pitch-point phase t_p/t_c", f"{summary['pitch_point_phase']:.4f}"),
        ("backlash (operating pitch circle)", _mm(summary["backlash_m"])),
        ("effective mass m_e", f"{summary['effective_mass_kg']:.6g} kg"),
        ("beta at pitch point (= tan phi_w)", f"{summary['beta_at_pitch_point']:.6f}"),
    ]
    width = max(len(r[0]) for r in rows)
    print(summary["name"])
    for label, value in rows:
        print(f"  {label:<{width}}  {value}")


def _mm(x: float) -> str:
    return f"{x * 1e3:.6g} mm ({x / 0.0254:.6g} in)"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="gearjax", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("geometry", help="derived geometry and mesh timing of a gear pair")
    _add_pair_options(p)
    p.add_argument("--json", action="store_true", help="one JSON object in SI units")
    p.set_defaults(func=_cmd_geometry)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except GearInputError as err:
        print(f"gearjax: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
