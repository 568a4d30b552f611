"""The nonlinear mesh: contact loss, free flight through the backlash, back-side contact.

docs/physics.md section 6. A tooth pair can only push. With ``b`` the backlash along the line of
action (LOA) and ``delta`` the DTE, pair slot ``j`` is in drive-side contact while its flank
deflection ``delta - e_j > 0`` (``e_j`` its profile error), the teeth fly freely while no flank
is compressed, and the back flanks carry load for ``delta < -b``:

    m_e delta'' + sum_j h_j (1 - mu sigma_j beta_j) N_j
                + h' sum_j (1 + mu sigma'_j beta'_j) N'_j = W,
    N_j  = k_j (delta - e_j) + c_j (delta' - e_j'),   h_j = [delta - e_j > 0],
    N'_j = k'_j (delta + b) + c'_j delta',           h'  = [delta + b < 0],

with damping only in contact (``c = 2 zeta sqrt(m_e / k_bar) k``). The back flanks of
symmetric teeth meet on the mirror image of the LOA, where the contact runs backwards: a
back-side pair that has been in contact for ``v`` mesh cycles sits at roll ``u' = eps - v``, so
with ``v_j = mod(tau + phi_b, 1) + j`` the set of back-side rolls at phase ``tau`` is the set of
drive-side rolls at the mirrored phase ``tau' = mod(eps - phi_b - tau, 1)``: the back side is
the same stiffness model, evaluated at ``tau'`` (same curve: same radii on mirrored flanks),
with ``sigma' = sgn(s_P - s')`` and ``beta' = beta(s')`` at the back-side positions ``s'``.

In normalised form (``xi = delta / x_s``, ``x_s = W / k_bar``, ``tau = t / t_c``,
``r = omega_n t_c``) the equation is ``xi'' = alpha xi + gamma xi' + phi`` in every region,
with ``alpha, gamma, phi`` the sums of :func:`region_coefficients`; the regions switch on the
state (``xi = e_j / x_s`` and ``xi = -b / x_s``), which the solvers locate by root finding.

The stiffness each pair carries is the model's per-slot stiffness: for the LTCA that is its
secant ``N_j / delta`` at the static load, whose force vanishes at ``delta = 0``; the LTCA's own
unloaded gaps are folded into it and are not separate switching surfaces (the tangent form of
issue 12 would make them so).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .. import xnp
from ..errors import GearInputError
from ..geometry import GearPair, backlash, tooth_thickness_at
from ..stiffness._model import distinct_phases
from .model import DTEModel, friction_signs

SWITCH_TOL = 1e-10
"""A switching function closer to zero than this (normalised) is on its surface: the side is
taken from the direction of motion."""


_SAME_PHASE = 1e-14
"""Declared jump phases closer than this (cycles) are one."""


def backlash_along_loa(pair: GearPair) -> float:
    """Backlash along the line of action (m): the circular backlash on the operating pitch
    circle from the tooth thicknesses and the centre distance, times ``cos(phi_w)``."""
    return float(backlash(pair) * jnp.cos(pair.operating_pressure_angle))


def back_side_phase(pair: GearPair) -> float:
    """Phase offset ``phi_b`` (mesh cycles) of the back-side mesh, from the tooth geometry.

    On the operating pitch circle (pitch ``p_w``) the back flank of a pinion tooth trails its
    drive flank by the pinion's thickness ``t_1``, and the gear's back flank trails the
    pinion's by the circular backlash ``j_w = p_w - t_1 - t_2``. Back-side contact happens
    with the two flanks half-way (the mesh deflects by ``j_w`` between drive and back contact;
    the half splits that small phase shift evenly), so a back-side pair crosses the pitch
    point ``Delta = (t_1 + j_w / 2) / p_w = 1/2 + (t_1 - t_2) / (2 p_w)`` cycles after a
    drive-side pair. A back-side pair crosses it when ``eps - (tau + phi_b + j) = u_P`` and a
    drive-side pair when ``tau + j = u_P`` (``u_P = AP / p_b``), hence

        phi_b = mod(eps - 2 u_P - Delta, 1).
    """
    rw1, rw2 = pair.operating_pitch_radii
    pitch = 2 * math.pi * float(rw1) / pair.pinion.teeth
    t1 = float(tooth_thickness_at(pair, 0, rw1))
    t2 = float(tooth_thickness_at(pair, 1, rw2))
    delta = 0.5 + (t1 - t2) / (2 * pitch)
    return float(np.mod(float(pair.contact_ratio) - 2 * float(pair.pitch_point_roll) - delta,
                        1.0))


class Contact(eqx.Module):
    """Backlash and back-side phase of a nonlinear mesh.

    Attributes:
        backlash: ``b`` along the line of action (m), an array leaf (differentiable);
            ``inf`` means the back flanks never meet.
        back_side_phase: ``phi_b`` in mesh cycles, ``[0, 1)`` (static: it places the
            back-side jumps on the phase grid).
    """

    backlash: Float[Array, ""]
    back_side_phase: float = eqx.field(static=True)

    def __init__(self, backlash: ArrayLike, back_side_phase: float):
        b = float(backlash)
        if not (b >= 0 and not math.isnan(b)):
            raise GearInputError("backlash", b, "must be >= 0 (m, along the line of action)")
        phi = float(back_side_phase)
        if not (0.0 <= phi < 1.0):
            raise GearInputError("back_side_phase", phi, "must lie in [0, 1) mesh cycles")
        self.backlash = jnp.asarray(b, dtype=float)
        self.back_side_phase = phi

    @classmethod
    def from_pair(cls, pair: GearPair, backlash: float | None = None,
                  phase: float | None = None) -> Contact:
        """Backlash and back-side phase from the tooth geometry, unless given."""
        return cls(backlash_along_loa(pair) if backlash is None else backlash,
                   back_side_phase(pair) if phase is None else phase)


class NonlinearModel(eqx.Module):
    """A :class:`~gearjax.dynamics.model.DTEModel` with a nonlinear mesh (:class:`Contact`)."""

    linear: DTEModel
    contact: Contact

    @property
    def pair(self) -> GearPair:
        return self.linear.pair

    def mirrored_phase(self, tau: ArrayLike) -> Array:
        """``tau' = mod(eps - phi_b - tau, 1)``: where the back-side pairs are."""
        return xnp.mod(self.pair.contact_ratio - self.contact.back_side_phase
                       - xnp.asarray(tau), 1.0)

    def jump_phases(self) -> tuple[float, ...]:
        """Drive-side jumps and their mirror images (the back side's), in [0, 1)."""
        drive = self.linear.jump_phases()
        c = float(self.pair.contact_ratio) - self.contact.back_side_phase
        mirrored = [float(np.mod(c - j, 1.0)) for j in (*drive, 0.0)]
        # a phase within round-off of one before it (or of the cycle's end) is that one: the
        # kept values are the ones the field jumps at, not rounded (rounded to 14 decimals,
        # the pitch point was declared 2.6e-15 before the friction reversal, so the first step
        # after it straddled the reversal: at quasi-static speeds no step passed atol); the
        # drive phases come first, so they are kept on a tie
        return tuple(sorted(distinct_phases([*sorted(drive), *sorted(mirrored)], _SAME_PHASE)))

    def slot_data(self, tau: ArrayLike, speed=None, torque=None) -> Array:
        """Per-slot terms at ``tau``, stacked on the last axis (see :data:`TERMS`).

        ``kap = k_j / k_bar``, ``sbk = sigma_j beta_j kap_j``, ``e`` the profile error (m) and
        ``de = de/dtau`` (m per cycle) on the drive side; ``kapb, sbkb`` on the back side.

        With a friction law that depends on the operating point (:attr:`has_law`), ``sigma_j``
        becomes the law's ``mu_j sigma_j`` at the scalar ``speed`` (rad/s) and ``torque``
        (N m); without them the blocks keep ``sigma_j``, a placeholder that
        :func:`~gearjax.dynamics.switching_grid.at_operating_point` replaces before any solver
        uses it (a grid's coefficients are built once, the law at each point). A back-side
        pair's law is evaluated at its own position ``s'_j`` and the static load share
        ``k'_j / sum k'`` of the mirrored drive pairs, that is, the Hertz pressure it would
        have if the back flanks carried the transmitted load ``W``: an impact has no static
        load of its own, and this is the mirror image of the drive side (an assumption,
        stated in docs/physics.md section 6).
        """
        lin = self.linear
        d = lin.slot_terms(tau)
        b = lin.slot_terms(self.mirrored_phase(tau))
        if self.has_law and speed is not None and torque is not None:
            sbk = friction_signs(lin, d, speed, torque) * self.pair.beta(d["s"]) * d["kappa"]
            sbkb = friction_signs(lin, b, speed, torque) * self.pair.beta(b["s"]) * b["kappa"]
        else:
            sbk, sbkb = d["sigma_beta"] * d["kappa"], b["sigma_beta"] * b["kappa"]
        return jnp.concatenate([d["kappa"], sbk, d["e"], d["de"], b["kappa"], sbkb], axis=-1)

    @property
    def has_law(self) -> bool:
        """Whether the friction depends on the operating point (a law, or the smooth
        reversal): the slot data are then per operating point."""
        return not self.linear.friction.is_constant

    @property
    def n_slots(self) -> int:
        return len(self.linear.stiffness.slots)


