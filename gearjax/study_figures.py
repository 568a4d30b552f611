"""Which figures a study draws, as a list of jobs: ``(file name, draw)``, ``draw() -> Figure``.

Building the list draws nothing; each job draws its figure when called. The list depends only
on its inputs (datasets and arrays, no model and no JAX), so a second process that builds it
from the same inputs gets the same jobs, and :mod:`gearjax.figure_worker` lets it draw some of
them beside this one.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import plotting

Job = tuple[str, Callable]


def figure_jobs(ds, stiffness, study=None) -> list[Job]:
    """The figures of a sweep ``ds`` and, where there is one, of its torque ``study``, in the
    order they are written.

    Args:
        ds: the sweep dataset (:func:`gearjax.sweep.sweep`, or the nonlinear or six-DOF one).
        stiffness: ``(phase, pairs)``: the mesh stiffness of each tooth pair (N/m, ``pairs``
            of shape ``(phases, pairs)``) over one cycle, for ``stiffness.png``.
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
        ds = ds.sel(direction=ds.direction.values[0])
    if "damping_ratio" in ds.dims:
        ds = ds.isel(damping_ratio=0)
    if "bearing_stiffness_n_per_m" in ds.dims:  # every case on one figure, the rest the first
        one = ds.isel(torque_n_m=0) if "torque_n_m" in ds.dims else ds
        jobs.append(("bearing_stiffness.png", lambda: plotting.bearing_stiffness_curves(one)))
        ds = ds.isel(bearing_stiffness_n_per_m=0)

    # every torque on the line plots; the maps show the first torque (their titles say which)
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
    if "torque_n_m" in ds.dims:
        ds = ds.isel(torque_n_m=0)

    amp = np.asarray(ds["order_amplitude_m"])
    finite = amp[np.isfinite(amp) & (amp > 0)]
    vmax = float(np.log10(finite.max())) if finite.size else None
    vmin = vmax - 4 if vmax is not None else None
    mus = [float(m) for m in np.atleast_1d(ds.mu.values)]
    for mu in mus:
        add(f"order_rpm_mu{mu:g}.png",
            lambda mu=mu: plotting.order_map(ds, mu, vmin=vmin, vmax=vmax))
        add(f"frequency_rpm_mu{mu:g}.png",
            lambda mu=mu: plotting.frequency_map(ds, mu, vmin=vmin, vmax=vmax))
        add(f"waterfall_mu{mu:g}.png", lambda mu=mu: plotting.waterfall(ds, mu))
    if 0.0 in mus and len(mus) > 1:
        for kind in ("order", "frequency"):
            add(f"difference_{kind}.png",
                lambda kind=kind: plotting.difference_map(ds, max(mus), 0.0, kind))
    if "pinion_bearing_oloa_n" in ds:
        jobs += _bearing_jobs(ds)
    add("stiffness.png", lambda: _stiffness(ds, *stiffness))
    add("dte_histories.png", lambda: _dte_histories(ds, max(mus)))
    return jobs


def _stiffness(ds, phase, pairs):
    pairs = np.asarray(pairs)
    ax = plotting.stiffness_history(phase, pairs.sum(-1), pairs)
    ax.set_title(plotting.title(ds, "mesh stiffness"), fontsize=9)
    return ax


def _dte_histories(ds, mu):
    ax = None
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
    """Response curves (up/down, linear overlaid), bifurcation diagram, free-flight map."""
    for dim in ("torque_n_m", "damping_ratio"):
        if dim in ds.dims:
            ds = ds.isel({dim: 0})
    return [
        ("response_ptp.png", lambda: plotting.response_curves(ds, "dte_ptp_m").figure),
        ("response_dynamic_factor.png",
         lambda: plotting.response_curves(ds, "dynamic_factor").figure),
        ("bifurcation.png", lambda: plotting.bifurcation(ds).figure),
        ("free_flight.png", lambda: plotting.free_flight_map(ds).figure),
    ]
