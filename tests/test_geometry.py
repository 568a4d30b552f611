"""Geometry and mesh timing against hand-worked formulas and the paper's Table 1."""

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import NASA_ART, operating_angle, standard_design, write_pair
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import gearjax
from gearjax.errors import GeometryError
from gearjax.geometry import friction_sign, in_contact, pair_positions

IN = 0.0254
LBF = 4.4482216152605


@pytest.fixture(scope="module")
def nasa():
    return gearjax.load_preset("nasa-art").pair


def test_nasa_art_matches_paper(nasa):
    # Table 1 and docs/physics.md section 5: eps = 1.43, t_b/t_c = 0.433, t_p/t_c = 0.718
    assert float(nasa.contact_ratio) == pytest.approx(1.433, abs=5e-4)
    assert float(nasa.lpstc_phase) == pytest.approx(0.433, abs=5e-4)
    assert float(nasa.pitch_point_phase) == pytest.approx(0.718, abs=5e-4)
    # m_e = 2.56e-3 lbf s^2/in, W = 1412 lbf at 2000 lbf in
    assert float(nasa.effective_mass) / (LBF / IN) == pytest.approx(2.56e-3, rel=2e-3)
    assert float(nasa.transmitted_load(2000 * LBF * IN)) / LBF == pytest.approx(1412, rel=1e-3)


def test_nasa_art_hand_worked(nasa):
    # Hand-worked in inches from Table 1, independent of the package's formulas' code.
    phi = math.radians(25)
    rb1, rb2 = 3.125 / 2 * math.cos(phi), 3.875 / 2 * math.cos(phi)
    t1t2 = 3.5 * math.sin(phi)
    s_a = t1t2 - math.sqrt((4.117 / 2) ** 2 - rb2**2)
    s_d = math.sqrt((3.372 / 2) ** 2 - rb1**2)
    pb = math.pi / 8 * math.cos(phi)
    assert float(nasa.base_pitch) == pytest.approx(pb * IN, rel=1e-12)
    assert float(nasa.s_A) == pytest.approx(s_a * IN, rel=1e-12)
    assert float(nasa.s_D) == pytest.approx(s_d * IN, rel=1e-12)
    assert float(nasa.s_P) == pytest.approx(rb1 * math.tan(phi) * IN, rel=1e-12)
    assert float(nasa.line_of_action_length) == pytest.approx(t1t2 * IN, rel=1e-12)
    # the mesh period at 1000 rpm: 25 teeth per pinion turn
    omega = 1000 * 2 * math.pi / 60
    assert float(nasa.mesh_period(omega)) == pytest.approx(60 / (1000 * 25), rel=1e-12)
    assert float(nasa.mesh_frequency(omega)) == pytest.approx(25 * 1000 / 60, rel=1e-12)


def test_beta_is_tan_phi_at_pitch_point(nasa):
    assert float(nasa.beta(nasa.s_P)) == pytest.approx(math.tan(math.radians(25)), rel=1e-12)


def test_paper_mode_at_16118_rpm(nasa):
    # docs/physics.md: 4.56e6 lbf/in gives about 6716 Hz, i.e. mesh frequency = mode near 16118 rpm
    k = 4.56e6 * LBF / IN
    fn = math.sqrt(k / float(nasa.effective_mass)) / (2 * math.pi)
    assert fn == pytest.approx(6716, rel=2e-3)
    assert fn * 60 / 25 == pytest.approx(16118, rel=2e-3)


def test_contact_pattern_nasa(nasa):
    tau = jnp.linspace(0, 1, 1001, endpoint=False)
    contact = np.asarray(in_contact(nasa, tau))
    counts = contact.sum(-1)
    eps = float(nasa.contact_ratio)
    # two pairs before t_b/t_c = eps - 1, one after
    assert np.all(counts[np.asarray(tau) < eps - 1 - 1e-9] == 2)
    assert np.all(counts[np.asarray(tau) > eps - 1 + 1e-9] == 1)
    assert not contact[:, 2].any()
    sign = np.asarray(friction_sign(nasa, tau))[:, 0]
    assert np.all(sign[np.asarray(tau) < 0.7176] == 1)
    assert np.all(sign[np.asarray(tau) > 0.7177] == -1)
    s = np.asarray(pair_positions(nasa, tau))
    np.testing.assert_allclose(s[:, 1] - s[:, 0], float(nasa.base_pitch), rtol=1e-12)


