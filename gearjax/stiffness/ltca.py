"""Quasi-static loaded tooth contact analysis (LTCA) with tip relief and early contact.

At each mesh phase the pairs act as springs ``k_j`` (their potential-energy stiffness, or a
tabulated single-pair curve) behind gaps ``g_j``; the loaded static transmission error
``delta`` solves

    sum_j k_j max(delta - g_j, 0) = W,        N_j = k_j max(delta - g_j, 0),

and, as the paper defines them (its k_i = N_i / (r_bp theta_p)), ``k_j_eff = N_j / delta``
(docs/physics.md section 2): the *secant* form, the default. Vibration about the loaded state
sees the *tangent* stiffness ``dN_j / d delta = k_j`` of each loaded pair instead, with the
force ``k_j (delta - g_j)``: ``form="tangent"`` hands the dynamics ``k_j`` and the gaps
``g_j`` as the errors ``e_j`` (:meth:`LoadedContact.pair_separation`), so the mesh force at
the static deflection is the same ``N_j`` and only its change with ``delta`` differs (the
tangent total is higher wherever a pair carries load behind a gap). ``g_j`` is

* inside the path of contact, the tip relief of either gear (linear or parabolic, amount and
  start radius per gear);
* outside it, the geometric gap between the approaching (or receding) tip corner and the
  mating flank, plus the relief at the tip: loaded deflection closes it before the
  theoretical entry at A and after the exit at D, so the entering pair's load grows from
  zero and the total stiffness is continuous. The gap is exact for rigid involutes: the
  corner's normal distance to the mating involute family, measured along that flank's normal
  (a base-circle tangent), which is what a rotation of either gear closes.

The root of the piecewise-linear, increasing left side is ``min_m (W + sum_{i<=m} k_i g_i) /
sum_{i<=m} k_i`` over the gaps in ascending order: each partial sum bounds the left side from
below, and the right number of engaged pairs attains it.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ..errors import GearInputError
from ..geometry import GearPair, involute
from ._model import CHUNK, StiffnessModel, evaluate_chunked, evaluate_prepared

EXTENSION = 0.5
"""How far outside the path (mesh cycles) early or late corner contact is searched."""

_FAR = 1.0  # gap (m) of a slot beyond the search range: never closed, and finite for gradients


class TipRelief(eqx.Module):
    """Tip relief of one gear: ``amount`` (m) at the tip, starting at radius ``start_radius``.

    ``exponent`` 1 is linear relief, 2 parabolic; ``amount = 0`` is a perfect involute.
    """

    amount: Float[Array, ""]
    start_radius: Float[Array, ""]
    exponent: int = eqx.field(static=True, default=1)


def no_relief(pair: GearPair, which: int) -> TipRelief:
    return TipRelief(amount=jnp.asarray(0.0), start_radius=pair.tip_radii[which], exponent=1)


def corner_gap(delta, flank_base, corner_base, center_distance, phi_w, s_entry):
    """Normal gap (m) between a tip corner and the mating involute flank, ``delta`` (m) of roll
    along the line of action before the corner reaches its end of the path of contact.

    Canonical frame: the flank gear at the origin, the corner gear at ``(0, a)``; the line of
    action leaves the flank gear's tangent point ``T = r_bf (sin phi_w, cos phi_w)`` along
    ``(-cos phi_w, sin phi_w)``; the corner touches it at ``T + s_entry d`` when ``delta = 0``
    (so it lies on the corner gear's tip circle).
    For entry (at A) the flank gear is the pinion; for exit (at D), by symmetry of the rolling
    motion reversed, the flank gear is the gear and ``s_entry = T1T2 - s_D``.
    """
    n = jnp.stack([jnp.sin(phi_w), jnp.cos(phi_w)])
    d = jnp.stack([-jnp.cos(phi_w), jnp.sin(phi_w)])
    point = flank_base * n + s_entry * d
    center = jnp.stack([jnp.zeros_like(center_distance), center_distance])
    # roll the corner gear back by delta / r_bc (it turns clockwise while meshing)
    angle = jnp.asarray(delta) / corner_base
    rel = point - center
    c, s = jnp.cos(angle), jnp.sin(angle)
    qx = center[0] + c * rel[0] - s * rel[1]
    qy = center[1] + s * rel[0] + c * rel[1]
    rho = jnp.sqrt(qx**2 + qy**2)
    psi_q = jnp.arctan2(qy, qx)
    psi_t = jnp.arctan2(n[1], n[0])
    alpha_q = jnp.arccos(jnp.clip(flank_base / rho, -1.0, 1.0))
    ell_q = flank_base * (psi_q + involute(alpha_q) - psi_t)
    return ell_q - (s_entry - delta)


def _relief_gap(pair: GearPair, relief: tuple[TipRelief, TipRelief], s: Array) -> Array:
    """Separation (m) that tip relief of pinion (near D) and gear (near A) adds at LOA ``s``."""
    rb1, rb2 = pair.base_radii
    p, g = relief
    s_start1 = jnp.sqrt(jnp.maximum(p.start_radius**2 - rb1**2, 0.0))
    span1 = jnp.maximum(pair.s_D - s_start1, 1e-15)
    x1 = jnp.clip((s - s_start1) / span1, 0.0, 1.0)
    s_start2 = pair.line_of_action_length - jnp.sqrt(jnp.maximum(g.start_radius**2 - rb2**2, 0.0))
    span2 = jnp.maximum(s_start2 - pair.s_A, 1e-15)
    x2 = jnp.clip((s_start2 - s) / span2, 0.0, 1.0)
    return p.amount * x1**p.exponent + g.amount * x2**g.exponent


def solve_contact(k: Array, gaps: Array, load: ArrayLike) -> Array:
    """``delta`` with ``sum_j k_j max(delta - g_j, 0) = W`` over the trailing axis."""
    order = jnp.argsort(gaps, axis=-1)
    g = jnp.take_along_axis(gaps, order, -1)
    kk = jnp.take_along_axis(k, order, -1)
    ck = jnp.cumsum(kk, -1)
    ckg = jnp.cumsum(kk * g, -1)
    safe = jnp.where(ck > 0, ck, 1.0)
    candidates = jnp.where(ck > 0, (jnp.asarray(load)[..., None] + ckg) / safe, jnp.inf)
    return jnp.min(candidates, -1)


FORMS = ("secant", "tangent")
"""How the LTCA's stiffness is handed to the dynamics."""


KINK_SCAN = 1025
"""Phases of the first scan for pairs starting or stopping to carry load: brackets of 1/1024
cycle, each refined to round-off (a slot's two transitions lie more than half a cycle apart;
4097 phases found the same kinks on every model compared; NASA-ART: 12 compiled calls, not 24)."""


class LoadedContact(StiffnessModel):
    """LTCA stiffness ``k_j = N_j / eps_l`` at one torque, with relief and early contact.

    Attributes:
        pair: the gear pair.
        base: single-pair stiffness model along the path (``PotentialEnergy`` or a table);
            outside the path, the corner contact takes the stiffness at the path's end.
        torque: pinion torque (N m).
        relief: tip relief of (pinion, gear).
    """

    pair: GearPair
    base: StiffnessModel
    torque: Float[Array, ""]
    relief: tuple[TipRelief, TipRelief]
    slots: tuple[int, ...] = eqx.field(static=True)
    kinks: Float[Array, " n"]  # concrete phases, a leaf so that other torques reuse compiles
    form: str = eqx.field(static=True)

    def __init__(self, pair, base, torque, relief=None, form: str = "secant"):
        if form not in FORMS:
            raise GearInputError("--stiffness-form", form, f"must be one of {', '.join(FORMS)}")
        self.form = form
        torque_f = float(torque)
        if not (math.isfinite(torque_f) and torque_f > 0):
            raise GearInputError("torque", torque_f, "must be a finite pinion torque above zero")
        self.pair = pair
        self.base = base
        self.torque = jnp.asarray(torque_f)
        self.relief = relief if relief is not None else (no_relief(pair, 0), no_relief(pair, 1))
        eps = float(pair.contact_ratio)
        self.slots = tuple(range(math.floor(-EXTENSION), math.ceil(eps + EXTENSION)))
        self.kinks = jnp.zeros(0)
        self.kinks = jnp.asarray(self._find_kinks())

    # --- the single-pair pieces ------------------------------------------------------------
    def _curve(self, u: Array) -> Array:
        """Base single-pair stiffness, held at its end values outside the path."""
        eps = self.pair.contact_ratio
        return self.base.curve(jnp.clip(u, 0.0, eps))

    def gaps(self, u: ArrayLike) -> Array:
        """Unloaded separation (m) of a pair at roll ``u``: relief, plus corner gaps outside."""
        p = self.pair
        u = jnp.asarray(u)
        s = p.s_A + u * p.base_pitch
        relief = _relief_gap(p, self.relief, jnp.clip(s, p.s_A, p.s_D))
        rb1, rb2 = p.base_radii
        phi_w = p.operating_pressure_angle
        before = jnp.maximum(-u, 0.0) * p.base_pitch
        after = jnp.maximum(u - p.contact_ratio, 0.0) * p.base_pitch
        g_entry = corner_gap(before, rb1, rb2, p.center_distance, phi_w, p.s_A)
        g_exit = corner_gap(after, rb2, rb1, p.center_distance, phi_w,
                            p.line_of_action_length - p.s_D)
        corner = jnp.where(u < 0, g_entry, jnp.where(u > p.contact_ratio, g_exit, 0.0))
        outside = (u < -EXTENSION) | (u > p.contact_ratio + EXTENSION)
        return jnp.where(outside, _FAR, relief + corner)

    def solve(self, tau: ArrayLike) -> tuple[Array, Array]:
        """Loaded STE ``eps_l`` (m) and per-slot loads ``N_j`` (N) at phase ``tau``."""
        u = self.slot_roll(tau)
        gaps = self.gaps(u)
        k = jnp.where(gaps < _FAR, self._curve(u), 0.0)
        load = jnp.broadcast_to(self.pair.transmitted_load(self.torque), jnp.shape(tau))
        delta = solve_contact(k, gaps, load)
        return delta, k * jnp.maximum(delta[..., None] - gaps, 0.0)

    def static_transmission_error(self, tau: ArrayLike) -> Array:
        return self.solve(tau)[0]

    def pair_loads(self, tau: ArrayLike) -> Array:
        return self.solve(tau)[1]

    def pair_stiffness(self, tau):
        """Secant ``N_j / delta``; tangent: ``dN_j / d delta = k_j`` of each loaded pair."""
        delta, loads = self.solve(tau)
        if self.form == "tangent":
            u = self.slot_roll(tau)
            return jnp.where(loads > 0, self._curve(u), 0.0)
        return loads / delta[..., None]

    @property
    def has_separation(self) -> bool:
        return self.form == "tangent"

    def pair_separation(self, tau):
        """Tangent form: the unloaded gap ``g_j`` of each loaded pair (zero for the secant
        form, whose force ``N_j delta / delta`` already holds it)."""
        if self.form != "tangent":
            return super().pair_separation(tau)
        _, loads = self.solve(tau)
        return jnp.where(loads > 0, self.gaps(self.slot_roll(tau)), 0.0)

    def jump_phases(self):
        return tuple(float(k) for k in np.asarray(self.kinks))

    def evaluation_model(self):
        return eqx.tree_at(lambda m: m.kinks, self, jnp.zeros(0))

    def _find_kinks(self) -> tuple[float, ...]:
        """Phases where a pair starts or stops carrying load (kinks), located to round-off by
        multisection: each compiled call (:func:`evaluate_prepared`, one chunk of phases)
        splits every bracket into as many pieces as the chunk allows, so about ten calls
        place all kinks instead of the 52 of a bisection."""
        model = self.evaluation_model()
        tau = np.linspace(0.0, 1.0, KINK_SCAN)
        on = evaluate_prepared(model, tau) > 0
        rows, slots = np.nonzero(on[1:] != on[:-1])
        lo, hi = tau[rows], tau[rows + 1]
        start_on = on[rows, slots]
        per = max(2, CHUNK // max(1, lo.size))
        frac = np.arange(1, per + 1) / (per + 1)
        brackets = np.arange(lo.size)
        for _ in range(64):
            if lo.size == 0 or np.all(hi - lo <= 4 * np.spacing(np.maximum(abs(lo), 1.0))):
                break
            t = lo[:, None] + (hi - lo)[:, None] * frac  # (brackets, per), inside each
            now = (evaluate_prepared(model, t) > 0)[brackets[:, None], np.arange(per),
                                                    slots[:, None]]
            changed = now != start_on[:, None]
            first = np.where(changed.any(1), changed.argmax(1), per)  # first point past it
            lo = np.where(first > 0, t[brackets, np.maximum(first - 1, 0)], lo)
            hi = np.where(first < per, t[brackets, np.minimum(first, per - 1)], hi)
        # (a kink at the cycle's start is found at 0 or at 1 - 1e-16: one phase, 0)
        kinks = {x if x < 1.0 - 1e-12 else 0.0 for x in (float(v) % 1.0 for v in 0.5 * (lo + hi))}
        # the base curve is held constant outside the path (a kink at entry and exit), and tip
        # relief starts with a kink (linear) or a curvature jump (parabolic)
        p = self.pair
        kinks.update({0.0, float(p.lpstc_phase)})
        rb1, rb2 = (float(r) for r in p.base_radii)
        for i, rel in enumerate(self.relief):
            if float(rel.amount) > 0:
                lam = math.sqrt(max(float(rel.start_radius) ** 2 - (rb1, rb2)[i] ** 2, 0.0))
                s = lam if i == 0 else float(p.line_of_action_length) - lam
                kinks.add(((s - float(p.s_A)) / float(p.base_pitch)) % 1.0)
        return tuple(sorted(kinks))


def loaded_state(ltca: LoadedContact, phase) -> tuple[np.ndarray, np.ndarray]:
    """The loaded STE ``delta`` (m) and per-slot loads ``N_j`` (N) at concrete phases, from
    the compiled program the kink search already ran (:func:`evaluate_chunked`), not a second
    one (:meth:`LoadedContact.solve` under ``jit``): secant ``k_j = N_j / delta`` with
    ``sum N_j = W`` gives ``delta = W / sum k_j``; the tangent form's ``k_j`` and gaps ``g_j``
    of the loaded pairs give ``delta = (W + sum k_j g_j) / sum k_j``. Equal to the solve to
    round-off (about 1e-12: the sums of ``k_j g_j`` cancel)."""
    k = evaluate_chunked(ltca, phase)
    load = float(ltca.pair.transmitted_load(ltca.torque))
    if ltca.form == "tangent":
        gaps = evaluate_chunked(ltca, phase, separation=True)
        ste = (load + (k * gaps).sum(-1)) / k.sum(-1)
        return ste, k * np.maximum(ste[:, None] - gaps, 0.0)
    ste = load / k.sum(-1)
    return ste, k * ste[:, None]
