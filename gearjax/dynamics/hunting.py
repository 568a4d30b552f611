"""Tooth-to-tooth errors and the exact periodic steady state over the hunting period.

Real gears are not perfect: every tooth sits a little off its nominal place (pitch, or
spacing, errors) and every gear runs a little eccentric (runout). They put shaft orders and
sidebands into a measured DTE spectrum. With them the excitation repeats only when the same
two teeth meet again, after the *hunting period* of ``N = z_1 z_2 / gcd(z_1, z_2)`` mesh
cycles.

Errors (all along the line of action, in the equation's ``N_j = k_j (delta - e_j) + c_j
(delta' - e_j')``, docs/physics.md section 8):

* **Pitch deviations** ``f_i`` of each gear's teeth (ISO 1328 single pitch deviations on the
  reference circle: actual minus nominal pitch from tooth ``i - 1`` to tooth ``i``; they sum
  to zero over the revolution). Tooth ``i`` is then ``F_i = sum_{k <= i} f_k`` off its nominal
  place, ``F_i cos(alpha)`` along the line of action. A positive ``F_i`` sets the drive flank
  back (like removed material): the pair carries load later. The pair that enters at A at the
  start of mesh cycle ``n`` is pinion tooth ``n mod z_1`` with gear tooth ``n mod z_2``; its
  error ``e = (F1_{n mod z1} + F2_{n mod z2}) cos(alpha)`` holds for its whole engagement.
* **Runout** (eccentricity ``r_e`` at phase ``psi``) of each gear moves every pair's flank by
  the same ``r_e sin(2 pi (n + tau) / z + psi)`` along the line of action: one cycle per
  revolution of that gear (``z`` mesh cycles), ``psi`` its phase at the start of cycle 0.
* **A measured transmission error** (single-flank test) against the pinion angle over one
  revolution, common to every pair like the runout: its harmonics of the pinion rotation up
  to :data:`MAX_TE_ORDERS_PER_TOOTH` mesh orders (the table's trigonometric interpolant; its
  mean, an arbitrary reference, is dropped).

The equation stays linear with the same homogeneous part in every mesh cycle; the errors only
add forcing. So the one-cycle map of cycle ``c`` is ``X_{c+1} = Phi X_c + c_0 + sum_b w_{b,c}
d_b``: ``Phi`` and the nominal ``c_0`` from :mod:`gearjax.dynamics.periodic`, ``d_b`` the
response over one cycle to a unit error of basis ``b`` (one per pair slot for the pitch errors,
a cosine and a sine per shaft order of each gear for the runout and the measured TE), and
``w_{b,c}`` the cycle's error amplitudes. The periodic steady state over ``N`` cycles is the
fixed point of the product of the ``N`` maps,
``X_0 = (I - Phi^N)^-1 sum_c Phi^(N-1-c) (c_0 + sum_b w_{b,c} d_b)``, as exact as the
one-cycle solution (the same Magnus substeps), with the same Floquet multipliers.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..errors import GearInputError, SolverError, UnstableError
from ..geometry import GearPair
from ..stored import stored_jit
from .magnus import cycle_map, multipliers_2x2, substep_maps
from .model import DTEModel, Operating, check_operating, require_coulomb
from .periodic import (
    _STABLE_TOL,
    CycleCoefficients,
    coefficients_jit,
    gauss_coefficients,
    slot_terms_at_gauss_points,
)
from .substeps import make_grid


def hunting_period(pair: GearPair) -> int:
    """Mesh cycles until the same two teeth meet again: ``z_1 z_2 / gcd(z_1, z_2)``."""
    z1, z2 = pair.pinion.teeth, pair.gear.teeth
    return z1 * z2 // math.gcd(z1, z2)


class ToothErrors(eqx.Module):
    """Pitch deviations of both gears and the errors common to every pair as harmonics of each
    gear's rotation (m; module docstring).

    Attributes:
        pinion_pitch, gear_pitch: single pitch deviations, one per tooth.
        pinion_orders, gear_orders: ``(K, 2)`` amplitudes ``(a_k, b_k)`` of
            ``a_k cos(2 pi k t / T) + b_k sin(2 pi k t / T)``, ``k = 1 .. K``, ``T`` that gear's
            revolution (``z`` mesh cycles): the runout (``k = 1``) and a measured
            transmission error.
    """

    pinion_pitch: Float[Array, " z1"]
    gear_pitch: Float[Array, " z2"]
    pinion_orders: Float[Array, "k1 2"]
    gear_orders: Float[Array, "k2 2"]


MAX_TE_ORDERS_PER_TOOTH = 6
"""A transmission-error table keeps its harmonics up to this many mesh orders (``6 z_1``
pinion orders); the dropped rest is reported by :func:`te_table_orders`."""


def te_table_orders(pair: GearPair, angle, te) -> tuple[np.ndarray, float]:
    """Pinion-order harmonics ``(K, 2)`` of a transmission-error table over one pinion
    revolution, and the RMS of what is dropped besides the mean (m): the harmonics above
    :data:`MAX_TE_ORDERS_PER_TOOTH` mesh orders (and the Nyquist term).

    Args:
        angle: pinion angles (rad), equally spaced over one revolution from 0.
        te: the transmission error along the line of action there (m), positive where the
            flanks stand apart (as removed material).
    """
    angle, te = (np.asarray(x, dtype=float).ravel() for x in (angle, te))
    n = angle.size
    if n < 8 or te.size != n or not (np.all(np.isfinite(angle)) and np.all(np.isfinite(te))):
        raise GearInputError("mesh.transmission_error", f"{n} rows",
                             "needs at least 8 finite (angle, TE) rows over one revolution")
    step = 2 * np.pi / n
    if abs(angle[0]) > 1e-9 or np.max(np.abs(np.diff(angle) - step)) > 1e-6 * step:
        raise GearInputError(
            "mesh.transmission_error", f"angles {np.degrees(angle[0]):.6g} ... "
            f"{np.degrees(angle[-1]):.6g} deg", f"must start at 0 and be equally spaced over one "
            f"pinion revolution ({n} rows: every {360 / n:.6g} deg, the last {360 - 360 / n:.6g})")
    if np.max(np.abs(te)) > 0.1 * float(pair.module):
        raise GearInputError("mesh.transmission_error", f"max |TE| = {np.max(np.abs(te)):.3g} m",
                             "must stay below 0.1 module")
    c = np.fft.rfft(te) / n
    k_max = min((n - 1) // 2, MAX_TE_ORDERS_PER_TOOTH * pair.pinion.teeth)
    orders = np.stack([2 * c[1:k_max + 1].real, -2 * c[1:k_max + 1].imag], -1)
    k = np.arange(1, k_max + 1)
    kept = (orders[:, 0, None] * np.cos(np.outer(k, angle))
            + orders[:, 1, None] * np.sin(np.outer(k, angle))).sum(0)
    return orders, float(np.sqrt(np.mean((te - te.mean() - kept) ** 2)))


def make_tooth_errors(pair: GearPair, pinion_pitch=None, gear_pitch=None, pinion_runout=0.0,
                      pinion_runout_phase=0.0, gear_runout=0.0, gear_runout_phase=0.0,
                      transmission_error=None) -> ToothErrors:
    """Validated :class:`ToothErrors`: one pitch deviation per tooth (m, default none),
    summing to zero over the revolution; runout amplitudes (m, >= 0) and phases (rad), the
    runout ``r sin(2 pi c / z + psi)`` at ``c`` mesh cycles; optionally a measured
    transmission error ``(pinion angle (rad), TE (m))`` over one pinion revolution
    (:func:`te_table_orders`)."""
    pitch = []
    for label, values, z in (("pinion", pinion_pitch, pair.pinion.teeth),
                             ("gear", gear_pitch, pair.gear.teeth)):
        f = np.zeros(z) if values is None else np.asarray(values, dtype=float).ravel()
        if f.size != z:
            raise GearInputError(f"{label}.pitch_errors", f"{f.size} values",
                                 f"must give one pitch deviation per tooth ({z})")
        if not np.all(np.isfinite(f)) or np.max(np.abs(f), initial=0.0) > 0.1 * float(
                pair.module):
            raise GearInputError(f"{label}.pitch_errors", f"max |f| = {np.max(np.abs(f)):.3g} m",
                                 "must be finite and below 0.1 module")
        total = float(f.sum())
        if abs(total) > 1e-9 * max(1.0, float(np.abs(f).sum())) + 1e-12:
            raise GearInputError(
                f"{label}.pitch_errors", f"sum {total:.6g} m",
                "single pitch deviations must sum to zero over a revolution (the teeth close "
                "the circle); subtract their mean")
        pitch.append(jnp.asarray(f))
    for key, value in (("pinion.runout", pinion_runout), ("gear.runout", gear_runout)):
        if not (math.isfinite(float(value)) and 0 <= float(value) <= 0.1 * float(pair.module)):
            raise GearInputError(key, value, "must be finite, >= 0 and below 0.1 module")
    for key, value in (("pinion.runout_phase", pinion_runout_phase),
                       ("gear.runout_phase", gear_runout_phase)):
        if not math.isfinite(float(value)):
            raise GearInputError(key, value, "must be a finite angle")
    orders = []
    for r, psi in ((pinion_runout, pinion_runout_phase), (gear_runout, gear_runout_phase)):
        r, psi = float(r), float(psi)  # r sin(x + psi) = r sin(psi) cos(x) + r cos(psi) sin(x)
        orders.append(np.array([[r * math.sin(psi), r * math.cos(psi)]]))
    if transmission_error is not None:
        table, dropped = te_table_orders(pair, *transmission_error)
        spread = float(np.std(np.asarray(transmission_error[1], dtype=float)))
        if dropped > 0.01 * spread:
            import warnings

            warnings.warn(f"mesh.transmission_error: the harmonics above "
                          f"{MAX_TE_ORDERS_PER_TOOTH} mesh orders are dropped, {dropped:.3g} m "
                          f"RMS of the table's {spread:.3g} m", stacklevel=2)
        orders[0] = table + np.pad(orders[0], ((0, table.shape[0] - 1), (0, 0)))
    return ToothErrors(pitch[0], pitch[1], jnp.asarray(orders[0]), jnp.asarray(orders[1]))


def pair_errors(pair: GearPair, errors: ToothErrors, n) -> Array:
    """Pitch error along the line of action (m) of the pair that enters at cycle ``n``."""
    n = jnp.asarray(n)
    f1 = jnp.cumsum(errors.pinion_pitch)[jnp.mod(n, pair.pinion.teeth)]
    f2 = jnp.cumsum(errors.gear_pitch)[jnp.mod(n, pair.gear.teeth)]
    return (f1 + f2) * jnp.cos(pair.pressure_angle)


def common_error(pair: GearPair, errors: ToothErrors, cycles) -> Array:
    """The error every pair shares (m): runout and a measured transmission error, at
    ``cycles`` mesh cycles from the start (``n + tau``)."""
    c = jnp.asarray(cycles)
    out = jnp.zeros_like(c, dtype=float)
    for orders, z in ((errors.pinion_orders, pair.pinion.teeth),
                      (errors.gear_orders, pair.gear.teeth)):
        k = jnp.arange(1, orders.shape[0] + 1)
        x = 2 * jnp.pi * c[..., None] * k / z
        out = out + jnp.sum(orders[:, 0] * jnp.cos(x) + orders[:, 1] * jnp.sin(x), -1)
    return out


class HuntingResponse(eqx.Module):
    """Periodic steady state over the hunting period (SI units).

    Attributes:
        cycles: the hunting period ``N`` (mesh cycles).
        phase: output phases in mesh cycles, ``k / M`` for ``k = 0 .. N M - 1``.
        time: ``phase * t_c`` (s).
        dte: dynamic transmission error (m). dte_rate: its time derivative (m/s).
        multipliers: Floquet multipliers of one mesh cycle. stable: none outside the circle.
    """

    cycles: int = eqx.field(static=True)
    phase: Array
    time: Array
    dte: Array
    dte_rate: Array
    multipliers: Array
    stable: Array


def _basis_sums(model: DTEModel, coef: CycleCoefficients, orders: tuple[int, int]):
    """``(p0, p1, q0, q1)`` of a unit error of each basis (stacked on a leading axis): one per
    pair slot (that slot's error, constant over the cycle), then ``cos(2 pi k tau / z)`` and
    ``sin(2 pi k tau / z)`` of every pair for the pinion's and the gear's orders ``k``."""
    pair = model.pair
    t = slot_terms_at_gauss_points(model, coef.grid)
    kap, s = t["kappa"], t["s"]
    sb = jnp.sign(pair.s_P - s) * pair.beta(s) * kap
    out = [(kap[..., j], sb[..., j], jnp.zeros_like(kap[..., j]), jnp.zeros_like(kap[..., j]))
           for j in range(kap.shape[-1])]
    tau = coef.grid.gauss
    k_sum, sb_sum = kap.sum(-1), sb.sum(-1)
    sums = [jnp.stack(x) for x in zip(*out, strict=True)]
    for z, n_orders in ((pair.pinion.teeth, orders[0]), (pair.gear.teeth, orders[1])):
        # every order at once (not one traced block per order): cos then sin of each k
        w = (2 * jnp.pi / z * jnp.arange(1, n_orders + 1)).reshape((-1,) + (1,) * tau.ndim)
        shape = jnp.stack([jnp.cos(w * tau), jnp.sin(w * tau)], 1)
        slope = w[:, None] * jnp.stack([-jnp.sin(w * tau), jnp.cos(w * tau)], 1)
        shape, slope = (a.reshape((2 * n_orders,) + tau.shape) for a in (shape, slope))
        new = (shape * k_sum, shape * sb_sum, slope * k_sum, slope * sb_sum)
        sums = [jnp.concatenate([a, b]) for a, b in zip(sums, new, strict=True)]
    return tuple(sums)


def basis_weights(model: DTEModel, errors: ToothErrors) -> Array:
    """``w_{b,c}`` (``N x bases``, m): each cycle's amplitude of every error basis."""
    pair = model.pair
    n = hunting_period(pair)
    c = jnp.arange(n)
    slots = model.stiffness.slots
    cols = [pair_errors(pair, errors, c - j) for j in slots]
    cols = [jnp.stack(cols, -1)]
    for orders, z in ((errors.pinion_orders, pair.pinion.teeth),
                      (errors.gear_orders, pair.gear.teeth)):
        k = jnp.arange(1, orders.shape[0] + 1)
        big = 2 * jnp.pi * c[:, None] * k / z  # a cos(A + x) + b sin(A + x), split on x
        a, b = orders[:, 0], orders[:, 1]
        pairs = jnp.stack([a * jnp.cos(big) + b * jnp.sin(big),
                           -a * jnp.sin(big) + b * jnp.cos(big)], -1)  # (N, K, 2)
        cols.append(pairs.reshape(c.shape[0], 2 * orders.shape[0]))
    return jnp.concatenate(cols, -1)


@stored_jit(label="the hunting-period steady state")
def hunting_states(model: DTEModel, op: Operating, coef: CycleCoefficients,
                   errors: ToothErrors):
    """Normalised states ``(xi, xi')`` at every sample of the hunting period (``N x 2 x M``)
    and the Floquet multipliers of one cycle, for one operating point; jittable."""
    weights = basis_weights(model, errors)

    def maps_for(p0, p1, q0, q1):
        c = CycleCoefficients(coef.grid, coef.b0, coef.b1, p0, p1, q0, q1)
        c1, c2 = gauss_coefficients(model, op, c)
        return jnp.stack(cycle_map(substep_maps(c.grid.h, c1, c2)))  # (6, M)

    nominal = maps_for(coef.p0, coef.p1, coef.q0, coef.q1)
    zero = jnp.zeros_like(coef.p0)
    free = maps_for(zero, zero, zero, zero)
    orders = (errors.pinion_orders.shape[0], errors.gear_orders.shape[0])
    basis = jax.vmap(maps_for)(*_basis_sums(model, coef, orders)) - free  # (B, 6, M)
    # the basis responses are per metre of error (the equation divides errors by x_s)
    aff = jnp.array([2, 5])
    forcing = nominal[aff] + jnp.einsum("cb,bkm->ckm", weights, basis[:, aff])
    phi = nominal[jnp.array([0, 1, 3, 4]), -1].reshape(2, 2)  # (N, 2, M) above; Phi 2 x 2

    def step(x, f):
        return phi @ x + f[:, -1], x

    y, _ = jax.lax.scan(step, jnp.zeros(2), forcing)  # sum_c Phi^(N-1-c) f_c
    phi_n = jnp.linalg.matrix_power(phi, weights.shape[0])
    x0 = jnp.linalg.solve(jnp.eye(2) - phi_n, y)
    _, starts = jax.lax.scan(step, x0, forcing)  # X_c at the start of every cycle, (N, 2)
    hom = nominal[jnp.array([0, 1, 3, 4])].reshape(2, 2, -1)  # (2, 2, M)
    ends = jnp.einsum("ijm,cj->cim", hom, starts) + forcing  # state at (k + 1) / M, (N, 2, M)
    states = jnp.concatenate([starts[:, :, None], ends[:, :, :-1]], -1)  # at k / M
    return states, multipliers_2x2(phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1])


