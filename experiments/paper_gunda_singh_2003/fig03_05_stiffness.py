"""Paper Figs. 3-5 for NASA-ART: loaded STE, pair and total stiffness, equal vs realistic.

Run: ``python experiments/paper_gunda_singh_2003/fig03_05_stiffness.py [OUT_DIR]``
(default: this folder). Prints the mean stiffness of every model against the references.
"""

from __future__ import annotations

import sys
from pathlib import Path

import equinox as eqx
import matplotlib.pyplot as plt
import numpy as np

import gearjax
from gearjax import plotting
from gearjax.stiffness import (
    EqualSharing,
    LoadedContact,
    PotentialEnergy,
    compliance_terms,
    evaluate,
    iso6336_stiffness,
    mean_stiffness,
    scale_to_mean,
)
from gearjax.study import paper_mean_stiffness

HERE = Path(__file__).parent


def main(out: Path = HERE, samples: int = 1024) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pf = gearjax.load_preset("nasa-art")
    pair = pf.pair
    pe = PotentialEnergy(pair)
    ltca = LoadedContact(pair, pe, pf.input_torque)
    phase = np.arange(samples) / samples
    ste, loads = (np.asarray(x) for x in eqx.filter_jit(LoadedContact.solve)(ltca, phase))
    k_pairs = np.asarray(evaluate(ltca, phase))
    k_paper = paper_mean_stiffness()
    ideal = EqualSharing(pair, k_paper)
    realistic = scale_to_mean(ltca, k_paper)

    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot(phase, ste * 1e6)
    ax.set(xlabel="mesh phase t / t_c", ylabel="loaded STE (um)",
           title="Fig. 3: loaded static transmission error, 2000 lbf in (LTCA)")
    ax.grid(alpha=0.3)
    fig.savefig(out / "fig03_ste.png", dpi=110)
    plt.close(fig)

    ax = plotting.stiffness_history(phase, k_pairs.sum(-1), k_pairs,
                                    ["next pair (early contact)", "pair 0", "pair 1"])
    ax.set_title("Fig. 4: pair and total stiffness k_j = N_j / eps_l (LTCA)")
    ax.figure.savefig(out / "fig04_stiffness.png", dpi=110)
    plt.close(ax.figure)

    ax = plotting.stiffness_history(phase, np.asarray(evaluate(ideal, phase)).sum(-1),
                                    label="equal load sharing [1-3]")
    ax.plot(phase, np.asarray(evaluate(realistic, phase)).sum(-1) / 1e6, lw=2,
            label="LTCA (this model)")
    ax.legend()
    ax.set_title("Fig. 5: total mesh stiffness, both scaled to 4.56e6 lbf/in")
    ax.figure.savefig(out / "fig05_models.png", dpi=110)
    plt.close(ax.figure)

    terms = compliance_terms(pair, np.array([float(pair.s_A), float(pair.s_P),
                                             float(pair.s_D)]))
    total = sum(np.asarray(v) for v in terms.values())
    share = {k: (np.asarray(v) / total).round(3).tolist() for k, v in terms.items()}
    k_total = k_pairs.sum(-1)
    result = {
        "analytical_mean_n_per_m": float(mean_stiffness(pe)),
        "ltca_mean_n_per_m": float(mean_stiffness(ltca)),
        "iso6336_c_gamma_alpha_n_per_m": iso6336_stiffness(pair)["c_gamma_alpha_n_per_m"],
        "paper_fe_mean_n_per_m": k_paper,
        "compliance_share_at_A_P_D": share,
        "ltca_max_neighbour_jump_over_mean": float(
            np.abs(np.diff(np.append(k_total, k_total[0]))).max() / k_total.mean()),
        "entering_pair_first_load_n": float(loads[loads[:, 0] > 0, 0][0]),
        "ste_ptp_m": float(np.ptp(ste)),
    }
    return result


if __name__ == "__main__":
    import json

    print(json.dumps(main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE), indent=2))
