"""The second process that draws half a study's figures (gearjax.figure_worker): the same bytes
as drawn here, no JAX there, and every figure still drawn when it fails or dies. And what the
figures of a sweep over several torques show: every torque, each panel its own torque's data."""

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


def _nonlinear_like(ds):
    """The linear three-torque sweep dressed as a nonlinear one (both branches, the variables
    the nonlinear figures read), the down branch and each torque told apart by their values."""
    import xarray as xr

    down = ds.assign(dte_ptp_m=ds["dte_ptp_m"] * 3)
    nl = xr.concat([ds, down], xr.DataArray(["up", "down"], dims="direction", name="direction"))
    ptp = nl["dte_ptp_m"]
    return nl.assign(
        dynamic_factor=1 + ptp / float(ptp.max()), dte_ptp_linear_m=ptp * 0.9,
        poincare_dte_m=ptp.expand_dims(cycle=np.arange(8), axis=-1),
        free_flight_fraction=ptp * 0, back_contact=(ptp * 0).astype(int),
    ).assign_attrs(backlash_m=60e-6, stiffness_model="ltca (scaled to a mean)")  # (long titles)


def _lines(ax):
    return [np.asarray(line.get_ydata(), float) for line in ax.get_lines()
            if len(line.get_ydata()) > 1]


def test_a_sweep_over_torques_draws_each_torque_in_its_own_panel(inputs):
    """Response curves, bifurcation and free-flight maps, stiffness and DTE histories of a
    nonlinear sweep over three torques: one panel per torque, titled by it, each showing that
    torque's values (not the first torque's three times); the curves against speed draw every
    torque; a figure of one branch says which."""
    import matplotlib.pyplot as plt

    ds = _nonlinear_like(inputs["ds"])
    torques = np.asarray(ds.torque_n_m)
    phase = np.linspace(0, 1, 64, endpoint=False)
    per_torque = np.stack([np.stack([np.where(phase < 0.6, t * 1e7, 0.0), np.full(64, 1e9)],
                                    -1) for t in torques])
    jobs = dict(figure_jobs(ds, (phase, per_torque)))
    for name in ("response_ptp.png", "response_dynamic_factor.png", "bifurcation.png",
                 "free_flight.png", "stiffness.png", "dte_histories.png"):
        fig = jobs[name]()
        assert len(fig.axes) == 3, name
        for ax, t in zip(fig.axes, torques, strict=True):
            assert ax.get_title().startswith(f"T = {t:.4g} N m ("), name
        assert "NASA-ART" in fig.get_suptitle() and "T = " not in fig.get_suptitle(), name
        plt.close(fig)
    fig = jobs["response_ptp.png"]()
    for ax, t in zip(fig.axes, torques, strict=True):  # first line: mu = 0, run-up
        want = np.asarray(ds["dte_ptp_m"].sel(torque_n_m=t, mu=0.0, direction="up")) * 1e6
        np.testing.assert_allclose(_lines(ax)[0], want, rtol=1e-12)
    assert fig.axes[0].get_legend() is not None and fig.axes[1].get_legend() is None
    fig = jobs["stiffness.png"]()
    for ax, t in zip(fig.axes, torques, strict=True):  # total, then the pair that changes
        np.testing.assert_allclose(_lines(ax)[1], np.where(phase < 0.6, t * 10, 0.0))
    fig = jobs["ptp_vs_speed.png"]()
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert all(any(f"T = {t:.4g} N m" in x for x in labels) for t in torques)
    assert "run-up" in fig.axes[0].get_title()
    plt.close("all")


