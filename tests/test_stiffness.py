"""Mesh stiffness: compliance terms against independent integrals, LTCA, tables, ISO 6336."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax
from gearjax.errors import GearInputError
from gearjax.stiffness import (
    EqualSharing,
    LoadedContact,
    PairCurve,
    PotentialEnergy,
    compliance_terms,
    evaluate,
    iso6336_stiffness,
    load_pair_curve,
    load_static_analysis,
    mean_stiffness,
    scale_to_mean,
)
from gearjax.stiffness.ltca import TipRelief, corner_gap, solve_contact

LBF_PER_IN = 4.4482216152605 / 0.0254


@pytest.fixture(scope="module")
def pf():
    return gearjax.load_preset("nasa-art")


@pytest.fixture(scope="module")
def pair(pf):
    return pf.pair


@pytest.fixture(scope="module")
def ltca(pf):
    return LoadedContact(pf.pair, PotentialEnergy(pf.pair), pf.input_torque)


def test_hertz_closed_form(pair):
    terms = compliance_terms(pair, pair.s_P)
    e, nu, b = float(pair.youngs_modulus), 0.3, 1.25 * 0.0254
    assert float(terms["hertz"]) == pytest.approx(4 * (1 - nu**2) / (math.pi * e * b), rel=1e-12)


def test_analytical_mean_between_references(pair):
    # issue 3: between 0.8 x ISO 6336 c_gamma_alpha b and 1.2 x the paper's FE 4.56e6 lbf/in
    mean = float(mean_stiffness(PotentialEnergy(pair)))
    iso = iso6336_stiffness(pair)["c_gamma_alpha_n_per_m"]
    assert 0.8 * iso < mean < 1.2 * 4.56e6 * LBF_PER_IN
    assert iso == pytest.approx(5.85e8, rel=0.01)  # the reference value


def test_iso_worked_value():
    # z1 = z2 = 40, x = 0, alpha = 20 deg, h_fP = 1.25 m: q' = C1 + (C2 + C3)/40, C_B = 0.975
    data = {"mesh": {"module": "4 mm", "pressure_angle": "20 deg"},
            "pinion": {"teeth": 40, "outside_diameter": "168 mm", "root_diameter": "150 mm",
                       "face_width": "30 mm", "rim_diameter": "100 mm", "inertia": 0.01},
            "material": {"youngs_modulus": "206 GPa", "poisson_ratio": 0.3}}
    data["gear"] = data["pinion"]
    pair = gearjax.gearfile.parse_pair(data).pair
    iso = iso6336_stiffness(pair)
    q = 0.04723 + (0.15551 + 0.25791) / 40
    assert iso["q_prime_mm_um_per_n"] == pytest.approx(q, rel=1e-12)
    assert iso["c_b"] == pytest.approx(0.975, rel=1e-12)
    c_single = 0.8 * 0.975 / q
    assert iso["c_single_n_per_mm_um"] == pytest.approx(c_single, rel=1e-12)
    eps = float(pair.contact_ratio)
    assert iso["c_gamma_alpha_n_per_m"] == pytest.approx(
        c_single * (0.75 * eps + 0.25) * 30 * 1e6, rel=1e-12)


def test_equal_sharing_square_wave(pair):
    k = EqualSharing(pair, 8e8)
    tau = jnp.linspace(0, 1, 1000, endpoint=False)
    total = np.asarray(k.total_stiffness(tau))
    eps = float(pair.contact_ratio)
    np.testing.assert_allclose(np.unique(total.round(-3)), [8e8 / eps, 2 * 8e8 / eps], rtol=1e-6)
    assert float(mean_stiffness(k)) == pytest.approx(8e8, rel=1e-12)


def test_scale_to_mean(pair):
    scaled = scale_to_mean(PotentialEnergy(pair), 4.56e6 * LBF_PER_IN)
    assert float(mean_stiffness(scaled)) == pytest.approx(4.56e6 * LBF_PER_IN, rel=1e-12)


def test_solve_contact_parallel_springs_and_brute_force():
    rng = np.random.default_rng(0)
    k = jnp.asarray(rng.uniform(1e8, 5e8, (50, 3)))
    assert np.allclose(solve_contact(k, jnp.zeros((50, 3)), 5000.0), 5000.0 / k.sum(-1))
    gaps = jnp.asarray(rng.uniform(0, 2e-5, (50, 3)))
    delta = np.asarray(solve_contact(k, gaps, 5000.0))
    residual = (np.asarray(k) * np.maximum(delta[:, None] - np.asarray(gaps), 0)).sum(-1) - 5000
    assert np.abs(residual).max() < 1e-8


def test_ltca_loads_sum_and_continuity(pair, pf, ltca):
    tau = jnp.arange(2048) / 2048
    ste, loads = eqx.filter_jit(LoadedContact.solve)(ltca, tau)
    w = float(pair.transmitted_load(pf.input_torque))
    np.testing.assert_allclose(np.asarray(loads).sum(-1), w, rtol=1e-12)
    total = np.asarray(evaluate(ltca, tau)).sum(-1)
    jumps = np.abs(np.diff(np.append(total, total[0])))
    assert jumps.max() < 0.02 * total.mean()  # issue 3: no jump above 2 % of the mean
    # the entering pair (slot -1 near the end of the cycle, then slot 0) grows from zero load
    entering = np.concatenate([np.asarray(loads)[:, 0], np.asarray(loads)[:, 1]])
    start = np.argmax(entering > 0)
    assert start > 0 and entering[start] < 0.02 * w
    assert np.all(np.diff(entering[start:start + 100]) > 0)
    # k_j = N_j / eps_l, exactly the paper's definition
    np.testing.assert_allclose(np.asarray(evaluate(ltca, tau)),
                               np.asarray(loads) / np.asarray(ste)[:, None], rtol=1e-12)


def test_corner_gap_is_distance_to_flank(pair):
    """The corner gap against a brute-force minimum distance to the rigid pinion involute."""
    rb1, rb2 = (float(r) for r in pair.base_radii)
    a, phi = float(pair.center_distance), float(pair.operating_pressure_angle)
    s_a = float(pair.s_A)
    for delta in (1e-4, 5e-4, 1e-3):
        gap = float(corner_gap(delta, rb1, rb2, a, phi, s_a))
        # corner position: rotate A about the gear centre by delta / rb2 (counterclockwise)
        n = np.array([math.sin(phi), math.cos(phi)])
        d = np.array([-math.cos(phi), math.sin(phi)])
        pa = rb1 * n + s_a * d
        c = np.array([0.0, a])
        ang = delta / rb2
        rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        q = c + rot @ (pa - c)
        # pinion flank: the involute crossing the LOA at s_a - delta; sample it densely
        lam = np.linspace(0.0, 0.03, 400001)
        tangent_angle = math.atan2(n[1], n[0]) - (lam - (s_a - delta)) / rb1
        pts = (rb1 * np.stack([np.cos(tangent_angle), np.sin(tangent_angle)])
               + lam * np.stack([-np.sin(tangent_angle), np.cos(tangent_angle)]))
        dist = np.min(np.hypot(pts[0] - q[0], pts[1] - q[1]))
        assert gap > 0
        assert gap == pytest.approx(dist, rel=2e-3)  # normal distance vs nearest distance


def test_tip_relief_lowers_load_near_the_tip(pf):
    pair = pf.pair
    base = PotentialEnergy(pair)
    relief = (TipRelief(jnp.asarray(10e-6), jnp.asarray(pair.tip_radii[0] - 0.5e-3), 2),
              TipRelief(jnp.asarray(10e-6), jnp.asarray(pair.tip_radii[1] - 0.5e-3), 2))
    plain = LoadedContact(pair, base, pf.input_torque)
    relieved = LoadedContact(pair, base, pf.input_torque, relief=relief)
    tau = jnp.asarray([0.02, 0.4])  # near A (gear tip) and near D (pinion tip, pair 1)
    assert float(plain.pair_loads(tau)[0, 1]) > float(relieved.pair_loads(tau)[0, 1])
    assert float(plain.pair_loads(tau)[1, 2]) > float(relieved.pair_loads(tau)[1, 2])


@pytest.mark.parametrize("torque_factor", [0.05, 10.0])
def test_kink_search_does_not_depend_on_its_first_scan(pf, monkeypatch, torque_factor):
    """The load-onset kinks from a first scan of 1025 phases are those of 4097 (to round-off),
    each once in [0, 1): one at the cycle's start is 0, not also 1 - 1e-16."""
    from gearjax.stiffness import ltca as ltca_module

    pair = pf.pair
    relief = tuple(TipRelief(jnp.asarray(15e-6), jnp.asarray(pair.tip_radii[i] - 0.6e-3), 1)
                   for i in (0, 1))
    found = {}
    for scan in (4097, 1025):
        monkeypatch.setattr(ltca_module, "KINK_SCAN", scan)
        found[scan] = np.asarray(LoadedContact(pair, PotentialEnergy(pair),
                                               torque_factor * pf.input_torque, relief).kinks)
    assert found[1025].shape == found[4097].shape
    np.testing.assert_allclose(found[1025], found[4097], rtol=0, atol=1e-12)
    assert np.all((found[1025] >= 0) & (found[1025] < 1 - 1e-12))


