"""Friction laws: each against a value worked by hand from its source, the smooth reversal, the
laws inside the periodic solver (against time marching), the power loss with a law against the
ISO loss factor and an independent integration, tables, and refusals."""

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax
from gearjax.dynamics import DTEModel, Operating, rpm
from gearjax.dynamics.efficiency import iso_loss_factor, mesh_power_loss
from gearjax.dynamics.march import march
from gearjax.dynamics.periodic import periodic_response
from gearjax.errors import GearInputError
from gearjax.friction import (
    ISO14179,
    BenedictKelley,
    Kinematics,
    Lubricant,
    TableLaw,
    XuKahraman,
    kinematics,
    make_law,
)
from gearjax.stiffness.factory import build_stiffness

PF = gearjax.load_preset("nasa-art")
PAIR = PF.pair


def _kin(**kw):
    base = dict(s=0.02, sliding=1.0, sum_velocity=10.0, radius=0.01, load=1e5, pressure=1e9,
                speed=300.0, mesh_load=1e5)
    base.update(kw)
    return Kinematics(**{k: jnp.asarray(v, dtype=float) for k, v in base.items()})


def test_benedict_kelley_in_its_original_imperial_units():
    """1000 lb/in, 10 cP, V_s = 100 in/s, V_t = 500 in/s, S = 20 micro-inch:
    mu = 0.0127 * 50/30 * log10(3.17e8 * 1000 / (10 * 100 * 500^2))."""
    expected = 0.0127 * 50 / 30 * math.log10(3.17e8 * 1000 / (10 * 100 * 500**2))
    lub = Lubricant(viscosity=10e-3, roughness=(20 * 0.0254e-6, 20 * 0.0254e-6))
    kin = _kin(load=1000 * 4.4482216 / 0.0254, sliding=100 * 0.0254, sum_velocity=500 * 0.0254)
    got = float(BenedictKelley(lub).coefficient(PAIR, kin))
    assert abs(got / expected - 1) < 1e-4, (got, expected)
    assert abs(expected - 0.06568) < 1e-4  # the number worked by hand


def test_xu_kahraman_at_a_hand_worked_point():
    """p_h = 1 GPa, SR = 0.2, V_e = 10 m/s, nu_0 = 10 mPa s, R = 10 mm, S = 0.3 um."""
    b = (-8.916465, 1.03303, 1.036077, -0.354068, 2.812084, -0.100601, 0.752755, -0.390958,
         0.620305)  # Xu et al. 2007, Table 3
    sr, ph, ve, nu, r, s = 0.2, 1.0, 10.0, 10.0, 0.01, 0.3
    f = b[0] + b[3] * sr * ph * math.log10(nu) + b[4] * math.exp(-sr * ph * math.log10(nu)) \
        + b[8] * math.exp(s)
    expected = math.exp(f) * ph ** b[1] * sr ** b[2] * ve ** b[5] * nu ** b[6] * r ** b[7]
    lub = Lubricant(viscosity=10e-3, roughness=(0.3e-6, 0.3e-6))
    got = float(XuKahraman(lub).coefficient(PAIR, _kin(sliding=2.0, sum_velocity=20.0)))
    assert abs(got / expected - 1) < 1e-12
    assert 0.0147 < got < 0.0149  # 0.01480 worked by hand
    # it vanishes at the pitch point (no sliding)
    assert float(XuKahraman(lub).coefficient(PAIR, _kin(sliding=0.0))) < 1e-20


def test_iso_mean_coefficient_for_nasa_art():
    """mu_mz = 0.048 (F_bt/b / (v_sum rho_redC))^0.2 eta^-0.05 Ra^0.25 X_L, worked from the
    geometry summary (N/mm, m/s, mm, mPa s, um)."""
    g = gearjax.geometry_summary(PAIR)
    torque, speed = 225.97, rpm(3000.0)
    f_bt = torque / g["pinion_base_radius_m"]
    b_mm = 1.25 * 25.4
    sp, length = g["s_P_m"], g["line_of_action_length_m"]
    rho_mm = sp * (length - sp) / length * 1e3
    v_sum = 2 * float(speed) * sp
    expected = 0.048 * (f_bt / b_mm / (v_sum * rho_mm)) ** 0.2 * 20 ** -0.05 * 0.5 ** 0.25 * 0.8
    lub = Lubricant(viscosity=20e-3, roughness=(0.4e-6, 0.6e-6), oil_type="pao")
    law = ISO14179(lub)
    s = jnp.linspace(g["s_A_m"], g["s_D_m"], 5)
    got = np.asarray(law.signed(PAIR, s, jnp.ones((5,)), speed, torque))
    assert np.allclose(np.abs(got), expected, rtol=1e-12), (got, expected)
    assert np.array_equal(np.sign(got), np.sign(sp - np.asarray(s)))


