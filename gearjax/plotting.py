"""Matplotlib figures. Each function takes ``ax=None`` and returns its Axes (or Figure).

Not imported by ``gearjax/__init__``: import ``gearjax.plotting`` where figures are wanted.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def _axes(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    return ax


def stiffness_history(phase, total, pairs=None, labels=None, ax=None, **kw):
    """Total and per-pair mesh stiffness over one mesh cycle (N/m shown as N/um)."""
    ax = _axes(ax)
    ax.plot(phase, np.asarray(total) / 1e6, lw=2, label=kw.pop("label", "total"), **kw)
    if pairs is not None:
        pairs = np.asarray(pairs)
        for j in range(pairs.shape[-1]):
            name = labels[j] if labels else f"pair {j}"
            ax.plot(phase, pairs[..., j] / 1e6, lw=1, ls="--", label=name)
    ax.set_xlabel("mesh phase t / t_c")
    ax.set_ylabel("stiffness (N/um)")
    ax.set_xlim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend()
    return ax


def dte_history(x, dte, ax=None, xlabel="mesh phase t / t_c", **kw):
    """DTE (shown in um) against phase or time."""
    ax = _axes(ax)
    ax.plot(x, np.asarray(dte) * 1e6, **kw)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("DTE (um)")
    ax.grid(alpha=0.3)
    if kw.get("label"):
        ax.legend()
    return ax
