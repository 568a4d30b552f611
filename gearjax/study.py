"""The paper's speed study (Gunda & Singh 2003, Figs. 8-14) as one function: the main job.

:func:`run_study` sweeps speed x mu (x torque x zeta) at the periodic steady state, adds the
torque study at one speed (Fig. 14), writes the netCDF files and every figure into a folder,
and returns the datasets. ``gearjax sweep`` calls it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .dynamics.model import DTEModel
from .errors import GearInputError
from .gearfile import PairFile
from .stiffness.factory import build_stiffness
from .sweep import netcdf_bytes, sweep
from .units import parse_quantity
from .writing import OutputFolder

PAPER_MEAN_STIFFNESS = "4.56e6 lbf/in"
"""The paper's External2D mean mesh stiffness of NASA-ART."""


@dataclass
class StudySettings:
    """What to sweep (SI units; speeds in rpm) and how to model it."""

    speed_rpm: np.ndarray
    mu: tuple[float, ...] = (0.0, 0.1)
    damping_ratio: tuple[float, ...] = (0.05,)
    torque: tuple[float, ...] = ()
    stiffness: str = "ltca"
    stiffness_form: str = "secant"  # the LTCA's: secant (the paper's) or tangent
    table: str | None = None
    mean_stiffness: float | None = None
    friction_on_elastic_only: bool = False
    torque_study_rpm: float | None = 2000.0
    torque_study: tuple[float, ...] = field(default_factory=tuple)
    samples_per_cycle: int = 256
    contact: str = "nonlinear"
    backlash: float | None = None  # along the line of action (m); None: from the gear file
    back_side_phase: float | None = None
    direction: str = "both"
    bearings: object = None  # six-DOF Bearings (--dof 6), or a list of (stiffness, Bearings)
    # cases for a sweep over bearing stiffness; None: the single-DOF model
    friction: object = None  # a gearjax.friction law (mu then scales it); None: Coulomb


def model_for(pair_file: PairFile, s: StudySettings):
    """``torque -> DTEModel`` (LTCA depends on the load) or one model for all torques."""
    def build(torque: float) -> DTEModel:
        k = build_stiffness(pair_file, s.stiffness, table=s.table, torque=torque,
                            mean=s.mean_stiffness, form=s.stiffness_form)
        return DTEModel(k, friction_on_elastic_only=s.friction_on_elastic_only,
                        friction=s.friction)

    return build if s.stiffness == "ltca" else build(s.torque[0])


def run_study(pair_file: PairFile, s: StudySettings, out: str | Path, progress: bool = True,
              log=print) -> dict:
    """Run the sweep (and the torque study), write ``sweep.nc`` and figures to ``out``."""
    from concurrent.futures import ThreadPoolExecutor

    if not s.torque:
        raise GearInputError("--torque", None, "is required (the gear file has no input_torque)")
    with OutputFolder(out) as folder:
        build = model_for(pair_file, s)
        # the torque study runs in a thread beside the sweep (whose compiled scan releases the
        # GIL) and the drawing of its figures; its own figures follow
        pool = ThreadPoolExecutor(1)
        try:
            study = _torque_study(pool, build, s, log)
            results = _compute(pair_file, s, progress, log, build)
            model = build(s.torque[0]) if callable(build) and not isinstance(build, DTEModel) \
                else build
            folder.add("sweep.nc", netcdf_bytes(results["sweep"]))
            sweep_figures(results["sweep"], model, folder, study is not None)
            if study is not None:
                results["torque_study"] = study.result()
                folder.add("torque_study.nc", netcdf_bytes(results["torque_study"]))
                study_figures(results["torque_study"], results["sweep"], folder)
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
        results["files"] = folder.publish()
    ds = results["sweep"]
    unstable = int((ds["stable"] == 0).sum())
    lost = int(ds["contact_loss"].sum())
    log(f"points: {ds['dte_ptp_m'].size}, unstable: {unstable}, teeth separate: {lost}")
    if "period" in ds:
        log(f"  no period up to 8: {int((ds['period'] == 0).sum())}, unbounded: "
            f"{int((ds['period'] < 0).sum())}, back-side impacts: {int(ds['back_contact'].sum())}")
    return results


