"""Matplotlib figures. Each function takes ``ax=None`` and returns its Axes (or Figure).
The nonlinear sweep's figures are in :mod:`gearjax.plotting_nonlinear`.

Not imported by ``gearjax/__init__``: import ``gearjax.plotting`` where figures are wanted.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def make_axes(ax):
    """``ax``, or the Axes of a new figure (7 x 4 in, constrained layout) where it is None."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    return ax


def stiffness_history(phase, total, pairs=None, labels=None, ax=None, **kw):
    """Total and per-pair mesh stiffness over one mesh cycle (N/m shown as N/um)."""
    ax = make_axes(ax)
    ax.plot(phase, np.asarray(total) / 1e6, lw=2, label=kw.pop("label", "total"), **kw)
    if pairs is not None:
        pairs = np.asarray(pairs)
        for j in range(pairs.shape[-1]):
            name = slot_label(phase, pairs[..., j])
            if labels:
                name += f" ({labels[j]})"
            ax.plot(phase, pairs[..., j] / 1e6, lw=1, ls="--", label=name)
    ax.set_xlabel("mesh phase t / t_c")
    ax.set_ylabel("stiffness (N/um)")
    ax.set_xlim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend()
    return ax


def slot_label(phase, k) -> str:
    """A tooth pair named by when it is in contact during the cycle shown."""
    on = np.asarray(k) > 0
    phase = np.asarray(phase)
    if on.all():
        return "pair in contact all cycle"
    if not on.any():
        return "pair out of contact"
    if on[0] and not on[-1]:
        return f"pair leaving at phase {phase[np.argmin(on)]:.3g}"
    if not on[0] and on[-1]:
        return f"pair entering at phase {phase[np.argmax(on)]:.3g}"
    start = phase[np.argmax(on)]
    return f"pair in contact from phase {start:.3g}"


def dte_history(x, dte, ax=None, xlabel="mesh phase t / t_c", **kw):
    """DTE (shown in um) against phase or time."""
    ax = make_axes(ax)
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


_AXIS_NAMES = {"torque_n_m": "torque", "bearing_stiffness_n_per_m": "bearing stiffness",
               "damping_ratio": "damping ratio"}


def _mark_contact_loss(ax, ds, mu=None):
    """Tick the speeds where a flank unloads above the axes: at ``mu`` (any mu where None), at
    any torque; where the ticks join several values of an axis, the legend names it."""
    if "contact_loss" not in ds:
        return
    lost_all = ds["contact_loss"] if mu is None else ds["contact_loss"].sel(mu=mu)
    extra = [d for d in lost_all.dims if d != "speed_rpm"]
    lost = np.asarray(lost_all.any(extra) if extra else lost_all).astype(bool)
    if lost.any():
        rpm = np.asarray(ds.speed_rpm)
        label = ("contact loss (free flight)" if "backlash_m" in ds.attrs
                 else "teeth separate (linear model invalid)")
        joined = [_AXIS_NAMES.get(d, d) for d in extra if lost_all.sizes[d] > 1]
        if joined:  # (the ticks are the union over these)
            label += ", at any " + " or ".join(joined)
        ax.plot(rpm[lost], np.full(lost.sum(), ax.get_ylim()[1]), "|", color="red", ms=8,
                clip_on=False, label=label)
        ax.legend(fontsize=8)  # (placed clear of the curves and of the ticks)


def _what(variable):
    """(quantity, unit) of an order-amplitude variable: the DTE or a force of the six-DOF
    sweep (``<force>_order_amplitude_n``)."""
    if variable == "order_amplitude_m":
        return "DTE", "m"
    name = variable.removesuffix("_order_amplitude_n")
    for direction in ("oloa", "loa"):
        if name.endswith(f"_bearing_{direction}"):
            return f"{name.split('_')[0]} {direction.upper()} bearing force", "N"
    return name.replace("_", " "), "N"


def order_map(ds, mu, ax=None, vmin=None, vmax=None, variable="order_amplitude_m"):
    """Order vs pinion rpm colormap of log10 order amplitude of the DTE (the paper's Figs. 8,
    10) or of a six-DOF force (``variable``, e.g. ``pinion_bearing_oloa_order_amplitude_n``)."""
    ax = make_axes(ax)
    what, unit = _what(variable)
    amp = ds[variable].sel(mu=mu)
    mesh = ax.pcolormesh(ds.speed_rpm, ds.order, _log10(amp).T, shading="nearest",
                         cmap="viridis", vmin=vmin, vmax=vmax)
    ax.figure.colorbar(mesh, ax=ax, label=f"log10({what} amplitude / {unit})")
    if not np.isfinite(_log10(amp)).any():
        ax.text(0.5, 0.5, f"no {what} at {mu_label(ds, mu)}", transform=ax.transAxes,
                ha="center")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("mesh order")
    ax.set_title(_title(ds, f"{what if what != 'DTE' else ''} order vs rpm, {mu_label(ds, mu)}"
                        .strip()), fontsize=8 if what != "DTE" else 9)
    _mark_contact_loss(ax, ds, mu)
    return ax


