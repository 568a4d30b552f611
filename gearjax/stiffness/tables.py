"""Stiffness from tables: a single-pair curve, or the static analysis of an FE gear code.

Two CSV layouts are read:

* single-pair stiffness along the engagement: columns ``cycle`` (mesh cycles since the pair
  entered contact, covering 0 ... eps) and ``stiffness_n_per_m``;
* a static analysis (the kind of table External2D or another FE/contact code writes): columns
  ``phase`` (mesh cycles, covering one cycle from 0), ``ste_m`` (loaded static transmission
  error, m) and ``pair0_load_n``, ``pair1_load_n``, ... (N; pair 0 enters at A at phase 0). The
  paper's ``k_j = N_j / eps_l`` turns it into the single-pair curve ``k(phase + j)``.

Both become a :class:`PairCurve`: a not-a-knot cubic spline (interpax) over the part of the
engagement the table covers, zero outside it.
"""

from __future__ import annotations

import csv
from pathlib import Path

import equinox as eqx
import interpax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ..errors import GearInputError
from ..geometry import GearPair
from ._model import StiffnessModel

_COVER_TOL = 0.02  # mesh cycles a table may fall short of the engagement's ends (held there)


class PairCurve(StiffnessModel):
    """Single-pair stiffness ``k(u)`` from samples, cubic-spline interpolated, zero outside."""

    pair: GearPair
    knots: Float[Array, " n"]
    values: Float[Array, " n"]
    spline: interpax.CubicSpline
    slots: tuple[int, ...] = eqx.field(static=True)
    _ends: tuple[float, float] = eqx.field(static=True)

    def __init__(self, pair: GearPair, knots: ArrayLike, values: ArrayLike, source="table",
                 contact: tuple[float, float] | None = None):
        """``contact``: the roll range in contact (default the knots' range); outside the
        knots but inside it the end values are held."""
        knots = np.asarray(knots, dtype=float)
        values = np.asarray(values, dtype=float)
        _check_samples(knots, values, source, "cycle", "stiffness_n_per_m")
        self.pair = pair
        self.knots = jnp.asarray(knots)
        self.values = jnp.asarray(values)
        self.spline = interpax.CubicSpline(self.knots, self.values, bc_type="not-a-knot",
                                           extrapolate=True)
        lo, hi = (float(knots[0]), float(knots[-1])) if contact is None else contact
        self._ends = (float(lo), float(hi))
        self.slots = tuple(range(int(np.floor(lo)), int(np.ceil(hi - 1e-12))))

    def curve(self, u: ArrayLike) -> Array:
        """Spline value at roll ``u`` (N/m), not masked to the table's range."""
        u = jnp.asarray(u)
        return self.spline(jnp.clip(u, self.knots[0], self.knots[-1]).ravel()).reshape(u.shape)

    def pair_stiffness(self, tau):
        u = self.slot_roll(tau)
        lo, hi = self._ends
        return jnp.where((u >= lo) & (u <= hi), jnp.maximum(self.curve(u), 0.0), 0.0)

    def jump_phases(self):
        lo, hi = self._ends
        return (lo % 1.0, hi % 1.0)


def _check_samples(x, y, source, xname, yname):
    if x.ndim != 1 or x.shape != y.shape or x.size < 4:
        raise GearInputError(source, f"{x.size} rows", f"needs at least 4 rows of {xname}, {yname}")
    for name, arr in ((xname, x), (yname, y)):
        bad = np.nonzero(~np.isfinite(arr))[0]
        if bad.size:
            raise GearInputError(f"{source}: {name}", arr[bad[0]],
                                 f"row {bad[0] + 1} is not a finite number")
    if np.any(y < 0):
        i = int(np.nonzero(y < 0)[0][0])
        raise GearInputError(f"{source}: {yname}", float(y[i]),
                             f"row {i + 1} is negative; stiffness must be >= 0")
    if np.any(np.diff(x) <= 0):
        i = int(np.nonzero(np.diff(x) <= 0)[0][0])
        raise GearInputError(f"{source}: {xname}", float(x[i + 1]),
                             f"row {i + 2} does not increase (after {x[i]!r})")


def _read_columns(path: str | Path, required: list[str], prefix_optional: str | None = None):
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(line for line in fh if not line.lstrip().startswith("#")))
    except OSError as err:
        raise GearInputError("table", str(path), f"cannot be read ({err.strerror})") from None
    if not rows:
        raise GearInputError("table", str(path), "is empty")
    header = [h.strip() for h in rows[0]]
    extra = [h for h in header if h not in required
             and not (prefix_optional and h.startswith(tuple(np.atleast_1d(prefix_optional))))]
    missing = [h for h in required if h not in header]
    if missing or extra:
        raise GearInputError(
            f"{path.name}: columns", ",".join(header),
            f"expected columns {','.join(required)}"
            + (" and pairN_load_n for each pair" if prefix_optional else ""),
        )
    data = {}
    for j, name in enumerate(header):
        col = []
        for i, row in enumerate(rows[1:]):
            try:
                col.append(float(row[j]))
            except (ValueError, IndexError):
                raise GearInputError(f"{path.name}: {name}", row[j] if j < len(row) else "",
                                     f"row {i + 1} is not a number") from None
        data[name] = np.asarray(col)
    return data


