"""A stiffness model replaced by its piecewise Chebyshev interpolant, evaluated once.

The loaded tooth contact analysis solves a contact problem for every phase it is asked about,
and its graph (potential-energy integrals, corner gaps, the sorted-gap solve) is large: eager
calls cost about half a second each and every compiled program that contains it compiles for
seconds. :class:`Tabulated` evaluates the model once, in one compiled call, at
``degree + 1`` Chebyshev points on every smooth piece of the cycle (between its jump and kink
phases, pieces of at most 1/16 cycle), and from then on answers any phase with a short
Clenshaw sum. The slot stiffnesses are analytic between the kinks, so the interpolant agrees
with the model to about 1e-12 of the mean stiffness at the default degree (tested).

What it gives up: it is a fixed table. Derivatives with respect to the interpolated values
exist, but the table does not depend on the original model's inputs (torque, tip relief,
geometry); differentiate the original model for those. The :func:`build_stiffness` factory
returns tabulated LTCA models, because the CLI and the sweeps never differentiate through the
contact analysis.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import chebyshev
from ..geometry import GearPair
from ._model import StiffnessModel, cycle_breaks, evaluate, evaluate_chunked, on_path

DEGREE = 16
"""Chebyshev degree per smooth piece."""


class Tabulated(StiffnessModel):
    """The piecewise Chebyshev interpolant of another model's slot stiffnesses.

    Attributes:
        pair: the gear pair.
        source: the original model (kept for what only it can do, e.g. the LTCA's loads and
            static transmission error; :meth:`pair_stiffness` never calls it).
        breaks: piece boundaries in [0, 1] (the source's jump phases among them).
        coeffs: Chebyshev coefficients, shape ``(pieces, slots, degree + 1)``.
    """

    pair: GearPair
    source: StiffnessModel
    breaks: Float[Array, " pieces_plus_1"]
    coeffs: Float[Array, "pieces slots k"]
    slots: tuple[int, ...] = eqx.field(static=True)
    jumps: Float[Array, " n"]  # concrete phases, a leaf so that other torques reuse compiles
    separation_coeffs: Float[Array, "pieces slots k"] | None  # tangent LTCA: its g_j

    def __init__(self, source: StiffnessModel, degree: int = DEGREE):
        self.pair = source.pair
        self.source = source
        self.slots = tuple(source.slots)
        self.jumps = jnp.asarray(source.jump_phases(), dtype=float)
        breaks = cycle_breaks(source)
        values = evaluate_chunked(source, chebyshev.nodes(breaks, degree))  # (P, n, S)
        self.breaks = jnp.asarray(breaks)
        self.coeffs = chebyshev.coefficients(values, degree).swapaxes(1, 2)
        self.separation_coeffs = None
        if source.has_separation:
            gaps = evaluate_chunked(source, chebyshev.nodes(breaks, degree), separation=True)
            self.separation_coeffs = chebyshev.coefficients(gaps, degree).swapaxes(1, 2)

    def pair_stiffness(self, tau):
        tau = jnp.mod(jnp.asarray(tau, dtype=float), 1.0)
        piece, x = chebyshev.locate(self.breaks, tau)
        return chebyshev.clenshaw(self.coeffs[piece], x[..., None])

    @property
    def has_separation(self) -> bool:
        return self.separation_coeffs is not None

    def pair_separation(self, tau):
        if self.separation_coeffs is None:
            return super().pair_separation(tau)
        tau = jnp.mod(jnp.asarray(tau, dtype=float), 1.0)
        piece, x = chebyshev.locate(self.breaks, tau)
        return chebyshev.clenshaw(self.separation_coeffs[piece], x[..., None])

    def jump_phases(self):
        return tuple(float(j) for j in np.asarray(self.jumps))


def max_interpolation_error(model: Tabulated, samples: int = 20001) -> float:
    """Largest ``|interpolant - source|`` over ``samples`` phases, relative to the largest
    slot stiffness (a check, run by the tests)."""
    tau = np.linspace(0.0, 1.0, samples, endpoint=False)
    exact = evaluate_chunked(model.source, tau)
    approx = np.asarray(evaluate(model, jnp.asarray(tau)))
    return float(np.max(np.abs(approx - exact)) / np.max(np.abs(exact)))


CURVE_PIECES = 8
"""Equal pieces of the path of contact in :class:`CurveInterpolant` (degree :data:`DEGREE`)."""


class CurveInterpolant(StiffnessModel):
    """A single-pair stiffness curve (``source.curve``, e.g. the potential-energy model's)
    replaced by its piecewise Chebyshev interpolant on the path ``0 <= u <= eps``.

    The loaded tooth contact analysis evaluates its base curve at every slot of every phase
    it is asked about; with the potential-energy integrals in it (two 48-point quadratures
    per tooth), its compiled program took 1.9 s to compile, against about 0.6 s with this
    interpolant in their place (``experiments/benchmarks/RESULTS.md``). The curve is analytic
    along the path, so :data:`CURVE_PIECES` pieces of degree :data:`DEGREE` agree with it to
    about 3e-15 of its largest value (``tests/test_stiffness.py``). The nodes are evaluated once,
    in NumPy for a concrete pair (:mod:`gearjax.xnp`). Like :class:`Tabulated`, it does not
    follow the source's inputs (the pair's geometry) under differentiation.
    """

    pair: GearPair
    breaks: Float[Array, " pieces_plus_1"]
    coeffs: Float[Array, "pieces k"]
    slots: tuple[int, ...] = eqx.field(static=True)
    jumps: Float[Array, " n"]  # concrete phases, a leaf (as in Tabulated)

    def __init__(self, source: StiffnessModel, pieces: int = CURVE_PIECES,
                 degree: int = DEGREE):
        self.pair = source.pair
        self.slots = tuple(source.slots)
        self.jumps = np.asarray(source.jump_phases(), dtype=float)
        breaks = np.linspace(0.0, float(source.pair.contact_ratio), pieces + 1)
        self.breaks = breaks
        self.coeffs = chebyshev.coefficients(source.curve(chebyshev.nodes(breaks, degree)),
                                             degree)

    def curve(self, u):
        """Single-pair stiffness at roll ``u`` in [0, eps] (N/m)."""
        piece, x = chebyshev.locate(self.breaks, jnp.asarray(u))
        return chebyshev.clenshaw(self.coeffs[piece], x)

    def pair_stiffness(self, tau):
        return on_path(self, tau)

    def jump_phases(self):
        return tuple(float(j) for j in np.asarray(self.jumps))