def test_pair_curve_table_round_trip(tmp_path, pair):
    pe = PotentialEnergy(pair)
    u = np.linspace(0, float(pair.contact_ratio), 60)
    path = tmp_path / "k.csv"
    np.savetxt(path, np.column_stack([u, pe.curve(u)]), delimiter=",",
               header="cycle,stiffness_n_per_m", comments="")
    table = load_pair_curve(pair, path)
    tau = jnp.linspace(0, 1, 333, endpoint=False)
    np.testing.assert_allclose(evaluate(table, tau), evaluate(pe, tau), rtol=1e-6)


def test_static_analysis_table_round_trip(tmp_path, ltca):
    tau = np.arange(400) / 400
    ste, loads = (np.asarray(x) for x in ltca.solve(jnp.asarray(tau)))
    # write it as an FE code would: pair 0 enters at phase 0 (slot -1 is the next pair 0)
    cols = {"phase": tau, "ste_m": ste, "pair0_load_n": loads[:, 1], "pair1_load_n": loads[:, 2]}
    path = tmp_path / "fe.csv"
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",",
               header=",".join(cols), comments="")
    table = load_static_analysis(ltca.pair, path)
    want = np.asarray(evaluate(ltca, jnp.asarray(tau)))[:, 1:].sum(-1)
    got = np.asarray(evaluate(table, jnp.asarray(tau))).sum(-1)
    inside = (tau > 0.01) & (tau < 0.9)  # away from the early-contact part this table omits
    np.testing.assert_allclose(got[inside], want[inside], rtol=2e-3)


