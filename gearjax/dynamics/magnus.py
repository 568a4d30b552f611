"""The affine substep maps of the linear DTE equation and their composition over a cycle.

With ``X = (xi, xi')``, one substep of ``X' = [[0, 1], [alpha, gamma]] X + (0, phi)`` is the
affine map ``X -> F X + f``, kept as the six entries of the augmented 3x3 matrix
``[[F, f], [0, 1]]`` (arrays of any common shape, so a whole grid, or a batch of operating
points on trailing axes, is mapped at once). The substep's map is the exponential of its
fourth-order Magnus matrix (two Gauss points, exact for constant coefficients), by a degree-8
Taylor polynomial with Cayley-Hamilton's recurrence.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

_TAYLOR_DEGREE = 8


def matmul_aff(a, b):
    """Product of two augmented 3x3 matrices ``[[m11 m12 m13], [m21 m22 m23], [0 0 1]]``.

    Each is a tuple of six arrays ``(m11, m12, m13, m21, m22, m23)``; the last row of ``a`` may
    also be zero (a Magnus matrix): then the ``a13, a23`` terms are the forcing column.
    """
    a11, a12, a13, a21, a22, a23 = a
    b11, b12, b13, b21, b22, b23 = b
    return (a11 * b11 + a12 * b21, a11 * b12 + a12 * b22, a11 * b13 + a12 * b23 + a13,
            a21 * b11 + a22 * b21, a21 * b12 + a22 * b22, a21 * b13 + a22 * b23 + a23)


def _expm_taylor(omega, loop: bool = False):
    """``exp`` of an augmented Magnus matrix ``[[A, w], [0, 0]]`` (``A`` 2x2) by its Taylor
    polynomial of degree :data:`_TAYLOR_DEGREE` (``loop``: its terms summed in a
    ``fori_loop``, not unrolled).

    By Cayley-Hamilton, ``A^2 = t A - d I`` (``t``, ``d`` the trace and determinant), so
    ``A^k = p_k A + q_k I`` with ``p_(k+1) = t p_k + q_k``, ``q_(k+1) = -d p_k``: the polynomial
    is ``c0 I + c1 A`` and the forcing column ``(d0 I + d1 A) w`` with four scalar sums, about
    a third of the arithmetic of Horner's rule on the 3x3 matrix (the same polynomial)."""
    a11, a12, a13, a21, a22, a23 = omega
    t, d = a11 + a22, a11 * a22 - a12 * a21
    one, zero = jnp.ones_like(t), jnp.zeros_like(t)

    def step(k, last, state):  # add A^k / k! to exp, A^k / (k + 1)! to phi_1; then A^(k+1)
        p, q, c0, c1, d0, d1, inv = state  # A^k = p A + q I, inv = 1 / k!
        inv_next = inv / (k + 1)
        w = jnp.where(last, 0.0, inv_next)  # phi_1's terms end at A^(degree - 1)
        return (t * p + q, -d * p, c0 + q * inv, c1 + p * inv, d0 + q * w, d1 + p * w,
                inv_next)

    if loop:  # A^1; exp's and phi_1's I; 1 / 1!
        state = jax.lax.fori_loop(1, _TAYLOR_DEGREE + 1, lambda k, s: step(
            k.astype(one.dtype), k == _TAYLOR_DEGREE, s), (one, zero, one, zero, one, zero, one))
    else:  # (the factorials as constants)
        state = (one, zero, one, zero, one, zero, 1.0)
        for k in range(1, _TAYLOR_DEGREE + 1):
            state = step(float(k), k == _TAYLOR_DEGREE, state)
    _, _, c0, c1, d0, d1, _ = state
    return (c0 + c1 * a11, c1 * a12, d0 * a13 + d1 * (a11 * a13 + a12 * a23),
            c1 * a21, c0 + c1 * a22, d0 * a23 + d1 * (a21 * a13 + a22 * a23))


def _magnus_step(h, c1, c2):
    """Augmented fourth-order Magnus matrix of one substep from the Gauss-point coefficients.

    ``c = (alpha, gamma, phi)`` with ``A = [[0, 1, 0], [alpha, gamma, phi], [0, 0, 0]]``.
    """
    a1, g1, f1 = c1
    a2, g2, f2 = c2
    k = math.sqrt(3) / 12 * h**2
    half = 0.5 * h
    return (k * (a1 - a2), h + k * (g1 - g2), k * (f1 - f2),
            half * (a1 + a2) + k * (g2 * a1 - g1 * a2), half * (g1 + g2) + k * (a2 - a1),
            half * (f1 + f2) + k * (g2 * f1 - g1 * f2))


def substep_maps(h, c1, c2, loop: bool = False):
    """The affine map of every substep (six arrays of shape (M, q)).

    Args:
        h: substep widths (M, q); c1, c2: :func:`equation_coefficients` at the two Gauss
            points of every substep.
        loop: the Taylor polynomial's terms summed in a loop, not unrolled (the same
            arithmetic in a smaller program: for a step taken inside a rarely taken branch,
            where compiling it costs more than running it).
    """
    return _expm_taylor(_magnus_step(h, c1, c2), loop)


def cycle_map(steps):
    """Affine maps from phase 0 to each output phase ``(k+1)/M`` (six arrays of shape (M,))
    from the :func:`substep_maps` ``steps`` (six (M, q) arrays). Steps with trailing axes (a
    batch of points, ``(M, q, *b)``) give maps with the same trailing axes."""

    def interval(carry, step_row):
        carry, _ = jax.lax.scan(lambda p, e: (matmul_aff(e, p), None), carry, step_row)
        return carry, carry

    one = jnp.ones_like(steps[0][0, 0])
    zero = jnp.zeros_like(one)
    _, maps = jax.lax.scan(interval, (one, zero, zero, zero, one, zero), steps)
    return maps


def multipliers_2x2(f11, f12, f21, f22):
    """Eigenvalues (complex, stacked) of the 2x2 one-cycle map ``[[f11, f12], [f21, f22]]``:
    the Floquet multipliers."""
    half_tr = 0.5 * (f11 + f22)
    disc = jnp.sqrt((half_tr**2 - (f11 * f22 - f12 * f21)).astype(complex))
    return jnp.stack([half_tr + disc, half_tr - disc])