def frequency_map(ds, mu, ax=None, vmin=None, vmax=None):
    """Frequency vs pinion rpm map of log10 DTE amplitude (the paper's Figs. 9, 11).

    The steady-state response is periodic in the mesh cycle, so its spectrum has lines at the
    mesh harmonics ``n f_m`` only; each is drawn at its frequency.
    """
    ax = make_axes(ax)
    amp = _log10(ds["order_amplitude_m"].sel(mu=mu))
    rpm = np.asarray(ds.speed_rpm)
    freq = np.asarray(ds.mesh_frequency_hz)[:, None] * np.asarray(ds.order)[None, :]
    sc = ax.scatter(np.repeat(rpm, amp.shape[1]), freq.ravel() / 1e3, c=amp.ravel(), s=4,
                    cmap="viridis", vmin=vmin, vmax=vmax, marker="s", linewidths=0)
    ax.figure.colorbar(sc, ax=ax, label="log10(DTE amplitude / m)")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("frequency (kHz)")
    ax.set_title(_title(ds, f"frequency vs rpm, {mu_label(ds, mu)}"), fontsize=9)
    if "natural_frequency_hz" in ds.attrs:
        ax.axhline(natural_frequency_hz(ds) / 1e3, color="red", lw=0.8, ls="--",
                   label="natural frequency")
        ax.legend(fontsize=8)  # (placed clear of the curves and of the ticks)
    _mark_contact_loss(ax, ds, mu)
    return ax


def natural_frequency_hz(ds) -> float:
    """The natural frequency ``sqrt(k_bar / m_e) / 2 pi`` of ``ds`` (a sweep dataset at one
    torque, or one whose torques share it)."""
    hz = np.atleast_1d(ds.attrs["natural_frequency_hz"])
    if hz.size == 1:
        return float(hz[0])
    torque = ds.coords["torque_n_m"].values if "torque_n_m" in ds.coords else None
    if torque is None or np.ndim(torque) != 0:
        raise ValueError("the natural frequency differs between this sweep's torques: select "
                         "one torque first")
    loads = np.asarray(ds.attrs["stiffness_load_torque_n_m"])
    return float(hz[int(np.argmin(np.abs(loads - float(torque))))])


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
    ax.set_title(_title(ds, f"waterfall, {mu_label(ds, mu)}"), fontsize=9)
    return ax


def difference_map(ds, mu, reference_mu=0.0, kind="order", ax=None,
                   variable="order_amplitude_m"):
    """``log10(A_mu / A_ref)`` of the DTE (or a six-DOF force: ``variable``) per mesh order
    (Fig. 12) or frequency (Fig. 13)."""
    ax = make_axes(ax)
    what, _ = _what(variable)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = _log10(ds[variable].sel(mu=mu) / ds[variable].sel(mu=reference_mu))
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
    sym = "delta" if what == "DTE" else "F"
    ax.figure.colorbar(art, ax=ax, label=f"log10({sym}_mu={mu:g} / {sym}_mu={reference_mu:g})")
    ax.set_xlabel("pinion speed (rpm)")
    per = "order" if kind == "order" else "frequency"
    ax.set_title(_title(ds, f"friction effect on the {what} per {per}"), fontsize=8)
    _mark_contact_loss(ax, ds)
    return ax