def test_kinematics_of_the_nominal_involute():
    g = gearjax.geometry_summary(PAIR)
    w1 = 300.0
    w2 = w1 * 25 / 31
    s = g["s_A_m"]
    kin = kinematics(PAIR, s, w1, 1e5)
    assert abs(float(kin.sliding) - (w1 * s - w2 * (g["line_of_action_length_m"] - s))) < 1e-12
    assert abs(float(kinematics(PAIR, g["s_P_m"], w1, 1e5).sliding)) < 1e-9
    # Hertz: p = sqrt(w E' / (2 pi R)) with E' = E / (1 - nu^2)
    e_red = float(PAIR.youngs_modulus) / (1 - 0.09)
    assert abs(float(kin.pressure) / math.sqrt(1e5 * e_red / (2 * math.pi * float(kin.radius)))
               - 1) < 1e-12


def test_smooth_reversal_tends_to_the_sign_and_is_differentiable():
    s = jnp.asarray([float(PAIR.s_P) - 1e-3, float(PAIR.s_P) + 1e-3])
    exact = np.asarray(make_law("coulomb").signed(PAIR, s, jnp.ones(2), 300.0, 200.0))
    sharp = np.asarray(make_law("coulomb", slip_velocity=1e-4).signed(PAIR, s, jnp.ones(2),
                                                                       300.0, 200.0))
    assert np.allclose(sharp, exact, atol=1e-12)
    # gradient of the DTE with respect to speed through the smooth law (finite differences)
    model = DTEModel(build_stiffness(PF, "ideal"), friction=make_law("coulomb",
                                                                      slip_velocity=0.5))

    from gearjax.dynamics.periodic import coefficients_jit, steady_state
    from gearjax.dynamics.substeps import make_grid

    def ptp(speed):
        op = Operating(speed, PF.input_torque, 0.1, 0.05)
        return jnp.ptp(steady_state(model, op, coef).xi)

    coef = coefficients_jit(model, make_grid(model, rpm(3000.0), 64, 8, 0.1, 0.05))
    w = float(rpm(3000.0))
    grad = float(jax.grad(ptp)(jnp.asarray(w)))
    fd = (float(ptp(jnp.asarray(w * (1 + 1e-6)))) - float(ptp(jnp.asarray(w * (1 - 1e-6))))) \
        / (2e-6 * w)
    assert abs(grad / fd - 1) < 1e-4, (grad, fd)


@pytest.mark.parametrize("name, scale", [("xu-kahraman", 1.0), ("benedict-kelley", 1.0),
                                         ("iso-tr-14179-2", 1.5), ("coulomb-smooth", 0.1)])
def test_periodic_solution_with_a_law_equals_time_marching(name, scale):
    k = build_stiffness(PF, "ideal")
    law = make_law("coulomb", slip_velocity=0.2) if name == "coulomb-smooth" else make_law(name)
    model = DTEModel(k, friction=law)
    op = Operating(rpm(4000.0), PF.input_torque, scale, 0.05)
    per = np.asarray(periodic_response(model, op, 64).dte)
    marched = np.asarray(march(model, op, cycles=120, samples_per_cycle=64).dte)[-65:-1]
    assert np.max(np.abs(per - marched)) < 1e-6 * np.ptp(per)
    # the law changes the answer (it is not silently Coulomb with mu = scale)
    coulomb = np.asarray(periodic_response(DTEModel(k), op, 64).dte)
    assert np.max(np.abs(per - coulomb)) > 1e-3 * np.ptp(per)