def _compute(pair_file: PairFile, s: StudySettings, progress, log, build) -> dict:
    log(f"sweep: {len(s.speed_rpm)} speeds x {len(s.mu)} mu x {len(s.damping_ratio)} zeta x "
        f"{len(s.torque)} torque(s), stiffness {s.stiffness}")
    if s.contact == "nonlinear":
        from .sweep_nonlinear import nonlinear_sweep

        backlash = s.backlash if s.backlash is not None else pair_file.backlash
        shown = "from the tooth geometry" if backlash is None else f"{backlash * 1e6:.4g} um"
        log(f"nonlinear mesh: backlash {shown} along the line of action, direction "
            f"{s.direction}")
        ds = nonlinear_sweep(build, s.speed_rpm, s.mu, s.damping_ratio, s.torque,
                             backlash=backlash, back_side_phase=s.back_side_phase,
                             direction=s.direction, samples_per_cycle=s.samples_per_cycle,
                             progress=progress)
    else:
        cases = s.bearings if isinstance(s.bearings, list | tuple) else [(None, s.bearings)]
        for k, b in cases if s.bearings is not None else ():
            freqs = np.asarray(b.natural_frequencies())
            shown = "" if k is None else f" at {k:.4g} N/m"
            log(f"six-DOF pair{shown}: bearing frequencies sqrt(k/m) LOA "
                f"{freqs[0, 0]:.4g} / {freqs[0, 1]:.4g} Hz, OLOA {freqs[1, 0]:.4g} / "
                f"{freqs[1, 1]:.4g} Hz (pinion / gear)")
        if len(cases) > 1:
            from .sweep_six_dof import bearing_sweep

            ds = bearing_sweep(build, cases, s.speed_rpm, s.mu, s.damping_ratio, s.torque,
                               samples_per_cycle=s.samples_per_cycle, progress=progress)
        else:
            ds = sweep(build, s.speed_rpm, s.mu, s.damping_ratio, s.torque,
                       samples_per_cycle=s.samples_per_cycle, progress=progress,
                       bearings=cases[0][1])
    return {"sweep": ds}


def _torque_study(pool, build, s: StudySettings, log):
    """The linear torque study at one speed (the paper's Fig. 14), started in ``pool``; None
    when there is none."""
    if not (s.torque_study and s.torque_study_rpm is not None):
        return None
    first = s.bearings[0][1] if isinstance(s.bearings, list | tuple) else s.bearings
    log(f"torque study: {len(s.torque_study)} torques at {s.torque_study_rpm:g} rpm")
    return pool.submit(sweep, build, [s.torque_study_rpm], s.mu, s.damping_ratio[:1],
                       s.torque_study, samples_per_cycle=s.samples_per_cycle, progress=False,
                       bearings=first)


def write_figures(results: dict, model: DTEModel, folder: OutputFolder) -> list[Path]:
    """Stage every figure of a study in ``folder`` (written when it is published)."""
    study = results.get("torque_study")
    files = sweep_figures(results["sweep"], model, folder, study is not None)
    if study is not None:
        files += study_figures(study, results["sweep"], folder)
    return files


def study_figures(study, ds, folder: OutputFolder) -> list[Path]:
    """The torque study's figures: DTE and (with friction) efficiency against torque."""
    from . import plotting

    files = [folder.add_figure("ptp_vs_torque.png", plotting.ptp_vs_torque(study).figure)]
    if float(np.max(ds.mu)) > 0 and "efficiency" in study:
        files.append(folder.add_figure("efficiency_vs_torque.png",
                                       plotting.efficiency_curves(study, "torque_n_m").figure))
    return files