def test_the_maps_of_a_sweep_over_torques_show_each_torque(inputs):
    """The order, frequency and difference maps of a three-torque sweep: one panel per
    torque (each with its colour bar), titled by it, each holding that torque's amplitudes on
    one colour scale for all."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import PathCollection, QuadMesh

    ds = inputs["ds"]
    torques = np.asarray(ds.torque_n_m)
    jobs = dict(figure_jobs(ds, inputs["stiffness"]))
    amp = ds["order_amplitude_m"]
    for name, kind in (("order_rpm_mu0.1.png", QuadMesh), ("frequency_rpm_mu0.1.png",
                                                           PathCollection),
                       ("difference_order.png", QuadMesh)):
        fig = jobs[name]()
        panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        assert len(panels) == 3 and len(fig.axes) == 6, name
        scales = set()
        for ax, t in zip(panels, torques, strict=True):
            assert ax.get_title().startswith(f"T = {t:.4g} N m ("), name
            art = next(c for c in ax.collections if isinstance(c, kind))
            one = amp.sel(torque_n_m=t)
            want = (np.log10(one.sel(mu=0.1) / one.sel(mu=0.0)) if name.startswith("diff")
                    else np.log10(one.sel(mu=0.1)))
            got = np.asarray(art.get_array(), float).reshape(np.shape(want.T) if kind is
                                                             QuadMesh else np.shape(want))
            np.testing.assert_allclose(got, np.asarray(want.T if kind is QuadMesh else want),
                                       rtol=1e-12, err_msg=name)
            scales.add(art.get_clim())
        assert len(scales) == 1 or name.startswith("diff"), name
        assert "T = " not in fig.get_suptitle(), name
        plt.close(fig)


def test_more_torques_than_panels_are_spread_and_counted(inputs):
    import matplotlib.pyplot as plt

    from gearjax import plotting_nonlinear
    from gearjax.study_figures import MAX_TORQUE_PANELS, torque_panels

    ds = _nonlinear_like(inputs["ds"]).isel(torque_n_m=[0, 1, 2, 0, 1, 2, 0, 1])
    ds = ds.assign_coords(torque_n_m=np.arange(1.0, 9.0) * 100)
    fig = torque_panels(ds, lambda one, ax: plotting_nonlinear.free_flight_map(one, ax))
    shown = [float(ax.get_title().split()[2]) for ax in fig.axes]
    assert len(shown) == MAX_TORQUE_PANELS and shown[0] == 100 and shown[-1] == 800
    assert f"({MAX_TORQUE_PANELS} of 8 torques shown)" in fig.get_suptitle()
    plt.close(fig)


def _lost_at(ds, **where):
    """``ds`` with contact lost at the one point ``where`` (coordinate values) alone."""
    lost = ds["contact_loss"].copy(data=np.zeros(ds["contact_loss"].shape, bool))
    lost.loc[where] = True
    return ds.assign(contact_loss=lost)


def test_contact_loss_marks_say_when_they_join_curves(inputs):
    """The contact-loss ticks of a figure with several curves (three torques, two mu) are
    the speeds where any curve loses contact, and the legend says over what; on one curve's
    figure they are that curve's."""
    import matplotlib.pyplot as plt

    from gearjax import plotting

    ds = _lost_at(inputs["ds"], torque_n_m=300.0, mu=0.1, speed_rpm=6000.0)
    for data, suffix in ((ds, ", at any torque or mu"),
                         (ds.sel(torque_n_m=300.0, mu=[0.1]), "")):
        ax = plotting.ptp_vs_speed(data)
        marks = [line for line in ax.get_lines() if line.get_marker() == "|"]
        assert len(marks) == 1 and list(marks[0].get_xdata()) == [6000.0]
        assert marks[0].get_label() == "teeth separate (linear model invalid)" + suffix
        plt.close(ax.figure)


def test_the_legend_leaves_the_contact_loss_ticks_visible(inputs):
    """Contact lost at the slowest speed, whose tick sits in the axes' top-left corner: the
    legend is placed clear of it (it was pinned to the upper left, over the tick)."""
    import matplotlib.pyplot as plt

    from gearjax import plotting

    ax = plotting.ptp_vs_speed(_lost_at(inputs["ds"].sel(torque_n_m=200.0), speed_rpm=2000.0))
    ax.figure.canvas.draw()
    box = ax.get_legend().get_window_extent()
    mark = next(line for line in ax.get_lines() if line.get_marker() == "|")
    for x, y in ax.transData.transform(np.c_[mark.get_xdata(), mark.get_ydata()]):
        assert not box.contains(x, y), (box, x, y)
    plt.close(ax.figure)