def hunting_response(model: DTEModel, op: Operating, errors: ToothErrors,
                     samples_per_cycle: int = 64, substeps: int | None = None
                     ) -> HuntingResponse:
    """The periodic steady state of the DTE over the hunting period with tooth errors.

    Linear mesh, Coulomb friction (the constant-law path of :mod:`gearjax.dynamics.periodic`).

    Raises:
        GearInputError: bad operating values; UnstableError: a Floquet multiplier outside
        the unit circle; SolverError: a non-finite result.
    """
    check_operating(op, model)
    require_coulomb(model, "the hunting-period steady state")
    grid = make_grid(model, op.speed, samples_per_cycle, substeps, op.mu, op.zeta)
    coef = coefficients_jit(model, grid)
    states, lam = hunting_states(model, op, coef, errors)
    states, lam = np.asarray(states), np.asarray(lam)
    rpm = float(op.speed) * 30 / math.pi
    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(lam))):
        raise SolverError(f"the hunting-period solution is not finite at {rpm:.6g} rpm")
    stable = bool(np.max(np.abs(lam)) <= 1 + _STABLE_TOL)
    if not stable:
        raise UnstableError(f"parametrically unstable at {rpm:.6g} rpm: Floquet multipliers "
                            f"|lambda| = {abs(lam[0]):.6g}, {abs(lam[1]):.6g} (> 1)")
    n = states.shape[0]
    xs = float(model.static_deflection(op.torque))
    tc = float(model.pair.mesh_period(op.speed))
    phase = np.arange(n * samples_per_cycle) / samples_per_cycle
    return HuntingResponse(
        cycles=n, phase=jnp.asarray(phase), time=jnp.asarray(phase * tc),
        dte=jnp.asarray(states[:, 0].reshape(-1) * xs),
        dte_rate=jnp.asarray(states[:, 1].reshape(-1) * xs / tc),
        multipliers=jnp.asarray(lam), stable=jnp.asarray(stable))


