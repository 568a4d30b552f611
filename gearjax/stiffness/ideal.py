"""Equal load sharing (Vaishya & Singh, the paper's refs 1-3): a square-wave total stiffness.

Every pair in contact has the same constant stiffness ``k_bar / eps``, so the total is
``k_bar / eps`` times the number of pairs in contact: a square wave whose mean is ``k_bar``.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..geometry import GearPair
from ._model import StiffnessModel, check_positive_mean, contact_slots, path_mask


class EqualSharing(StiffnessModel):
    """Constant single-pair stiffness; the total is a square wave of mean ``mean_stiffness``."""

    pair: GearPair
    mean_stiffness: Float[Array, ""]
    slots: tuple[int, ...] = eqx.field(static=True)

    def __init__(self, pair: GearPair, mean_stiffness):
        check_positive_mean("mean_stiffness", mean_stiffness)
        self.pair = pair
        self.mean_stiffness = jnp.asarray(mean_stiffness, dtype=float)
        self.slots = contact_slots(pair)

    def pair_stiffness(self, tau):
        u = self.slot_roll(tau)
        k_single = self.mean_stiffness / self.pair.contact_ratio
        return jnp.where(path_mask(self.pair, u), k_single, 0.0)

    def jump_phases(self):
        return (0.0, float(self.pair.lpstc_phase))