def test_log_axes_are_labelled_in_plain_numbers(inputs):
    """The nonlinear response curves' log axes read 20, 30, 40, 60, 100, 200 um and 2, 3, 4,
    6, 10 (a dynamic factor), not 2 x 10^1: every labelled tick in view is a plain number
    equal to its tick, and the axes over about a decade label ticks between the decades."""
    import matplotlib.pyplot as plt

    from gearjax.study_figures import figure_jobs

    ds = _nonlinear_like(inputs["ds"])
    ramp = np.geomspace(1.0, 10.0, ds.sizes["speed_rpm"])
    ptp = ds["dte_ptp_m"] * 0 + 20e-6 * _along_speed(ds, ramp)  # (20-200 um)
    ds = ds.assign(dte_ptp_m=ptp, dte_ptp_linear_m=ptp * 0.9,
                   dynamic_factor=ds["dynamic_factor"] * 0 + 1.2 * _along_speed(ds, ramp))
    jobs = dict(figure_jobs(ds, (np.linspace(0, 1, 64, endpoint=False), np.ones((64, 2)))))
    for name in ("response_ptp.png", "response_dynamic_factor.png"):
        fig = jobs[name]()
        fig.canvas.draw()
        for ax in fig.axes:
            assert ax.get_yscale() == "log", name
            lo, hi = ax.get_ylim()
            shown = {}
            for locator, formatter in ((ax.yaxis.get_major_locator(),
                                        ax.yaxis.get_major_formatter()),
                                       (ax.yaxis.get_minor_locator(),
                                        ax.yaxis.get_minor_formatter())):
                locs = [v for v in locator() if lo <= v <= hi]
                for v, text in zip(locs, formatter.format_ticks(locs), strict=True):
                    if text:
                        shown[v] = text
            assert len(shown) >= 3, (name, shown)
            for v, text in shown.items():
                assert float(text.replace("\N{MINUS SIGN}", "-")) == pytest.approx(v), text
            assert any(not float(np.log10(v)).is_integer() for v in shown), (name, shown)
        plt.close(fig)


def _along_speed(ds, values):
    """``values`` (one per speed) as a DataArray on the speed axis."""
    import xarray as xr

    return xr.DataArray(values, dims="speed_rpm", coords={"speed_rpm": ds.speed_rpm})


def test_every_title_of_a_study_fits_its_figure(inputs):
    """matplotlib clips a title wider than the figure: each figure's titles are wrapped where
    needed when it is rendered (gearjax.titles), and lie inside the figure then; a title that
    fits is left alone."""
    import matplotlib.pyplot as plt

    from gearjax.titles import fit_titles

    ds = _nonlinear_like(inputs["ds"])
    phase = np.linspace(0, 1, 64, endpoint=False)
    long = 0
    for name, job in figure_jobs(ds, (phase, np.ones((64, 2)))):
        fig = job()
        texts = [ax.title for ax in fig.axes] + [fig._suptitle] * (fig._suptitle is not None)
        before = [t.get_text() for t in texts]
        fit_titles(fig)
        fig.canvas.draw()
        for t, old in zip(texts, before, strict=True):
            box = t.get_window_extent()
            assert box.x0 >= 0 and box.x1 <= fig.bbox.x1, (name, t.get_text())
            assert " ".join(t.get_text().split()) == " ".join(old.split())  # (only wrapped)
            long += "\n" in t.get_text()
            if "\n" not in t.get_text():
                assert t.get_text() == old
        plt.close(fig)
    assert long >= 5  # (the premise: these titles need more than one line)
