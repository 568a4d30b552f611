"""Sweeps: dataset layout, netCDF, multi-device sharding, and the paper's observations."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr

import gearjax
from gearjax.dynamics import DTEModel
from gearjax.stiffness.factory import build_stiffness
from gearjax.study import paper_mean_stiffness
from gearjax.sweep import save, sweep

LBF, IN = 4.4482216152605, 0.0254
TORQUE = 2000 * LBF * IN


@pytest.fixture(scope="module")
def model():
    pf = gearjax.load_preset("nasa-art")
    return DTEModel(build_stiffness(pf, "ltca", mean=paper_mean_stiffness()))


@pytest.fixture(scope="module")
def paper_sweep(model):
    speeds = np.arange(1000, 15001, 10.0)  # the paper grid: 2802 points
    return sweep(model, speeds, [0.0, 0.1], [0.05], [TORQUE], progress=False)


def test_dataset_layout(paper_sweep, tmp_path):
    ds = paper_sweep
    assert ds["dte_m"].dims == ("mu", "speed_rpm", "phase")
    assert ds["order_amplitude_m"].dims == ("mu", "speed_rpm", "order")
    assert ds["dte_ptp_m"].dims == ("mu", "speed_rpm")
    for var in ("dte_m", "order_amplitude_m", "dte_ptp_m"):
        assert ds[var].attrs["units"] == "m"
    assert ds.speed_rpm.attrs["units"] == "rpm"
    assert "floquet_multiplier_abs" in ds and "stable" in ds and "contact_loss" in ds
    assert ds.attrs["gearjax_version"] == gearjax.__version__
    assert ds.attrs["stiffness_model"] == "ltca (scaled to a mean)"
    path = tmp_path / "s.nc"
    save(ds, path)
    back = xr.open_dataset(path, engine="h5netcdf")
    np.testing.assert_array_equal(back["dte_m"].values, ds["dte_m"].values)
    assert back.attrs["mean_stiffness_n_per_m"] == pytest.approx(paper_mean_stiffness())


def test_order_two_resonance_near_paper_mode(paper_sweep):
    # the paper: mode at 6716 Hz, so mesh harmonic n crosses it near 16118 / n rpm
    amp = paper_sweep["order_amplitude_m"].sel(mu=0.1)
    for n in (2, 3):
        peak = float(amp.speed_rpm[int(amp.sel(order=n).argmax("speed_rpm"))])
        assert peak == pytest.approx(16118 / n, rel=0.03)


def test_friction_raises_second_harmonic(paper_sweep):
    a = paper_sweep["order_amplitude_m"].sel(order=2)
    low = a.speed_rpm < 6000  # below the order-2 resonance (paper, Figs. 12-13)
    ratio = (a.sel(mu=0.1) / a.sel(mu=0.0)).where(low, drop=True)
    assert float(np.median(ratio)) > 1.2


def test_ptp_grows_with_torque_and_friction():
    pf = gearjax.load_preset("nasa-art")

    def build(t):
        return DTEModel(build_stiffness(pf, "ltca", torque=t, mean=paper_mean_stiffness()))

    torques = TORQUE * np.array([0.5, 1.0, 1.5])
    ds = sweep(build, [2000.0], [0.0, 0.1], [0.05], torques, progress=False)
    ptp = ds["dte_ptp_m"].squeeze("speed_rpm")
    assert ptp.dims == ("torque_n_m", "mu")
    assert np.all(np.diff(ptp.sel(mu=0.0)) > 0) and np.all(np.diff(ptp.sel(mu=0.1)) > 0)
    assert np.all(ptp.sel(mu=0.1) > ptp.sel(mu=0.0))
    assert np.ndim(ds.attrs["mean_stiffness_n_per_m"]) == 0  # (scaled: one mean for all)


def test_a_load_dependent_mean_is_recorded_per_torque():
    """The LTCA not scaled to a mean stiffens with the load: the dataset records each torque's
    mean stiffness and natural frequency (not the first torque's for all), and the frequency
    map of a torque draws that torque's natural frequency."""
    import matplotlib.pyplot as plt

    from gearjax import plotting

    pf = gearjax.load_preset("nasa-art")
    models = {t: DTEModel(build_stiffness(pf, "ltca", torque=t)) for t in TORQUE * np.array(
        [0.25, 1.5])}
    ds = sweep(models.__getitem__, [2000.0, 3000.0], [0.0], [0.05], list(models),
               progress=False)
    means = np.array([float(m.mean_stiffness) for m in models.values()])
    assert means[1] > 1.01 * means[0]  # (the premise: the mean depends on the load)
    np.testing.assert_allclose(ds.attrs["mean_stiffness_n_per_m"], means, rtol=1e-12)
    hz = [float(m.natural_frequency()) / (2 * np.pi) for m in models.values()]
    np.testing.assert_allclose(ds.attrs["natural_frequency_hz"], hz, rtol=1e-12)
    for i, want in enumerate(hz):
        ax = plotting.frequency_map(ds.isel(torque_n_m=i), 0.0)
        assert float(ax.get_lines()[0].get_ydata()[0]) == pytest.approx(want / 1e3, rel=1e-12)
        plt.close(ax.figure)
    with pytest.raises(ValueError, match="select one torque"):
        plotting.natural_frequency_hz(ds)


def test_unstable_points_are_flagged():
    # a strongly varying stiffness with no damping: parametric resonance near f_m = 2 f_n
    pf = gearjax.load_preset("nasa-art")
    k = build_stiffness(pf, "ideal", mean=paper_mean_stiffness())
    model = DTEModel(k)
    fn = float(model.natural_frequency()) / (2 * np.pi)
    rpm_2fn = 2 * fn / 25 * 60
    ds = sweep(model, [rpm_2fn * 0.5, rpm_2fn], [0.0], [0.0], [TORQUE], progress=False)
    stable = ds["stable"].sel(mu=0.0).values
    assert stable.tolist() == [1, 0]
    assert np.isnan(ds["dte_m"].sel(mu=0.0).values[1]).all()
    assert np.isnan(ds["dte_ptp_m"].sel(mu=0.0).values[1])


def test_substep_levels_by_hand():
    """Each speed's substeps raised to one of at most ``most`` values, the sum least (sums
    worked out by hand: two levels {2, 5} give 28 against 30 for {3, 5} and 34 for {4, 5})."""
    from gearjax.sweep import runs, substep_levels

    need = [5, 5, 4, 3, 2, 2, 2, 2]
    assert list(substep_levels(need, 1)) == [5] * 8
    assert list(substep_levels(need, 2)) == [5, 5, 5, 5, 2, 2, 2, 2]
    assert list(substep_levels(need, 3)) == [5, 5, 5, 3, 2, 2, 2, 2]  # 26 (ties {2, 4, 5})
    assert list(substep_levels(need, 9)) == need
    assert runs([5, 5, 5, 3, 2, 2]) == [(0, 3), (3, 4), (4, 6)]
    # thousands of distinct needs (very slow speeds): a bounded search, still every speed
    # at least its need and the slowest's kept
    many = np.maximum(2, np.ceil(20000.0 / np.arange(1, 15001))).astype(int)
    levels = substep_levels(many, 3)
    assert np.all(levels >= many) and levels[0] == many[0] and np.unique(levels).size == 3
    assert levels.sum() < 0.01 * many.size * many[0]


def test_speed_groups_match_one_grid(model, paper_sweep):
    """A sweep of 2048 points or more gives its faster speeds fewer substeps (up to three
    grids): the DTE equals one grid with the slowest speed's substeps everywhere to 1e-7 of
    the peak-to-peak (every seventh speed), the loss to 1e-4, and a fast speed equals its
    single-point solve; a smaller sweep keeps one grid."""
    from gearjax.dynamics import Operating, periodic_response, rpm
    from gearjax.dynamics.substeps import auto_substeps

    groups = paper_sweep.attrs["substeps_by_speed"].split("; ")
    assert 2 <= len(groups) <= 3, groups
    q = [int(g.split(": ")[1]) for g in groups]
    assert q == sorted(q, reverse=True) and q[0] == paper_sweep.attrs["substeps_per_sample"]
    speeds = paper_sweep.speed_rpm.values
    assert q[0] == auto_substeps(model, [rpm(speeds[0])], 256, [0.0, 0.1], [0.05])
    some = paper_sweep.isel(speed_rpm=slice(0, None, 7))  # 201 speeds: one grid
    one = sweep(model, some.speed_rpm.values, [0.0, 0.1], [0.05], [TORQUE], progress=False)
    assert one.attrs["substeps_by_speed"] == f"1000-15000 rpm: {q[0]}"
    ptp = one["dte_ptp_m"].values
    err = np.abs(some["dte_m"].values - one["dte_m"].values).max(-1) / ptp
    assert np.max(err) < 1e-7, np.max(err)
    loss, loss_one = some["mesh_power_loss_w"].values[1], one["mesh_power_loss_w"].values[1]
    assert np.max(np.abs(loss / loss_one - 1)) < 1e-4
    single = periodic_response(model, Operating(rpm(12000.0), TORQUE, 0.1, 0.05), 256)
    got = paper_sweep["dte_m"].sel(mu=0.1, speed_rpm=12000.0).values
    assert np.max(np.abs(got - np.asarray(single.dte))) < 1e-9 * np.ptp(got)


def test_chunking_does_not_change_results(model):
    speeds = np.linspace(2000, 9000, 37)
    a = sweep(model, speeds, [0.0, 0.1], [0.05], [TORQUE], progress=False)
    b = sweep(model, speeds, [0.0, 0.1], [0.05], [TORQUE], progress=False, chunk_size=10)
    np.testing.assert_allclose(a["dte_m"], b["dte_m"], rtol=1e-13)


_MULTI = textwrap.dedent("""
    import sys, numpy as np, jax
    import gearjax
    gearjax.enable_compilation_cache()  # the suite's cache: a second run compiles nothing
    from gearjax.dynamics import DTEModel
    from gearjax.stiffness.factory import build_stiffness
    from gearjax.sweep import sweep
    assert len(jax.devices()) == int(sys.argv[2]), jax.devices()
    pf = gearjax.load_preset("nasa-art")
    model = DTEModel(build_stiffness(pf, "analytical"))
    ds = sweep(model, np.linspace(1500, 12000, 23), [0.0, 0.1], [0.05], [226.0],
               progress=False, chunk_size=16)
    np.savez(sys.argv[1], dte=ds["dte_m"].values, amp=ds["order_amplitude_m"].values,
             devices=ds.attrs["devices"])
""")


def test_four_host_devices_match_one(tmp_path):
    results = {}
    for n in (1, 4):
        env = dict(os.environ, JAX_PLATFORMS="cpu", JAX_NUM_CPU_DEVICES=str(n))
        out = tmp_path / f"r{n}.npz"
        subprocess.run([sys.executable, "-c", _MULTI, str(out), str(n)], env=env, check=True,
                       timeout=600)
        results[n] = np.load(out)
    assert int(results[4]["devices"]) == 4
    np.testing.assert_allclose(results[4]["dte"], results[1]["dte"], rtol=1e-12, atol=0)
    np.testing.assert_allclose(results[4]["amp"], results[1]["amp"], rtol=1e-10, atol=1e-20)
