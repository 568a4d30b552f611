"""The paper's speed study (Gunda & Singh 2003, Figs. 8-14) as one function: the main job.

:func:`run_study` sweeps speed x mu (x torque x zeta) at the periodic steady state, adds the
torque study at one speed (Fig. 14), writes the netCDF files and every figure into a folder,
and returns the datasets. ``gearjax sweep`` calls it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .dynamics.model import DTEModel
from .errors import GearInputError
from .figure_worker import FigureWorker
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
    """``torque -> DTEModel`` (LTCA depends on the load; each torque's model is built once) or
    one model for all torques."""
    @functools.cache
    def build(torque: float) -> DTEModel:
        k = build_stiffness(pair_file, s.stiffness, table=s.table, torque=torque,
                            mean=s.mean_stiffness, form=s.stiffness_form)
        return DTEModel(k, friction_on_elastic_only=s.friction_on_elastic_only,
                        friction=s.friction)

    return build if s.stiffness == "ltca" else build(s.torque[0])


def run_study(pair_file: PairFile, s: StudySettings, out: str | Path, progress: bool = True,
              log=print, figure_worker: bool = True) -> dict:
    """Run the sweep (and the torque study), write ``sweep.nc`` and figures to ``out``
    (``figure_worker``: a second process draws half the figures, :mod:`gearjax.figure_worker`)."""
    from concurrent.futures import ThreadPoolExecutor

    from .study_figures import study_jobs

    if not s.torque:
        raise GearInputError("--torque", None, "is required (the gear file has no input_torque)")
    with OutputFolder(out) as folder, FigureWorker(start=figure_worker) as figures:
        build = model_for(pair_file, s)
        # the torque study runs in a thread beside the sweep (whose compiled scan releases the
        # GIL) and the drawing of its figures; its own figures follow
        pool = ThreadPoolExecutor(1)
        try:
            study = _torque_study(pool, build, s, log)
            results = _compute(pair_file, s, progress, log, build)
            per_torque = callable(build) and not isinstance(build, DTEModel)
            model = [build(float(t)) for t in s.torque] if per_torque else build
            folder.add("sweep.nc", netcdf_bytes(results["sweep"]))
            if study is not None:
                results["torque_study"] = study.result()
            inputs = figure_inputs(results, model)
            drawn = figures.draw(inputs)
            after = len(study_jobs(inputs["study"], inputs["ds"])) if study is not None else 0
            for name, data in drawn[:len(drawn) - after]:
                folder.add(name, data)
            if study is not None:
                folder.add("torque_study.nc", netcdf_bytes(results["torque_study"]))
            for name, data in drawn[len(drawn) - after:]:
                folder.add(name, data)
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


def figure_inputs(results: dict, model: DTEModel | list[DTEModel]) -> dict:
    """What :func:`gearjax.study_figures.figure_jobs` draws a study's figures from: the
    datasets and the mesh stiffness over one cycle of ``model`` (a list: one model per torque
    of the sweep, for a stiffness that depends on the load)."""
    from .stiffness import evaluate_chunked

    phase = np.arange(512) / 512
    models = model if isinstance(model, list | tuple) else [model]
    # (in calls of 256 phases: the program the sweep compiled for its substep bound serves)
    pairs = np.stack([evaluate_chunked(m.stiffness, phase) for m in models])
    return {"ds": results["sweep"], "stiffness": (phase, pairs if len(models) > 1 else pairs[0]),
            "study": results.get("torque_study")}


def write_figures(results: dict, model: DTEModel | list[DTEModel],
                  folder: OutputFolder) -> list[Path]:
    """Stage every figure of a study in ``folder`` (written when it is published), drawn in
    this process."""
    drawn = FigureWorker(start=False).draw(figure_inputs(results, model))
    return [folder.add(name, data) for name, data in drawn]


def paper_mean_stiffness() -> float:
    return parse_quantity("PAPER_MEAN_STIFFNESS", PAPER_MEAN_STIFFNESS, "stiffness")