def test_units_do_not_matter(tmp_path):
    inches = gearjax.load_pair(write_pair(tmp_path, NASA_ART, "in.toml")).pair
    si = {
        "mesh": {"module": 0.003175, "pressure_angle": math.radians(25), "center_distance": 0.0889},
        "pinion": {"teeth": 25, "outside_diameter": "85.6488 mm", "root_diameter": 2.811 * IN,
                   "face_width": "31.75 mm", "rim_diameter": "5.715 cm",
                   "inertia": f"{8.48e-3 * LBF * IN} kg*m**2"},
        "gear": {"teeth": 31, "outside_diameter": 4.117 * IN, "root_diameter": 3.561 * IN,
                 "face_width": 1.25 * IN, "rim_diameter": 3.005 * IN,
                 "inertia": 2.0e-2 * LBF * IN},
        "material": {"youngs_modulus": "206.8427 GPa", "poisson_ratio": 0.3},
    }
    metric = gearjax.load_pair(write_pair(tmp_path, si, "si.toml")).pair
    a, b = gearjax.geometry_summary(inches), gearjax.geometry_summary(metric)
    for key, value in a.items():
        if isinstance(value, float):
            assert b[key] == pytest.approx(value, rel=1e-6, abs=1e-12), key


def _independent(z1, z2, m, phi, x1, x2, a, ha=1.0):
    """Contact geometry from first principles for a shifted pair at centre distance a."""
    r1, r2 = m * z1 / 2, m * z2 / 2
    rb1, rb2 = r1 * math.cos(phi), r2 * math.cos(phi)
    ra1, ra2 = r1 + m * (ha + x1), r2 + m * (ha + x2)
    phiw = math.acos((rb1 + rb2) / a)
    t1t2 = a * math.sin(phiw)
    s_a = t1t2 - math.sqrt(ra2**2 - rb2**2)
    s_d = math.sqrt(ra1**2 - rb1**2)
    pb = 2 * math.pi * rb1 / z1
    return {"contact_ratio": (s_d - s_a) / pb, "pitch_point_phase": ((rb1 * math.tan(phiw) - s_a)
            / pb) % 1.0, "base_pitch_m": pb, "operating_pressure_angle_deg": math.degrees(phiw)}


@pytest.mark.parametrize(
    "z1, z2, m, phi, x1, x2, ha",
    [
        (17, 43, 2.0, 20.0, 0.3, 0.1, 1.0),  # shifted pair, eps < 2, a from the zero-backlash law
        (40, 80, 1.5, 14.5, 0.0, 0.0, 1.0),  # low pressure angle, eps > 1.8
        (60, 90, 1.0, 16.0, 0.0, 0.0, 1.35),  # high contact ratio, eps > 2
    ],
)
def test_against_independent_computation(tmp_path, z1, z2, m, phi, x1, x2, ha):
    phi_r = math.radians(phi)
    phiw = operating_angle(z1, z2, x1, x2, phi_r)
    a = m * (z1 + z2) / 2 * math.cos(phi_r) / math.cos(phiw)
    data = standard_design(z1, z2, m, phi, addendum=ha, dedendum=ha + 0.25, x1=x1, x2=x2,
                           a_mm=a)
    pair = gearjax.load_pair(write_pair(tmp_path, data)).pair
    got = gearjax.geometry_summary(pair)
    want = _independent(z1, z2, m * 1e-3, phi_r, x1, x2, a * 1e-3, ha)
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
    # zero-backlash centre distance: the teeth just fit
    assert abs(got["backlash_m"]) < 1e-9


