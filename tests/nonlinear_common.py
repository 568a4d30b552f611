"""Shared by the nonlinear-mesh tests: NASA-ART with the paper's mean stiffness, and one
orbit search on one compiled grid."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

import gearjax
from gearjax.dynamics import Operating, periodic_response, rpm
from gearjax.dynamics import shooting as sh
from gearjax.dynamics import switching as sw
from gearjax.dynamics import switching_grid as sg
from gearjax.dynamics.contact import Contact, NonlinearModel, back_side_phase, params

PAIR = gearjax.load_preset("nasa-art").pair
KBAR = 4.56e6 * 4.4482216152605 / 0.0254  # N/m
TORQUE = 2000 * 4.4482216152605 * 0.0254  # N m
M = 128


_FIND = eqx.filter_jit(sh.find_orbit)


def FIND(nl, coef, p, start, settle_cycles):  # noqa: N802 (a compiled function's name)
    """:func:`~gearjax.dynamics.shooting.find_orbit` compiled, its budget an input (one
    program for every budget)."""
    return _FIND(nl, coef, p, start, jnp.asarray(settle_cycles))
CYCLE = eqx.filter_jit(sw.cycle)


def orbit(model, backlash, speed_rpm, mu, zeta, start=None):
    nl = NonlinearModel(model, Contact(backlash, back_side_phase(PAIR)))
    op = Operating(rpm(speed_rpm), TORQUE, mu, zeta)
    q = sg.substeps_for(nl, [rpm(6000.0)], [zeta], M)  # one grid (one compile) for every test
    coef = sg.compiled_coefficients(nl, sg.make_switching_grid(nl, M, q))
    p = params(nl, op)
    if start is None:
        lin = periodic_response(model, op, M, allow_unstable=True)
        xs = float(model.static_deflection(TORQUE))
        tc = float(model.pair.mesh_period(op.speed))
        start = jnp.array([float(lin.dte[0]) / xs, float(lin.dte_rate[0]) * tc / xs])
    found = FIND(nl, coef, p, start, 150)
    _, samples, stats = CYCLE(nl, coef, p, found.orbit.x0)
    return nl, op, coef, p, found, samples, stats


def eqx_replace(p, mu, b_hat):
    return eqx.tree_at(lambda q: (q.mu, q.b_hat), p, (mu, b_hat))