TERMS = ("kap", "sbk", "e", "de", "kapb", "sbkb")
"""Order of the per-slot term blocks in :meth:`NonlinearModel.slot_data`."""


def split_terms(data: Array, n: int) -> tuple[Array, ...]:
    """The six ``(..., n)`` blocks of :meth:`NonlinearModel.slot_data`."""
    return tuple(data[..., i * n:(i + 1) * n] for i in range(len(TERMS)))


class Params(eqx.Module):
    """Normalised operating values: ``r = omega_n t_c``, mu, zeta, ``1/x_s``, ``b / x_s``;
    and the operating point's ``speed`` (rad/s) and ``torque`` (N m), which a friction law
    needs (:meth:`NonlinearModel.slot_data`)."""

    r: Array
    mu: Array
    zeta: Array
    inv_xs: Array
    b_hat: Array
    speed: Array
    torque: Array


def params(model: NonlinearModel, op) -> Params:
    lin = model.linear
    inv_xs = 1.0 / lin.static_deflection(op.torque)
    return Params(r=lin.frequency_ratio(op.speed), mu=op.mu, zeta=op.zeta, inv_xs=inv_xs,
                  b_hat=model.contact.backlash * inv_xs, speed=jnp.asarray(op.speed),
                  torque=jnp.asarray(op.torque))


