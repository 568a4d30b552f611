"""``gearjax stiffness``: mesh stiffness and load sharing over one mesh cycle."""

from __future__ import annotations

import numpy as np

from .common import (
    add_output_options,
    add_pair_options,
    add_stiffness_options,
    build_stiffness,
    check_outputs,
    finite_columns,
    integer,
    load,
    positive_torque,
    print_summary,
    save_figure,
    slot_labels,
    warn_tooth_model,
    write_csv,
)

MAX_SAMPLES = 16384
"""Most ``--samples-per-cycle`` for the stiffness table (the LTCA solves each sample)."""


def add_parser(sub) -> None:
    p = sub.add_parser("stiffness", help="mesh stiffness and load sharing over one mesh cycle")
    add_pair_options(p)
    add_stiffness_options(p, "ltca", "--model")
    p.add_argument("--torque", metavar="Q", help="pinion torque for ltca, e.g. '2000 lbf*in' "
                   "(default: the gear file's input_torque)")
    p.add_argument("--samples-per-cycle", type=int, default=512, metavar="N",
                   help=f"phases per mesh cycle, 8 to {MAX_SAMPLES} (default 512)")
    add_output_options(p)
    p.set_defaults(func=run)


def run(args) -> None:
    from ..dynamics.model import DTEModel, check_load
    from ..stiffness import Scaled, evaluate, iso6336_stiffness, mean_stiffness
    from ..stiffness.factory import unwrap
    from ..stiffness.ltca import LoadedContact, loaded_state

    check_outputs(args)
    n = integer("--samples-per-cycle", args.samples_per_cycle, 8, MAX_SAMPLES)
    pair_file = load(args)
    torque = positive_torque("--torque", args.torque)
    model = build_stiffness(args, pair_file, torque)
    phase = np.arange(n) / n
    pairs = np.asarray(evaluate(model, phase))
    total = pairs.sum(-1)
    labels = slot_labels(model)
    columns = {"phase": phase, "total_stiffness_n_per_m": total}
    columns.update({f"{lab}_stiffness_n_per_m": pairs[:, i] for i, lab in enumerate(labels)})
    ltca = unwrap(model)
    if isinstance(ltca, LoadedContact):
        ste, loads = loaded_state(ltca, phase)
        if isinstance(model, Scaled):  # scaled: the STE the scaled stiffness gives, k_j = N_j / ste
            ste = ste / float(model.factor)
        columns["ste_m"] = ste
        columns.update({f"{lab}_load_n": loads[:, i] for i, lab in enumerate(labels)})
    finite_columns(columns, f"{args.model} stiffness")
    mean = float(mean_stiffness(model))
    if isinstance(ltca, LoadedContact):  # (the load it was solved for: not past the model)
        check_load(DTEModel(model, mean=mean), float(ltca.torque), "--torque")
    iso = iso6336_stiffness(pair_file.pair)
    jumps = np.abs(np.diff(np.append(total, total[0])))
    summary = {
        "model": args.model,
        "mean_stiffness_n_per_m": mean,
        "min_stiffness_n_per_m": float(total.min()),
        "max_stiffness_n_per_m": float(total.max()),
        "max_neighbour_jump_over_mean": float(jumps.max() / total.mean()),
        "iso6336_c_gamma_n_per_m": iso["c_gamma_alpha_n_per_m"],
        "iso6336_c_single_n_per_m": iso["c_single_n_per_m"],
        "jump_phases": [float(p) for p in model.jump_phases()],
        "tooth_elasticity": pair_file.pair.tooth_elasticity,
        "slots": labels,
    }
    if args.out:
        write_csv(args.out, columns)
    if args.plot:
        from .. import plotting

        ax = plotting.stiffness_history(phase, total, pairs, labels)
        ax.set_title(f"{pair_file.pair.name}: {args.model} mesh stiffness")
        save_figure(ax, args.plot)
    print_summary(summary, args.json)
    if args.model != "table":
        warn_tooth_model(pair_file.pair)