def test_high_contact_ratio_has_three_pair_slots(tmp_path):
    data = standard_design(60, 90, 1.0, 16.0, addendum=1.35, dedendum=1.6)
    pair = gearjax.load_pair(write_pair(tmp_path, data)).pair
    eps = float(pair.contact_ratio)
    assert 2 < eps < 3
    tau = jnp.linspace(0, 1, 2001, endpoint=False)
    counts = np.asarray(in_contact(pair, tau)).sum(-1)
    assert set(np.unique(counts)) == {2, 3}
    # the mean number of pairs in contact equals the contact ratio
    assert counts.mean() == pytest.approx(eps, abs=2e-3)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    z1=st.integers(14, 80), ratio=st.floats(1.0, 4.0), m=st.floats(0.5, 10.0),
    phi=st.floats(14.5, 30.0), x1=st.floats(0.0, 0.5), ha=st.floats(0.8, 1.3),
)
def test_properties_of_valid_pairs(z1, ratio, m, phi, x1, ha):
    z2 = int(round(z1 * ratio))
    data = standard_design(z1, z2, m, phi, addendum=ha, dedendum=ha + 0.25, x1=x1, x2=-x1)
    from gearjax.gearfile import parse_pair

    try:
        pair = parse_pair(data).pair
    except GeometryError:
        assume(False)
        return
    s = gearjax.geometry_summary(pair)
    assert 0 <= s["s_A_m"] < s["s_P_m"] < s["s_D_m"] <= s["line_of_action_length_m"]
    assert 1 <= s["contact_ratio"] < 3
    assert 0 <= s["pitch_point_phase"] < 1 and 0 <= s["lpstc_phase"] < 1
    # the mean number of pairs in contact is the contact ratio, for any eps in [1, 3)
    tau = jnp.linspace(0, 1, 4000, endpoint=False)
    assert float(in_contact(pair, tau).sum(-1).mean()) == pytest.approx(s["contact_ratio"],
                                                                        abs=1e-3)
    assert s["effective_mass_kg"] > 0


def test_jit_vmap_grad(nasa):
    @jax.jit
    def eps_of_center_distance(a):
        return jax.tree_util.tree_map(lambda x: x, nasa).__class__(
            pinion=nasa.pinion, gear=nasa.gear, module=nasa.module,
            pressure_angle=nasa.pressure_angle, center_distance=a,
            youngs_modulus=nasa.youngs_modulus, poisson_ratio=nasa.poisson_ratio,
        ).contact_ratio

    a0 = nasa.center_distance
    grads = jax.vmap(jax.grad(eps_of_center_distance))(jnp.array([a0, a0 * 1.001]))
    h = 1e-7
    fd = (eps_of_center_distance(a0 + h) - eps_of_center_distance(a0 - h)) / (2 * h)
    assert float(grads[0]) == pytest.approx(float(fd), rel=1e-5)
    assert float(grads[0]) < 0  # pulling the gears apart shortens the path of contact


def test_json_cli_keys(capsys):
    from gearjax.cli import main

    assert main(["geometry", "--preset", "nasa-art", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("contact_ratio", "base_pitch_m", "lpstc_phase", "pitch_point_phase",
                "effective_mass_kg"):
        assert key in out
    assert out["contact_ratio"] == pytest.approx(1.433, abs=5e-4)


def test_concrete_geometry_in_numpy_traced_geometry_in_jax(nasa):
    """A made pair holds NumPy leaves, so its geometry runs in NumPy (no XLA program per
    operation); traced, the same code gives JAX arrays, equal to rounding, and gradients."""
    from gearjax.design import check_pair
    from gearjax.tooth import form_radius, tooth_shapes

    quantities = {
        "s_A": lambda p: p.s_A, "s_D": lambda p: p.s_D, "contact_ratio": lambda p: p.contact_ratio,
        "base_radius": lambda p: p.base_radii[0], "form_radius": lambda p: form_radius(
            tooth_shapes(p)[1]), "mesh_period": lambda p: p.mesh_period(300.0)}
    assert all(isinstance(leaf, np.ndarray) for leaf in jax.tree_util.tree_leaves(nasa))
    for name, f in quantities.items():
        concrete = f(nasa)
        assert not isinstance(concrete, jax.Array), name
        traced = jax.jit(f)(nasa)
        assert isinstance(traced, jax.Array), name
        assert float(traced) == pytest.approx(float(concrete), rel=4e-16, abs=0), name
    import logging

    with jax.log_compiles():  # the checks compile nothing
        records = []
        handler = logging.Handler()
        handler.emit = records.append
        logging.getLogger("jax").addHandler(handler)
        try:
            check_pair(nasa)
        finally:
            logging.getLogger("jax").removeHandler(handler)
    assert not [r for r in records if "Compiling" in r.getMessage()]
    import equinox as eqx

    grad = jax.grad(lambda m: eqx.tree_at(lambda p: p.module, nasa, m).s_D)(
        jnp.asarray(float(nasa.module)))
    assert np.isfinite(float(grad)) and float(grad) != 0
