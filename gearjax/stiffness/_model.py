"""The common interface of mesh-stiffness models, and what every model gets from it.

A model gives the stiffness of each *pair slot* as a function of the mesh phase ``tau``: slot
``j`` holds the tooth pair whose roll since entry at A is ``u_j = mod(tau, 1) + j`` mesh cycles
(docs/physics.md section 1). Slot 0 is the pair that enters at A at phase 0; slot -1, used only by
models with contact outside the theoretical path (loaded tooth contact), is the pair that will
enter at the next phase 0 and already touches early. The total mesh stiffness is the sum over
slots and is periodic with period 1 in ``tau``.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .. import xnp
from ..errors import GearInputError
from ..geometry import GearPair
from ..stored import stored_jit


class StiffnessModel(eqx.Module):
    """Abstract base: per-slot mesh stiffness ``k_j(tau)`` (N/m) of a gear pair."""

    pair: eqx.AbstractVar[GearPair]
    slots: eqx.AbstractVar[tuple[int, ...]]

    @abc.abstractmethod
    def pair_stiffness(self, tau: ArrayLike) -> Float[Array, "... slots"]:
        """Stiffness of each slot at phase ``tau`` (N/m); zero for a slot not in contact."""

    @abc.abstractmethod
    def jump_phases(self) -> tuple[float, ...]:
        """Phases in [0, 1) where the total or a slot's stiffness jumps or has a kink."""

    def slot_roll(self, tau: ArrayLike) -> Float[Array, "... slots"]:
        """Roll since entry ``u_j = mod(tau, 1) + j`` of each slot (mesh cycles)."""
        tau = jnp.asarray(tau)
        return jnp.mod(tau, 1.0)[..., None] + jnp.asarray(self.slots, dtype=tau.dtype)

    @property
    def has_separation(self) -> bool:
        """Whether the model acts beyond unloaded separations (:meth:`pair_separation`)."""
        return False

    def pair_separation(self, tau: ArrayLike) -> Float[Array, "... slots"]:
        """Unloaded separation ``g_j`` (m) of each slot beyond which its stiffness acts, the
        pair force being ``k_j (delta - g_j)``: zero for every model but the tangent form of
        the loaded contact, whose separations enter the dynamics as the errors ``e_j``."""
        return jnp.zeros(jnp.shape(tau) + (len(self.slots),))

    def evaluation_model(self) -> StiffnessModel:
        """The model as :func:`evaluate_chunked` compiles it: leaves that only describe it
        (not its stiffness) replaced by fixed-shape ones, so every instance shares one
        compiled program. Default: the model itself."""
        return self

    def total_stiffness(self, tau: ArrayLike) -> Float[Array, ...]:
        """Total mesh stiffness ``k(tau) = sum_j k_j(tau)`` (N/m)."""
        return self.pair_stiffness(tau).sum(-1)


class Scaled(StiffnessModel):
    """Another model with every stiffness multiplied by ``factor`` (a differentiable leaf)."""

    base: StiffnessModel
    factor: Float[Array, ""]
    pair: GearPair
    slots: tuple[int, ...] = eqx.field(static=True)

    def __init__(self, base: StiffnessModel, factor: ArrayLike):
        self.base = base
        self.factor = jnp.asarray(factor, dtype=float)
        self.pair = base.pair
        self.slots = base.slots

    def pair_stiffness(self, tau):
        return self.factor * self.base.pair_stiffness(tau)

    @property
    def has_separation(self) -> bool:
        return self.base.has_separation

    def pair_separation(self, tau):
        return self.base.pair_separation(tau)

    def jump_phases(self):
        return self.base.jump_phases()


@stored_jit(label="the stiffness model")
def evaluate(model: StiffnessModel, tau: ArrayLike, separation: bool = False) -> Array:
    """``model.pair_stiffness(tau)`` (or ``pair_separation`` with ``separation``), compiled
    (eager evaluation of the heavier models is slow)."""
    return model.pair_separation(tau) if separation else model.pair_stiffness(tau)


CHUNK = 256
"""Phases per compiled call of :func:`evaluate_chunked`."""


def evaluate_chunked(model: StiffnessModel, tau, separation: bool = False) -> np.ndarray:
    """``model.pair_stiffness(tau)`` (or ``pair_separation``) for concrete phases of any
    shape, in compiled calls of a fixed size (:data:`CHUNK` phases): an expensive model (the
    LTCA) compiles once, whatever the number of phases asked for."""
    return evaluate_prepared(model.evaluation_model(), tau, separation)


