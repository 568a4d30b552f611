"""The phase grid of one mesh cycle shared by every speed: output samples, jumps, substeps.

One cycle ``[0, 1)`` is cut into ``M`` equal output intervals (the DTE is reported at their
left ends, ``k / M``). Each is split into ``q`` substeps, and every known jump of the
coefficients (pair entry/exit, friction reversal at the pitch point, LTCA kinks) falls on a
substep edge, so the integrator never steps across a discontinuity. The two Gauss-Legendre
points of each substep are where the coefficients are sampled.
"""

from __future__ import annotations

import math

import equinox as eqx
import numpy as np
from jaxtyping import Array, Float

from ..errors import GearInputError
from ..stiffness._model import smooth_pieces

PIECES = 16  # the coefficients are interpolated on pieces at most 1/PIECES cycle long
_SNAP = 1e-10  # a jump closer than this to an output point is taken to lie on it


class PhaseGrid(eqx.Module):
    """Substeps of one cycle: ``start``, ``h`` and Gauss points, shape ``(M, q)``.

    ``count`` (``(M,)``) is how many of an interval's ``q`` substeps are real: a ragged grid
    (:func:`build_grid` with ``ragged=True``) pads the intervals that need fewer with
    zero-width substeps at their end, whose maps are the identity, so a solver may skip them
    (:func:`~gearjax.dynamics.linear_cycle.cycle_maps`) or step through them, with the same
    result.
    """

    start: Float[Array, "M q"]
    h: Float[Array, "M q"]
    gauss: Float[Array, "2 M q"]
    piece_index: Array  # (2, M, q): which smooth piece each Gauss point lies in
    piece_x: Array  # (2, M, q): its position in that piece, mapped to [-1, 1]
    pieces: Float[Array, " S"]  # edges of the smooth pieces of the coefficients
    count: Array  # (M,): real substeps per interval (q in a regular grid)

    @property
    def samples_per_cycle(self) -> int:
        return self.start.shape[0]

    @property
    def substeps(self) -> int:
        return self.start.shape[1]

    @property
    def phase(self) -> np.ndarray:
        """Output phases ``k / M``."""
        return np.arange(self.samples_per_cycle) / self.samples_per_cycle


def _jumps_inside(jumps, samples_per_cycle: int) -> dict[int, list[float]]:
    """The jumps inside each output interval ``(k / M, (k + 1) / M)`` (further than
    :data:`_SNAP` from its ends), by interval ``k``; intervals without one are left out."""
    m = samples_per_cycle
    inside: dict[int, list[float]] = {}
    for j in sorted(float(j) % 1.0 for j in jumps):
        for k in {min(int(j * m), m - 1), max(int(j * m) - 1, 0)}:  # (rounding at an edge)
            if k / m + _SNAP < j < (k + 1) / m - _SNAP:
                inside.setdefault(k, []).append(j)
    return inside


def min_substeps(jumps, samples_per_cycle: int) -> int:
    """Fewest substeps per output interval that leave one substep between any two jumps."""
    return _fewest(_jumps_inside(jumps, samples_per_cycle))


def _fewest(inside: dict) -> int:
    """:func:`min_substeps` from :func:`_jumps_inside`."""
    return max((len(v) for v in inside.values()), default=0) + 1


def _split(edges, q: int, ragged: bool) -> tuple[list, list]:
    """Substep starts and widths of an interval cut at ``edges`` (its ends and jumps)."""
    a, b = edges[0], edges[-1]
    lengths = np.diff(edges)
    if ragged:
        counts = np.maximum(1, np.ceil(q * lengths / (b - a) - 1e-9).astype(int))
    else:
        counts = np.maximum(1, np.floor(q * lengths / (b - a)).astype(int))
        while counts.sum() < q:
            counts[np.argmax(lengths / counts)] += 1
        while counts.sum() > q:
            counts[np.argmax(np.where(counts > 1, counts, 0))] -= 1
    row_s, row_h = [], []
    for lo, length, n in zip(edges[:-1], lengths, counts, strict=True):
        row_s += list(lo + length * np.arange(n) / n)
        row_h += [length / n] * n
    return row_s, row_h


def build_grid(jumps, samples_per_cycle: int, substeps: int, *,
               ragged: bool = False) -> PhaseGrid:
    """Grid with ``substeps`` per output interval, jumps on substep edges.

    Regular (the default): every interval has exactly ``substeps``, shared among the pieces
    its jumps cut it into. Ragged: every piece of an interval gets as many substeps as keep
    them no wider than ``1 / (M substeps)``, so an interval with a jump may have more than
    ``substeps`` and one without has exactly ``substeps``; the rows are padded to the longest
    with zero-width substeps (:attr:`PhaseGrid.count`). A ragged grid needs no minimum: one
    substep per interval is allowed."""
    m, q = samples_per_cycle, substeps
    jumps = sorted(float(j) % 1.0 for j in jumps)
    inside = _jumps_inside(jumps, m)
    need = _fewest(inside)
    if not ragged and q < need:
        raise GearInputError("substeps", q, f"is below the {need} the jumps need")
    if q < 1:
        raise GearInputError("substeps", q, "must be at least 1")
    cut = {k: _split([k / m, *js, (k + 1) / m], q, ragged) for k, js in inside.items()}
    width = max([q, *(len(r[0]) for r in cut.values())])
    # the intervals without a jump: q equal substeps (as _split cuts them)
    a, b = np.arange(m) / m, (np.arange(m) + 1) / m
    length = (b - a)[:, None]
    starts = np.repeat(b[:, None], width, axis=1)
    widths = np.zeros((m, width))
    starts[:, :q] = a[:, None] + length * np.arange(q) / q
    widths[:, :q] = length / q
    count = np.full(m, q)
    for k, (row_s, row_h) in cut.items():
        starts[k] = row_s + [(k + 1) / m] * (width - len(row_s))
        widths[k] = row_h + [0.0] * (width - len(row_h))
        count[k] = len(row_s)
    offset = 0.5 - math.sqrt(3) / 6
    gauss = np.stack([starts + offset * widths, starts + (1 - offset) * widths])
    pieces = smooth_pieces(jumps, PIECES, _SNAP)
    lo, hi = pieces[:-1], pieces[1:]
    idx = np.clip(np.searchsorted(pieces, gauss, side="right") - 1, 0, lo.size - 1)
    x = (2 * gauss - (lo + hi)[idx]) / (hi - lo)[idx]
    return PhaseGrid(start=starts, h=widths, gauss=gauss, piece_index=idx, piece_x=x,
                     pieces=pieces, count=count)
