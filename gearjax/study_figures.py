"""Which figures a study draws, as a list of jobs: ``(file name, draw)``, ``draw() -> Figure``.

Building the list draws nothing; each job draws its figure when called. The list depends only
on its inputs (datasets and arrays, no model and no JAX), so a second process that builds it
from the same inputs gets the same jobs, and :mod:`gearjax.figure_worker` lets it draw some of
them beside this one.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import plotting, plotting_nonlinear

Job = tuple[str, Callable]


MAX_TORQUE_PANELS = 6
"""A sweep over more torques draws this many of them (evenly spread, the first and the last
among them) on the figures with one panel per torque; their titles say so."""


def figure_jobs(ds, stiffness, study=None) -> list[Job]:
    """The figures of a sweep ``ds`` and, where there is one, of its torque ``study``, in the
    order they are written.

    A sweep over several torques draws every torque: the curves against speed one line per
    torque, the nonlinear response curves, bifurcation and free-flight maps, the stiffness
    (when it depends on the load), the order, frequency and difference maps and the DTE
    histories one panel per torque (at most :data:`MAX_TORQUE_PANELS`); the waterfall (3D
    axes) and a six-DOF sweep's bearing figures show the first torque (their titles say
    which).

    Args:
        ds: the sweep dataset (:func:`gearjax.sweep.sweep`, or the nonlinear or six-DOF one).
        stiffness: ``(phase, pairs)``: the mesh stiffness of each tooth pair (N/m, ``pairs``
            of shape ``(phases, pairs)``, or ``(torques, phases, pairs)`` for a stiffness that
            depends on the load, one per torque of ``ds``) over one cycle, for
            ``stiffness.png``.
        study: the torque study's dataset (its torque figures replace the sweep's), or None.
    """
    jobs = sweep_jobs(ds, stiffness, study is not None)
    if study is not None:
        jobs += study_jobs(study, ds)
    return jobs


def study_jobs(study, ds) -> list[Job]:
    """The torque study's figures: DTE and (with friction) efficiency against torque."""
    jobs = [("ptp_vs_torque.png", lambda: plotting.ptp_vs_torque(study).figure)]
    if float(np.max(ds.mu)) > 0 and "efficiency" in study:
        jobs.append(("efficiency_vs_torque.png",
                     lambda: plotting.efficiency_curves(study, "torque_n_m").figure))
    return jobs


