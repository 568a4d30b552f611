"""``gearjax geometry``: derived geometry and mesh timing of a gear pair."""

from __future__ import annotations

import json

from .common import add_pair_options, load, mm, warn_tooth_model


def add_parser(sub) -> None:
    p = sub.add_parser("geometry", help="derived geometry and mesh timing of a gear pair")
    add_pair_options(p)
    p.add_argument("--json", action="store_true", help="one JSON object in SI units")
    p.set_defaults(func=run)


def run(args) -> None:
    from ..geometry import geometry_summary
    from ..stiffness.energy import tooth_fit_report

    pair = load(args).pair
    summary = geometry_summary(pair) | tooth_fit_report(pair)
    if abs(summary["backlash_m"]) < 1e-12:
        summary["backlash_m"] = 0.0
    if args.json:
        print(json.dumps(summary, indent=2))
        warn_tooth_model(pair)
        return
    rows = [
        ("teeth (pinion / gear)", f"{summary['pinion_teeth']} / {summary['gear_teeth']}"),
        ("module", mm(summary["module_m"])),
        ("pressure angle (reference / operating)",
         f"{summary['pressure_angle_deg']:.4f} / "
         f"{summary['operating_pressure_angle_deg']:.4f} deg"),
        ("centre distance", mm(summary["center_distance_m"])),
        ("base radii (pinion / gear)",
         f"{mm(summary['pinion_base_radius_m'])} / {mm(summary['gear_base_radius_m'])}"),
        ("base pitch p_b", mm(summary["base_pitch_m"])),
        ("line of action T1T2", mm(summary["line_of_action_length_m"])),
    ]
    rows += [(f"  s_{k} (from T1)", mm(summary[f"s_{k}_m"])) for k in "ABPCD"]
    rows += [
        ("contact ratio", f"{summary['contact_ratio']:.4f} ({summary['n_pairs']} pair slots)"),
        ("pair-exit phase t_b/t_c", f"{summary['lpstc_phase']:.4f}"),
        ("pitch-point phase t_p/t_c", f"{summary['pitch_point_phase']:.4f}"),
        ("backlash (operating pitch circle)", mm(summary["backlash_m"])),
        ("effective mass m_e", f"{summary['effective_mass_kg']:.5g} kg"),
        ("beta at pitch point (= tan phi_w)", f"{summary['beta_at_pitch_point']:.6f}"),
        ("cutter addendum / tip radius (pinion)",
         f"{mm(summary['pinion_cutter_addendum_m'])} / "
         f"{mm(summary['pinion_cutter_tip_radius_m'])}"),
        ("cutter addendum / tip radius (gear)",
         f"{mm(summary['gear_cutter_addendum_m'])} / {mm(summary['gear_cutter_tip_radius_m'])}"),
        ("form diameters (pinion / gear)",
         f"{mm(summary['pinion_form_diameter_m'])} / {mm(summary['gear_form_diameter_m'])}"),
        ("root thicknesses S_f (pinion / gear)",
         f"{mm(summary['pinion_root_thickness_m'])} / {mm(summary['gear_root_thickness_m'])}"),
        ("tooth elasticity", summary["tooth_elasticity"]),
    ]
    width = max(len(r[0]) for r in rows)
    print(summary["name"])
    for label, value in rows:
        print(f"  {label:<{width}}  {value}")
    warn_tooth_model(pair)
