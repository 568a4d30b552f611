"""What the LTCA's tangent stiffness changes against the paper's secant form (issue 12).

The paper hands the dynamics ``k_j = N_j / eps_l`` (secant). Vibration about the loaded state
sees ``dN_j / d delta`` (tangent) with the unloaded gaps as errors ``e_j``. Both from our LTCA
at 2000 lbf in, unscaled (the paper's 4.56e6 lbf/in scaling is a secant mean); linear mesh,
mu = 0.1, zeta = 0.05, 1000-18000 rpm in 20 rpm steps (the order-1 resonance lies
near 16200 rpm).

    python experiments/paper_gunda_singh_2003/tangent_vs_secant.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gearjax  # noqa: E402
from gearjax.dynamics import DTEModel  # noqa: E402
from gearjax.stiffness import evaluate, mean_stiffness  # noqa: E402
from gearjax.stiffness.factory import build_stiffness  # noqa: E402
from gearjax.sweep import sweep  # noqa: E402

HERE = Path(__file__).parent
TORQUE = 2000 * 4.4482216152605 * 0.0254


def main(out: Path = HERE, step: float = 20.0) -> dict:
    pf = gearjax.load_preset("nasa-art")
    speeds = np.arange(1000.0, 18000.0 + step / 2, step)
    tau = np.linspace(0.0, 1.0, 2048, endpoint=False)
    result, curves = {}, {}
    for form in ("secant", "tangent"):
        k = build_stiffness(pf, "ltca", form=form)
        total = np.asarray(evaluate(k, tau)).sum(-1)
        ds = sweep(DTEModel(k), speeds, mu=(0.1,), damping_ratio=(0.05,), torque=(TORQUE,),
                   progress=False)
        ptp = np.asarray(ds["dte_ptp_m"]).ravel()
        curves[form] = (total, ptp)
        peak = int(np.argmax(np.where(speeds > 12000, ptp, 0)))
        peak2 = int(np.argmax(np.where((speeds > 7000) & (speeds < 10000), ptp, 0)))
        result[form] = {"mean_stiffness_n_per_m": float(mean_stiffness(k)),
                        "min_total_n_per_m": float(total.min()),
                        "max_total_n_per_m": float(total.max()),
                        "order1_peak_rpm": float(speeds[peak]),
                        "order1_peak_dte_ptp_m": float(ptp[peak]),
                        "order2_peak_rpm": float(speeds[peak2]),
                        "order2_peak_dte_ptp_m": float(ptp[peak2]),
                        "dte_ptp_at_4000_rpm_m": float(ptp[np.argmin(abs(speeds - 4000))])}
    ratio = curves["tangent"][0] / curves["secant"][0]
    result["tangent_over_secant_total"] = {"mean": float(ratio.mean()),
                                           "max": float(ratio.max())}
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7))
    for form, (total, ptp) in curves.items():
        a1.plot(tau, total / 1e6, label=form)
        a2.plot(speeds, ptp * 1e6, label=form)
    a1.set(xlabel="mesh phase", ylabel="total mesh stiffness (N/um)",
           title="NASA-ART, LTCA at 2000 lbf in: secant N_j/delta vs tangent dN_j/d delta")
    a2.set(xlabel="pinion speed (rpm)", ylabel="peak-to-peak DTE (um)",
           title="linear mesh, mu = 0.1, zeta = 0.05, unscaled")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(out / "tangent_vs_secant.png", dpi=110)
    plt.close(fig)
    return result


if __name__ == "__main__":
    res = main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
    print(json.dumps(res, indent=2))