def test_quasi_static_loss_with_the_iso_law_is_its_loss_factor():
    """The ISO law is one coefficient for the whole mesh: at 30 rpm with equal load sharing the
    loss is mu_mz H_V T_1 Omega_1 (ISO/TR 14179-2's own expression)."""
    model = DTEModel(build_stiffness(PF, "ideal"), friction=make_law("iso-tr-14179-2"))
    scale = 1e-4  # loads unchanged by friction to 1e-6, loss linear in the coefficient
    op = Operating(rpm(30.0), PF.input_torque, scale, 0.05)
    mu_mz = abs(float(model.friction.signed(PAIR, PAIR.s_A[None], jnp.ones(1), op.speed,
                                            op.torque)[0]))
    loss, _ = mesh_power_loss(model, op, 128)
    p_in = PF.input_torque * float(op.speed)
    assert abs(loss / (scale * mu_mz * p_in * iso_loss_factor(PAIR)) - 1) < 1e-5


def test_quasi_static_loss_with_xu_kahraman_against_an_independent_integration():
    """Ideal stiffness (equal sharing), 300 rpm: the static loads share W equally between the
    pairs in contact; integrate sum mu_j N_j |v_j| over the path by NumPy, Xu's formula typed
    again here."""
    model = DTEModel(build_stiffness(PF, "ideal"), friction=make_law("xu-kahraman"))
    scale = 1e-4
    op = Operating(rpm(300.0), PF.input_torque, scale, 0.05)
    loss, _ = mesh_power_loss(model, op, 256)

    g = gearjax.geometry_summary(PAIR)
    length, pb = g["line_of_action_length_m"], g["base_pitch_m"]
    s_a, s_d = g["s_A_m"], g["s_D_m"]
    w1 = float(op.speed)
    w2 = w1 * 25 / 31
    w_total = PF.input_torque / g["pinion_base_radius_m"]
    width = 1.25 * 0.0254
    e_red = float(PAIR.youngs_modulus) / (1 - 0.3**2)
    b = (-8.916465, 1.03303, 1.036077, -0.354068, 2.812084, -0.100601, 0.752755, -0.390958,
         0.620305)
    nu, s_um = 10.0, 0.4  # the default lubricant: 10 mPa s, Ra 0.4 um
    tau = (np.arange(200_000) + 0.5) / 200_000
    total = np.zeros_like(tau)
    n_contact = np.zeros_like(tau)
    for j in range(-1, 3):
        s = s_a + (tau + j) * pb
        n_contact += (s >= s_a) & (s <= s_d)
    for j in range(-1, 3):
        s = s_a + (tau + j) * pb
        on = (s >= s_a) & (s <= s_d)
        u1, u2 = w1 * s, w2 * (length - s)
        vs, ve = u1 - u2, 0.5 * (u1 + u2)
        radius = s * (length - s) / length
        load = w_total / np.maximum(n_contact, 1) / width
        ph = np.sqrt(load * e_red / (2 * np.pi * radius)) * 1e-9
        sr = np.abs(vs / ve)
        x = sr * ph * np.log10(nu)
        mu = np.exp(b[0] + b[3] * x + b[4] * np.exp(-x) + b[8] * np.exp(s_um)) * ph ** b[1] \
            * sr ** b[2] * ve ** b[5] * nu ** b[6] * radius ** b[7]
        total += np.where(on, scale * mu * load * width * np.abs(vs), 0.0)
    ref = total.mean()
    assert abs(loss / ref - 1) < 2e-4, (loss, ref)


def test_table_law():
    # a constant table is the Coulomb law
    k = build_stiffness(PF, "ideal")
    table = TableLaw(jnp.asarray([-2.0, 2.0]), jnp.asarray([0.07, 0.07]), "slide_to_roll")
    op = Operating(rpm(3000.0), PF.input_torque, 1.0, 0.05)
    a = np.asarray(periodic_response(DTEModel(k, friction=make_law("table", table=table,
                                                                    pair=PAIR)), op, 64).dte)
    op_c = Operating(rpm(3000.0), PF.input_torque, 0.07, 0.05)
    b = np.asarray(periodic_response(DTEModel(k), op_c, 64).dte)
    assert np.max(np.abs(a - b)) < 1e-12 * np.ptp(b)
    # against position: linear in s - s_P
    law = TableLaw(jnp.asarray([-20.0, 20.0]), jnp.asarray([0.0, 0.2]), "position_mm")
    kin = kinematics(PAIR, jnp.asarray(float(PAIR.s_P) + 0.005), 300.0, 1e5)
    assert abs(float(law.coefficient(PAIR, kin)) - 0.125) < 1e-12
    # a table that does not cover the path is refused
    short = TableLaw(jnp.asarray([-0.1, 0.1]), jnp.asarray([0.05, 0.05]), "slide_to_roll")
    with pytest.raises(GearInputError, match="cover the path of contact"):
        make_law("table", table=short, pair=PAIR)
    with pytest.raises(GearInputError, match="strictly increasing"):
        TableLaw(jnp.asarray([0.0, 0.0]), jnp.asarray([0.1, 0.1]))


