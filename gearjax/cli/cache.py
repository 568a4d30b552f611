"""``gearjax cache``: the persistent XLA compilation cache (where it is; clear it)."""

from __future__ import annotations

from ..cache_dirs import enable_compilation_cache as enable_compilation_cache


def add_parser(sub) -> None:
    p = sub.add_parser("cache", help="the compilation cache: where it is, or clear it")
    p.add_argument("action", choices=("info", "clear"), nargs="?", default="info",
                   help="info (default) or clear")
    p.set_defaults(func=run)


def cache_folder() -> str:
    """Where compiled XLA programs are kept: ``GEARJAX_CACHE_DIR``, else the user cache folder."""
    from ..cache_dirs import cache_dir

    return cache_dir("xla")


def run(args) -> None:
    import shutil
    from pathlib import Path

    folder = Path(cache_folder())
    files = [f for f in folder.rglob("*") if f.is_file()] if folder.exists() else []
    size = sum(f.stat().st_size for f in files)
    if args.action == "clear":
        shutil.rmtree(folder, ignore_errors=True)
        print(f"removed {len(files)} cached programs ({size / 1e6:.1f} MB) from {folder}")
    else:
        print(f"{folder}: {len(files)} cached programs, {size / 1e6:.1f} MB")