@pytest.mark.parametrize("content, words", [
    ("cycle,stiffness_n_per_m\n0,1e8\n0.5,nan\n1,1e8\n1.5,1e8\n", "finite number"),
    ("cycle,stiffness_n_per_m\n0,1e8\n0.5,-1e8\n1,1e8\n1.5,1e8\n", "negative"),
    ("cycle,stiffness_n_per_m\n0,1e8\n0.5,1e8\n0.5,1e8\n1.5,1e8\n", "does not increase"),
    ("cycle,k\n0,1e8\n0.5,1e8\n1,1e8\n1.5,1e8\n", "expected columns"),
    ("cycle,stiffness_n_per_m\n0,1e8\n0.5,1e8\n1,1e8\n1.4,1e8\n", "cover the engagement"),
    ("cycle,stiffness_n_per_m\n0,1e8\n0.5,abc\n1,1e8\n1.5,1e8\n", "not a number"),
    ("cycle,stiffness_n_per_m\n0,1e8\n", "at least 4 rows"),
])
def test_bad_pair_tables(tmp_path, pair, content, words):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(GearInputError, match=words):
        load_pair_curve(pair, path)


def test_ltca_output_reads_back_as_a_static_table(tmp_path, ltca):
    """``gearjax stiffness --model ltca --out`` (with the early-contact column) round trip."""
    from gearjax.cli import main

    path = tmp_path / "ltca.csv"
    assert main(["stiffness", "--preset", "nasa-art", "--model", "ltca", "--samples-per-cycle",
                 "1024", "--out", str(path)]) == 0
    table = load_static_analysis(ltca.pair, path)
    tau = jnp.asarray(np.arange(1000) / 1000)
    want = np.asarray(evaluate(ltca, tau)).sum(-1)
    got = np.asarray(evaluate(table, tau)).sum(-1)
    np.testing.assert_allclose(got, want, rtol=1e-3)  # spline of a kinked curve near kinks
    assert table.slots[0] == -1


