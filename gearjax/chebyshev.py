"""Piecewise Chebyshev interpolation of smooth-piecewise functions of the mesh phase.

Used wherever an expensive function of the phase (a stiffness model, the slot sums of the
equation) is needed at many phases: it is evaluated once at ``degree + 1`` Chebyshev points of
the first kind on every smooth piece, and the interpolant is summed by Clenshaw's recurrence.
For a function analytic on each piece the error falls geometrically with the degree (near
round-off at degree 16 on pieces of 1/16 cycle or less; tested for the stiffness models).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from . import xnp


def nodes(breaks, degree: int):
    """Chebyshev points on each piece between sorted ``breaks``: shape ``(pieces, degree+1)``
    (a NumPy array for concrete ``breaks``, traceable otherwise)."""
    xp = np if isinstance(breaks, (np.ndarray, list, tuple)) else jnp
    breaks = xp.asarray(breaks, dtype=float)
    lo, hi = breaks[:-1], breaks[1:]
    n = degree + 1
    x = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    return 0.5 * (hi - lo)[:, None] * x + 0.5 * (hi + lo)[:, None]


def coefficients(values, degree: int):
    """Chebyshev coefficients from values at :func:`nodes` (node axis first after the pieces:
    ``values`` of shape ``(pieces, degree+1, ...)``; result the same shape, coefficient axis in
    place of the node axis; NumPy for NumPy ``values``)."""
    n = degree + 1
    t_mat = np.cos(np.outer(np.arange(n), np.pi * (np.arange(n) + 0.5) / n)) * 2 / n
    t_mat[0] /= 2
    return xnp.tensordot(t_mat, values, axes=([1], [1])).swapaxes(0, 1)


def clenshaw(c, x, loop: bool = False):
    """``sum_k c[..., k] T_k(x)`` by Clenshaw's recurrence (``c`` broadcast against ``x``;
    ``loop``: its steps in a ``fori_loop``, not unrolled: a smaller program, the same
    arithmetic)."""
    top = c.shape[-1] - 1
    if loop:  # (the carry has its final shape from the start)
        def step(i, b):
            ck = jax.lax.dynamic_index_in_dim(c, top - i, -1, keepdims=False)
            return 2 * x * b[0] - b[1] + ck, b[0]

        zero = jnp.zeros(jnp.broadcast_shapes(jnp.shape(x), c.shape[:-1]),
                         jnp.result_type(x, c))
        b1, b2 = jax.lax.fori_loop(0, top, step, (zero, zero))
        return x * b1 - b2 + c[..., 0]
    b1 = jnp.zeros_like(x)
    b2 = jnp.zeros_like(x)
    for k in range(top, 0, -1):
        b1, b2 = 2 * x * b1 - b2 + c[..., k], b1
    return x * b1 - b2 + c[..., 0]


def locate(breaks, tau):
    """Piece index and local coordinate in [-1, 1] of phases ``tau`` in [0, 1): each piece is
    closed on the left, ``[b_i, b_{i+1})``."""
    breaks = jnp.asarray(breaks)
    i = jnp.clip(jnp.searchsorted(breaks, tau, side="right") - 1, 0, breaks.size - 2)
    lo, hi = breaks[i], breaks[i + 1]
    return i, (2 * tau - lo - hi) / (hi - lo)
