"""``gearjax cache``: the persistent caches (compiled XLA programs, traced programs): where
they are; clear them."""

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

    from ..cache_dirs import cache_dir

    # with GEARJAX_CACHE_DIR the traced programs lie inside the compiled ones' folder
    folders = [Path(cache_folder())]
    if not Path(cache_dir("programs")).is_relative_to(folders[0]):
        folders.append(Path(cache_dir("programs")))
    files = [f for d in folders if d.exists() for f in d.rglob("*") if f.is_file()]
    size = sum(f.stat().st_size for f in files)
    shown = " and ".join(str(d) for d in folders)
    if args.action == "clear":
        for folder in folders:
            shutil.rmtree(folder, ignore_errors=True)
        print(f"removed {len(files)} cached programs ({size / 1e6:.1f} MB) from {shown}")
    else:
        print(f"{shown}: {len(files)} cached programs, {size / 1e6:.1f} MB")
