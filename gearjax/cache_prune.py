"""Keep the caches between runs bounded: the least recently used entries go first.

Every gearjax version (and every change of its source) traces and compiles its programs
afresh, under new keys, so the compiled XLA programs (JAX's persistent cache) and the traced
programs (:mod:`gearjax.stored`) of earlier versions would pile up for good. At most once a
day (a stamp file in the cache folder), :func:`prune_if_due` removes the least recently used
entries until both caches together hold at most three quarters of :func:`limit_bytes`, once
they hold more than it. Recency is a file's access or modification time, whichever is later:
a stored program's is renewed when it is loaded (:func:`touch`); an XLA program's access time
is kept by the filesystem (with ``relatime``, at least once a day).

Only the caches' own files are considered (:data:`gearjax.cache_dirs.ENTRIES`), so a
``GEARJAX_CACHE_DIR`` that also holds other files keeps them. An entry that another process
is reading when it is removed is compiled or traced again there (a missing entry is a miss).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from .cache_dirs import ENTRIES

DEFAULT_LIMIT_MB = 1024
"""Both caches together may hold this many megabytes (``GEARJAX_CACHE_MAX_MB`` sets it; the
main job's programs take about 4 MB, a run of the whole test suite about 60 MB)."""

STAMP = ".gearjax-pruned"
EVERY_S = 86400.0
"""Seconds between two prunings."""

ENVIRONMENT = "GEARJAX_CACHE_MAX_MB"


def valid_limit(text: str) -> bool:
    """Whether ``GEARJAX_CACHE_MAX_MB``'s text is a finite number >= 0 (the CLI refuses it
    otherwise)."""
    try:
        return 0 <= float(text) < float("inf")
    except ValueError:
        return False


def limit_bytes() -> int | None:
    """The limit in bytes from ``GEARJAX_CACHE_MAX_MB`` (unset or empty:
    :data:`DEFAULT_LIMIT_MB`); None for no limit: ``0``, or a value that is not a number >= 0."""
    text = os.environ.get(ENVIRONMENT, "").strip() or str(DEFAULT_LIMIT_MB)
    if not valid_limit(text) or float(text) == 0:
        return None
    return int(float(text) * 1e6)


def _entries(xla: Path, programs: Path) -> list[tuple[float, int, list[Path]]]:
    """``(last use, bytes, files)`` of every cache entry: an XLA program (its ``-cache`` file
    and, where JAX keeps one, its ``-atime`` file), a stored program (``.jaxexport`` and
    ``.json``); the files are those of :data:`gearjax.cache_dirs.ENTRIES`, an entry's files
    those that differ only in the pattern's suffix."""
    groups: dict[tuple[str, str], list[Path]] = {}
    for kind, folder in (("xla", xla), ("programs", programs)):
        if not folder.is_dir():
            continue
        suffixes = [pattern.removeprefix("*") for pattern in ENTRIES[kind]]
        for f in folder.iterdir():
            for suffix in suffixes:
                if f.name.endswith(suffix) and f.is_file():
                    groups.setdefault((kind, f.name[:-len(suffix)]), []).append(f)
    out = []
    for files in groups.values():
        used, size, kept = 0.0, 0, []
        for f in files:
            try:
                st = f.stat()
            except OSError:  # removed meanwhile
                continue
            used, size = max(used, st.st_atime, st.st_mtime), size + st.st_size
            kept.append(f)
        if kept:
            out.append((used, size, kept))
    return out


def prune(xla: str | os.PathLike, programs: str | os.PathLike, limit: int) -> tuple[int, int]:
    """Remove the least recently used entries of the two caches while they hold more than
    ``limit`` bytes, down to three quarters of it; ``(entries removed, bytes removed)``."""
    entries = sorted(_entries(Path(xla), Path(programs)), key=lambda e: e[0])
    total = sum(size for _, size, _ in entries)
    if total <= limit:
        return 0, 0
    removed = freed = 0
    for _, size, files in entries:
        if total - freed <= 0.75 * limit:
            break
        for f in files:
            try:
                f.unlink()
            except OSError:
                pass
        removed, freed = removed + 1, freed + size
    return removed, freed


def prune_if_due(xla: str, programs: str, now: float | None = None) -> tuple[int, int] | None:
    """:func:`prune` where the last pruning (the stamp in ``xla``) is a day old or there was
    none, and there is a limit; None where it was not due. Never raises (a read-only cache
    is left as it is)."""
    limit = limit_bytes()
    if limit is None:
        return None
    stamp = Path(xla) / STAMP
    now = time.time() if now is None else now
    try:
        if now - stamp.stat().st_mtime < EVERY_S:
            return None
    except OSError:  # no stamp yet
        pass
    try:
        stamp.touch()
        os.utime(stamp, (now, now))
        return prune(xla, programs, limit)
    except OSError:
        return None


def touch(path: Path) -> None:
    """Mark a cache entry as used now (its modification time)."""
    try:
        os.utime(path)
    except OSError:
        pass
