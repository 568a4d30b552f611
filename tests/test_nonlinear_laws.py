"""Friction laws in the nonlinear mesh: an independent SciPy event-located reference with a
position-dependent coefficient (contact loss, and back-side impacts), the linear limit with a
lubricated law, a run-up/coast-down sweep against single points, and the CLI."""

from __future__ import annotations

import json

import jax.numpy as jnp
import numpy as np
import pytest
from nonlinear_common import KBAR, PAIR, TORQUE, M
from reference_impact import reference_cycles

from gearjax.dynamics import DTEModel, Operating, periodic_response, rpm
from gearjax.dynamics.contact import Contact, back_side_phase
from gearjax.dynamics.nonlinear import nonlinear_response
from gearjax.friction import TableLaw, make_law
from gearjax.stiffness import EqualSharing

# mu against s - s_P (mm): 0.03 at the pitch point, rising to 0.15 / 0.12 at +-50 mm
X_MM = np.array([-50.0, 0.0, 50.0])
MU_TAB = np.array([0.15, 0.03, 0.12])


def table_mu(offset_m):
    return float(np.interp(offset_m * 1e3, X_MM, MU_TAB))


@pytest.fixture(scope="module")
def table_model():
    law = make_law("table", table=TableLaw(jnp.asarray(X_MM), jnp.asarray(MU_TAB),
                                           "position_mm"), pair=PAIR)
    return DTEModel(EqualSharing(PAIR, KBAR), friction=law)


@pytest.mark.parametrize("backlash, expect_back", [(60e-6, False), (8e-6, True)])
def test_law_orbit_matches_scipy_event_reference(table_model, backlash, expect_back):
    """The orbit with a coefficient that varies along the path (drive and back flanks each
    at their own position) against SciPy with the same table typed in NumPy: 1e-6 of the
    peak-to-peak; and it is not the Coulomb orbit."""
    speed = 13300.0
    # the library's single-point path (the programs test_law_in_run_up_and_coast_down uses)
    one = nonlinear_response(table_model, Contact(backlash, back_side_phase(PAIR)),
                             Operating(rpm(speed), TORQUE, 1.0, 0.05), M)
    assert one.period == 1 and one.stable
    assert one.free_flight_fraction > 0.01
    assert one.back_contact == expect_back
    ours = np.asarray(one.dte)
    start = (float(one.dte[0]), float(one.dte_rate[0]))
    ref, end, _ = reference_cycles(PAIR, KBAR, TORQUE, backlash, speed, 1.0, 0.05, start,
                                   samples_per_cycle=M, mu_of_position=table_mu)
    ptp = np.ptp(ours)
    assert np.max(np.abs(ref[:, 0] - ours)) < 1e-6 * ptp
    assert abs(end[0] - start[0]) < 1e-6 * ptp  # the reference closes the orbit
    coulomb, _, _ = reference_cycles(PAIR, KBAR, TORQUE, backlash, speed, 0.03, 0.05, start,
                                     samples_per_cycle=M)
    assert np.max(np.abs(coulomb[:, 0] - ours)) > 1e-4 * ptp  # the law matters here


def test_lubricated_law_linear_limit_and_power_loss():
    """No contact loss: the nonlinear response with the Xu-Kahraman law is the linear
    periodic steady state with that law (the shooting path, forced by a given start), and its
    sampled power loss carries the law's mu_j."""
    from gearjax.dynamics.efficiency import mesh_power_loss, sampled_power_loss

    law = make_law("xu-kahraman")
    model = DTEModel(EqualSharing(PAIR, KBAR), friction=law)
    op = Operating(rpm(6000.0), TORQUE, 1.5, 0.05)
    lin = periodic_response(model, op, M)
    assert float(np.min(np.asarray(lin.dte))) > 0
    contact = Contact(100e-6, back_side_phase(PAIR))
    start = (float(lin.dte[0]) * 1.01, float(lin.dte_rate[0]))  # not the linear shortcut
    nl = nonlinear_response(model, contact, op, M, start=start)
    assert nl.method == "shooting" and nl.period == 1
    err = np.max(np.abs(np.asarray(nl.dte) - np.asarray(lin.dte)))
    assert err < 1e-8 * np.ptp(np.asarray(lin.dte))
    exact, _ = mesh_power_loss(model, op, M)
    from gearjax.dynamics import pair_forces

    forces = pair_forces(model, op, lin.phase, lin.dte, lin.dte_rate)
    sampled = sampled_power_loss(model, op, np.asarray(lin.phase), forces["normal"])
    # the rectangle rule over M samples, loads that jump (equal sharing): about 1/M
    assert abs(sampled / float(exact) - 1) < 2 / M
    coulomb = sampled_power_loss(DTEModel(EqualSharing(PAIR, KBAR)), op,
                                 np.asarray(lin.phase), forces["normal"])
    assert abs(coulomb / sampled - 1) > 0.5  # mu_j ~ 0.01-0.02 against mu = 1.5


