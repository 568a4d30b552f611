"""``gearjax cache``: the persistent XLA compilation cache (where it is; clear it)."""

from __future__ import annotations

import os


def add_parser(sub) -> None:
    p = sub.add_parser("cache", help="the compilation cache: where it is, or clear it")
    p.add_argument("action", choices=("info", "clear"), nargs="?", default="info",
                   help="info (default) or clear")
    p.set_defaults(func=run)


def cache_folder() -> str:
    """Where compiled XLA programs are kept: ``GEARJAX_CACHE_DIR``, else the user cache folder."""
    from ..cache_dirs import cache_dir

    return cache_dir("xla")


def enable_compilation_cache() -> None:
    """Keep compiled XLA programs between runs, so a second run compiles nothing it did before."""
    import jax

    folder = cache_folder()
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:  # a read-only home: run without the cache
        return
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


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
