"""Paper Figs. 6-7: DTE at 2.4 rpm with mu = 0 and 0.1; equal-sharing vs LTCA at 100 rpm.

Run: ``python experiments/paper_gunda_singh_2003/fig06_07_dte.py [OUT_DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import gearjax
from gearjax import plotting
from gearjax.dynamics import DTEModel, Operating, periodic_response, rpm
from gearjax.stiffness.factory import build_stiffness
from gearjax.study import paper_mean_stiffness

HERE = Path(__file__).parent
ZETA = 0.05


def main(out: Path = HERE) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pf = gearjax.load_preset("nasa-art")
    k = paper_mean_stiffness()
    ltca = DTEModel(build_stiffness(pf, "ltca", mean=k))
    ideal = DTEModel(build_stiffness(pf, "ideal", mean=k))
    torque = pf.input_torque
    result = {}

    ax = None
    for mu in (0.0, 0.1):
        res = periodic_response(ltca, Operating(rpm(2.4), torque, mu, ZETA), 512)
        ax = plotting.dte_history(res.phase, res.dte, ax=ax, label=f"mu = {mu:g}")
        result[f"fig6_ptp_mu{mu:g}_m"] = float(np.ptp(res.dte))
        result[f"fig6_mean_mu{mu:g}_m"] = float(np.mean(res.dte))
    ax.axvline(float(pf.pair.pitch_point_phase), color="k", lw=0.8, ls=":")
    ax.set_title("Fig. 6: DTE at 2.4 rpm, 2000 lbf in (dotted: pitch point)")
    ax.figure.savefig(out / "fig06_low_speed.png", dpi=110)
    plt.close(ax.figure)

    ax = None
    for name, model in (("equal load sharing [1-3]", ideal), ("LTCA (realistic)", ltca)):
        res = periodic_response(model, Operating(rpm(100.0), torque, 0.1, ZETA), 1024)
        ax = plotting.dte_history(res.phase, res.dte, ax=ax, label=name)
        # ringing after each event: the largest local swing of the DTE rate
        rate = np.asarray(res.dte_rate)
        result[f"fig7_rate_ptp_{'ideal' if model is ideal else 'ltca'}_m_per_s"] = float(
            np.ptp(rate))
    ax.set_title("Fig. 7: DTE at 100 rpm, mu = 0.1")
    ax.figure.savefig(out / "fig07_stiffness_models.png", dpi=110)
    plt.close(ax.figure)
    return result


if __name__ == "__main__":
    import json

    print(json.dumps(main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE), indent=2))
