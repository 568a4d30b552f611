"""Where gearjax keeps what it caches between runs (compiled XLA programs, parsed units)."""

from __future__ import annotations

import os

ENTRIES = {"xla": ("*-cache", "*-atime"), "programs": ("*.jaxexport", "*.json"),
           "units": ("*.json", "*.pickle")}
"""The files each cache writes (JAX's compilation cache, :mod:`gearjax.stored`, pint): what
``gearjax cache clear`` removes and :mod:`gearjax.cache_prune` weighs, and nothing else, so a
``GEARJAX_CACHE_DIR`` that also holds other files (a home folder typed by mistake) keeps
them."""


def cache_dir(kind: str) -> str:
    """The folder for one kind of cache: ``xla`` (compiled programs), ``programs`` (traced
    programs, :mod:`gearjax.stored`) or ``units`` (pint's parsed definitions). With
    ``GEARJAX_CACHE_DIR`` set, the compiled programs lie in that folder itself and the others
    in a subfolder of it; otherwise all lie in the user cache folder's ``gearjax/<kind>``."""
    root = os.environ.get("GEARJAX_CACHE_DIR")
    if root:
        return root if kind == "xla" else os.path.join(root, kind)
    from platformdirs import user_cache_dir

    return os.path.join(user_cache_dir("gearjax"), kind)


def enable_compilation_cache() -> None:
    """Keep compiled XLA programs between runs (JAX's persistent compilation cache, in
    ``cache_dir("xla")``), so a second run compiles nothing it compiled before. The CLI does
    this on every command (``--no-cache`` turns it off); call it at the top of a notebook or
    script for the same (``gearjax.enable_compilation_cache()``). The traced programs are
    kept too (:mod:`gearjax.stored`), so a second run does not trace them again either."""
    import jax

    from . import stored
    from .cache_prune import prune_if_due

    folder = cache_dir("xla")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:  # a read-only home: run without the cache
        return
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    stored.enable(cache_dir("programs"))
    # (once a day: the least recently used entries beyond GEARJAX_CACHE_MAX_MB go)
    prune_if_due(folder, cache_dir("programs"))