def test_refusals():
    with pytest.raises(GearInputError, match="friction_law"):
        make_law("stribeck")
    with pytest.raises(GearInputError, match="oil_type"):
        Lubricant(oil_type="olive")
    with pytest.raises(GearInputError, match="viscosity"):
        Lubricant(viscosity=-1.0)
    with pytest.raises(GearInputError, match="1.27 um"):
        BenedictKelley(Lubricant(roughness=(2e-6, 2e-6)))
    with pytest.raises(GearInputError, match="slip_velocity"):
        make_law("coulomb", slip_velocity=0.0)


def test_six_dof_with_a_law_on_rigid_bearings_is_the_single_dof_model():
    """Rigid bearings: the six-DOF pair's DTE, friction force and loss with the Xu-Kahraman
    law equal the single-DOF model's; on the preset's bearings the law changes the OLOA
    bearing force (it is not silently Coulomb)."""
    from gearjax.dynamics import pair_forces
    from gearjax.dynamics.six_dof import SixDOFModel, periodic_response_6dof

    model = DTEModel(build_stiffness(PF, "ideal"), friction=make_law("xu-kahraman"))
    op = Operating(rpm(4000.0), PF.input_torque, 1.2, 0.05)
    one = periodic_response(model, op, 64)
    rigid = periodic_response_6dof(SixDOFModel(model, PF.bearings(stiffness=math.inf)), op, 64)
    h = {k: np.asarray(v) for k, v in rigid.histories.items()}
    d1 = np.asarray(one.dte)
    assert np.max(np.abs(h["dte_m"] - d1)) < 1e-7 * np.ptp(d1)  # grids differ: 6e-9
    f1 = np.asarray(pair_forces(model, op, one.phase, one.dte, one.dte_rate)["friction"]).sum(-1)
    assert np.max(np.abs(h["friction_force_n"] - f1)) < 1e-7 * np.ptp(f1)
    loss, _ = mesh_power_loss(model, op, 64)
    # the six-DOF loss is the rectangle rule over the 64 samples, the single-DOF one Gauss
    # quadrature between the jumps: the ideal stiffness jumps, so they differ by ~1.5 %
    assert abs(float(np.mean(h["mesh_power_loss_w"])) / loss - 1) < 0.03
    soft = periodic_response_6dof(SixDOFModel(model, PF.bearings()), op, 64)
    coulomb = periodic_response_6dof(SixDOFModel(DTEModel(model.stiffness), PF.bearings()),
                                     Operating(rpm(4000.0), PF.input_torque, 1.2, 0.05), 64)
    a = np.asarray(soft.histories["pinion_bearing_oloa_n"])
    b = np.asarray(coulomb.histories["pinion_bearing_oloa_n"])
    assert np.ptp(b) > 5 * np.ptp(a)  # mu 1.2 against the law's ~0.015 x 1.2


def test_fit_recovers_a_law_scale_and_damping():
    """Traces of the Xu-Kahraman law at scale 1.3, zeta 0.06, 0.1 % noise: friction_scale and
    zeta come back within their standard errors (and within 2 %)."""
    from gearjax.fit import Trace, fit

    model = DTEModel(build_stiffness(PF, "ideal"), friction=make_law("xu-kahraman"))
    rng = np.random.default_rng(4)
    traces = []
    for rpm_value in (3000.0, 5000.0, 9000.0):
        op = Operating(rpm(rpm_value), PF.input_torque, 1.3, 0.06)
        r = periodic_response(model, op, 128)
        t = np.asarray(r.time)
        d = np.asarray(r.dte)
        noise = 0.001 * np.ptp(d)  # the law's mu ~ 0.015 moves the DTE little
        tt = np.concatenate([t, t + float(r.time[-1] + r.time[1])])
        traces.append(Trace(tt, np.tile(d, 2) + rng.normal(0, noise, 2 * d.size),
                            float(op.speed), PF.input_torque, name=f"{rpm_value:g} rpm"))
    res = fit(model, traces, ("friction_scale", "damping_ratio"), damping_ratio=0.04,
              samples_per_cycle=128)
    assert res.converged, res.reason
    assert res.fitted == ("friction_scale", "damping_ratio")
    for name, truth in (("friction_scale", 1.3), ("damping_ratio", 0.06)):
        assert abs(res.estimates[name] - truth) < max(3 * res.std_errors[name], 1e-9), name
        assert abs(res.estimates[name] / truth - 1) < 0.02, name
    d = res.as_dict()
    assert d["friction_law"] == "xu-kahraman" and "mu" not in d
    with pytest.raises(GearInputError, match="friction_scale"):
        fit(model, traces, ("mu",))
    with pytest.raises(GearInputError, match="Coulomb"):
        fit(DTEModel(build_stiffness(PF, "ideal")), traces, ("friction_scale",))


