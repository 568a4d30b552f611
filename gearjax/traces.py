"""Measured DTE traces for the fits (:mod:`gearjax.fit`): the :class:`Trace` record, its
checks (rows, units, span) and reading one from a CSV or an xarray DataArray."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import GearInputError

MIN_DTE_PTP = 1e-12
"""Smallest peak-to-peak DTE of a trace (m): a picometre is below any encoder's resolution."""


@dataclass(frozen=True)
class Trace:
    """A measured DTE trace: ``time_s`` (s), ``dte_m`` (m), at ``speed`` (rad/s), ``torque``."""

    time_s: np.ndarray
    dte_m: np.ndarray
    speed: float
    torque: float
    name: str = "trace"


def check_trace(time_s, dte_m, name: str = "trace", min_cycles: float = 1.0,
                mesh_period: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Validate a trace; return float arrays. Errors name the column and the row."""
    t = np.asarray(time_s, dtype=float)
    d = np.asarray(dte_m, dtype=float)
    if t.ndim != 1 or t.shape != d.shape:
        raise GearInputError(name, f"{t.shape} / {d.shape}", "time_s and dte_m must be 1-D "
                             "columns of the same length")
    if t.size < 16:
        raise GearInputError(name, f"{t.size} rows", "needs at least 16 samples")
    for col, arr in (("time_s", t), ("dte_m", d)):
        bad = np.nonzero(~np.isfinite(arr))[0]
        if bad.size:
            raise GearInputError(f"{name}: {col}", arr[bad[0]], f"row {bad[0] + 1} is not a "
                                 "finite number")
    if np.any(np.diff(t) <= 0):
        i = int(np.nonzero(np.diff(t) <= 0)[0][0])
        raise GearInputError(f"{name}: time_s", float(t[i + 1]),
                             f"row {i + 2} does not increase")
    if np.ptp(d) > 1e-2:
        raise GearInputError(f"{name}: dte_m", float(np.ptp(d)), "peak-to-peak above 1 cm: "
                             "the DTE must be in metres (e.g. 1.2e-5, not 12 um)")
    if np.ptp(d) == 0:
        raise GearInputError(f"{name}: dte_m", float(d[0]), "is constant: nothing to fit")
    if np.ptp(d) < MIN_DTE_PTP:
        raise GearInputError(f"{name}: dte_m", float(np.ptp(d)), f"peak-to-peak below "
                             f"{MIN_DTE_PTP:g} m: no measurement resolves that; the DTE must be "
                             "in metres")
    span = np.ptp(t) + float(np.median(np.diff(t)))  # a periodic record of one cycle counts
    if mesh_period is not None and span < min_cycles * mesh_period * (1 - 1e-6):
        raise GearInputError(f"{name}: time_s", f"{np.ptp(t):.4g} s", f"covers less than "
                             f"{min_cycles:g} mesh cycle(s) of {mesh_period:.4g} s")
    return t, d


def load_trace_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read the ``time_s`` and ``dte_m`` columns of a CSV (header required; other columns,
    ``#`` comments, blank lines, a byte-order mark and CRLF line ends are accepted, so the CSV
    that ``gearjax simulate --out`` writes reads back)."""
    from .reading import numeric_columns, read_table

    header, rows = read_table(path, "--trace")
    missing = [c for c in ("time_s", "dte_m") if c not in header]
    if missing:
        raise GearInputError(f"{Path(path).name}: columns", ",".join(header)[:80],
                             "needs the columns time_s and dte_m (others are ignored)")
    data = numeric_columns(path, header, rows, ["time_s", "dte_m"])
    return check_trace(data["time_s"], data["dte_m"], name=Path(path).name)


def trace_from_dataarray(da, time_dim: str = "time_s") -> tuple[np.ndarray, np.ndarray]:
    """A trace from an xarray DataArray of DTE (m) along a time coordinate (s)."""
    units = da.attrs.get("units", "m")
    if units not in ("m", "meter", "metre"):
        raise GearInputError(da.name or "trace", units, "DTE must be in metres (units 'm')")
    return check_trace(da[time_dim].values, da.values, name=str(da.name))
