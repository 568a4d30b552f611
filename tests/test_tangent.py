"""The LTCA's tangent stiffness: dW/d delta at the loaded state, with the gaps as errors."""

import equinox as eqx
import numpy as np
import pytest

import gearjax
from gearjax.dynamics import DTEModel, Operating, periodic_response, rpm
from gearjax.errors import GearInputError
from gearjax.stiffness import evaluate, mean_stiffness
from gearjax.stiffness.factory import build_stiffness

LBF, IN = 4.4482216152605, 0.0254
TORQUE = 2000 * LBF * IN


@pytest.fixture(scope="module")
def pf():
    return gearjax.load_preset("nasa-art")


@pytest.fixture(scope="module")
def forms(pf):
    return {f: build_stiffness(pf, "ltca", form=f) for f in ("secant", "tangent")}


def test_tangent_is_the_derivative_of_the_load(pf, forms):
    """Total tangent stiffness = dW / d delta of the contact analysis, by central differences
    in the torque, away from the phases where a pair starts or stops carrying load."""
    tangent = forms["tangent"].source
    tau = np.linspace(0.0, 1.0, 401, endpoint=False)
    kinks = np.array(tangent.jump_phases())
    far = np.min(np.abs(((tau[:, None] - kinks) + 0.5) % 1 - 0.5), -1) > 2e-3
    h = 1e-4
    solve = eqx.filter_jit(lambda m, t: m.solve(t)[0])  # one compile for both torques
    lo = solve(build_stiffness(pf, "ltca", torque=TORQUE * (1 - h), tabulate=False), tau)
    hi = solve(build_stiffness(pf, "ltca", torque=TORQUE * (1 + h), tabulate=False), tau)
    w = float(pf.pair.transmitted_load(TORQUE))
    fd = 2 * h * w / (np.asarray(hi) - np.asarray(lo))
    total = np.asarray(evaluate(forms["tangent"], tau)).sum(-1)
    np.testing.assert_allclose(total[far], fd[far], rtol=1e-7)
    # the same loads at the static deflection: k_j (delta - g_j) = N_j
    delta, loads = (np.asarray(x) for x in eqx.filter_jit(type(tangent).solve)(tangent, tau))
    k = np.asarray(evaluate(tangent, tau))
    g = np.asarray(evaluate(tangent, tau, True))
    np.testing.assert_allclose(k * (delta[:, None] - g), loads, rtol=0, atol=1e-9 * w)
    # tangent >= secant everywhere, equal where no pair sits behind a gap
    secant = np.asarray(evaluate(forms["secant"], tau)).sum(-1)
    assert np.all(total >= secant * (1 - 1e-12))
    assert float(mean_stiffness(forms["tangent"])) > float(mean_stiffness(forms["secant"]))


def test_quasi_static_dte_is_the_static_transmission_error(forms):
    """At a crawl the dynamic TE of either form is the LTCA's loaded STE."""
    tangent = forms["tangent"]
    for form, stiffness in forms.items():
        model = DTEModel(stiffness)
        res = periodic_response(model, Operating(rpm(20.0), TORQUE, 0.0, 0.05), 128)
        ste = np.asarray(eqx.filter_jit(type(tangent.source).static_transmission_error)(
            tangent.source, np.asarray(res.phase)))
        np.testing.assert_allclose(np.asarray(res.dte), ste, rtol=2e-3, err_msg=form)


def test_tangent_needs_the_ltca(pf):
    with pytest.raises(GearInputError, match="--stiffness-form"):
        build_stiffness(pf, "analytical", form="tangent")
    with pytest.raises(GearInputError, match="--stiffness-form"):
        build_stiffness(pf, "ltca", form="chord")


def test_cli_stiffness_form(capsys):
    import json

    from gearjax.cli import main

    means = {}
    for form in ("secant", "tangent"):
        assert main(["stiffness", "--preset", "nasa-art", "--model", "ltca",
                     "--stiffness-form", form, "--samples-per-cycle", "256", "--json"]) == 0
        means[form] = json.loads(capsys.readouterr().out)["mean_stiffness_n_per_m"]
    assert means["tangent"] == pytest.approx(1.0291 * means["secant"], rel=2e-3)
    assert main(["stiffness", "--preset", "nasa-art", "--model", "analytical",
                 "--stiffness-form", "tangent"]) == 2
    assert "--stiffness-form" in capsys.readouterr().err