def region_coefficients(data: Array, h: Array, hb: Array, p: Params, elastic_only: bool):
    """``(alpha, gamma, phi)`` of ``xi'' = alpha xi + gamma xi' + phi`` in one contact region:
    the drive flanks in contact (:func:`drive_coefficients` of their sums) and the back ones.

    Args:
        data: :meth:`NonlinearModel.slot_data` (``..., 6 n``).
        h: drive-side contact of each slot (``..., n``; 1.0 or 0.0).
        hb: back-side contact (``...``; 1.0 or 0.0).
    """
    n = h.shape[-1]
    alpha, gamma, phi = drive_coefficients(drive_sums(data, n, h), p, elastic_only)
    _, _, _, _, kapb, sbkb = split_terms(data, n)
    wb = jnp.sum(kapb + p.mu * sbkb, -1)  # (1 + mu sigma' beta') kappa'
    wbd = jnp.sum(kapb, -1) if elastic_only else wb
    r2 = p.r**2
    back = jnp.where(hb > 0, p.b_hat * wb, 0.0)  # b = inf: never back contact
    return alpha - r2 * hb * wb, gamma - 2 * p.zeta * p.r * hb * wbd, phi - r2 * back


def drive_sums(data: Array, n: int, h: Array | None = None) -> Array:
    """The slot sums that :func:`drive_coefficients` needs, from :meth:`NonlinearModel.slot_data`
    (``..., 6 n``): ``sum kap, sum sbk`` and the same weighted by ``e`` and by ``de``, stacked on
    the last axis (``..., 6``), over the slots in drive contact ``h`` (``..., n``; default all).
    They do not depend on the operating point (unless a friction law is in ``sbk``, evaluated
    at one point)."""
    kap, sbk, e, de, _, _ = split_terms(data, n)
    if h is not None:
        kap, sbk = h * kap, h * sbk
    return jnp.stack([jnp.sum(x, -1) for x in (kap, sbk, kap * e, sbk * e, kap * de,
                                                sbk * de)], -1)


