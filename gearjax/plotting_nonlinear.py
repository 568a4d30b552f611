"""Figures of a nonlinear sweep (:mod:`gearjax.sweep_nonlinear`): response curves of both
branches, the bifurcation diagram (Poincare samples) and the free-flight map. Each takes
``ax=None`` and returns its Axes; the shared titles and axes are :mod:`gearjax.plotting`'s.

Log axes are labelled in plain numbers (20, 30, 100 um; a dynamic factor of 2, 3, 4), with
matplotlib's choice of which ticks carry a label.
"""

from __future__ import annotations

import numpy as np
from matplotlib import ticker

from . import plotting


class _PlainLogFormatter(ticker.LogFormatter):
    """matplotlib's choice of the log ticks to label (all decades; between them 2, 3, 4, 6 or
    every integer where the axis spans little), written as plain numbers, not as 2 x 10^1."""

    def __call__(self, x, pos=None):
        return f"{x:.4g}" if super().__call__(x, pos) else ""


def plain_log_y(ax) -> None:
    """A log y axis whose tick labels are plain numbers (major and minor ticks)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(_PlainLogFormatter())
    ax.yaxis.set_minor_formatter(_PlainLogFormatter(labelOnlyBase=False))


def response_curves(ds, variable="dte_ptp_m", ax=None):
    """Nonlinear response against speed, run-up (solid) and coast-down (dashed) per mu, the
    linear mesh's peak-to-peak (thin grey) overlaid; jumps show where a branch ends."""
    ax = plotting.make_axes(ax)
    scale, unit = (1e6, "um") if variable.endswith("_m") else (1.0, "")
    rpm = np.asarray(ds.speed_rpm)
    for i, mu in enumerate(np.atleast_1d(ds.mu.values)):
        color = f"C{i}"
        for d, ls in (("up", "-"), ("down", "--")):
            if d in list(ds.direction.values):
                y = np.asarray(ds[variable].sel(mu=mu, direction=d)) * scale
                ax.plot(rpm, y, ls=ls, color=color, lw=1.2, label=f"mu = {float(mu):g}, {d}")
        if variable == "dte_ptp_m":
            lin = np.asarray(ds["dte_ptp_linear_m"].sel(mu=mu).isel(direction=0)) * scale
            ax.plot(rpm, lin, color=color, lw=0.6, alpha=0.5, ls=":",
                    label=f"mu = {float(mu):g}, linear mesh")
    plain_log_y(ax)
    ax.set_xlabel("pinion speed (rpm)")
    label = {"dte_ptp_m": "peak-to-peak DTE", "dynamic_factor": "dynamic factor (max F / W)"}
    ax.set_ylabel(f"{label.get(variable, variable)}" + (f" ({unit})" if unit else ""))
    ax.set_title(plotting.title(ds, "nonlinear mesh"), fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return ax


def bifurcation(ds, mu=None, ax=None):
    """Poincare samples (DTE at phase 0 of successive cycles) against speed, both directions:
    one dot per speed for period-1 orbits, n for period n, a cloud where no period is found."""
    ax = plotting.make_axes(ax)
    mu = float(np.max(ds.mu.values)) if mu is None else mu
    rpm = np.asarray(ds.speed_rpm)
    for d, color in (("up", "C0"), ("down", "C3")):
        if d not in list(ds.direction.values):
            continue
        pts = np.asarray(ds["poincare_dte_m"].sel(mu=mu, direction=d)) * 1e6
        xx = np.broadcast_to(rpm[:, None], pts.shape)
        ax.plot(xx.ravel(), pts.ravel(), ",", color=color, alpha=0.8)
        ax.plot([], [], ".", color=color, label=d)
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("DTE at phase 0 (um)")
    ax.set_title(plotting.title(ds, f"Poincare samples, {plotting.mu_label(ds, mu)}"),
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def free_flight_map(ds, ax=None):
    """Fraction of the period with no flank in contact, against speed (per mu and direction);
    back-side impacts marked with crosses."""
    ax = plotting.make_axes(ax)
    rpm = np.asarray(ds.speed_rpm)
    for i, mu in enumerate(np.atleast_1d(ds.mu.values)):
        for d, ls in (("up", "-"), ("down", "--")):
            if d not in list(ds.direction.values):
                continue
            sel = ds.sel(mu=mu, direction=d)
            ax.plot(rpm, np.asarray(sel["free_flight_fraction"]), ls=ls, color=f"C{i}",
                    label=f"mu = {float(mu):g}, {d}")
            back = np.asarray(sel["back_contact"]) > 0
            if back.any():
                ax.plot(rpm[back], np.asarray(sel["free_flight_fraction"])[back], "x",
                        color=f"C{i}", ms=3)
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("free-flight fraction of the period")
    ax.set_title(plotting.title(ds, "contact loss (x: back-side impacts)"), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return ax
