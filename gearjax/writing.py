"""Writing results: atomically, so a crash, an interrupt or a full disk never leaves half a file.

Every output goes to a temporary file in the destination folder and is renamed over the
destination only once it is complete (``os.replace`` is atomic on POSIX and Windows). A run
that writes a folder of results (the sweep) stages all its files in a hidden sibling folder
and moves them in at the end, holding a lock file beside the folder so that a second run
aimed at the same folder is refused instead of silently overwriting the first.

Errors: a path that cannot be used (missing parent, no permission, a folder where a file
should be) is bad input, :class:`~gearjax.errors.GearInputError` naming the option; a write
that fails for lack of space or an I/O error is :class:`~gearjax.errors.OutputError`.
"""

from __future__ import annotations

import errno
import io
import os
import shutil
from pathlib import Path

from .errors import GearInputError, OutputError

_DISK_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG}

FIGURE_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "eps", "ps", "tif", "tiff", "webp")
"""Figure formats by file suffix (what matplotlib's Agg, PDF, SVG and PS backends write)."""


def _fail(err: OSError, path: Path, option: str):
    if err.errno in _DISK_ERRORS:
        raise OutputError(path, err.strerror or str(err)) from None
    raise GearInputError(option, str(path), f"cannot be written ({err.strerror})") from None


def check_output_path(option: str, path: str | None, suffixes: tuple[str, ...] | None = None
                      ) -> Path | None:
    """Validate an output path before any work is done: not empty, a writable folder around
    it, and (for figures) a suffix matplotlib can write."""
    if path is None:
        return None
    if not str(path).strip():
        raise GearInputError(option, path, "is empty; give a file name")
    p = Path(path)
    if suffixes is not None and p.suffix.lower().lstrip(".") not in suffixes:
        raise GearInputError(option, str(path), f"has no known figure suffix; use one of "
                             f".{', .'.join(suffixes)}")
    if p.is_dir():
        raise GearInputError(option, str(path), "is a folder; give a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise GearInputError(option, str(path), f"folder {str(parent)!r} does not exist")
    if p.exists() and not p.is_file():  # a device such as /dev/null or /dev/full
        return p
    if not os.access(parent, os.W_OK):
        raise GearInputError(option, str(path), f"folder {str(parent)!r} is not writable")
    return p


def write_bytes(path: str | Path, data: bytes, option: str = "--out") -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    if path.exists() and not path.is_file():  # a device: nothing to rename over
        try:
            with path.open("wb") as fh:
                fh.write(data)
        except OSError as err:
            _fail(err, path, option)
        return path
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        _fail(err, path, option)
    except BaseException:  # KeyboardInterrupt and the like: leave nothing behind
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text(path: str | Path, text: str, option: str = "--out") -> Path:
    return write_bytes(path, text.encode("utf-8"), option)


def figure_bytes(fig, suffix: str, dpi: int = 110) -> bytes:
    """A matplotlib figure rendered in memory in the format its suffix names; the figure is
    closed (also when rendering fails)."""
    import matplotlib.pyplot as plt

    from .titles import fit_titles

    buffer = io.BytesIO()
    try:
        fit_titles(fig)
        fig.savefig(buffer, format=suffix.lower().lstrip(".") or "png", dpi=dpi)
    finally:
        plt.close(fig)
    return buffer.getvalue()


def save_figure(fig, path: str | Path, option: str = "--plot", dpi: int = 120) -> Path:
    """Render ``fig`` and write it atomically; the figure is closed."""
    path = Path(path)
    return write_bytes(path, figure_bytes(fig, path.suffix, dpi), option)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


class OutputFolder:
    """A results folder written as a whole: files are staged, then moved in together.

    Use as a context manager. On entry the folder is locked (a hidden lock file beside it
    holding this process id; a lock whose process is gone is taken over); nothing is created
    until :meth:`publish`. On exit the lock and any staged files are removed, whether the
    run ended normally, with an error or with an interrupt.
    """

    def __init__(self, path: str | Path, option: str = "--out"):
        if path is None or not str(path).strip():
            raise GearInputError(option, path, "is empty; give a folder name")
        self.path = Path(path)
        self.option = option
        if self.path.exists() and not self.path.is_dir():
            raise GearInputError(option, str(path), "exists and is not a folder")
        self.parent = self.path.parent if str(self.path.parent) else Path(".")
        self.lock = self.parent / f".{self.path.name}.gearjax-lock"
        self.staged: dict[str, bytes] = {}
        self._locked = False

    def __enter__(self) -> OutputFolder:
        try:
            self.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            _fail(err, self.parent, self.option)
        for _ in range(2):
            try:
                fd = os.open(self.lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    pid = int(self.lock.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and pid != os.getpid() and _alive(pid):
                    raise GearInputError(self.option, str(self.path), f"is in use by another "
                                         f"gearjax run (process {pid}); wait for it or choose "
                                         "another folder") from None
                self.lock.unlink(missing_ok=True)  # stale: its run is gone
                continue
            except OSError as err:
                _fail(err, self.lock, self.option)
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            self._locked = True
            return self
        raise GearInputError(self.option, str(self.path), "cannot be locked")

    def __exit__(self, *exc) -> None:
        self.staged.clear()
        if self._locked:
            self.lock.unlink(missing_ok=True)
            self._locked = False

    def add(self, name: str, data: bytes) -> Path:
        """Stage a file (bytes); returns the path it will have once published."""
        self.staged[name] = data
        return self.path / name

    def publish(self) -> list[Path]:
        """Write every staged file: into a hidden staging folder, then renamed in one by one
        (a new folder is renamed in whole, so it appears complete or not at all)."""
        stage = self.parent / f".{self.path.name}.{os.getpid()}.staging"
        try:
            shutil.rmtree(stage, ignore_errors=True)
            stage.mkdir()
            for name, data in self.staged.items():
                with (stage / name).open("wb") as fh:
                    fh.write(data)
                    fh.flush()
                    os.fsync(fh.fileno())
            if not self.path.exists():
                os.replace(stage, self.path)
            else:
                for name in self.staged:
                    os.replace(stage / name, self.path / name)
        except OSError as err:
            _fail(err, self.path, self.option)
        finally:
            shutil.rmtree(stage, ignore_errors=True)
        return [self.path / name for name in self.staged]