def ptp_vs_speed(ds, ax=None):
    """Peak-to-peak DTE against speed, one line per mu (and per torque when swept)."""
    ax = make_axes(ax)
    torques = np.atleast_1d(ds.torque_n_m.values) if "torque_n_m" in ds.dims else [None]
    for t in torques:
        sel = ds if t is None else ds.sel(torque_n_m=t)
        for mu in np.atleast_1d(ds.mu.values):
            label = mu_label(ds, mu) + ("" if t is None else f", T = {t:.4g} N m")
            ax.plot(sel.speed_rpm, sel["dte_ptp_m"].sel(mu=mu) * 1e6, label=label)
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("peak-to-peak DTE (um)")
    ax.set_title(_title(ds, "peak-to-peak DTE"), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _mark_contact_loss(ax, ds)
    return ax


def efficiency_curves(ds, x="speed_rpm", ax=None):
    """Mesh efficiency against speed (or torque, ``x="torque_n_m"``), one line per mu (and
    per torque when swept against speed); mu = 0 is left out (no friction loss)."""
    ax = make_axes(ax)
    sel = ds
    if x == "torque_n_m" and "speed_rpm" in ds["efficiency"].dims:
        sel = ds.isel(speed_rpm=0)
    others = [d for d in ("torque_n_m",) if d in sel["efficiency"].dims and d != x]
    groups = np.atleast_1d(sel[others[0]].values) if others else [None]
    for g in groups:
        part = sel if g is None else sel.sel({others[0]: g})
        for mu in np.atleast_1d(ds.mu.values):
            if mu == 0:
                continue
            label = mu_label(ds, mu) + ("" if g is None else f", T = {g:.4g} N m")
            xs = np.asarray(part[x])
            if x == "torque_n_m":
                from .units import unit_factor

                xs = xs / unit_factor("lbf*in", "torque")
            ax.plot(xs, part["efficiency"].sel(mu=mu) * 100, label=label)
    ax.set_xlabel("pinion speed (rpm)" if x == "speed_rpm" else "pinion torque (lbf in)")
    ax.set_ylabel("mesh efficiency (%)")
    ax.set_title(title(sel, "mesh efficiency"), fontsize=9)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    return ax


def ptp_vs_torque(ds, speed_rpm=None, ax=None):
    """Peak-to-peak DTE against pinion torque (the paper's Fig. 14), one line per mu."""
    ax = make_axes(ax)
    sel = ds if speed_rpm is None else ds.sel(speed_rpm=speed_rpm, method="nearest")
    if "speed_rpm" in sel["dte_ptp_m"].dims:
        sel = sel.isel(speed_rpm=0)
    from .units import unit_factor

    torque_lbf_in = np.asarray(sel.torque_n_m) / unit_factor("lbf*in", "torque")
    for mu, style in zip(np.atleast_1d(sel.mu.values), ("--", "-", ":", "-."), strict=False):
        ax.plot(torque_lbf_in, sel["dte_ptp_m"].sel(mu=mu) * 1e6, style, marker="o",
                label=mu_label(ds, mu))
    ax.set_xlabel("pinion torque (lbf in)")
    ax.set_ylabel("peak-to-peak DTE (um)")
    ax.set_title(_title(sel, f"{float(sel.speed_rpm):g} rpm"), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend()
    return ax


def title(ds, what):
    """A figure title naming the gear set, what is shown, torque, damping, backlash, stiffness."""
    return _title(ds, what)


def mu_label(ds, mu) -> str:
    """``mu = 0.1`` for the Coulomb law, ``xu-kahraman x 1`` for the scale on another law."""
    law = ds.attrs.get("friction_law", "Coulomb")
    if law.startswith("Coulomb"):
        return f"mu = {float(mu):g}"
    return f"{law.split(',')[0]} friction x {float(mu):g}"


def _title(ds, what):
    name = ds.attrs.get("geometry_name", "")
    zeta = ds.coords["damping_ratio"].values if "damping_ratio" in ds.coords else None
    torque = ds.coords["torque_n_m"].values if "torque_n_m" in ds.coords else None
    parts = [name, what]
    if torque is not None and np.ndim(torque) == 0:
        parts.append(f"T = {float(torque):.4g} N m")
    if zeta is not None and np.ndim(zeta) == 0:
        parts.append(f"zeta = {float(zeta):g}")
    direction = ds.coords["direction"].values if "direction" in ds.coords else None
    if direction is not None and np.ndim(direction) == 0:  # one branch of a nonlinear sweep
        parts.append({"up": "run-up", "down": "coast-down"}.get(str(direction), str(direction)))
    if "backlash_m" in ds.attrs:
        parts.append(f"b = {ds.attrs['backlash_m'] * 1e6:.4g} um")
    if "stiffness_model" in ds.attrs:
        parts.append(f"{ds.attrs['stiffness_model']} stiffness")
    kb = ds.coords.get("bearing_stiffness_n_per_m")
    if kb is not None and np.ndim(kb.values) == 0:
        parts.append("rigid bearings" if np.isinf(kb.values) else
                     f"bearings {float(kb.values):.3g} N/m")
    law = ds.attrs.get("friction_law", "Coulomb")
    if law.startswith("Coulomb") and not law.startswith("Coulomb, mu N_j, direction sgn"):
        parts.append("smooth friction reversal")
    return ", ".join(p for p in parts if p)


def bearing_stiffness_curves(ds, mu=None):
    """Six-DOF sweep over bearing stiffness: peak-to-peak DTE and pinion bearing forces
    (LOA, OLOA) against speed, one line per stiffness, at ``mu`` (default the largest)."""
    mu = float(np.max(ds.mu)) if mu is None else mu
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True, layout="constrained")
    panels = (("dte_ptp_m", 1e6, "peak-to-peak DTE (um)"),
              ("pinion_bearing_loa_ptp_n", 1e-3, "pinion LOA bearing force p-p (kN)"),
              ("pinion_bearing_oloa_ptp_n", 1e-3, "pinion OLOA bearing force p-p (kN)"))
    for ax, (var, scale, label) in zip(axes, panels, strict=True):
        for k in np.atleast_1d(ds.bearing_stiffness_n_per_m.values):
            sel = ds.sel(bearing_stiffness_n_per_m=k, mu=mu)
            ax.plot(sel.speed_rpm, sel[var] * scale,
                    label="rigid" if np.isinf(k) else f"{k:.3g} N/m")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, title="bearing stiffness", title_fontsize=8)
    axes[-1].set_xlabel("pinion speed (rpm)")
    import textwrap

    axes[0].set_title(textwrap.fill(_title(ds, f"six-DOF pair against bearing stiffness, "
                                           f"{mu_label(ds, mu)}"), 95), fontsize=9)
    _mark_contact_loss(axes[0], ds, mu)
    return fig
