"""The generated tooth (rack-cut trochoidal fillet) and the tooth compliance terms, against
closed forms of the generating process and a brute-force cut of the tooth by the rack."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import gearjax
from gearjax.design import make_pair
from gearjax.errors import GearInputError, GeometryError
from gearjax.stiffness import PotentialEnergy, compliance_terms, mean_stiffness
from gearjax.stiffness.energy import (
    beam_compliances,
    fillet_compliance,
    tooth_fit_report,
    tooth_model_warnings,
)
from gearjax.tooth import fillet_point, fillet_range, form_radius, root_angle, tooth_shapes


def _iso_pair(width=0.02, **changes):
    """A module-3, 20 deg, 20/40 pair cut by the ISO 53 profile A rack (not in the repository's
    files)."""
    m = 0.003
    gear = lambda z: {"teeth": z, "outside_diameter": m * (z + 2), "face_width": width,  # noqa: E731
                      "rim_diameter": m * z * 0.6, "inertia": 1e-3, "profile_shift": 0.0}
    data = dict(pinion=gear(20), gear=gear(40), module=m, pressure_angle=math.radians(20),
                youngs_modulus=2.06e11, poisson_ratio=0.3)
    data.update(changes)
    return make_pair(**data)


@pytest.fixture(scope="module", params=["nasa-art", "iso-20-40"])
def pair(request):
    return gearjax.load_preset("nasa-art").pair if request.param == "nasa-art" else _iso_pair()


def _rack(tooth):
    """The generating data in plain floats, from the module docstring's formulas."""
    m, a = float(tooth.module), float(tooth.pressure_angle)
    r, rf, rho = float(tooth.pitch_radius), float(tooth.root_radius), float(tooth.cutter_tip_radius)
    shift = float(tooth.shift)
    h = r + shift - rf
    xc = math.pi * m / 4 + (h - rho) * math.tan(a) + rho / math.cos(a)
    return dict(m=m, a=a, r=r, rf=rf, rho=rho, h=h, xc=xc, yc=rf + rho, shift=shift)


def _centre_in_gear_frame(g, phi):
    """Centre of the rack's tip round, seen from the gear, after a gear rotation ``phi``."""
    cx, cy = g["xc"] - g["r"] * phi, g["yc"]
    return cx * np.cos(phi) + cy * np.sin(phi), -cx * np.sin(phi) + cy * np.cos(phi)


def _cut_half_thickness(g, y, phis):
    """Brute force: the tooth's half thickness at height ``y`` is the nearest x at which any
    position of the rack's tip round crosses the line at ``y``."""
    def edge(phi):
        cx, cy = _centre_in_gear_frame(g, phi)
        gap = g["rho"] ** 2 - (y - cy) ** 2
        return np.where(gap > 0, cx - np.sqrt(np.maximum(gap, 0)), np.inf)

    values = edge(phis)
    k = int(np.argmin(values))
    lo, hi = phis[max(k - 1, 0)], phis[min(k + 1, len(phis) - 1)]
    return minimize_scalar(lambda p: float(edge(p)), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-13}).fun


