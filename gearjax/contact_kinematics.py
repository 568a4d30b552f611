"""Nominal contact kinematics of the tooth pairs, what the friction laws
(:mod:`gearjax.friction`) read.

Nominal kinematics (rigid involutes at constant speed, docs/physics.md section 3), with
``L = T1T2`` and ``Omega_2 = Omega_1 z_1 / z_2``:

    rolling speeds         u_1 = Omega_1 s,  u_2 = Omega_2 (L - s)            (m/s)
    sliding velocity       v_s = u_1 - u_2 = (Omega_1 + Omega_2) (s - s_P)    (signed)
    entraining velocity    V_e = (u_1 + u_2) / 2;  sum velocity U = u_1 + u_2
    slide-to-roll ratio    SR = v_s / V_e
    radii of curvature     rho_1 = s, rho_2 = L - s,  R = rho_1 rho_2 / L
    Hertz pressure         p_h = sqrt(w E' / (2 pi R)),  E' = E / (1 - nu^2)

The static load of pair ``j`` is its share of the transmitted load ``W = T_1 / r_b1`` in
proportion to its stiffness, ``w_j = W k_j / (b sum_i k_i)`` (exact for the LTCA's secant
stiffness, which is ``N_j / delta`` at one common deflection).

Every function here is pure and jittable.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike


class Kinematics(eqx.Module):
    """The nominal contact kinematics of pairs at ``s`` (see the module docstring; SI)."""

    s: Array
    sliding: Array  # v_s, signed (m/s)
    sum_velocity: Array  # U = u_1 + u_2 (m/s)
    radius: Array  # R, reduced radius of curvature (m)
    load: Array  # w, static load of the pair per unit face width (N/m)
    pressure: Array  # p_h, maximum Hertz pressure (Pa)
    speed: Array  # Omega_1 (rad/s)
    mesh_load: Array  # W / b, the transmitted load per unit face width (N/m)

    @property
    def entraining(self) -> Array:
        return 0.5 * self.sum_velocity

    @property
    def slide_to_roll(self) -> Array:
        return self.sliding / self.entraining


def kinematics(pair, s: ArrayLike, speed: ArrayLike, load: ArrayLike,
               mesh_load: ArrayLike | None = None) -> Kinematics:
    """Nominal kinematics of pairs at ``s`` (m) at pinion speed ``speed`` (rad/s) under static
    loads per unit face width ``load`` (N/m); ``mesh_load``: the whole mesh's ``W / b`` (N/m,
    default ``load``)."""
    s = jnp.asarray(s)
    length = pair.line_of_action_length
    w1 = jnp.asarray(speed)
    w2 = w1 * pair.pinion.teeth / pair.gear.teeth
    # clip to the path's ends so that out-of-contact slots (load 0) stay finite
    rho1 = jnp.clip(s, 1e-9, None)
    rho2 = jnp.clip(length - s, 1e-9, None)
    radius = rho1 * rho2 / (rho1 + rho2)
    e_red = pair.youngs_modulus / (1 - pair.poisson_ratio**2)
    load = jnp.asarray(load)
    loaded = load > 0  # sqrt at zero load has an infinite derivative: keep it out of grads
    pressure = jnp.where(loaded, jnp.sqrt(jnp.where(loaded, load, 1.0) * e_red
                                          / (2 * jnp.pi * radius)), 0.0)
    return Kinematics(s=s, sliding=w1 * s - w2 * (length - s),
                      sum_velocity=w1 * s + w2 * (length - s), radius=radius, load=load,
                      pressure=pressure,
                      speed=w1, mesh_load=load if mesh_load is None else jnp.asarray(mesh_load))


def static_loads(pair, k: ArrayLike, torque: ArrayLike) -> Array:
    """Static load per unit face width of each slot (N/m): ``W k_j / (b sum k)``, slots last."""
    k = jnp.asarray(k)
    total = jnp.sum(k, -1, keepdims=True)
    share = k / jnp.where(total > 0, total, 1.0)
    return pair.transmitted_load(torque)[..., None] * share / contact_width(pair)


def contact_width(pair) -> Array:
    """The face width in contact, the smaller of the two (m)."""
    return jnp.minimum(pair.pinion.face_width, pair.gear.face_width)


def slot_kinematics(pair, s, k, speed, torque) -> Kinematics:
    """:func:`kinematics` of slots at ``s`` with stiffnesses ``k`` (slots on the last axis) at a
    scalar pinion speed (rad/s) and torque (N m)."""
    w = pair.transmitted_load(jnp.asarray(torque)) / contact_width(pair)
    return kinematics(pair, s, speed, static_loads(pair, k, torque), w)