def load_pair_curve(pair: GearPair, path: str | Path) -> PairCurve:
    """Read a ``cycle,stiffness_n_per_m`` CSV; it must cover the engagement ``[0, eps]`` to
    within 0.02 mesh cycles (the end values are held over the rest)."""
    data = _read_columns(path, ["cycle", "stiffness_n_per_m"])
    x, y = data["cycle"], data["stiffness_n_per_m"]
    name = Path(path).name
    _check_samples(x, y, name, "cycle", "stiffness_n_per_m")
    eps = float(pair.contact_ratio)
    if x[0] > _COVER_TOL or x[-1] < eps - _COVER_TOL:
        raise GearInputError(f"{name}: cycle", f"{x[0]:.4g} ... {x[-1]:.4g}",
                             f"must cover the engagement 0 ... {eps:.4f} mesh cycles")
    # the geometry says when the pair is in contact: a table a little short of it is held at
    # its end values; one that reaches beyond it (FE with extended contact) is followed
    return PairCurve(pair, x, y, source=name, contact=(min(x[0], 0.0), max(x[-1], eps)))


def static_analysis_to_curve(phase, ste, loads, source="table", offsets=None):
    """``k_j = N_j / eps_l`` of a static analysis, as samples ``(u, k)`` of one pair's curve.

    Args:
        phase: (n,) mesh phases in [0, 1), increasing from 0.
        ste: (n,) loaded static transmission error (m), > 0.
        loads: (n, pairs) loads (N) of pair 0, 1, ... (pair ``j`` has roll ``phase + j``).
        offsets: the ``j`` of each column (default 0, 1, ...; -1 for the next pair, already
            in early contact before it reaches A), increasing.
    """
    phase, ste, loads = (np.asarray(a, dtype=float) for a in (phase, ste, loads))
    if np.any(ste <= 0):
        i = int(np.nonzero(ste <= 0)[0][0])
        raise GearInputError(f"{source}: ste_m", float(ste[i]), f"row {i + 1} must be > 0")
    k = loads / ste[:, None]
    offsets = np.arange(loads.shape[1]) if offsets is None else np.asarray(offsets)
    u = (phase[:, None] + offsets).T.ravel()
    k = k.T.ravel()
    on = np.nonzero(k > 0)[0]
    lo, hi = max(on[0] - 1, 0), min(on[-1] + 1, k.size - 1)  # keep one zero at each end
    return u[lo:hi + 1], k[lo:hi + 1]


def load_static_analysis(pair: GearPair, path: str | Path) -> PairCurve:
    """Read a ``phase,ste_m,pair0_load_n,...`` CSV of a static FE analysis.

    An optional ``pair_next_load_n`` column holds the pair that enters at the next phase 0
    and is already in early contact; stiffness columns that ``gearjax stiffness --out``
    writes beside the loads (``*_stiffness_n_per_m``) are ignored, so its output reads back.
    """
    name = Path(path).name
    data = _read_columns(path, ["phase", "ste_m"], prefix_optional=("pair", "total_stiffness"))
    data = {k: v for k, v in data.items() if not k.endswith("_stiffness_n_per_m")}
    pair_cols = sorted((c for c in data if c.startswith("pair")), key=_pair_index(name))
    if not pair_cols:
        raise GearInputError(f"{name}: columns", ",".join(data),
                             "needs pair0_load_n, pair1_load_n, ... columns")
    phase = data["phase"]
    loads = np.stack([data[c] for c in pair_cols], axis=1)
    _check_samples(phase, data["ste_m"], name, "phase", "ste_m")
    for c in pair_cols:
        _check_samples(phase, data[c], name, "phase", c)
    spacing = float(np.median(np.diff(phase)))
    if phase[0] > 1e-9 or phase[-1] < 1 - 1.5 * spacing or phase[-1] >= 1:
        raise GearInputError(f"{name}: phase", f"{phase[0]:.4g} ... {phase[-1]:.4g}",
                             "must cover one mesh cycle: start at 0, end just below 1")
    offsets = [_pair_index(name)(c) for c in pair_cols]
    u, k = static_analysis_to_curve(phase, data["ste_m"], loads, source=name, offsets=offsets)
    return PairCurve(pair, u, k, source=name)


def _pair_index(name):
    def key(col):
        if col == "pair_next_load_n":
            return -1
        stem = col.removeprefix("pair").removesuffix("_load_n")
        if not col.endswith("_load_n") or not stem.isdigit():
            raise GearInputError(f"{name}: columns", col,
                                 "pair columns are named pairN_load_n or pair_next_load_n")
        return int(stem)
    return key
