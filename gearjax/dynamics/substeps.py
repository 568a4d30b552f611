"""How many substeps an output interval needs at a speed, and the linear mesh's phase grid.

The substeps are chosen so that ``h |lambda|_max <= RH_MAX`` over the cycle (``lambda`` the
eigenvalues of the coefficient matrix: stiffness, friction and damping all count), at the
slowest speed of a grid; every jump of the coefficients falls on a substep edge
(:mod:`gearjax.dynamics.grid`).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from ..errors import GearInputError
from .grid import PhaseGrid, build_grid, min_substeps
from .linear_cycle import substeps_for_rate
from .model import DTEModel

RH_MAX = 0.05
"""Largest ``r h`` (substep times frequency ratio) the automatic substep count allows."""


MAX_SUBSTEPS_PER_CYCLE = 2**21
"""Most substeps in one mesh cycle (samples x substeps per sample): about 2 million, a few
hundred MB of coefficients. Slower speeds or stiffer meshes than that are refused."""


def eigen_rate(model: DTEModel, speeds, mu=0.0, zeta=0.0) -> float:
    """A bound on ``max |lambda|`` of the coefficient matrix ``[[0, 1], [alpha, gamma]]`` over
    the cycle (per mesh cycle), at the slowest speed and the largest mu and zeta given.

    ``|lambda| <= |gamma| + sqrt(|alpha|)`` with ``|alpha| = r^2 |b|``, ``|gamma| = 2 zeta r
    |a|`` and ``|b|, |a| <= max(b0 + mu |b1|)``: stiffness, friction and damping all count, so
    an overdamped point gets the substeps its fast decay needs.
    """
    slowest = float(np.min(np.asarray(speeds)))
    r = float(model.frequency_ratio(slowest))
    # 256 phases of the (periodic) cycle: the shape of the CLI's default output samples, so
    # that one compiled mesh-terms program serves both
    t = model.slot_terms(jnp.arange(256) / 256)
    b0 = np.asarray(t["kappa"]).sum(-1)
    b1 = np.abs(np.asarray(t["sigma_beta"] * t["kappa"]).sum(-1))
    mu_max = float(np.max(np.asarray(mu)))
    if not model.friction.is_constant:  # mu scales the law, bounded by its largest value
        mu_max *= float(model.friction.bound)
    zeta_max = float(np.max(np.asarray(zeta)))
    b = float(np.max(b0 + mu_max * b1))
    return r * (math.sqrt(b) + 2.0 * zeta_max * b)


def check_substeps(model, speeds, samples_per_cycle: int, substeps: int) -> None:
    """Refuse a phase grid too fine to allocate, naming the speed that would fit."""
    total = samples_per_cycle * substeps
    if total <= MAX_SUBSTEPS_PER_CYCLE:
        return
    slowest_rpm = float(np.min(np.asarray(speeds))) * 30 / math.pi
    ratio = float(model.natural_frequency()) / float(model.pair.mesh_frequency(
        float(np.min(np.asarray(speeds)))) * 2 * math.pi)
    raise GearInputError(
        "speed", f"{slowest_rpm:.6g}",
        f"(rpm) needs {total:,} substeps per mesh cycle (the natural frequency is "
        f"{ratio:.4g} times the mesh frequency there), and at most "
        f"{MAX_SUBSTEPS_PER_CYCLE:,} are allowed: use speeds from about "
        f"{slowest_rpm * total / MAX_SUBSTEPS_PER_CYCLE:.4g} rpm up, or fewer samples per cycle")


def auto_substeps(model: DTEModel, speeds, samples_per_cycle: int, mu=0.0, zeta=0.0) -> int:
    """Substeps per output interval for ``h |lambda|_max <= RH_MAX`` (:func:`eigen_rate`) at
    the slowest of ``speeds``."""
    need = int(substeps_by_speed(model, np.min(np.asarray(speeds)), samples_per_cycle, mu,
                                 zeta)[0])
    check_substeps(model, speeds, samples_per_cycle, need)
    return need


def substeps_by_speed(model: DTEModel, speeds, samples_per_cycle: int, mu=0.0, zeta=0.0):
    """:func:`auto_substeps` of each speed alone (an integer array like ``speeds``): the rate
    :func:`eigen_rate` bounds is ``r`` times a factor of the cycle, and ``r`` falls as
    ``1 / speed``."""
    check_samples_per_cycle(samples_per_cycle)
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    slowest = float(np.min(speeds))
    rate = eigen_rate(model, slowest, mu, zeta) * slowest / speeds
    floor = max(2, min_substeps(model.jump_phases(), samples_per_cycle))
    need = np.array([substeps_for_rate(float(r), samples_per_cycle, floor, RH_MAX)
                     for r in rate])
    return need * model.friction.substep_factor  # a law that is not smooth on its pieces


def check_samples_per_cycle(samples_per_cycle) -> None:
    """Refuse a number of output samples per cycle that is not an integer >= 8."""
    if isinstance(samples_per_cycle, bool) or not isinstance(samples_per_cycle, int) or \
            samples_per_cycle < 8:
        raise GearInputError("samples_per_cycle", samples_per_cycle, "must be an integer >= 8")


def make_grid(model: DTEModel, speeds, samples_per_cycle: int = 256,
              substeps: int | None = None, mu=0.0, zeta=0.0) -> PhaseGrid:
    """The phase grid for ``model`` at the given (concrete) speeds, friction coefficients and
    damping ratios (the largest of each sets the substeps)."""
    check_samples_per_cycle(samples_per_cycle)
    if substeps is None:
        substeps = auto_substeps(model, speeds, samples_per_cycle, mu, zeta)
    check_substeps(model, speeds, samples_per_cycle, substeps)
    return build_grid(model.jump_phases(), samples_per_cycle, substeps)
