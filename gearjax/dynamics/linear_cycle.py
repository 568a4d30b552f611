"""Cycle maps of linear periodic systems of any size: periodic steady state and Floquet.

For ``x' = A(tau) x + f(tau)`` with ``A, f`` periodic in the mesh phase (period 1), one cycle
maps the state affinely, ``x(1) = Phi x(0) + c``; the periodic steady state is
``x* = (I - Phi)^-1 c`` and the eigenvalues of ``Phi`` are the Floquet multipliers. This is the
``n``-state form of :mod:`~gearjax.dynamics.periodic` (which keeps a hand-unrolled 2-state
version for speed): it is built on the same :class:`~gearjax.dynamics.grid.PhaseGrid`, with the
fourth-order Magnus integrator on the augmented matrix ``[[A, f], [0, 0]]`` (two Gauss points per
substep, exact for constant coefficients) and a degree-8 Taylor exponential evaluated with
Paterson-Stockmeyer (four matrix products). The substep exponentials are formed inside the scan,
so memory does not grow with the number of substeps.

Substeps are chosen so that ``h max|lambda(A)| <= RH_MAX`` (:func:`substeps_for_rate`), the rule
the 2-state solver uses; the multi-DOF tests check the result against an independent SciPy
integration.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

RH_MAX = 0.05
"""Largest ``h max|lambda|`` per substep (the same rule as the single-DOF solver)."""

_INV_FACT = tuple(1.0 / math.factorial(k) for k in range(9))


def augmented(a: Float[Array, "... n n"], f: Float[Array, "... n"]) -> Array:
    """``[[A, f], [0, 0]]``: the ``(n+1) x (n+1)`` matrix of the affine field ``A x + f``."""
    top = jnp.concatenate([a, f[..., None]], axis=-1)
    return jnp.concatenate([top, jnp.zeros_like(top[..., :1, :])], axis=-2)


def magnus(h, g1: Array, g2: Array) -> Array:
    """Fourth-order Magnus exponent of one substep from the (augmented) matrices at its two
    Gauss points: ``h/2 (G1 + G2) + sqrt(3)/12 h^2 [G2, G1]``."""
    h = jnp.asarray(h)[..., None, None]
    return 0.5 * h * (g1 + g2) + (math.sqrt(3) / 12) * h**2 * (g2 @ g1 - g1 @ g2)


def expm_taylor(x: Array) -> Array:
    """``exp(X)`` by the degree-8 Taylor polynomial (Paterson-Stockmeyer: four products).

    Accurate to round-off for ``||X|| <~ 0.1``, which the substep rule guarantees."""
    eye = jnp.eye(x.shape[-1], dtype=x.dtype)
    x2 = x @ x
    x3 = x2 @ x
    c = _INV_FACT
    b0 = c[0] * eye + c[1] * x + c[2] * x2
    b1 = c[3] * eye + c[4] * x + c[5] * x2
    b2 = c[6] * eye + c[7] * x + c[8] * x2
    return b0 + x3 @ (b1 + x3 @ b2)


def cycle_maps(h: Float[Array, "M q"], build, size: int, count=None) -> Array:
    """Augmented maps from phase 0 to the end of each output interval, shape ``(M, m, m)``.

    ``build(i, k) -> (G1, G2)`` forms the augmented ``m x m`` matrices (``m = size``) at the two
    Gauss points of substep ``k`` of output interval ``i``; they are formed inside the scan, so
    memory stays at one substep's matrices whatever the grid. With ``count`` (``(M,)``, the
    real substeps of each interval of a ragged grid) the zero-width padding is skipped by a
    ``lax.cond`` on the grid alone (not on the batched state), so the work follows the real
    substeps and reverse-mode derivatives still exist.
    """
    m_out, q = h.shape

    def interval(carry, i):
        def advance(p, k):
            g1, g2 = build(i, k)
            return expm_taylor(magnus(h[i, k], g1, g2)) @ p

        def substep(p, k):
            if count is None:
                return advance(p, k), None
            return jax.lax.cond(k < count[i], advance, lambda p, k: p, p, k), None

        carry, _ = jax.lax.scan(substep, carry, jnp.arange(q))
        return carry, carry

    _, maps = jax.lax.scan(interval, jnp.eye(size), jnp.arange(m_out))
    return maps


def steady_from_maps(maps: Float[Array, "M m m"]) -> tuple[Array, Array]:
    """Periodic states at the output phases ``k / M`` (shape ``(M, n)``) and the full-cycle map
    ``Phi`` (``n x n``) from the augmented interval maps of :func:`cycle_maps`."""
    n = maps.shape[-1] - 1
    full = maps[-1]
    phi, c = full[:n, :n], full[:n, n]
    x0 = jnp.linalg.solve(jnp.eye(n) - phi, c)
    x_aug = jnp.concatenate([x0, jnp.ones((1,))])
    states = jnp.einsum("kij,j->ki", maps[:-1, :n, :], x_aug)
    return jnp.concatenate([x0[None], states]), phi


def floquet_multipliers(phi) -> np.ndarray:
    """Eigenvalues of cycle maps ``phi`` (``(..., n, n)``), complex, on the host with NumPy.

    Not inside the compiled program: jax 0.10's CPU ``eigvals`` (LAPACK ``geev``), batched over
    a thousand points inside a jitted sweep, deadlocked on its second call here (measured). A
    stability verdict is not a quantity to differentiate, so nothing is lost.
    """
    return np.linalg.eigvals(np.asarray(phi))


def substeps_for_rate(rate: float, samples_per_cycle: int, minimum: int = 1,
                      rh_max: float = RH_MAX) -> int:
    """Substeps per output interval for ``h rate <= rh_max`` (``rate``: ``max|lambda|`` per
    mesh cycle), and at least ``minimum``."""
    return max(1, math.ceil(rate / (rh_max * samples_per_cycle)), minimum)