def test_bad_static_table(tmp_path, pair):
    path = tmp_path / "bad.csv"
    path.write_text("phase,ste_m,pair0_load_n\n0,1e-5,10\n0.25,0,10\n0.5,1e-5,10\n0.75,1e-5,1\n")
    with pytest.raises(GearInputError, match="ste_m"):
        load_static_analysis(pair, path)
    path.write_text("phase,ste_m,pair0_load_n\n0,1e-5,10\n0.1,1e-5,10\n0.2,1e-5,10\n0.3,1e-5,1\n")
    with pytest.raises(GearInputError, match="one mesh cycle"):
        load_static_analysis(pair, path)


def test_stiffness_is_differentiable(pair):
    def mean_k(face):
        p = eqx.tree_at(lambda q: (q.pinion.face_width, q.gear.face_width), pair, (face, face))
        return mean_stiffness(PotentialEnergy(p))

    b = pair.pinion.face_width
    g = jax.grad(mean_k)(b)
    h = 1e-7
    fd = (mean_k(b + h) - mean_k(b - h)) / (2 * h)
    assert float(g) == pytest.approx(float(fd), rel=1e-5)
    assert float(g) > 0


def test_short_table_is_held_to_the_geometric_contact(tmp_path, pair):
    eps = float(pair.contact_ratio)
    path = tmp_path / "k.csv"
    path.write_text("cycle,stiffness_n_per_m\n0,3e8\n0.5,4e8\n1,4e8\n1.43,3e8\n")
    assert eps - 1.43 < 0.02
    table = load_pair_curve(pair, path)
    k = np.asarray(evaluate(table, jnp.asarray([eps - 1 - 1e-4])))  # pair 1 just before exit
    assert k[0, 1] == pytest.approx(3e8, rel=1e-9)
    assert table.jump_phases()[1] == pytest.approx(eps % 1)


def test_pair_curve_slots(pair):
    curve = PairCurve(pair, [0, 0.5, 1.0, float(pair.contact_ratio)], [1e8, 2e8, 2e8, 1e8])
    assert curve.slots == (0, 1)


