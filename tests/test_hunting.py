"""Pitch errors and runout: the steady state over the hunting period against long marching,
and the spectral lines they must (and must not) put into the DTE."""

import math

import numpy as np
import pytest
from helpers import two_dof_reference_with_errors

import gearjax
from gearjax.design import make_pair
from gearjax.dynamics import DTEModel, Operating, rpm
from gearjax.dynamics.hunting import (
    hunting_period,
    hunting_response,
    make_tooth_errors,
    pair_errors,
    spectrum,
)
from gearjax.errors import GearInputError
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
    rng = np.random.default_rng(3)
    f1, f2 = (rng.normal(0.0, 2e-6, z) for z in (20, 40))
    # a measured TE over one pinion revolution: 360 rows of a known function (pinion angle th)
    te = lambda th: 2e-6 * np.sin(3 * th + 0.4) + 0.5e-6 * np.cos(20 * th)  # noqa: E731
    dte = lambda th: 6e-6 * np.cos(3 * th + 0.4) - 10e-6 * np.sin(20 * th)  # noqa: E731
    angles = np.arange(360) * 2 * np.pi / 360
    errors = make_tooth_errors(pair, pinion_pitch=f1 - f1.mean(), gear_pitch=f2 - f2.mean(),
                               pinion_runout=8e-6, pinion_runout_phase=0.7, gear_runout=5e-6,
                               gear_runout_phase=-1.2, transmission_error=(angles, te(angles)))
    res = hunting_response(model, Operating(rpm(speed), torque, mu, zeta), errors, m)
    n = res.cycles
    tc = float(pair.mesh_period(rpm(speed)))

    def common(t):  # runout r sin(2 pi c / z + psi) of both gears and the TE, written out
        c = t / tc
        a1, a2 = 2 * np.pi * c / 20, 2 * np.pi * c / 40
        e = 8e-6 * np.sin(a1 + 0.7) + 5e-6 * np.sin(a2 - 1.2) + te(a1)
        de = (8e-6 * np.cos(a1 + 0.7) * 2 * np.pi / 20 + 5e-6 * np.cos(a2 - 1.2) * 2 * np.pi / 40
              + dte(a1) * 2 * np.pi / 20) / tc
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
    angles = np.linspace(0.0, 2 * np.pi, 36, endpoint=False)
    with pytest.raises(GearInputError, match="mesh.transmission_error.*equally spaced"):
        make_tooth_errors(pair, transmission_error=(angles ** 1.01, np.zeros(36)))
    with pytest.raises(GearInputError, match="mesh.transmission_error.*at least 8"):
        make_tooth_errors(pair, transmission_error=(angles[:4], np.zeros(4)))
    fine = np.arange(3600) * 2 * np.pi / 3600  # 200th pinion order: above 6 mesh orders
    with pytest.warns(UserWarning, match="transmission_error.*dropped"):
        e = make_tooth_errors(pair, transmission_error=(fine, 1e-6 * np.sin(fine)
                                                         + 1e-7 * np.sin(200 * fine)))
    assert e.pinion_orders.shape == (6 * 25, 2)
    np.testing.assert_allclose(np.asarray(e.pinion_orders)[0], [0.0, 1e-6], atol=1e-15)
    # deviations that sum to zero leave every tooth back in place after a revolution
    g = np.random.default_rng(0).normal(0, 1e-6, 25)
    e = make_tooth_errors(pair, pinion_pitch=g - g.mean())
    pe = np.asarray(pair_errors(pair, e, np.arange(60)))
    np.testing.assert_allclose(pe[:35] - pe[25:], 0.0, atol=1e-18)


