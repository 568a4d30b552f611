"""Matplotlib figures. Each function takes ``ax=None`` and returns its Axes (or Figure).

Not imported by ``gearjax/__init__``: import ``gearjax.plotting`` where figures are wanted.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def _axes(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    return ax


def stiffness_history(phase, total, pairs=None, labels=None, ax=None, **kw):
    """Total and per-pair mesh stiffness over one mesh cycle (N/m shown as N/um)."""
    ax = _axes(ax)
    ax.plot(phase, np.asarray(total) / 1e6, lw=2, label=kw.pop("label", "total"), **kw)
    if pairs is not None:
        pairs = np.asarray(pairs)
        for j in range(pairs.shape[-1]):
            name = labels[j] if labels else f"pair {j}"
            ax.plot(phase, pairs[..., j] / 1e6, lw=1, ls="--", label=name)
    ax.set_xlabel("mesh phase t / t_c")
    ax.set_ylabel("stiffness (N/um)")
    ax.set_xlim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend()
    return ax


def dte_history(x, dte, ax=None, xlabel="mesh phase t / t_c", **kw):
    """DTE (shown in um) against phase or time."""
    ax = _axes(ax)
    ax.plot(x, np.asarray(dte) * 1e6, **kw)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("DTE (um)")
    ax.grid(alpha=0.3)
    if kw.get("label"):
        ax.legend()
    return ax


def _log10(x):
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log10(np.where(x > 0, x, np.nan))


def _mark_contact_loss(ax, ds, mu):
    if "contact_loss" not in ds:
        return
    lost = np.asarray(ds["contact_loss"].sel(mu=mu)).astype(bool)
    if lost.any():
        rpm = np.asarray(ds.speed_rpm)
        ax.plot(rpm[lost], np.full(lost.sum(), ax.get_ylim()[1]), "|", color="red", ms=8,
                clip_on=False, label="teeth separate (linear model invalid)")
        ax.legend(loc="upper left", fontsize=8)


def order_map(ds, mu, ax=None, vmin=None, vmax=None):
    """Order vs pinion rpm colormap of log10 DTE order amplitude (the paper's Figs. 8, 10)."""
    ax = _axes(ax)
    amp = ds["order_amplitude_m"].sel(mu=mu)
    mesh = ax.pcolormesh(ds.speed_rpm, ds.order, _log10(amp).T, shading="nearest",
                         cmap="viridis", vmin=vmin, vmax=vmax)
    ax.figure.colorbar(mesh, ax=ax, label="log10(DTE amplitude / m)")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("mesh order")
    ax.set_title(f"order vs rpm, mu = {mu:g}")
    _mark_contact_loss(ax, ds, mu)
    return ax


def frequency_map(ds, mu, ax=None, vmin=None, vmax=None):
    """Frequency vs pinion rpm map of log10 DTE amplitude (the paper's Figs. 9, 11).

    The steady-state response is periodic in the mesh cycle, so its spectrum has lines at the
    mesh harmonics ``n f_m`` only; each is drawn at its frequency.
    """
    ax = _axes(ax)
    amp = _log10(ds["order_amplitude_m"].sel(mu=mu))
    rpm = np.asarray(ds.speed_rpm)
    freq = np.asarray(ds.mesh_frequency_hz)[:, None] * np.asarray(ds.order)[None, :]
    sc = ax.scatter(np.repeat(rpm, amp.shape[1]), freq.ravel() / 1e3, c=amp.ravel(), s=4,
                    cmap="viridis", vmin=vmin, vmax=vmax, marker="s", linewidths=0)
    ax.figure.colorbar(sc, ax=ax, label="log10(DTE amplitude / m)")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("frequency (kHz)")
    ax.set_title(f"frequency vs rpm, mu = {mu:g}")
    if "natural_frequency_hz" in ds.attrs:
        ax.axhline(ds.attrs["natural_frequency_hz"] / 1e3, color="red", lw=0.8, ls="--",
                   label="natural frequency")
        ax.legend(loc="upper left", fontsize=8)
    return ax


def waterfall(ds, mu, ax=None):
    """Waterfall of mesh-order amplitudes against rpm (3D axes)."""
    if ax is None:
        fig = plt.figure(figsize=(8, 5), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    amp = np.asarray(ds["order_amplitude_m"].sel(mu=mu)) * 1e6
    rpm = np.asarray(ds.speed_rpm)
    for i, n in enumerate(np.asarray(ds.order)):
        ax.plot(rpm, np.full_like(rpm, n), amp[:, i], lw=0.8)
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("mesh order")
    ax.set_zlabel("DTE amplitude (um)")
    ax.set_title(f"waterfall, mu = {mu:g}")
    return ax


def difference_map(ds, mu, reference_mu=0.0, kind="order", ax=None):
    """``log10(delta_mu / delta_ref)`` per mesh order (Fig. 12) or frequency (Fig. 13)."""
    ax = _axes(ax)
    ratio = _log10(ds["order_amplitude_m"].sel(mu=mu) / ds["order_amplitude_m"].sel(
        mu=reference_mu))
    lim = np.nanmax(np.abs(ratio)) if np.isfinite(ratio).any() else 1.0
    rpm = np.asarray(ds.speed_rpm)
    if kind == "order":
        art = ax.pcolormesh(rpm, ds.order, ratio.T, shading="nearest", cmap="RdBu_r",
                            vmin=-lim, vmax=lim)
        ax.set_ylabel("mesh order")
    else:
        freq = np.asarray(ds.mesh_frequency_hz)[:, None] * np.asarray(ds.order)[None, :]
        art = ax.scatter(np.repeat(rpm, ratio.shape[1]), freq.ravel() / 1e3,
                         c=np.asarray(ratio).ravel(), s=4, cmap="RdBu_r", vmin=-lim, vmax=lim,
                         marker="s", linewidths=0)
        ax.set_ylabel("frequency (kHz)")
    ax.figure.colorbar(art, ax=ax, label=f"log10(delta_mu={mu:g} / delta_mu={reference_mu:g})")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_title(f"friction effect per {'order' if kind == 'order' else 'frequency'}")
    return ax


def ptp_vs_speed(ds, ax=None):
    """Peak-to-peak DTE against speed, one line per mu."""
    ax = _axes(ax)
    for mu in np.atleast_1d(ds.mu.values):
        ax.plot(ds.speed_rpm, ds["dte_ptp_m"].sel(mu=mu) * 1e6, label=f"mu = {mu:g}")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("peak-to-peak DTE (um)")
    ax.grid(alpha=0.3)
    ax.legend()
    return ax


def ptp_vs_torque(ds, speed_rpm=None, ax=None):
    """Peak-to-peak DTE against pinion torque (the paper's Fig. 14), one line per mu."""
    ax = _axes(ax)
    sel = ds if speed_rpm is None else ds.sel(speed_rpm=speed_rpm, method="nearest")
    if "speed_rpm" in sel["dte_ptp_m"].dims:
        sel = sel.isel(speed_rpm=0)
    from .units import registry

    torque_lbf_in = registry().Quantity(np.asarray(sel.torque_n_m), "N*m").to("lbf*in").magnitude
    for mu, style in zip(np.atleast_1d(sel.mu.values), ("--", "-", ":", "-."), strict=False):
        ax.plot(torque_lbf_in, sel["dte_ptp_m"].sel(mu=mu) * 1e6, style, marker="o",
                label=f"mu = {mu:g}")
    ax.set_xlabel("pinion torque (lbf in)")
    ax.set_ylabel("peak-to-peak DTE (um)")
    ax.set_title(f"{float(sel.speed_rpm):g} rpm")
    ax.grid(alpha=0.3)
    ax.legend()
    return ax