def sweep_figures(ds, model: DTEModel, folder: OutputFolder, torque_study: bool = False
                  ) -> list[Path]:
    """The sweep's figures; ``torque_study``: a torque study draws the torque figures."""
    from . import plotting
    from .stiffness import evaluate

    files = []
    if "direction" in ds.dims:
        files += _nonlinear_figures(ds, folder)
        ds = ds.sel(direction=ds.direction.values[0])
    if "damping_ratio" in ds.dims:
        ds = ds.isel(damping_ratio=0)

    def save_fig(ax, name):
        files.append(folder.add_figure(name, ax.figure))

    if "bearing_stiffness_n_per_m" in ds.dims:  # every case on one figure, the rest the first
        one = ds.isel(torque_n_m=0) if "torque_n_m" in ds.dims else ds
        files.append(folder.add_figure("bearing_stiffness.png",
                                       plotting.bearing_stiffness_curves(one)))
        ds = ds.isel(bearing_stiffness_n_per_m=0)

    # every torque on the line plots; the maps show the first torque (their titles say which)
    save_fig(plotting.ptp_vs_speed(ds), "ptp_vs_speed.png")
    if not torque_study and "torque_n_m" in ds.dims:
        save_fig(plotting.ptp_vs_torque(ds, float(np.median(ds.speed_rpm))), "ptp_vs_torque.png")
    friction = float(np.max(ds.mu)) > 0
    if friction and "efficiency" in ds:
        save_fig(plotting.efficiency_curves(ds), "efficiency_vs_speed.png")
        if not torque_study and "torque_n_m" in ds.dims:
            save_fig(plotting.efficiency_curves(
                ds.sel(speed_rpm=float(np.median(ds.speed_rpm)), method="nearest")
                .expand_dims("speed_rpm"), "torque_n_m"), "efficiency_vs_torque.png")
    if "torque_n_m" in ds.dims:
        ds = ds.isel(torque_n_m=0)

    amp = np.asarray(ds["order_amplitude_m"])
    finite = amp[np.isfinite(amp) & (amp > 0)]
    vmax = float(np.log10(finite.max())) if finite.size else None
    vmin = vmax - 4 if vmax is not None else None
    mus = [float(m) for m in np.atleast_1d(ds.mu.values)]
    for mu in mus:
        save_fig(plotting.order_map(ds, mu, vmin=vmin, vmax=vmax), f"order_rpm_mu{mu:g}.png")
        save_fig(plotting.frequency_map(ds, mu, vmin=vmin, vmax=vmax),
                 f"frequency_rpm_mu{mu:g}.png")
        save_fig(plotting.waterfall(ds, mu), f"waterfall_mu{mu:g}.png")
    if 0.0 in mus and len(mus) > 1:
        mu = max(mus)
        save_fig(plotting.difference_map(ds, mu, 0.0, "order"), "difference_order.png")
        save_fig(plotting.difference_map(ds, mu, 0.0, "frequency"), "difference_frequency.png")
    if "pinion_bearing_oloa_n" in ds:
        files += bearing_figures(ds, folder)
    phase = np.arange(512) / 512
    pairs = np.asarray(evaluate(model.stiffness, phase))
    ax = plotting.stiffness_history(phase, pairs.sum(-1), pairs)
    ax.set_title(plotting.title(ds, "mesh stiffness"), fontsize=9)
    save_fig(ax, "stiffness.png")
    ax = None
    rpm = np.asarray(ds.speed_rpm)
    for target in (rpm[0], np.median(rpm), rpm[-1]):
        sel = ds.sel(speed_rpm=target, method="nearest")
        ax = plotting.dte_history(ds.phase, sel["dte_m"].sel(mu=max(mus)), ax=ax,
                                  label=f"{float(sel.speed_rpm):g} rpm, mu = {max(mus):g}")
    ax.set_title(plotting.title(ds, "steady-state DTE"), fontsize=9)
    save_fig(ax, "dte_histories.png")
    return files


def bearing_figures(ds, folder: OutputFolder) -> list[Path]:
    """Six-DOF: bearing-force order maps (LOA and OLOA, pinion) per mu on one colour scale,
    and the friction difference maps (the paper's Figs. 12-13 for the bearing forces; the
    OLOA difference is against the smallest nonzero mu when mu = 0 gives no OLOA force)."""
    from . import plotting

    files = []
    mus = [float(m) for m in np.atleast_1d(ds.mu.values)]
    for direction in ("loa", "oloa"):
        var = f"pinion_bearing_{direction}_order_amplitude_n"
        amp = np.asarray(ds[var])
        finite = amp[np.isfinite(amp) & (amp > 0)]
        vmax = float(np.log10(finite.max())) if finite.size else None
        vmin = vmax - 4 if vmax is not None else None
        for mu in mus:
            ax = plotting.order_map(ds, mu, vmin=vmin, vmax=vmax, variable=var)
            files.append(folder.add_figure(f"bearing_{direction}_order_rpm_mu{mu:g}.png",
                                           ax.figure))
        ref = 0.0 if direction == "loa" else min((m for m in mus if m > 0), default=None)
        if 0.0 in mus and ref is not None and max(mus) > ref:
            ax = plotting.difference_map(ds, max(mus), ref, "order", variable=var)
            files.append(folder.add_figure(f"bearing_{direction}_difference_order.png",
                                           ax.figure))
    return files


def _nonlinear_figures(ds, folder: OutputFolder) -> list[Path]:
    """Response curves (up/down, linear overlaid), bifurcation diagram, free-flight map."""
    from . import plotting

    for dim in ("torque_n_m", "damping_ratio"):
        if dim in ds.dims:
            ds = ds.isel({dim: 0})
    files = []
    for name, ax in (("response_ptp.png", plotting.response_curves(ds, "dte_ptp_m")),
                     ("response_dynamic_factor.png",
                      plotting.response_curves(ds, "dynamic_factor")),
                     ("bifurcation.png", plotting.bifurcation(ds)),
                     ("free_flight.png", plotting.free_flight_map(ds))):
        files.append(folder.add_figure(name, ax.figure))
    return files


def paper_mean_stiffness() -> float:
    return parse_quantity("PAPER_MEAN_STIFFNESS", PAPER_MEAN_STIFFNESS, "stiffness")