def test_gear_file_errors_and_the_cli(tmp_path, capsys):
    """pitch_errors as a list and as a CSV, runout with its phase, a TE table: simulate and
    sweep solve the hunting period and report it; bad deviations name the key."""
    import json

    from helpers import NASA_ART, write_pair

    from gearjax.cli import main

    rng = np.random.default_rng(4)
    f = rng.normal(0, 1.0, 25)
    f -= f.mean()
    g = rng.normal(0, 1.0, 31)
    g -= g.mean()
    (tmp_path / "te.csv").write_text("pinion_angle_deg,te_m\n" + "".join(
        f"{a},{1e-6 * math.sin(math.radians(a)):.15e}\n" for a in range(0, 360, 2)))
    (tmp_path / "gear_pitch.csv").write_text(
        "pitch_error_m\n" + "\n".join(f"{x * 1e-6:.12e}" for x in g) + "\n")
    data = {**NASA_ART, "mesh": {**NASA_ART["mesh"], "transmission_error": "te.csv"},
            "pinion": {**NASA_ART["pinion"], "tooth_thickness": "0.196 in",
                                   "pitch_errors": [f"{x:.12f} um" for x in f],
                                   "runout": "5 um", "runout_phase": "30 deg"},
            "gear": {**NASA_ART["gear"], "tooth_thickness": "0.196 in",
                     "pitch_errors": "gear_pitch.csv"}}
    path = write_pair(tmp_path, data)
    pf = gearjax.load_pair(path)
    errors = pf.tooth_errors()
    np.testing.assert_allclose(np.asarray(errors.gear_pitch), g * 1e-6, rtol=1e-10)
    # 5 um sin(x + 30 deg) = 2.5 um cos(x) + 4.33 um sin(x); the TE table adds its harmonics
    np.testing.assert_allclose(np.asarray(errors.pinion_orders)[:2],
                               [[2.5e-6, 5e-6 * math.cos(math.radians(30)) + 1e-6], [0, 0]],
                               atol=1e-15)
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
    # the sweep over the hunting period: the same steady state as simulate's at 3000 rpm
    assert main(["sweep", "--pair", str(path), "--speed-rpm", "2000,3000", "--mu", "0.1",
                 "--stiffness", "analytical", "--samples-per-cycle", "16", "--torque",
                 "2000 lbf*in", "--out", str(tmp_path / "sw"), "--quiet"]) == 0
    assert "hunting period" in capsys.readouterr().err
    import xarray as xr

    with xr.open_dataset(tmp_path / "sw" / "sweep_hunting.nc") as ds:
        assert ds.attrs["hunting_period_cycles"] == 775
        ptp = float(ds["dte_ptp_m"].sel(speed_rpm=3000.0).squeeze())
        assert ptp == pytest.approx(summary["dte_ptp_m"], rel=1e-6)
        first = float(ds["pinion_order_amplitude_m"].sel(speed_rpm=3000.0, shaft_order=1)
                      .squeeze())
        want = [x["amplitude_m"] for x in summary["spectrum_lines"]
                if round(x["pinion_order"], 6) == 1.0][0]
        assert first == pytest.approx(want, rel=1e-6)
    assert (tmp_path / "sw" / "hunting_orders.png").stat().st_size > 10_000
    assert main(["sweep", "--pair", str(path), "--contact", "nonlinear", "--torque", "200",
                 "--out", str(tmp_path / "sw2")]) == 2
    assert "tooth errors" in capsys.readouterr().err
    # a TE table without its columns: one line on stderr, exit 2, nothing written
    (tmp_path / "te_bad.csv").write_text("angle,te\n0,0\n")
    bad_te = {**data, "mesh": {**data["mesh"], "transmission_error": "te_bad.csv"}}
    bad_path = write_pair(tmp_path, bad_te, "bad_te.toml")
    assert main(["sweep", "--pair", str(bad_path), "--torque", "200", "--out",
                 str(tmp_path / "sw3")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pinion_angle_deg,te_m" in err and "Traceback" not in err
    assert not (tmp_path / "sw3").exists()
    bad = {**data, "pinion": {**data["pinion"], "pitch_errors": ["1 um"] * 25}}
    with pytest.raises(GearInputError, match="pinion.pitch_errors.*sum to zero"):
        gearjax.load_pair(write_pair(tmp_path, bad, "bad.toml"))