def test_cli_friction_laws(tmp_path, capsys):
    from gearjax.cli import main

    args = ["simulate", "--preset", "nasa-art", "--speed-rpm", "3000", "--stiffness", "ideal",
            "--samples-per-cycle", "128", "--contact", "linear", "--json"]
    assert main(args + ["--friction-law", "iso-tr-14179-2", "--friction-scale", "1.2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["contact"] == "linear" and out["friction_law"] == "iso-tr-14179-2"
    lub = PF.friction_lubricant()
    model = DTEModel(build_stiffness(PF, "ideal"), friction=make_law("iso-tr-14179-2", lub))
    op = Operating(rpm(3000.0), PF.input_torque, 1.2, 0.05)
    loss, eff = mesh_power_loss(model, op, 128)
    assert abs(out["mesh_power_loss_w"] / loss - 1) < 1e-12 and abs(out["efficiency"] - eff) < 1e-15
    mu_iso = abs(float(model.friction.signed(PAIR, PAIR.s_A[None], jnp.ones(1), op.speed,
                                             op.torque)[0])) * 1.2
    assert abs(out["friction_coefficient_max"] / mu_iso - 1) < 1e-12
    assert out["friction_coefficient_min"] == out["friction_coefficient_max"]

    table = tmp_path / "mu.csv"
    table.write_text("# a falling coefficient\nslide_to_roll,mu\n-3,0.08\n0,0.02\n3,0.08\n")
    assert main(args + ["--friction-law", "table", "--friction-table", str(table),
                        "--slip-velocity", "0.05 m/s"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["friction_law"].startswith("table, smooth reversal")
    # |mu_j tanh(v_s / v_0)|: below the table near the pitch point, up to its largest value
    assert 0 <= out["friction_coefficient_min"] < 0.02 < out["friction_coefficient_max"] <= 0.08

    # per-trace scales of the law from two simulated traces
    for sp, scale in (("3000", "1.2"), ("5000", "0.8")):
        assert main(args[:-1] + ["--speed-rpm", sp, "--friction-law", "xu-kahraman",
                                 "--friction-scale", scale, "--out",
                                 str(tmp_path / f"t{sp}.csv")]) == 0
    capsys.readouterr()
    assert main(["fit", "--preset", "nasa-art", "--trace", str(tmp_path / "t3000.csv"),
                 "--trace", str(tmp_path / "t5000.csv"), "--speed-rpm", "3000,5000",
                 "--stiffness", "ideal", "--friction-law", "xu-kahraman", "--fit",
                 "mu_per_trace,damping_ratio", "--samples-per-cycle", "128", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert np.allclose(got["mu_per_trace"], [1.2, 0.8], rtol=1e-4), got["mu_per_trace"]
    assert len(got["mu_per_trace_std"]) == 2 and got["fitted"] == ["mu_per_trace",
                                                                    "damping_ratio"]

    for extra, key in ((["--friction-law", "xu-kahraman", "--mu", "0.1"], "--mu"),
                       (["--friction-scale", "2"], "--friction-scale"),
                       (["--friction-law", "table"], "--friction-law"),
                       (["--friction-law", "nope"], "--friction-law = 'nope'"),
                       (["--friction-law", "table", "--friction-table", str(tmp_path / "x.csv")],
                        "--friction-table"),
                       (["--slip-velocity", "3 kg"], "--slip-velocity")):
        assert main(args + extra) == 2, extra
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) in (1, 2) and key in err[-1], (extra, err)
