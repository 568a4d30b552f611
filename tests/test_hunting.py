"""Pitch errors and runout: the steady state over the hunting period against long marching,
and the spectral lines they must (and must not) put into the DTE."""

import math

import numpy as np
import pytest
from helpers import two_dof_reference_with_errors

import gearjax
from gearjax.dynamics import DTEModel, Operating, rpm
from gearjax.dynamics.hunting import (
    hunting_period,
    hunting_response,
    make_tooth_errors,
    pair_errors,
    runout_error,
    spectrum,
)
from gearjax.errors import GearInputError
from gearjax.geometry import make_pair
from gearjax.stiffness import PairCurve, PotentialEnergy

TORQUE = 2000 * 4.4482216152605 * 0.0254


def _pair_20_40():
    m = 0.003
    gear = lambda z: {"teeth": z, "outside_diameter": m * (z + 2), "face_width": 0.02,  # noqa: E731
                      "rim_diameter": m * z * 0.6, "inertia": 2e-4 * (z / 20) ** 4,
                      "profile_shift": 0.0}
    return make_pair(pinion=gear(20), gear=gear(40), module=m, pressure_angle=math.radians(20),
                     youngs_modulus=2.06e11, poisson_ratio=0.3)


def _errors(pair, rng, pinion=True, gear=True):
    def pitch(z):
        f = rng.normal(0.0, 2e-6, z)
        return f - f.mean()

    return make_tooth_errors(
        pair, pinion_pitch=pitch(pair.pinion.teeth) if pinion else None,
        gear_pitch=pitch(pair.gear.teeth) if gear else None,
        pinion_runout=8e-6 if pinion else 0.0, pinion_runout_phase=0.7,
        gear_runout=5e-6 if gear else 0.0, gear_runout_phase=-1.2)


def test_hunting_steady_state_against_long_marching():
    pair = _pair_20_40()
    assert hunting_period(pair) == 40  # 20 * 40 / gcd 20
    u = np.linspace(0, float(pair.contact_ratio), 41)
    curve = (u, np.asarray(PotentialEnergy(pair).curve(u)))
    model = DTEModel(PairCurve(pair, *curve))
    fn = float(model.natural_frequency()) / (2 * math.pi)
    speed = 0.7 * fn * 60 / pair.pinion.teeth  # mesh at 0.7 of the mode (rpm)
    torque, mu, zeta, m = 150.0, 0.08, 0.08, 32
    errors = _errors(pair, np.random.default_rng(3))
    res = hunting_response(model, Operating(rpm(speed), torque, mu, zeta), errors, m)
    n = res.cycles
    tc = float(pair.mesh_period(rpm(speed)))

    def common(t):
        c = t / tc
        e, de = (float(x) for x in (runout_error(pair, errors, c),
                                    (runout_error(pair, errors, c + 1e-6)
                                     - runout_error(pair, errors, c - 1e-6)) / 2e-6 / tc))
        return e, de

    pitch = np.asarray(pair_errors(pair, errors, np.arange(-3, 3 * n)))
    ref = two_dof_reference_with_errors(
        pair, curve, float(rpm(speed)), torque, mu, zeta, cycles=2 * n, samples=m,
        pair_error=lambda k: pitch[k + 3], common_error=common)
    got = np.asarray(res.dte).reshape(n, m)
    ptp = np.ptp(ref[n:])
    assert ptp > 2 * np.ptp(got[0])  # the errors matter: cycle-to-cycle variation
    np.testing.assert_allclose(got, ref[n:], rtol=0, atol=1e-6 * ptp)