def sweep_jobs(ds, stiffness, torque_study: bool = False) -> list[Job]:
    """The sweep's figures; ``torque_study``: a torque study draws the torque figures."""
    jobs: list[Job] = []

    def add(name, draw):  # draw() -> Axes
        jobs.append((name, lambda: draw().figure))

    if "direction" in ds.dims:
        jobs += _nonlinear_jobs(ds)
        ds = ds.sel(direction=ds.direction.values[0])  # (the titles say which)
    if "damping_ratio" in ds.dims:
        ds = ds.isel(damping_ratio=0)
    if "bearing_stiffness_n_per_m" in ds.dims:  # every case on one figure, the rest the first
        one = ds.isel(torque_n_m=0) if "torque_n_m" in ds.dims else ds
        jobs.append(("bearing_stiffness.png", lambda: plotting.bearing_stiffness_curves(one)))
        ds = ds.isel(bearing_stiffness_n_per_m=0)

    # every torque on the line plots, the panels and the maps; the waterfall (3D axes) shows
    # the first torque (its title says which)
    full = ds
    median_rpm = float(np.median(ds.speed_rpm))
    add("ptp_vs_speed.png", lambda: plotting.ptp_vs_speed(full))
    if not torque_study and "torque_n_m" in ds.dims:
        add("ptp_vs_torque.png", lambda: plotting.ptp_vs_torque(full, median_rpm))
    if float(np.max(ds.mu)) > 0 and "efficiency" in ds:
        add("efficiency_vs_speed.png", lambda: plotting.efficiency_curves(full))
        if not torque_study and "torque_n_m" in ds.dims:
            add("efficiency_vs_torque.png", lambda: plotting.efficiency_curves(
                full.sel(speed_rpm=median_rpm, method="nearest").expand_dims("speed_rpm"),
                "torque_n_m"))
    first = ds.isel(torque_n_m=0) if "torque_n_m" in ds.dims else ds
    amp = np.asarray(ds["order_amplitude_m"])  # (one colour scale for every torque's panel)
    finite = amp[np.isfinite(amp) & (amp > 0)]
    vmax = float(np.log10(finite.max())) if finite.size else None
    vmin = vmax - 4 if vmax is not None else None
    mus = [float(m) for m in np.atleast_1d(ds.mu.values)]

    def panels(name, draw):  # draw(one, ax) -> Axes; one panel per torque
        jobs.append((name, lambda: torque_panels(full, draw)))

    for mu in mus:
        panels(f"order_rpm_mu{mu:g}.png", lambda one, ax, mu=mu: plotting.order_map(
            one, mu, ax=ax, vmin=vmin, vmax=vmax))
        panels(f"frequency_rpm_mu{mu:g}.png", lambda one, ax, mu=mu: plotting.frequency_map(
            one, mu, ax=ax, vmin=vmin, vmax=vmax))
        add(f"waterfall_mu{mu:g}.png", lambda mu=mu: plotting.waterfall(first, mu))
    if 0.0 in mus and len(mus) > 1:
        for kind in ("order", "frequency"):
            panels(f"difference_{kind}.png", lambda one, ax, kind=kind: plotting.difference_map(
                one, max(mus), 0.0, kind, ax=ax))
    if "pinion_bearing_oloa_n" in ds:
        jobs += _bearing_jobs(first)
    jobs.append(("stiffness.png", lambda: _stiffness(ds, *stiffness)))
    jobs.append(("dte_histories.png", lambda: torque_panels(
        ds, lambda one, ax: _dte_histories(one, max(mus), ax))))
    return jobs


def torque_panels(ds, draw):
    """The Figure of ``draw(one, ax)`` (which draws the dataset ``one`` of one torque into
    ``ax`` with its full title): one panel per torque of ``ds`` (at most
    :data:`MAX_TORQUE_PANELS`), each titled by its torque under the figure's common title; a
    ``ds`` without a torque axis (or with one torque) is drawn as it is, in one Axes."""
    import matplotlib.pyplot as plt

    from .units import unit_factor

    if "torque_n_m" not in ds.dims or ds.sizes["torque_n_m"] == 1:
        one = ds.isel(torque_n_m=0) if "torque_n_m" in ds.dims else ds
        return draw(one, None).figure
    n = ds.sizes["torque_n_m"]
    shown = np.unique(np.round(np.linspace(0, n - 1, min(n, MAX_TORQUE_PANELS))).astype(int))
    fig, axes = plt.subplots(len(shown), 1, figsize=(7, 1.2 + 2.6 * len(shown)), sharex=True,
                             layout="constrained", squeeze=False)
    common, first_labels = "", None
    for ax, i in zip(axes[:, 0], shown, strict=True):
        one = ds.isel(torque_n_m=int(i))
        draw(one, ax)
        labels = ax.get_legend_handles_labels()[1]
        if first_labels is None:
            first_labels = labels
        elif labels == first_labels and ax.get_legend() is not None:
            ax.get_legend().remove()  # the first panel's legend serves
        torque = float(one.torque_n_m)
        tag = f"T = {torque:.4g} N m"
        common = " ".join(ax.get_title().split()).replace(f", {tag}", "")
        ax.set_title(f"{tag} ({torque / unit_factor('lbf*in', 'torque'):.4g} lbf in)",
                     fontsize=9)
        if ax is not axes[-1, 0]:
            ax.set_xlabel("")
    if len(shown) < n:
        common += f" ({len(shown)} of {n} torques shown)"
    fig.suptitle(common, fontsize=9)  # (wrapped where it is drawn: gearjax.titles)
    return fig