@pytest.mark.parametrize("which", [0, 1])
def test_fillet_slope_is_the_derivative_of_the_point(pair, which):
    """The hand-differentiated slope equals forward-mode differentiation of the point, in
    NumPy (concrete data) and traced, over the whole fillet."""
    from gearjax.tooth import fillet_slope

    tooth = tooth_shapes(pair)[which]
    phi = np.linspace(*(float(p) for p in fillet_range(tooth)), 33)
    _, (jx, jy) = jax.jvp(lambda q: fillet_point(tooth, q), (jnp.asarray(phi),),
                          (jnp.ones(phi.size),))
    sx, sy = fillet_slope(tooth, phi)
    assert isinstance(sx, np.ndarray)
    scale = float(np.max(np.hypot(jx, jy)))
    np.testing.assert_allclose(sx, jx, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(sy, jy, rtol=0, atol=1e-13 * scale)
    tx, ty = jax.jit(lambda q: fillet_slope(tooth, q))(jnp.asarray(phi))
    np.testing.assert_allclose(tx, jx, rtol=0, atol=1e-13 * scale)


def test_potential_energy_curve_in_numpy_equals_the_traced_one(pair):
    model = PotentialEnergy(pair)
    u = np.linspace(0.0, float(pair.contact_ratio), 101)
    k = model.curve(u)
    assert isinstance(k, np.ndarray)
    traced = jax.jit(lambda m, x: m.curve(x))(model, jnp.asarray(u))
    np.testing.assert_allclose(k, traced, rtol=1e-14)


@pytest.mark.parametrize("which", [0, 1])
def test_root_point_and_radius_closed_forms(pair, which):
    tooth = tooth_shapes(pair)[which]
    g = _rack(tooth)
    theta = g["xc"] / g["r"]
    assert float(root_angle(tooth)) == pytest.approx(theta, rel=1e-13)
    phi_root, _ = fillet_range(tooth)
    x, y = fillet_point(tooth, phi_root)
    assert float(x) == pytest.approx(g["rf"] * math.sin(theta), rel=1e-12)
    assert float(y) == pytest.approx(g["rf"] * math.cos(theta), rel=1e-12)
    # curvature at the lowest point: rho + a^2 / (r + a), a = r - y_c (module docstring)
    a = g["r"] - g["yc"]
    d1 = jax.jacfwd(lambda p: jnp.stack(fillet_point(tooth, p)))(phi_root)
    d2 = jax.jacfwd(jax.jacfwd(lambda p: jnp.stack(fillet_point(tooth, p))))(phi_root)
    curvature = abs(d1[0] * d2[1] - d1[1] * d2[0]) / (d1[0] ** 2 + d1[1] ** 2) ** 1.5
    assert 1 / float(curvature) == pytest.approx(g["rho"] + a**2 / (g["r"] + a), rel=1e-9)


@pytest.mark.parametrize("which", [0, 1])
def test_root_thickness_against_a_brute_force_cut(pair, which):
    """S_f = 2 r_f theta_f: by brute force, the angle on the root circle that the rack's tip
    round comes closest to (touches) over all rack positions."""
    tooth = tooth_shapes(pair)[which]
    g = _rack(tooth)
    phis = np.linspace(0.0, 2 * g["xc"] / g["r"], 40001)

    def clearance(theta):
        px, py = g["rf"] * math.sin(theta), g["rf"] * math.cos(theta)
        dist = lambda p: math.hypot(px - _centre_in_gear_frame(g, p)[0],  # noqa: E731
                                    py - _centre_in_gear_frame(g, p)[1])
        cx, cy = _centre_in_gear_frame(g, phis)
        k = int(np.argmin(np.hypot(px - cx, py - cy)))
        return minimize_scalar(dist, bounds=(phis[max(k - 1, 0)], phis[min(k + 1, len(phis) - 1)]),
                               method="bounded", options={"xatol": 1e-14}).fun - g["rho"]

    guess = g["xc"] / g["r"]
    best = minimize_scalar(clearance, bounds=(0.5 * guess, 1.5 * guess), method="bounded",
                           options={"xatol": 1e-12})
    assert abs(best.fun) < 1e-13  # it touches the root circle there
    report = tooth_fit_report(pair)
    label = ("pinion", "gear")[which]
    assert report[f"{label}_root_thickness_m"] == pytest.approx(2 * g["rf"] * best.x, rel=1e-6)


@pytest.mark.parametrize("which", [0, 1])
def test_fillet_is_the_envelope_and_meets_the_involute(pair, which):
    tooth = tooth_shapes(pair)[which]
    g = _rack(tooth)
    phi_root, phi_form = (float(p) for p in fillet_range(tooth))
    phis = np.linspace(phi_root - 0.2, phi_form + 0.2, 4001)
    for phi in np.linspace(phi_root, phi_form, 7):
        x, y = (float(v) for v in fillet_point(tooth, phi))
        assert x == pytest.approx(_cut_half_thickness(g, y, phis), abs=1e-10)
    # the form point lies on the involute, at the closed-form form radius
    x, y = (float(v) for v in fillet_point(tooth, phi_form))
    depth = g["h"] - g["shift"] - g["rho"] * (1 - math.sin(g["a"]))
    roll = g["r"] * math.sin(g["a"]) - depth / math.sin(g["a"])
    rb = float(tooth.base_radius)
    assert math.hypot(x, y) == pytest.approx(math.hypot(rb, roll), rel=1e-12)
    assert float(form_radius(tooth)) == pytest.approx(math.hypot(rb, roll), rel=1e-12)
    a2 = float(tooth.half_angle_base)
    alpha = a2 - roll / rb
    assert x == pytest.approx(rb * (math.sin(alpha) + (a2 - alpha) * math.cos(alpha)), rel=1e-10)


def _independent_beam(tooth, lam, e_bend, g_shear):
    """Bending, shear, axial compliances: the involute part in its angle, the fillet in y with
    the brute-force cut profile (substitution y = y_root + (y_form - y_root) t^2, Gauss)."""
    g = _rack(tooth)
    rb, a2, b = float(tooth.base_radius), float(tooth.half_angle_base), float(tooth.face_width)
    a_c = a2 - lam / rb
    hx = lambda a: rb * (np.sin(a) + (a2 - a) * np.cos(a))  # noqa: E731
    hy = lambda a: rb * (np.cos(a) - (a2 - a) * np.sin(a))  # noqa: E731
    xc, yc = hx(a_c), hy(a_c)

    def terms(y, h, w):
        arm = xc * math.sin(a_c) + (yc - y) * math.cos(a_c)
        return (np.sum(arm**2 / (e_bend * (2 * h) ** 3 * b / 12) * w),
                np.sum(1.2 * math.cos(a_c) ** 2 / (g_shear * 2 * h * b) * w),
                np.sum(math.sin(a_c) ** 2 / (e_bend * 2 * h * b) * w))

    depth = g["h"] - g["shift"] - g["rho"] * (1 - math.sin(g["a"]))
    a_form = a2 - (g["r"] * math.sin(g["a"]) - depth / math.sin(g["a"])) / rb
    t, w = np.polynomial.legendre.leggauss(200)
    alpha = 0.5 * (a_form - a_c) * t + 0.5 * (a_form + a_c)
    inv = terms(hy(alpha), hx(alpha), 0.5 * (a_form - a_c) * w * rb * (a2 - alpha) * np.cos(alpha))
    y_root = g["rf"] * math.cos(g["xc"] / g["r"])
    y_form = hy(a_form)
    u = 0.5 * (t + 1)
    y = y_root + (y_form - y_root) * u**2
    phis = np.linspace(g["xc"] / g["r"] - 0.1, g["xc"] / g["r"] + 0.6, 8001)
    h = np.array([_cut_half_thickness(g, yy, phis) for yy in y])
    fil = terms(y, h, 0.5 * w * (y_form - y_root) * 2 * u)
    return [i + f for i, f in zip(inv, fil, strict=True)]


@pytest.mark.parametrize("which", [0, 1])
def test_beam_terms_against_an_independent_integral(pair, which):
    tooth = tooth_shapes(pair)[which]
    e, nu = float(pair.youngs_modulus), float(pair.poisson_ratio)
    e_star = e / (1 - nu**2) if pair.tooth_elasticity == "plane-strain" else e
    length = float(pair.line_of_action_length)
    for where in (0.02, 0.5, 0.98):
        s = float(pair.s_A) + where * (float(pair.s_D) - float(pair.s_A))
        lam = s if which == 0 else length - s
        got = beam_compliances(tooth, jnp.asarray(lam), e, nu, elastic_modulus=e_star)
        want = _independent_beam(tooth, lam, e_star, e / (2 * (1 + nu)))
        for name, gv, wv in zip(("bending", "shear", "axial"), got, want, strict=True):
            assert float(gv) == pytest.approx(wv, rel=2e-6), name
        terms = compliance_terms(pair, jnp.asarray(s))
        label = ("pinion", "gear")[which]
        assert float(terms[f"{label}_bending"]) == pytest.approx(float(got[0]), rel=1e-12)


def test_sainsot_term_by_hand(pair):
    """Sainsot et al. (2004), evaluated by hand on the generated root at the pitch point."""
    tooth = tooth_shapes(pair)[0]
    g = _rack(tooth)
    rb, a2 = float(tooth.base_radius), float(tooth.half_angle_base)
    a_c = a2 - float(pair.s_P) / rb
    xc = rb * (math.sin(a_c) + (a2 - a_c) * math.cos(a_c))
    yc = rb * (math.cos(a_c) - (a2 - a_c) * math.sin(a_c))
    theta = g["xc"] / g["r"]
    uf = yc + xc * math.tan(a_c) - g["rf"] * math.cos(theta)
    sf = 2 * g["rf"] * theta
    hf = g["rf"] / float(tooth.rim_radius)
    coef = {"L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
            "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
            "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
            "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904)}
    x = {k: A / theta**2 + B * hf**2 + C * hf / theta + D / theta + E * hf + F
         for k, (A, B, C, D, E, F) in coef.items()}
    e, nu = float(pair.youngs_modulus), float(pair.poisson_ratio)
    e_star = e / (1 - nu**2) if pair.tooth_elasticity == "plane-strain" else e
    b = float(tooth.face_width)
    want = math.cos(a_c) ** 2 / (e_star * b) * (x["L"] * (uf / sf) ** 2 + x["M"] * uf / sf
                                                + x["P"] * (1 + x["Q"] * math.tan(a_c) ** 2))
    assert float(fillet_compliance(tooth, pair.s_P, e_star)) == pytest.approx(want, rel=1e-12)
    assert float(compliance_terms(pair, pair.s_P)["pinion_fillet"]) == pytest.approx(
        want, rel=1e-12)


def test_elasticity_choice_and_its_effect():
    wide = _iso_pair()  # b = 20 mm = 6.7 m: plane strain under auto
    assert wide.tooth_elasticity == "plane-strain"
    assert _iso_pair(width=0.012).tooth_elasticity == "plane-stress"  # 4 m < 5 m
    stress = _iso_pair(tooth_elasticity="plane-stress")
    t_strain, t_stress = compliance_terms(wide, wide.s_P), compliance_terms(stress, stress.s_P)
    nu = 0.3
    for key in ("pinion_bending", "pinion_axial", "gear_fillet"):
        assert float(t_strain[key]) == pytest.approx((1 - nu**2) * float(t_stress[key]), rel=1e-12)
    for key in ("pinion_shear", "hertz"):
        assert float(t_strain[key]) == pytest.approx(float(t_stress[key]), rel=1e-12)
    with pytest.raises(GearInputError, match="tooth_elasticity"):
        _iso_pair(tooth_elasticity="plain-strain")


def test_cutter_data_validation():
    m = 0.003
    with pytest.raises(GearInputError, match="pinion.cutter_tip_radius"):
        _iso_pair(pinion={"teeth": 20, "outside_diameter": 0.066, "face_width": 0.02,
                          "rim_diameter": 0.036, "inertia": 1e-3, "cutter_tip_radius": 0.6 * m})
    with pytest.raises(GearInputError, match="pinion.cutter_addendum"):
        _iso_pair(pinion={"teeth": 20, "outside_diameter": 0.066, "face_width": 0.02,
                          "rim_diameter": 0.036, "inertia": 1e-3, "root_diameter": 0.0525,
                          "cutter_addendum": 1.0 * m})
    # a deep cutter raises the form circle above the start of contact: refused, named
    with pytest.raises(GeometryError, match="form circle"):
        _iso_pair(pinion={"teeth": 20, "outside_diameter": 0.066, "face_width": 0.02,
                          "rim_diameter": 0.036, "inertia": 1e-3, "cutter_addendum": 1.25 * m,
                          "cutter_tip_radius": 0.38 * m},
                  gear={"teeth": 40, "outside_diameter": 0.1272, "face_width": 0.02,
                        "rim_diameter": 0.072, "inertia": 1e-3})
    default = _iso_pair()
    assert float(default.pinion.root_diameter) == pytest.approx(m * (20 - 2.5), rel=1e-12)
    assert float(default.pinion.cutter_tip_radius) == pytest.approx(0.38 * m, rel=1e-12)


def test_fit_range_warnings_and_mean_stiffness():
    nasa = gearjax.load_preset("nasa-art").pair
    lines = tooth_model_warnings(nasa)
    assert any("h_f = 1.249" in line for line in lines)  # thin rims: below Sainsot's 1.4
    mean = float(mean_stiffness(PotentialEnergy(nasa)))
    # the generated root is thicker than the involute extended to the root: stiffer than the
    # 6.45e8 N/m of the involute-only tooth, below the paper's FE 7.99e8 N/m
    assert 7.0e8 < mean < 7.99e8


def test_cli_reports_the_tooth_model(capsys):
    import json

    from gearjax.cli import main

    assert main(["geometry", "--preset", "nasa-art", "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["tooth_elasticity"] == "plane-strain"
    assert out["pinion_sainsot_h_f_in_range"] is False
    assert out["pinion_form_diameter_m"] < out["pinion_root_thickness_m"] * 1e3  # both there
    assert "Sainsot" in captured.err and "h_f = 1.249" in captured.err
    assert main(["geometry", "--preset", "nasa-art", "--json",
                 "--tooth-elasticity", "plane-stress"]) == 0
    assert json.loads(capsys.readouterr().out)["tooth_elasticity"] == "plane-stress"
    with pytest.raises(SystemExit) as exit_:
        main(["geometry", "--preset", "nasa-art", "--tooth-elasticity", "plain"])
    assert exit_.value.code == 2 and "--tooth-elasticity" in capsys.readouterr().err