@pytest.mark.parametrize("which", ["pinion", "gear"])
def test_runout_and_pitch_errors_give_exactly_their_shaft_orders(which):
    pair = gearjax.load_preset("nasa-art").pair
    model = DTEModel(PotentialEnergy(pair))
    errors = _errors(pair, np.random.default_rng(1), pinion=which == "pinion",
                     gear=which == "gear")
    res = hunting_response(model, Operating(rpm(4000.0), TORQUE, 0.1, 0.05), errors, 32)
    orders, amp = spectrum(res)
    n = res.cycles
    z = pair.pinion.teeth if which == "pinion" else pair.gear.teeth
    k = np.arange(amp.size)
    shaft = k % (n // z) == 0  # multiples of 1 / z: that gear's shaft orders
    assert amp[~shaft].max() < 1e-12 * amp.max()
    assert amp[n // z] > 1e-7  # the first shaft order is there (m)
    # runout alone: only the mesh orders and their first sidebands n +- 1/z
    only = make_tooth_errors(pair, **{f"{which}_runout": 8e-6})
    _, amp1 = spectrum(hunting_response(model, Operating(rpm(4000.0), TORQUE, 0.1, 0.05),
                                        only, 32))
    side = np.isin(k % n, (0, n // z, n - n // z))
    assert amp1[~side].max() < 1e-12 * amp1.max()
    # the sidebands of order 1 are there (the mesh stiffness modulates the runout)
    assert min(amp1[n + n // z], amp1[n - n // z]) > 1e-8 * amp1.max()


def test_pitch_errors_must_close_the_circle():
    pair = gearjax.load_preset("nasa-art").pair
    f = np.full(25, 1e-6)
    with pytest.raises(GearInputError, match="pinion.pitch_errors.*sum to zero"):
        make_tooth_errors(pair, pinion_pitch=f)
    with pytest.raises(GearInputError, match="gear.pitch_errors.*one pitch deviation per tooth"):
        make_tooth_errors(pair, gear_pitch=np.zeros(30))
    with pytest.raises(GearInputError, match="pinion.runout"):
        make_tooth_errors(pair, pinion_runout=-1e-6)
    # deviations that sum to zero leave every tooth back in place after a revolution
    g = np.random.default_rng(0).normal(0, 1e-6, 25)
    e = make_tooth_errors(pair, pinion_pitch=g - g.mean())
    pe = np.asarray(pair_errors(pair, e, np.arange(60)))
    np.testing.assert_allclose(pe[:35] - pe[25:], 0.0, atol=1e-18)


def test_gear_file_errors_and_the_cli(tmp_path, capsys):
    """pitch_errors as a list and as a CSV, runout with its phase: simulate solves the hunting
    period and reports it; a sweep refuses them; bad deviations name the key."""
    import json

    from helpers import NASA_ART, write_pair

    from gearjax.cli import main

    rng = np.random.default_rng(4)
    f = rng.normal(0, 1.0, 25)
    f -= f.mean()
    g = rng.normal(0, 1.0, 31)
    g -= g.mean()
    (tmp_path / "gear_pitch.csv").write_text(
        "pitch_error_m\n" + "\n".join(f"{x * 1e-6:.12e}" for x in g) + "\n")
    data = {**NASA_ART, "pinion": {**NASA_ART["pinion"], "tooth_thickness": "0.196 in",
                                   "pitch_errors": [f"{x:.12f} um" for x in f],
                                   "runout": "5 um", "runout_phase": "30 deg"},
            "gear": {**NASA_ART["gear"], "tooth_thickness": "0.196 in",
                     "pitch_errors": "gear_pitch.csv"}}
    path = write_pair(tmp_path, data)
    pf = gearjax.load_pair(path)
    errors = pf.tooth_errors()
    np.testing.assert_allclose(np.asarray(errors.gear_pitch), g * 1e-6, rtol=1e-10)
    assert float(errors.pinion_runout_phase) == pytest.approx(math.radians(30))
    out = tmp_path / "h.csv"
    assert main(["simulate", "--pair", str(path), "--speed-rpm", "3000", "--mu", "0.1",
                 "--stiffness", "analytical", "--contact", "linear", "--samples-per-cycle",
                 "16", "--torque", "2000 lbf*in", "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["hunting_period_cycles"] == 775
    assert summary["solution"] == "periodic over the hunting period"
    lines = {round(x["pinion_order"], 6) for x in summary["spectrum_lines"]}
    assert 1.0 in lines  # the pinion's first shaft order
    assert len(out.read_text().splitlines()) == 775 * 16 + 1
    assert main(["sweep", "--pair", str(path), "--speed-rpm", "1000:2000:500",
                 "--out", str(tmp_path / "sw")]) == 2
    assert "tooth errors" in capsys.readouterr().err
    bad = {**data, "pinion": {**data["pinion"], "pitch_errors": ["1 um"] * 25}}
    with pytest.raises(GearInputError, match="pinion.pitch_errors.*sum to zero"):
        gearjax.load_pair(write_pair(tmp_path, bad, "bad.toml"))
