"""A second process that draws half of a study's figures while this one draws the rest.

Matplotlib draws on one core, and a study's figures (the main job's seventeen) took about 5 s
of a warm ``gearjax sweep`` on a 2-core CPU while the other core was idle. The worker is
started when the study starts (:class:`FigureWorker`), so its imports (matplotlib, xarray;
never JAX: it does not run ``gearjax/__init__``) overlap the sweep. When the sweep is done it
receives the inputs of :func:`gearjax.study_figures.figure_jobs`, builds the same job list,
and draws the jobs a feeder thread hands it, one at a time, while the main thread draws the
others; so neither waits for a slower half.

Nothing depends on it: where it cannot start, dies, fails a figure or stops answering, this
process draws what is left itself (a figure that fails raises here, as it would without a
worker). Its figures are byte-for-byte the ones this process draws, with this process's
matplotlib settings (``rcParams``; ``tests/test_figure_worker.py``), and the warnings it
records are raised again here.
"""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

_BOOT = ("import sys, types; package = types.ModuleType('gearjax'); "
         "package.__path__ = [sys.argv[1]]; sys.modules['gearjax'] = package; "
         "from gearjax.figure_worker import serve; serve()")
"""The worker's program: ``gearjax`` as a bare package (its ``__init__``, which imports JAX, is
not run), then :func:`serve`."""

WAIT_AFTER = 120.0
"""Seconds the main thread waits, once the other figures are done, for the one the worker is
drawing before it stops the worker and draws that one itself (a worker still starting up, with
none in hand, is not waited for)."""


def render(draw, dpi: int = 110) -> bytes:
    """The PNG of the figure ``draw()`` makes; the figure is closed."""
    from .writing import figure_bytes

    return figure_bytes(draw(), ".png", dpi)


class FigureWorker:
    """The worker process, started at once (where this machine has a second core); call
    :meth:`draw` once, and :meth:`close` (or use it as a context manager)."""

    def __init__(self, start: bool = True):
        self._proc = None
        self.worker_figures = 0  # how many figures the worker drew
        self.worker_imported_jax = None  # whether JAX was imported there (it never should be)
        self._in_hand = None  # the job the worker is drawing
        self._started = False  # whether its "started" message (imports done) has been read
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
            else (os.cpu_count() or 1)
        if not start or cores < 2:  # (no second core: the worker would only compete)
            return
        env = dict(os.environ, MPLBACKEND="Agg")
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", _BOOT, str(Path(__file__).parent)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                env=env)
        except OSError:
            self._proc = None

    def __enter__(self):
        return self

    def wait_started(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for the worker to finish its imports (before
        :meth:`draw`; the main job does not wait, the tests do): whether it has."""
        import select

        proc = self._proc
        if self._started or proc is None:
            return self._started
        try:
            if select.select([proc.stdout], [], [], timeout)[0]:
                self._started = pickle.load(proc.stdout) == ("started",)
        except (OSError, EOFError, pickle.UnpicklingError):
            pass
        return self._started

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:
            proc.kill()
            proc.wait()
            for pipe in (proc.stdin, proc.stdout):
                try:
                    pipe.close()
                except OSError:
                    pass

    def draw(self, inputs: dict, dpi: int = 110) -> list[tuple[str, bytes]]:
        """``(name, PNG)`` of every job of ``figure_jobs(**inputs)``, in order."""
        from .study_figures import figure_jobs

        jobs = figure_jobs(**inputs)
        done: list[bytes | None] = [None] * len(jobs)
        queue = iter(range(len(jobs)))
        lock = threading.Lock()

        def take(worker: bool = False):
            with lock:
                i = next(queue, None)
                if worker:
                    self._in_hand = i
                return i

        feeder = None
        if self._proc is not None and self._proc.poll() is None:
            import matplotlib

            rc = {k: v for k, v in matplotlib.rcParams.items() if k != "backend"}
            feeder = threading.Thread(target=self._feed, args=(rc, inputs, dpi, take, done),
                                      daemon=True, name="gearjax-figures")
            feeder.start()
        while (i := take()) is not None:
            done[i] = render(jobs[i][1], dpi)
        if feeder is not None:  # wait for the figure the worker is drawing, if any
            deadline = time.monotonic() + WAIT_AFTER
            while (feeder.is_alive() and self._in_hand is not None
                   and time.monotonic() < deadline):
                feeder.join(0.01)
            if feeder.is_alive():  # nothing in hand (still starting), or no answer
                self.close()
                feeder.join()
        for i, data in enumerate(done):
            if data is None:  # the worker's failed, or it died: drawn (or raised) here
                done[i] = render(jobs[i][1], dpi)
        return [(name, data) for (name, _), data in zip(jobs, done, strict=True)]

    def _feed(self, rc, inputs, dpi, take, done) -> None:
        proc = self._proc
        try:
            if not self._started:
                self._started = pickle.load(proc.stdout) == ("started",)
            pickle.dump(("inputs", rc, inputs, dpi), proc.stdin, pickle.HIGHEST_PROTOCOL)
            proc.stdin.flush()
            kind, count, self.worker_imported_jax = pickle.load(proc.stdout)
            if (kind, count) != ("ready", len(done)):  # (it built other jobs: none drawn there)
                return
            while (i := take(worker=True)) is not None:
                pickle.dump(("job", i), proc.stdin)
                proc.stdin.flush()
                kind, j, data, caught = pickle.load(proc.stdout)
                if kind != "ok" or j != i:
                    return  # (left undone: drawn by the main thread, which raises its error)
                done[i] = data
                self._in_hand = None
                self.worker_figures += 1
                for message, category in caught:
                    warnings.warn(message, category, stacklevel=2)
        except Exception:  # a dead or stopped worker: what is left is drawn by the main thread
            return


def serve() -> None:
    """The worker's loop: read the inputs, then draw each job asked for and send its PNG."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to report
    inp, out = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # (nothing but replies on the pipe)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401  (imported while the main process still sweeps)
    import xarray  # noqa: F401

    from .study_figures import figure_jobs

    pickle.dump(("started",), out)
    out.flush()

    jobs, dpi = [], 110
    while True:
        try:
            message = pickle.load(inp)
        except EOFError:
            return
        if message[0] == "inputs":
            _, rc, inputs, dpi = message
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # (deprecated settings, set here as there)
                matplotlib.rcParams.update(rc)
            jobs = figure_jobs(**inputs)
            pickle.dump(("ready", len(jobs), "jax" in sys.modules), out)
            out.flush()
            continue
        i = message[1]
        try:
            with warnings.catch_warnings(record=True) as caught:
                data = render(jobs[i][1], dpi)
            reply = ("ok", i, data, [(str(w.message), w.category) for w in caught])
        except Exception as err:  # noqa: BLE001  (the main process draws it and raises)
            reply = ("error", i, repr(err), [])
        pickle.dump(reply, out, pickle.HIGHEST_PROTOCOL)
        out.flush()