def test_law_in_run_up_and_coast_down(table_model):
    """The sweep evaluates the law at each speed: its points equal single-point responses."""
    from gearjax.sweep_nonlinear import nonlinear_sweep

    speeds = [12000.0, 13300.0]
    ds = nonlinear_sweep(table_model, speeds, mu=(1.0,), torque=(TORQUE,), backlash=60e-6,
                         samples_per_cycle=M, progress=False, settle_cycles=150,
                         direction="down")
    assert ds.attrs["friction_law"].startswith("table")
    one = nonlinear_response(table_model, Contact(60e-6, back_side_phase(PAIR)),
                             Operating(rpm(13300.0), TORQUE, 1.0, 0.05), M)
    got = ds["dte_m"].sel(direction="down", mu=1.0, speed_rpm=13300.0).values
    assert np.max(np.abs(got - np.asarray(one.dte))) < 1e-6 * np.ptp(np.asarray(one.dte))


def test_cli_law_runs_the_nonlinear_mesh(capsys):
    from gearjax.cli import main

    assert main(["simulate", "--preset", "nasa-art", "--speed-rpm", "13400", "--stiffness",
                 "ideal", "--samples-per-cycle", "64", "--friction-law", "iso-tr-14179-2",
                 "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["contact"] == "nonlinear" and out["friction_law"] == "iso-tr-14179-2"
    assert out["mesh_power_loss_w"] > 0 and 0.9 < out["efficiency"] < 1
    assert "Coulomb law only" not in captured.err


def test_continuation_carries_the_speed_into_the_law():
    """Pseudo-arclength continuation in speed with a speed-dependent law (Benedict-Kelley):
    the branch's last orbit is the orbit shot at that speed with the law evaluated there, and
    not the one with the law frozen at the starting speed. (The start, and both shots, are
    the library's own single-point programs on the branch's grid: one compile serves all.)"""
    import gearjax
    from gearjax.dynamics import switching_grid as sg
    from gearjax.dynamics.contact import NonlinearModel, params
    from gearjax.dynamics.continuation import continue_branch
    from gearjax.dynamics.nonlinear import _shoot

    law = make_law("benedict-kelley", gearjax.load_preset("nasa-art").friction_lubricant())
    model = DTEModel(EqualSharing(PAIR, KBAR), friction=law)
    contact = Contact(60e-6, back_side_phase(PAIR))
    nl = NonlinearModel(model, contact)
    op = Operating(rpm(14000.0), TORQUE, 1.5, 0.05)
    start = nonlinear_response(model, contact, op, M)
    assert start.method == "shooting"
    # the grid nonlinear_response used at 14000 rpm is the branch's (slowest 12500 rpm)
    q = sg.substeps_for(nl, [op.speed], [op.zeta], M)
    assert q == sg.substeps_for(nl, [rpm(12500.0)], [op.zeta], M)
    xs = float(model.static_deflection(TORQUE))
    tc = float(model.pair.mesh_period(op.speed))
    x_start = (float(start.dte[0]) / xs, float(start.dte_rate[0]) * tc / xs)
    branch = continue_branch(model, contact, op, 12500.0, x_start, samples_per_cycle=M,
                             slowest_rpm=12500.0, max_points=12)
    end = float(branch.speed_rpm[-1])
    assert end < 13200.0
    at_end = params(nl, Operating(rpm(end), TORQUE, 1.5, 0.05))
    x_end = np.asarray(branch.x0[-1])  # (NumPy, as nonlinear_response passes its start)
    grid = sg.make_switching_grid(nl, M, q)

    def shot(law_rpm):  # the orbit at the end speed, the law evaluated at law_rpm
        coef = sg.compiled_coefficients(nl, grid, speed=jnp.asarray(rpm(law_rpm)),
                                        torque=jnp.asarray(TORQUE))
        return _shoot(nl, coef, at_end, x_end, 1)

    right, wrong = shot(end), shot(14000.0)
    assert bool(right.converged) and bool(wrong.converged)
    err = float(jnp.max(jnp.abs(right.x0 - x_end)))
    gap = float(jnp.max(jnp.abs(wrong.x0 - x_end)))
    assert err < 1e-8 * float(jnp.max(jnp.abs(x_end))), err
    assert gap > 1e3 * max(err, 1e-13), (gap, err)
