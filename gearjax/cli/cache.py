"""``gearjax cache``: the persistent caches (compiled XLA programs, traced programs, parsed
units): where they are; clear them."""

from __future__ import annotations

from pathlib import Path

from ..cache_dirs import ENTRIES as _ENTRIES
from ..cache_dirs import enable_compilation_cache as enable_compilation_cache
from ..cache_prune import ENVIRONMENT, STAMP, limit_bytes


def add_parser(sub) -> None:
    p = sub.add_parser("cache", help="the compilation cache: where it is, or clear it")
    p.add_argument("action", choices=("info", "clear"), nargs="?", default="info",
                   help="info (default) or clear")
    p.set_defaults(func=run)


def cache_folder() -> str:
    """Where compiled XLA programs are kept: ``GEARJAX_CACHE_DIR``, else the user cache folder."""
    from ..cache_dirs import cache_dir

    return cache_dir("xla")


def _folders() -> dict[str, Path]:
    from ..cache_dirs import cache_dir

    return {kind: Path(cache_dir(kind)) for kind in _ENTRIES}


def _entries(folders: dict[str, Path]) -> list[Path]:
    return [f for kind, folder in folders.items() if folder.is_dir()
            for pattern in _ENTRIES[kind] for f in folder.glob(pattern) if f.is_file()]


def run(args) -> None:
    folders = _folders()
    files = _entries(folders)
    size = sum(f.stat().st_size for f in files)
    # with GEARJAX_CACHE_DIR the other caches lie inside the compiled programs' folder
    shown = " and ".join(str(d) for kind, d in folders.items() if kind == "xla"
                         or not d.is_relative_to(folders["xla"]))
    if args.action == "clear":
        for f in files:
            f.unlink(missing_ok=True)
        (folders["xla"] / STAMP).unlink(missing_ok=True)
        for folder in sorted(folders.values(), key=lambda d: -len(d.parts)):
            try:
                folder.rmdir()  # only where nothing else is left in it
            except OSError:
                pass
        print(f"removed {len(files)} cached files ({size / 1e6:.1f} MB) from {shown}")
    else:
        limit = limit_bytes()
        kept = ("no limit" if limit is None else f"at most {limit / 1e6:.6g} MB kept, the least "
                "recently used going first")
        print(f"{shown}: {len(files)} cached files, {size / 1e6:.1f} MB ({kept}; "
              f"{ENVIRONMENT} sets it)")
