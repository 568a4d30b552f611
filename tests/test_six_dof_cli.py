"""``--dof 6`` in the CLI: simulate columns and summary, sweep netCDF variables and units,
bearing values from the gear file and their errors."""

import json

import numpy as np
import pytest
import xarray as xr

import gearjax
from gearjax.cli import main


def test_simulate_six_dof(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["simulate", "--preset", "nasa-art", "--speed-rpm", "5000", "--mu", "0.1",
                 "--dof", "6", "--stiffness", "ideal", "--samples-per-cycle", "64", "--json",
                 "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["dof"] == 6 and summary["contact"] == "linear" and summary["stable"]
    assert len(summary["floquet_multipliers_abs"]) == 10
    assert summary["bearings"]["pinion_bearing_stiffness_oloa_n_per_m"] == 1e8
    assert summary["forces"]["pinion_bearing_oloa"]["ptp_n"] > 0
    data = np.genfromtxt(out, delimiter=",", names=True)
    for col in ("mesh_force_n", "friction_force_n", "pinion_bearing_loa_n",
                "pinion_bearing_oloa_n", "gear_bearing_loa_n", "gear_bearing_oloa_n",
                "torsional_te_m"):
        assert col in data.dtype.names
    # the bearings hold the gears against the mean mesh force W = T_1 / r_b1
    w = float(gearjax.load_preset("nasa-art").pair.transmitted_load(summary["torque_n_m"]))
    assert np.mean(data["pinion_bearing_loa_n"]) == pytest.approx(w, rel=0.05)
    assert np.mean(data["gear_bearing_loa_n"]) == pytest.approx(-w, rel=0.05)


def test_rigid_bearings_from_the_cli_equal_one_dof(capsys):
    args = ["simulate", "--preset", "nasa-art", "--speed-rpm", "7000", "--mu", "0.1",
            "--contact", "linear", "--stiffness", "ideal", "--samples-per-cycle", "64", "--json"]
    assert main(args) == 0
    one = json.loads(capsys.readouterr().out)
    assert main(args + ["--dof", "6", "--bearing-stiffness", "inf"]) == 0
    six = json.loads(capsys.readouterr().out)
    assert six["dte_ptp_m"] == pytest.approx(one["dte_ptp_m"], rel=1e-6)


def test_sweep_six_dof_netcdf(tmp_path):
    out = tmp_path / "sw"
    assert main(["sweep", "--speed-rpm", "3000,6000,9000", "--dof", "6", "--stiffness", "ideal",
                 "--samples-per-cycle", "32", "--mean-stiffness", "none", "--torque",
                 "2000 lbf*in", "--quiet", "--out", str(out)]) == 0
    ds = xr.open_dataset(out / "sweep.nc")
    assert ds.attrs["degrees_of_freedom"] == 6
    for name in ("mesh_force", "friction_force", "pinion_bearing_loa", "pinion_bearing_oloa",
                 "gear_bearing_loa", "gear_bearing_oloa"):
        for var in (f"{name}_n", f"{name}_ptp_n", f"{name}_order_amplitude_n"):
            assert ds[var].attrs["units"] == "N", var
    assert ds["torsional_te_m"].attrs["units"] == "m"
    assert ds.sizes["multiplier"] == 10
    assert float(ds["pinion_bearing_oloa_ptp_n"].sel(mu=0.0).max()) == 0.0
    assert float(ds["pinion_bearing_oloa_ptp_n"].sel(mu=0.1).min()) > 0.0
    assert (out / "bearing_oloa_order_rpm_mu0.1.png").stat().st_size > 10_000
    assert (out / "bearing_loa_difference_order.png").exists()


def test_sweep_over_bearing_stiffness(tmp_path):
    """A comma list of bearing stiffnesses sweeps them: one netCDF dimension, the case values
    as variables, one figure with every case; the rigid case is the single-DOF sweep."""
    out = tmp_path / "sw"
    common = ["sweep", "--speed-rpm", "3000,9000", "--stiffness", "ideal", "--contact",
              "linear", "--samples-per-cycle", "32", "--mean-stiffness", "none", "--torque",
              "2000 lbf*in", "--quiet"]
    assert main(common + ["--dof", "6", "--bearing-stiffness", "5e7 N/m,2e8,inf", "--out",
                          str(out)]) == 0
    ds = xr.open_dataset(out / "sweep.nc")
    k = ds["bearing_stiffness_n_per_m"]
    assert k.attrs["units"] == "N/m"
    np.testing.assert_array_equal(k.values, [5e7, 2e8, np.inf])
    np.testing.assert_array_equal(ds["pinion_bearing_stiffness_oloa_n_per_m"].values,
                                  [5e7, 2e8, np.inf])
    assert ds["gear_bearing_damping_loa_n_s_per_m"].attrs["units"] == "N s/m"
    assert ds["dte_ptp_m"].dims == ("bearing_stiffness_n_per_m", "mu", "speed_rpm")
    assert (out / "bearing_stiffness.png").stat().st_size > 10_000
    # softer bearings, larger OLOA motion: the bearing force differs from case to case
    oloa = ds["pinion_bearing_oloa_ptp_n"].sel(mu=0.1).values
    assert not np.allclose(oloa[0], oloa[1], rtol=1e-3)
    one = tmp_path / "one"
    assert main(common + ["--out", str(one)]) == 0
    ref = xr.open_dataset(one / "sweep.nc")["dte_m"]
    rigid = ds["dte_m"].sel(bearing_stiffness_n_per_m=np.inf)
    assert float(np.max(np.abs(rigid - ref))) < 1e-6 * float(ref.max() - ref.min())


@pytest.mark.parametrize("extra, key", [
    (["--contact", "nonlinear"], "--contact"),
    (["--bearing-stiffness", "-3 N/m"], "--bearing-stiffness"),
    (["--bearing-stiffness", "3 m"], "--bearing-stiffness"),
    (["--bearing-stiffness", "1e8,2e8"], "--bearing-stiffness"),  # a list only sweeps
])
def test_six_dof_usage_errors(extra, key, capsys):
    code = main(["simulate", "--preset", "nasa-art", "--speed-rpm", "5000", "--dof", "6",
                 *extra])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]


def test_missing_bearing_keys_are_named(tmp_path, capsys):
    text = (gearjax.gearfile.__file__.replace("gearfile.py", "presets/nasa-art.toml"))
    body = open(text).read().replace('bearing_stiffness_loa = "1e8 N/m"\n', "", 1)
    path = tmp_path / "pair.toml"
    path.write_text(body)
    code = main(["simulate", "--pair", str(path), "--speed-rpm", "5000", "--dof", "6"])
    assert code == 2
    assert "pinion.bearing_stiffness_loa" in capsys.readouterr().err


@pytest.mark.parametrize("line, key", [
    ('bearing_stiffness_loa = "-1e8 N/m"', "pinion.bearing_stiffness_loa"),
    ('bearing_stiffness_loa = "1e8 m"', "pinion.bearing_stiffness_loa"),
    ('bearing_damping_ratio = 20', "pinion.bearing_damping_ratio"),
    ('bearing_damping_ratio = 0.02\nbearing_damping_loa = "5 N*s/m"',
     "pinion.bearing_damping_ratio"),
])
def test_bad_bearing_values_in_the_gear_file(tmp_path, capsys, line, key):
    """A bad bearing value in the gear file: one line naming the key, exit 2, no file."""
    text = gearjax.gearfile.__file__.replace("gearfile.py", "presets/nasa-art.toml")
    body = open(text).read()
    first = ('bearing_stiffness_loa = "1e8 N/m"\nbearing_stiffness_oloa = "1e8 N/m"\n'
             'bearing_damping_ratio = 0.02\n')
    assert first in body
    path = tmp_path / "pair.toml"
    path.write_text(body.replace(first, line + "\n", 1))
    out = tmp_path / "s.csv"
    code = main(["simulate", "--pair", str(path), "--speed-rpm", "5000", "--dof", "6",
                 "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and key in err[0]
    assert not out.exists()


@pytest.mark.parametrize("value", ["2e8,5e7", "1e8,1e8", "1e8,3 m", "inf,1e8"])
def test_bad_bearing_stiffness_list_in_sweep(tmp_path, capsys, value):
    out = tmp_path / "sw"
    code = main(["sweep", "--speed-rpm", "3000,6000", "--dof", "6", "--stiffness", "ideal",
                 "--bearing-stiffness", value, "--quiet", "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--bearing-stiffness" in err[0], err
    assert not out.exists()