@pytest.mark.parametrize("relieved", [False, True], ids=["plain", "parabolic relief"])
def test_tabulated_ltca_equals_the_contact_analysis(pf, relieved):
    """The Chebyshev table the factory hands on agrees with the contact analysis it was made
    from (an independent evaluation at 20001 phases, none of them table nodes)."""
    from gearjax.stiffness.factory import build_stiffness, class_name, model_name
    from gearjax.stiffness.tabulated import Tabulated, max_interpolation_error

    pair = pf.pair
    relief = None
    if relieved:
        relief = (TipRelief(jnp.asarray(10e-6), jnp.asarray(pair.tip_radii[0] - 0.5e-3), 2),
                  TipRelief(jnp.asarray(10e-6), jnp.asarray(pair.tip_radii[1] - 0.5e-3), 2))
    exact = LoadedContact(pair, PotentialEnergy(pair), pf.input_torque, relief=relief)
    table = Tabulated(exact)
    assert max_interpolation_error(table) < 1e-11
    assert table.jump_phases() == exact.jump_phases()
    # each declared jump is a piece end exactly (not an ulp beside it: a march resumes just
    # after a declared jump and must not evaluate the piece before it)
    breaks = np.asarray(table.breaks).tolist()
    assert all(j % 1.0 in breaks for j in exact.jump_phases()), (exact.jump_phases(), breaks)
    assert breaks[0] == 0.0 and breaks[-1] == 1.0 and np.all(np.diff(breaks) > 1e-12)
    assert float(mean_stiffness(table)) == pytest.approx(float(mean_stiffness(exact)), rel=1e-12)
    built = build_stiffness(pf, "ltca")
    assert isinstance(built, Tabulated) and model_name(built) == "ltca"
    assert class_name(build_stiffness(pf, "ltca", mean=8e8)) == "Scaled(Tabulated(LoadedContact))"
    assert isinstance(build_stiffness(pf, "ltca", tabulate=False), LoadedContact)


def test_smooth_pieces_keep_the_jumps_exactly():
    """A jump beside an equal part replaces it; near-equal jumps are one (the first); a jump
    an ulp from the cycle's end lies on it; nothing is rounded."""
    from gearjax.stiffness._model import smooth_pieces

    near_part, a, b = 0.0625 + 1e-13, 0.1 + 0.2, 0.3  # a = 0.30000000000000004
    breaks = smooth_pieces([0.7, b, near_part, a, 1.0 - 1e-16, 1.25], 16).tolist()
    assert near_part in breaks and 0.0625 not in breaks
    assert b in breaks and a not in breaks and 0.7 in breaks and 0.25 in breaks
    assert breaks[0] == 0.0 and breaks[-1] == 1.0 and len(breaks) == 17 + 2


def test_curve_interpolant_of_the_potential_energy_curve(pf):
    """The factory's LTCA runs on the potential-energy curve's Chebyshev interpolant: equal to
    the curve to 1e-14 at 20001 rolls (none of them nodes), and the tabulated LTCA built on
    it equals the exact contact analysis on the exact curve to 1e-11."""
    from gearjax.stiffness.factory import build_stiffness, unwrap
    from gearjax.stiffness.tabulated import CurveInterpolant

    pair = pf.pair
    exact_curve = PotentialEnergy(pair)
    table = CurveInterpolant(exact_curve)
    u = np.linspace(0.0, float(pair.contact_ratio), 20001)
    ref = exact_curve.curve(u)
    got = np.asarray(eqx.filter_jit(lambda m, x: m.curve(x))(table, jnp.asarray(u)))
    assert np.max(np.abs(got - ref)) < 1e-14 * np.max(ref)
    assert table.jump_phases() == exact_curve.jump_phases()
    built = build_stiffness(pf, "ltca")
    assert isinstance(unwrap(built).base, CurveInterpolant)
    exact = build_stiffness(pf, "ltca", tabulate=False)
    assert isinstance(exact.base, PotentialEnergy)
    tau = np.linspace(0.0, 1.0, 2001)
    a, b = evaluate(built, jnp.asarray(tau)), evaluate(exact, jnp.asarray(tau))
    assert float(jnp.max(jnp.abs(a - b))) < 1e-11 * float(jnp.max(b))
    assert unwrap(built).jump_phases() == pytest.approx(exact.jump_phases(), abs=1e-12)

