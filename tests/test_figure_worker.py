"""The second process that draws half a study's figures (gearjax.figure_worker): the same bytes
as drawn here, no JAX there, and every figure still drawn when it fails or dies."""

import numpy as np
import pytest

from gearjax.dynamics import DTEModel
from gearjax.figure_worker import FigureWorker
from gearjax.stiffness import EqualSharing
from gearjax.study_figures import figure_jobs
from gearjax.sweep import sweep


@pytest.fixture(scope="module")
def inputs(pair):
    """A small sweep over three torques, and its middle speed as the torque study."""
    model = DTEModel(EqualSharing(pair, 2e9))
    ds = sweep(model, [2000.0, 4000.0, 6000.0, 8000.0], [0.0, 0.1], [0.05],
               [100.0, 200.0, 300.0], progress=False)
    phase = np.linspace(0, 1, 64, endpoint=False)
    pairs = np.stack([np.where(phase < 0.6, 1e9, 0.0), np.full(64, 1e9)], -1)
    return {"ds": ds, "stiffness": (phase, pairs), "study": ds.isel(speed_rpm=[1])}


@pytest.fixture(scope="module")
def here(inputs):
    return FigureWorker(start=False).draw(inputs)


@pytest.fixture(scope="module")
def small(inputs):
    """Without friction: seven figures."""
    return dict(inputs, ds=inputs["ds"].sel(mu=[0.0]), study=inputs["study"].sel(mu=[0.0]))


@pytest.fixture(scope="module")
def small_here(small):
    return FigureWorker(start=False).draw(small)


def test_the_workers_figures_are_the_ones_drawn_here(inputs, here):
    names = [name for name, _ in figure_jobs(**inputs)]
    assert [name for name, _ in here] == names and len(names) >= 10
    assert "ptp_vs_torque.png" in names and "efficiency_vs_torque.png" in names
    with FigureWorker() as worker:
        assert worker.wait_started(120)  # (else, on a busy machine, this process draws all)
        drawn = worker.draw(inputs)
        assert worker.worker_figures >= 1  # (it took its share)
        assert worker.worker_imported_jax is False
    assert [name for name, _ in drawn] == names
    for (name, a), (_, b) in zip(drawn, here, strict=True):
        assert a[:8] == b"\x89PNG\r\n\x1a\n" and a == b, name


def test_the_workers_figures_follow_this_process_settings(small, small_here):
    import matplotlib

    with matplotlib.rc_context({"lines.linewidth": 4.0, "axes.grid": True}):
        mine = FigureWorker(start=False).draw(small)
        with FigureWorker() as worker:
            assert worker.wait_started(120)
            drawn = worker.draw(small)
            assert worker.worker_figures >= 1
    assert len(mine) == 7 and mine == drawn
    assert mine[0][1] != small_here[0][1]  # (the settings changed the figure)


def test_a_dead_worker_leaves_every_figure_to_this_process(small, small_here):
    with FigureWorker() as worker:
        worker._proc.kill()
        worker._proc.wait()
        drawn = worker.draw(small)
        assert worker.worker_figures == 0
    assert drawn == small_here


def test_a_worker_that_does_not_start_is_not_waited_for(small, small_here, monkeypatch):
    import time

    import gearjax.figure_worker as figure_worker

    monkeypatch.setattr(figure_worker, "_BOOT", "import time; time.sleep(60)")
    start = time.perf_counter()
    with FigureWorker() as worker:
        drawn = worker.draw(small)
        assert worker.worker_figures == 0
    assert time.perf_counter() - start < 30 and drawn == small_here


def test_a_figure_that_fails_there_raises_here(small):
    broken = dict(small, ds=small["ds"].drop_vars("dte_m"))  # dte_histories.png needs it
    with pytest.raises(KeyError, match="dte_m"):
        FigureWorker(start=False).draw(broken)
    with FigureWorker() as worker, pytest.raises(KeyError, match="dte_m"):
        worker.draw(broken)
