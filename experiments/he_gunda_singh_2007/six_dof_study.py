"""The NASA-ART speed study with the six-DOF pair (after He, Gunda & Singh 2007).

Run: ``python experiments/he_gunda_singh_2007/six_dof_study.py [OUT_DIR]``. Sweeps
1000-15000 rpm (10 rpm steps) at mu = 0 and 0.1 with the preset's assumed bearings and the
paper's mean stiffness, writes the figures and ``summary.json``, and prints what ``REPORT.md``
quotes: per mesh order, how much friction changes the DTE and the LOA bearing force
(median over speed of ``A(mu=0.1) / A(mu=0)``), and how large the OLOA bearing force (zero
without friction) is against the LOA one.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

import gearjax
from gearjax import plotting
from gearjax.dynamics import DTEModel
from gearjax.stiffness.factory import build_stiffness
from gearjax.study import paper_mean_stiffness
from gearjax.sweep import sweep

HERE = Path(__file__).parent


def _median_ratio(a, b, stat=np.nanmedian):
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.asarray(a) / np.asarray(b)
    return [round(float(stat(r[:, k])), 4) for k in range(r.shape[1])]


def main(out: Path = HERE, step_rpm: float = 10.0) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pf = gearjax.load_preset("nasa-art")
    torque = pf.input_torque
    mesh = DTEModel(build_stiffness(pf, "ltca", torque=torque, mean=paper_mean_stiffness()))
    bearings = pf.bearings()
    speeds = np.arange(1000.0, 15000.0 + step_rpm / 2, step_rpm)
    start = time.perf_counter()
    ds = sweep(mesh, speeds, [0.0, 0.1], [0.05], [torque], bearings=bearings, progress=False)
    seconds = time.perf_counter() - start
    m0, m1 = ds.sel(mu=0.0), ds.sel(mu=0.1)
    summary = {
        "points": int(ds["dte_ptp_m"].size),
        "sweep_seconds_including_compile": seconds,
        "unstable": int((ds["stable"] == 0).sum()),
        "teeth_separate": int(ds["contact_loss"].sum()),
        "bearing_frequencies_hz": np.asarray(bearings.natural_frequencies()).tolist(),
        "friction_ratio_dte_per_order": _median_ratio(m1["order_amplitude_m"],
                                                      m0["order_amplitude_m"]),
        "friction_ratio_pinion_loa_per_order": _median_ratio(
            m1["pinion_bearing_loa_order_amplitude_n"],
            m0["pinion_bearing_loa_order_amplitude_n"]),
        "friction_ratio_gear_loa_per_order": _median_ratio(
            m1["gear_bearing_loa_order_amplitude_n"], m0["gear_bearing_loa_order_amplitude_n"]),
        "friction_ratio_dte_per_order_max": _median_ratio(
            m1["order_amplitude_m"], m0["order_amplitude_m"], np.nanmax),
        "friction_ratio_pinion_loa_per_order_max": _median_ratio(
            m1["pinion_bearing_loa_order_amplitude_n"],
            m0["pinion_bearing_loa_order_amplitude_n"], np.nanmax),
        "friction_ratio_pinion_loa_ptp_max": float(np.max(
            m1["pinion_bearing_loa_ptp_n"] / m0["pinion_bearing_loa_ptp_n"])),
        "friction_ratio_dte_ptp_max": float(np.max(m1["dte_ptp_m"] / m0["dte_ptp_m"])),
        "oloa_over_loa_pinion_mu0.1_per_order": _median_ratio(
            m1["pinion_bearing_oloa_order_amplitude_n"],
            m1["pinion_bearing_loa_order_amplitude_n"]),
        "oloa_ptp_mu0_max_n": float(m0["pinion_bearing_oloa_ptp_n"].max()),
        "oloa_ptp_mu0.1_median_n": float(m1["pinion_bearing_oloa_ptp_n"].median()),
        "loa_ptp_mu0_median_n": float(m0["pinion_bearing_loa_ptp_n"].median()),
        "loa_ptp_mu0.1_median_n": float(m1["pinion_bearing_loa_ptp_n"].median()),
        "dte_ptp_mu0_median_m": float(m0["dte_ptp_m"].median()),
        "dte_ptp_mu0.1_median_m": float(m1["dte_ptp_m"].median()),
        "oloa_peak_rpm_order1": float(speeds[int(np.nanargmax(
            m1["pinion_bearing_oloa_order_amplitude_n"].sel(order=1)))]),
    }
    _figures(ds, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _figures(ds, out: Path) -> None:
    import matplotlib.pyplot as plt

    for direction in ("loa", "oloa"):
        var = f"pinion_bearing_{direction}_order_amplitude_n"
        amp = np.asarray(ds[var])
        vmax = float(np.log10(amp[np.isfinite(amp) & (amp > 0)].max()))
        for mu in (0.0, 0.1):
            if direction == "oloa" and mu == 0.0:
                continue  # identically zero: there is nothing to draw
            ax = plotting.order_map(ds, mu, vmin=vmax - 4, vmax=vmax, variable=var)
            ax.figure.savefig(out / f"bearing_{direction}_order_rpm_mu{mu:g}.png", dpi=110)
            plt.close(ax.figure)
    for var, name in (("pinion_bearing_loa_order_amplitude_n", "bearing_loa_difference_order"),
                      ("order_amplitude_m", "dte_difference_order")):
        ax = plotting.difference_map(ds, 0.1, 0.0, "order", variable=var)
        ax.figure.savefig(out / f"{name}.png", dpi=110)
        plt.close(ax.figure)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, layout="constrained")
    for mu, style in ((0.0, "-"), (0.1, "--")):
        sel = ds.sel(mu=mu)
        axes[0].semilogy(ds.speed_rpm, sel["dte_ptp_m"] * 1e6, style, label=f"mu = {mu:g}")
        axes[1].semilogy(ds.speed_rpm, sel["pinion_bearing_loa_ptp_n"], style)
        if mu > 0:
            axes[2].semilogy(ds.speed_rpm, sel["pinion_bearing_oloa_ptp_n"], style,
                             color="C1")
    axes[0].set_ylabel("DTE p-p (um)")
    axes[1].set_ylabel("pinion LOA bearing\nforce p-p (N)")
    axes[2].set_ylabel("pinion OLOA bearing\nforce p-p (N)")
    axes[2].set_xlabel("pinion speed (rpm)")
    axes[0].legend()
    axes[0].set_title(plotting.title(ds, "six-DOF pair, assumed bearings 1e8 N/m"), fontsize=9)
    fig.savefig(out / "ptp_vs_speed.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    result = main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
    print(json.dumps(result, indent=2))
