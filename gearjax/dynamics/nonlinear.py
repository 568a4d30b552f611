"""The steady response of the nonlinear mesh at one operating point, in SI units.

:func:`nonlinear_response` starts from the linear periodic steady state (or a given state),
shoots the period-1 orbit and, if that fails or is unstable, marches until the transient has
died and shoots the period it finds (:mod:`~gearjax.dynamics.shooting`).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..errors import SolverError, check_count
from ..stored import stored_jit
from .contact import Contact, NonlinearModel, mesh_force, params
from .model import DTEModel, Operating, check_operating
from .periodic import UnstableError, periodic_response
from .shooting import find_orbit, shoot
from .switching import compiled_cycle
from .switching_grid import compiled_coefficients, make_switching_grid, substeps_for


class NonlinearResponse(eqx.Module):
    """Steady response over one mesh cycle (the first of ``period`` cycles), SI units.

    Attributes:
        phase, time, dte, dte_rate: as :class:`~gearjax.dynamics.periodic.PeriodicResponse`.
        period: 1..8 mesh cycles; 0: no period found (the settled response is shown).
        multipliers: Floquet multipliers of the orbit (complex, 2); stable: all inside.
        free_flight_fraction: time with no flank in contact, over the cycle.
        back_contact: back flanks meet during the cycle.
        dynamic_factor: largest total mesh force over ``W`` at the samples.
        poincare: DTE at phase 0 of 16 settled cycles (m) when marched, else the orbit's.
        method: ``"linear"`` (no contact loss: the linear state is exact), ``"shooting"`` or
            ``"march+shooting"``.
    """

    phase: Array
    time: Array
    dte: Array
    dte_rate: Array
    period: int
    multipliers: Array
    stable: bool
    free_flight_fraction: float
    back_contact: bool
    dynamic_factor: float
    poincare: Array
    method: str
    unresolved: int


_shoot = stored_jit(shoot, label="the shooting solver (nonlinear mesh)")
_find = stored_jit(find_orbit, label="the periodic-orbit search (nonlinear mesh)")


def nonlinear_response(model: DTEModel, contact: Contact, op: Operating,
                       samples_per_cycle: int = 256, start=None, settle_cycles: int = 200
                       ) -> NonlinearResponse:
    """The periodic (or settled) response of the nonlinear mesh at one operating point.

    Args:
        start: ``(delta (m), d delta/dt (m/s))`` at phase 0 to start from; default the linear
            periodic steady state.

    Raises:
        UnstableError: the response grows without bound (back-side impacts feeding it), or
            no start exists (the linear state is unstable and no start was given).
    """
    check_operating(op, model)
    check_count("settle_cycles", settle_cycles)
    nl = NonlinearModel(model, contact)
    m = samples_per_cycle
    xs = float(model.static_deflection(np.asarray(op.torque)))  # (NumPy: no XLA programs)
    tc = float(model.pair.mesh_period(np.asarray(op.speed)))
    p = params(nl, op)
    linear = None
    if start is None:
        linear = periodic_response(model, op, m)
        x_start = np.array([float(linear.dte[0]) / xs, float(linear.dte_rate[0]) * tc / xs])
    else:
        x_start = np.array([float(start[0]) / xs, float(start[1]) * tc / xs])
    linear_exact = linear is not None and float(np.min(np.asarray(linear.dte))) > 0
    if linear_exact:  # no flank unloads: the linear state is the orbit (as in the sweeps)
        x0, period, lam, stable, method = x_start, 1, linear.multipliers, bool(linear.stable), \
            "linear"
        pts = np.full(16, float(x_start[0]))
    else:
        q = substeps_for(nl, [op.speed], [op.zeta], m)
        # (a friction law is evaluated once, at this operating point)
        coef = compiled_coefficients(nl, make_switching_grid(nl, m, q),
                                     speed=jnp.asarray(op.speed), torque=jnp.asarray(op.torque))
        o = _shoot(nl, coef, p, x_start, 1)
        if bool(o.converged) and bool(o.stable):
            x0, period, lam, stable, method = o.x0, 1, o.multipliers, True, "shooting"
            pts = np.full(16, float(o.x0[0]))
        else:
            # (the budget as an input: one program serves every --settle-cycles)
            f = _find(nl, coef, p, x_start, np.asarray(settle_cycles, np.int64))
            fo = f.orbit
            period = int(fo.period)
            if period < 0:
                raise UnstableError("the response grows without bound (back-side impacts feed "
                                    "it; Floquet multiplier of the orbit it left > 1): no "
                                    "bounded steady state")
            x0, lam, stable, method = fo.x0, fo.multipliers, bool(fo.stable), "march+shooting"
            pts = np.asarray(f.poincare[:, 0])
    if not (np.all(np.isfinite(np.asarray(lam))) and np.all(np.isfinite(np.asarray(x0)))):
        raise SolverError(f"the orbit search overflowed (non-finite state or multipliers) at "
                          f"{float(op.speed) * 30 / np.pi:.6g} rpm: not converged; no verdict "
                          "on stability")
    phase = np.arange(m) / m
    if linear_exact:
        dte, rate = np.asarray(linear.dte), np.asarray(linear.dte_rate)
        free_flight, back_flank, unresolved = 0.0, 0.0, 0
    else:
        _, samples, stats = compiled_cycle(nl, coef, p, jnp.asarray(x0))
        dte = np.asarray(samples[:, 0]) * xs
        rate = np.asarray(samples[:, 1]) * xs / tc
        free_flight, back_flank, unresolved = (float(stats.free_flight),
                                               float(stats.back_contact), int(stats.unresolved))
    drive, back = mesh_force(nl, op, phase, dte, rate)
    total = np.asarray(drive.sum(-1) + back.sum(-1))
    w = float(model.pair.transmitted_load(np.asarray(op.torque)))
    return NonlinearResponse(
        phase=jnp.asarray(phase), time=jnp.asarray(phase * tc), dte=jnp.asarray(dte),
        dte_rate=jnp.asarray(rate), period=period, multipliers=jnp.asarray(lam), stable=stable,
        free_flight_fraction=free_flight,
        back_contact=bool(back_flank > 0 or np.any(np.asarray(back) < 0)),
        dynamic_factor=float(np.max(np.abs(total)) / w), poincare=jnp.asarray(pts * xs),
        method=method, unresolved=unresolved)
