"""Where gearjax keeps what it caches between runs (compiled XLA programs, parsed units)."""

from __future__ import annotations

import os


def cache_dir(kind: str) -> str:
    """The folder for one kind of cache: ``xla`` (compiled programs) or ``units`` (pint's
    parsed definitions). With ``GEARJAX_CACHE_DIR`` set, the compiled programs lie in that
    folder itself and the others in a subfolder of it; otherwise all lie in the user cache
    folder's ``gearjax/<kind>``."""
    root = os.environ.get("GEARJAX_CACHE_DIR")
    if root:
        return root if kind == "xla" else os.path.join(root, kind)
    from platformdirs import user_cache_dir

    return os.path.join(user_cache_dir("gearjax"), kind)
