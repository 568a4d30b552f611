"""gearjax: a differentiable JAX model of spur-gear-pair dynamics with sliding friction.

Importing gearjax turns on JAX's float64 mode (``jax_enable_x64``): transmission errors are
micrometres on top of metre-scale geometry, and single precision is not enough for them. It
also selects XLA's older CPU fusion emitters, which compile gearjax's programs faster, where
that is safe (:mod:`gearjax.xla_options`).
"""

import sys as _sys

from .xla_options import prefer_older_fusion_emitters as _prefer_older_fusion_emitters

_prefer_older_fusion_emitters()  # (before JAX starts its backend: gearjax/xla_options.py)

try:
    import jax as _jax
except ValueError as _err:  # a JAX_* environment variable JAX cannot read
    from .errors import jax_environment_error as _environment_error

    _bad = _environment_error(_err)
    if _bad is None:
        raise
    _argv = getattr(_sys, "orig_argv", [])
    if _argv[1:2] and (_argv[1].rsplit("/", 1)[-1] == "gearjax"
                       or _argv[1:3] == ["-m", "gearjax.cli"]):
        # the CLI, which cannot catch this itself (it is importing gearjax): one line, exit 2
        print(f"gearjax: error: {_bad}", file=_sys.stderr)
        raise SystemExit(2) from None
    raise _bad from None

_jax.config.update("jax_enable_x64", True)

from .cache_dirs import enable_compilation_cache as enable_compilation_cache  # noqa: E402
from .design import make_pair as make_pair  # noqa: E402
from .errors import GearInputError as GearInputError  # noqa: E402
from .errors import GeometryError as GeometryError  # noqa: E402
from .gearfile import load_pair as load_pair  # noqa: E402
from .gearfile import load_preset as load_preset  # noqa: E402
from .gearfile import preset_names as preset_names  # noqa: E402
from .geometry import Gear as Gear  # noqa: E402
from .geometry import GearPair as GearPair  # noqa: E402
from .geometry import geometry_summary as geometry_summary  # noqa: E402

__version__ = "0.1.0"
