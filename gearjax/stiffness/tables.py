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
    from ..reading import numeric_columns, read_table

    path = Path(path)
    header, rows = read_table(path, "--table")
    extra = [h for h in header if h not in required
             and not (prefix_optional and h.startswith(tuple(np.atleast_1d(prefix_optional))))]
    missing = [h for h in required if h not in header]
    if missing or extra or len(set(header)) != len(header):
        raise GearInputError(
            f"{path.name}: columns", ",".join(header)[:80],
            f"expected columns {','.join(required)}"
            + (" and pairN_load_n for each pair" if prefix_optional else "") + ", each once",
        )
    data = numeric_columns(path, header, rows, header)
    data["_lines"] = np.asarray([line for line, _ in rows])
    return data


def load_pair_curve(pair: GearPair, path: str | Path) -> PairCurve:
    """Read a ``cycle,stiffness_n_per_m`` CSV; it must cover the engagement ``[0, eps]`` to
    within 0.02 mesh cycles (the end values are held over the rest)."""
    data = _read_columns(path, ["cycle", "stiffness_n_per_m"])
    x, y = data["cycle"], data["stiffness_n_per_m"]
    name = Path(path).name
    _check_samples(x, y, name, "cycle", "stiffness_n_per_m")
    _check_magnitude(name, "stiffness_n_per_m", y, data["_lines"])
    inside = np.nonzero((y <= 0) & (x > _COVER_TOL) & (x < pair.contact_ratio - _COVER_TOL))[0]
    if inside.size:
        i = int(inside[0])
        raise GearInputError(f"{name}, line {data['_lines'][i]}: stiffness_n_per_m", float(y[i]),
                             f"is zero at cycle {x[i]:.4g}, where the pair is in contact "
                             f"(0 ... {float(pair.contact_ratio):.4f}); a meshing tooth pair has "
                             "stiffness > 0")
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
    lines = data.pop("_lines")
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
    _check_magnitude(name, "ste_m", data["ste_m"], lines, 1e-2)
    for c in pair_cols:
        _check_magnitude(name, c, data[c], lines, 1e9)
    if np.any(loads.sum(1) <= 0):
        i = int(np.nonzero(loads.sum(1) <= 0)[0][0])
        raise GearInputError(f"{name}, line {lines[i]}", f"phase {phase[i]:.4g}",
                             "no pair carries load there: the pair is always in contact, so "
                             "the loads must sum to > 0 at every phase")
    offsets = [_pair_index(name)(c) for c in pair_cols]
    u, k = static_analysis_to_curve(phase, data["ste_m"], loads, source=name, offsets=offsets)
    return PairCurve(pair, u, k, source=name)


_MAX_STIFFNESS = 1e13
"""Largest single-pair stiffness in a table (N/m): steel spur teeth are 1e8 to 1e10 N/m per
metre of face or so; 1e13 is far beyond any gear."""


def _check_magnitude(name, column, values, lines, limit=_MAX_STIFFNESS):
    big = np.nonzero(np.abs(values) > limit)[0]
    if big.size:
        i = int(big[0])
        raise GearInputError(f"{name}, line {lines[i]}: {column}", float(values[i]),
                             f"is beyond {limit:g} (SI units: N/m, N, m); not physical")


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