def drive_coefficients(sums: Array, p: Params, elastic_only: bool):
    """``(alpha, gamma, phi)`` of the flanks in drive contact from their :func:`drive_sums`
    (every slot: the region of full drive contact, whose sums a pass forms once; a slot
    without stiffness adds nothing): ``alpha = -r^2 sum (1 - mu sigma beta) kappa`` and the
    damping and error terms alike."""
    k, sb, ke, sbe, kde, sbde = (sums[..., i] for i in range(6))
    el = k - p.mu * sb
    damp = k if elastic_only else el
    qd = kde if elastic_only else kde - p.mu * sbde
    r2 = p.r**2
    forcing = r2 * (1 + p.inv_xs * (ke - p.mu * sbe)) + 2 * p.zeta * p.r * p.inv_xs * qd
    return -r2 * el, -2 * p.zeta * p.r * damp, forcing


def switches(data: Array, xi, dxi, p: Params, active: Array | None = None):
    """Switching functions ``g`` (``..., n + 1``) and their rates: ``xi - e_j / x_s`` per slot
    (drive contact where positive), then ``-(xi + b / x_s)`` (back contact where positive).

    A slot with zero stiffness (or not ``active``) cannot switch anything; its function is +1.
    """
    n = (data.shape[-1]) // len(TERMS)
    kap, _, e, de, kapb, _ = split_terms(data, n)
    xi = jnp.asarray(xi)[..., None]
    dxi = jnp.asarray(dxi)[..., None]
    if active is None:
        active = kap > 0
    g = jnp.where(active, xi - p.inv_xs * e, 1.0)
    dg = jnp.where(active, dxi - p.inv_xs * de, 0.0)
    g = jnp.concatenate([g, -(xi + p.b_hat)], -1)
    dg = jnp.concatenate([dg, -dxi], -1)
    return g, dg


def sides(g, dg):
    """Which side of each switching surface the state is on (1.0 positive), ties by motion."""
    on = jnp.abs(g) <= SWITCH_TOL
    return jnp.where(on, dg > 0, g > 0).astype(g.dtype)


def mesh_force(model: NonlinearModel, op, tau, dte, dte_rate):
    """Per-slot drive-side and back-side normal loads ``N_j, N'_j`` (N) at given states.

    Drive loads are zero where the flank is not compressed, back loads where ``delta >= -b``.
    Returns ``(drive (..., n), back (..., n))``.
    """
    # NumPy on concrete inputs (the CLI's), so that none of these operations is a small XLA
    # program of its own; jax.numpy when traced
    xp = xnp.eager_namespace(model, op, tau, dte, dte_rate)
    lin = model.linear
    pair = model.pair
    tau = xp.asarray(tau)
    d = lin.slot_terms(tau)  # (NumPy for concrete tau)
    bk = lin.slot_terms(model.mirrored_phase(tau))
    kbar = xp.asarray(lin.mean_stiffness)
    c_ratio = 2 * xp.asarray(op.zeta) * xp.sqrt(pair.effective_mass / kbar)
    tc = pair.mesh_period(xp.asarray(op.speed))
    dte = xp.asarray(dte)[..., None]
    rate = xp.asarray(dte_rate)[..., None]
    flank = dte - d["e"]
    drive = xp.where(flank > 0, d["k"] * flank + c_ratio * d["k"] * (rate - d["de"] / tc), 0.0)
    b = xp.asarray(model.contact.backlash)
    back = xp.where(dte + b < 0, bk["k"] * (dte + b) + c_ratio * bk["k"] * rate, 0.0)
    return drive, back
