"""The experiment scripts run and show what their REPORT.md says (coarser grids here)."""

import importlib.util
from pathlib import Path

import pytest

FOLDER = Path(__file__).parents[1] / "experiments" / "paper_gunda_singh_2003"
LBF_PER_IN = 4.4482216152605 / 0.0254


def _load(name, folder=FOLDER):
    spec = importlib.util.spec_from_file_location(name, folder / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_figs_3_5(tmp_path):
    r = _load("fig03_05_stiffness").main(tmp_path, samples=512)
    assert 0.8 * r["iso6336_c_gamma_alpha_n_per_m"] < r["analytical_mean_n_per_m"]
    assert r["analytical_mean_n_per_m"] < 1.2 * 4.56e6 * LBF_PER_IN
    assert r["ltca_max_neighbour_jump_over_mean"] < 0.02
    assert r["entering_pair_first_load_n"] < 0.02 * 6283  # grows from (near) zero
    assert len(list(tmp_path.glob("fig0*.png"))) == 3


def test_figs_6_7(tmp_path):
    r = _load("fig06_07_dte").main(tmp_path)
    assert r["fig6_ptp_mu0.1_m"] > r["fig6_ptp_mu0_m"]  # friction raises the peak-to-peak
    assert r["fig7_rate_ptp_ideal_m_per_s"] > 3 * r["fig7_rate_ptp_ltca_m_per_s"]


def test_figs_8_14(tmp_path):
    r = _load("fig08_14_sweep").main(tmp_path, step_rpm=100.0)
    assert r["order_peak_rpm"][2] == pytest.approx(16118 / 2, rel=0.03)
    assert r["order2_friction_ratio_median_below_6000rpm"] > 1.2
    ptp0, ptp1 = r["torque_study_ptp_um_mu0"], r["torque_study_ptp_um_mu0.1"]
    assert all(b > a for a, b in zip(ptp0, ptp0[1:], strict=False))
    assert all(f > n for f, n in zip(ptp1, ptp0, strict=True))
    assert len(list(tmp_path.glob("fig*.png"))) == 8


def test_six_dof_study(tmp_path):
    """He, Gunda & Singh 2007's finding on a coarse grid: friction creates the whole OLOA
    bearing force, of the order of the LOA force, and moves the DTE far less."""
    folder = FOLDER.parent / "he_gunda_singh_2007"
    r = _load("six_dof_study", folder).main(tmp_path, step_rpm=250.0)
    assert r["unstable"] == 0
    assert r["oloa_ptp_mu0_max_n"] == 0.0
    assert r["oloa_over_loa_pinion_mu0.1_per_order"][0] > 0.3
    assert 0.9 < r["friction_ratio_dte_per_order"][0] < 1.1
    assert r["friction_ratio_pinion_loa_per_order"][1] > 1.0
    assert len(list(tmp_path.glob("*.png"))) == 6
