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


def min_substeps(jumps, samples_per_cycle: int) -> int:
    """Fewest substeps per output interval that leave one substep between any two jumps."""
    m = samples_per_cycle
    most = 0
    for k in range(m):
        a, b = k / m, (k + 1) / m
        most = max(most, sum(a + _SNAP < j < b - _SNAP for j in jumps))
    return most + 1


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
    if not ragged and q < min_substeps(jumps, m):
        raise ValueError(f"substeps={q} is below the {min_substeps(jumps, m)} the jumps need")
    if q < 1:
        raise ValueError(f"substeps={q} must be at least 1")
    jumps = sorted(float(j) % 1.0 for j in jumps)
    rows = []
    for k in range(m):
        a, b = k / m, (k + 1) / m
        edges = [a] + [j for j in jumps if a + _SNAP < j < b - _SNAP] + [b]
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
        rows.append((row_s, row_h))
    count = np.array([len(r[0]) for r in rows])
    width = int(count.max())
    starts = np.empty((m, width))
    widths = np.zeros((m, width))
    for k, (row_s, row_h) in enumerate(rows):
        starts[k] = row_s + [(k + 1) / m] * (width - len(row_s))
        widths[k, :len(row_h)] = row_h
    offset = 0.5 - math.sqrt(3) / 6
    gauss = np.stack([starts + offset * widths, starts + (1 - offset) * widths])
    pieces = smooth_pieces(jumps, PIECES, _SNAP)
    lo, hi = pieces[:-1], pieces[1:]
    idx = np.clip(np.searchsorted(pieces, gauss, side="right") - 1, 0, lo.size - 1)
    x = (2 * gauss - (lo + hi)[idx]) / (hi - lo)[idx]
    return PhaseGrid(start=starts, h=widths, gauss=gauss, piece_index=idx, piece_x=x,
                     pieces=pieces, count=count)