def spectrum(res: HuntingResponse) -> tuple[np.ndarray, np.ndarray]:
    """``(orders, amplitude)``: the one-sided amplitude spectrum of the DTE over the hunting
    period, ``A`` of ``A cos(2 pi order tau + p)``, at mesh orders ``k / N`` (``k = 0`` the
    mean). Pinion shaft orders are multiples of ``1 / z_1``, the gear's of ``1 / z_2``."""
    amp = np.asarray(line_amplitudes(res.dte))
    return np.arange(amp.size) / res.cycles, amp


def line_amplitudes(x) -> Array:
    """One-sided amplitudes ``A_k`` of ``A_k cos(2 pi k t / T + p_k)`` of a record ``x`` over
    one period ``T`` (``A_0`` the mean); jittable."""
    x = jnp.ravel(jnp.asarray(x))
    amp = 2 * jnp.abs(jnp.fft.rfft(x)) / x.size
    return amp.at[0].divide(2)


def hunting_forces(model: DTEModel, op: Operating, errors: ToothErrors,
                   res: HuntingResponse) -> dict[str, Array]:
    """Per-slot normal loads ``N_j = k_j (delta - e_j) + c_j (delta' - e_j')`` (N) and
    friction forces ``mu sigma_j N_j`` (N) at every sample of ``res``, the pair's pitch error
    and the runout in ``e_j``."""
    pair = model.pair
    phase = jnp.asarray(res.phase)
    tau = jnp.mod(phase, 1.0)
    cycle = jnp.floor(phase).astype(int)
    t = model.slot_terms(tau)
    slots = jnp.asarray(model.stiffness.slots)
    tc = pair.mesh_period(op.speed)
    common, rate_r = jax.jvp(lambda c: common_error(pair, errors, c), (phase,),
                             (jnp.ones_like(phase),))
    e = t["e"] + pair_errors(pair, errors, cycle[:, None] - slots) + common[:, None]
    de = t["de"] + rate_r[:, None]
    k = t["k"]
    c = 2 * op.zeta * jnp.sqrt(pair.effective_mass / model.mean_stiffness) * k
    normal = k * (res.dte[:, None] - e) + c * (res.dte_rate[:, None] - de / tc)
    return {"normal": normal, "friction": op.mu * t["sigma"] * normal}