def evaluate_prepared(model: StiffnessModel, tau, separation: bool = False) -> np.ndarray:
    """:func:`evaluate_chunked` for a model already given as its :meth:`evaluation_model`
    (for callers that evaluate it many times)."""
    tau = np.asarray(tau, dtype=float)
    flat = tau.ravel()
    pad = (-flat.size) % CHUNK
    flat = np.concatenate([flat, np.zeros(pad)]).reshape(-1, CHUNK)
    out = np.concatenate([np.asarray(evaluate(model, jnp.asarray(c), separation))
                          for c in flat])
    return out[:tau.size].reshape(*tau.shape, -1)


def segment_nodes(breaks: ArrayLike, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on each interval between sorted ``breaks``."""
    x, w = np.polynomial.legendre.leggauss(order)
    breaks = np.asarray(breaks, dtype=float)
    lo, hi = breaks[:-1, None], breaks[1:, None]
    nodes = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
    return nodes.ravel(), (0.5 * (hi - lo) * w).ravel()


def distinct_phases(phases, tol: float) -> list[float]:
    """``phases`` taken mod 1, in the order given, each dropped where it lies within ``tol`` of
    one kept before it; one within ``tol`` below 1 is 0, the cycle's start. Nothing is rounded:
    the kept values are those given, so a caller lists first the ones that must win a tie."""
    kept: list[float] = []
    for p in phases:
        p = float(p) % 1.0
        p = 0.0 if p > 1.0 - tol else p
        if all(abs(p - q) > tol for q in kept):
            kept.append(p)
    return kept


def smooth_pieces(jumps, pieces: int = 16, tol: float = 1e-12) -> np.ndarray:
    """Sorted phases in [0, 1]: the cycle's ends, the jumps and ``pieces`` equal parts, merged
    by :func:`distinct_phases` in that order (a jump within ``tol`` of 0 or 1 lies on them; a
    piece ends exactly where the model declares a jump, not an ulp beside it, which would leave
    a step that starts just after the jump straddling it)."""
    kept = distinct_phases([0.0, *sorted(float(j) % 1.0 for j in jumps),
                            *np.linspace(0.0, 1.0, pieces + 1)[1:-1]], tol)
    return np.array(sorted([*kept, 1.0]))


def cycle_breaks(model: StiffnessModel, pieces: int = 16, extra=()) -> np.ndarray:
    """Sorted phases in [0, 1] that split one cycle into smooth pieces of the model, its
    jump phases among them exactly (:func:`smooth_pieces`)."""
    return smooth_pieces((*model.jump_phases(), *extra), pieces)


def mean_stiffness(model: StiffnessModel, order: int = 12) -> Array:
    """Mean total stiffness over one mesh cycle (N/m), integrated piecewise between jumps."""
    if isinstance(model, Scaled):  # (the base's compiled evaluation serves)
        return model.factor * mean_stiffness(model.base, order)
    nodes, weights = segment_nodes(cycle_breaks(model), order)
    k = evaluate(model, jnp.asarray(nodes))
    xp = xnp.eager_namespace(k)  # (a NumPy scalar for a concrete model)
    return xp.sum(weights * xp.asarray(k).sum(-1))


def check_positive_mean(key: str, mean) -> None:
    """Refuse a concrete mean stiffness that is not one finite number > 0 (N/m), naming
    ``key``; a traced one cannot be checked here (its concrete value was, where the model was
    built)."""
    if isinstance(mean, jax.core.Tracer):
        return
    value = np.asarray(mean)
    if value.dtype.kind not in "iuf" or value.shape != () or not (
            np.isfinite(value) and value > 0):
        raise GearInputError(key, mean, "must be the mean mesh stiffness, a finite number > 0 "
                             "(N/m)")


def scale_to_mean(model: StiffnessModel, mean: ArrayLike) -> Scaled:
    """``model`` scaled so that its mean total stiffness is ``mean`` (N/m)."""
    return Scaled(base=model, factor=jnp.asarray(mean) / mean_stiffness(model))


def contact_slots(pair: GearPair) -> tuple[int, ...]:
    """Slots ``0 .. ceil(eps) - 1`` of a model whose contact is the theoretical path."""
    eps = float(pair.contact_ratio)
    return tuple(range(int(np.ceil(eps - 1e-12))))


def path_mask(pair: GearPair, u: ArrayLike) -> Array:
    """True where a pair with roll ``u`` is on the theoretical path ``0 <= u <= eps``."""
    return (u >= 0) & (u <= pair.contact_ratio)


def on_path(model: StiffnessModel, tau: ArrayLike) -> Array:
    """Slot stiffnesses of a model whose pairs follow ``model.curve(u)`` along the theoretical
    path (``0 <= u <= eps``) and carry nothing off it."""
    u = model.slot_roll(tau)
    k = model.curve(jnp.clip(u, 0.0, model.pair.contact_ratio))
    return jnp.where(path_mask(model.pair, u), k, 0.0)