def _stiffness(ds, phase, pairs):
    """Each pair's stiffness over a cycle; one panel per torque where it depends on the load."""
    pairs = np.asarray(pairs)
    if "direction" in ds.coords and "direction" not in ds.dims:
        ds = ds.drop_vars("direction")  # (the stiffness is the same on both branches)

    def draw(one, ax, pairs=pairs):
        ax = plotting.stiffness_history(phase, pairs.sum(-1), pairs, ax=ax)
        ax.set_title(plotting.title(one, "mesh stiffness"), fontsize=9)
        return ax

    if pairs.ndim == 2:  # one stiffness for every torque: the title names none
        if "torque_n_m" in ds.dims:
            ds = ds.isel(torque_n_m=0, drop=ds.sizes["torque_n_m"] > 1)
        return torque_panels(ds, draw)
    index = {float(t): i for i, t in enumerate(np.asarray(ds.torque_n_m))}
    return torque_panels(ds, lambda one, ax: draw(one, ax, pairs[index[float(one.torque_n_m)]]))


def _dte_histories(ds, mu, ax=None):
    rpm = np.asarray(ds.speed_rpm)
    for target in (rpm[0], np.median(rpm), rpm[-1]):
        sel = ds.sel(speed_rpm=target, method="nearest")
        ax = plotting.dte_history(ds.phase, sel["dte_m"].sel(mu=mu), ax=ax,
                                  label=f"{float(sel.speed_rpm):g} rpm, mu = {mu:g}")
    ax.set_title(plotting.title(ds, "steady-state DTE"), fontsize=9)
    return ax


def _bearing_jobs(ds) -> list[Job]:
    """Six-DOF: bearing-force order maps (LOA and OLOA, pinion) per mu on one colour scale,
    and the friction difference maps (the paper's Figs. 12-13 for the bearing forces; the
    OLOA difference is against the smallest nonzero mu when mu = 0 gives no OLOA force)."""
    jobs: list[Job] = []
    mus = [float(m) for m in np.atleast_1d(ds.mu.values)]
    for direction in ("loa", "oloa"):
        var = f"pinion_bearing_{direction}_order_amplitude_n"
        amp = np.asarray(ds[var])
        finite = amp[np.isfinite(amp) & (amp > 0)]
        vmax = float(np.log10(finite.max())) if finite.size else None
        vmin = vmax - 4 if vmax is not None else None
        for mu in mus:
            jobs.append((f"bearing_{direction}_order_rpm_mu{mu:g}.png",
                         lambda mu=mu, var=var, vmin=vmin, vmax=vmax: plotting.order_map(
                             ds, mu, vmin=vmin, vmax=vmax, variable=var).figure))
        ref = 0.0 if direction == "loa" else min((m for m in mus if m > 0), default=None)
        if 0.0 in mus and ref is not None and max(mus) > ref:
            jobs.append((f"bearing_{direction}_difference_order.png",
                         lambda var=var, ref=ref: plotting.difference_map(
                             ds, max(mus), ref, "order", variable=var).figure))
    return jobs


def _nonlinear_jobs(ds) -> list[Job]:
    """Response curves (up/down, linear overlaid), bifurcation diagram, free-flight map: one
    panel per torque."""
    if "damping_ratio" in ds.dims:
        ds = ds.isel(damping_ratio=0)
    return [
        ("response_ptp.png", lambda: torque_panels(
            ds, lambda one, ax: plotting_nonlinear.response_curves(one, "dte_ptp_m", ax))),
        ("response_dynamic_factor.png", lambda: torque_panels(
            ds, lambda one, ax: plotting_nonlinear.response_curves(one, "dynamic_factor", ax))),
        ("bifurcation.png", lambda: torque_panels(
            ds, lambda one, ax: plotting_nonlinear.bifurcation(one, ax=ax))),
        ("free_flight.png", lambda: torque_panels(
            ds, lambda one, ax: plotting_nonlinear.free_flight_map(one, ax))),
    ]
