"""XLA's CPU code generator for gearjax's programs: the older fusion emitters, which compile
them in about two thirds of the time.

gearjax's programs are loops (scans over speed, Newton iterations, substep maps) around small
elementwise fusions. With jaxlib 0.10.2 on a 2-core CPU, XLA's newer MLIR fusion emitters,
its default, spent 59-74 s compiling the programs of ``tests/test_dynamics.py`` and
``tests/test_stiffness.py`` (cold caches, four runs), and its older emitters
(``--xla_cpu_use_fusion_emitters=false``) 40-45 s in runs alternating with those. The results
agree to rounding: ``sweep.nc`` of the main job within 1e-12 of each variable's largest value,
the discrete verdicts (period, stability, contact loss) and the figures identical. Warm run
times were the same within this machine's noise (``experiments/benchmarks/RESULTS.md``,
session 19).

:func:`prefer_older_fusion_emitters` adds the flag to ``XLA_FLAGS`` when gearjax is imported,
before JAX starts its backend (XLA reads the variable then), and only where it is safe:

- only for the jaxlib versions in :data:`TESTED_JAXLIB` (later XLA versions are reported to
  have removed the flag, and XLA aborts the process on a flag it does not know);
- not where ``XLA_FLAGS`` names the flag already (the user chose);
- not where JAX's backend is running already (too late: the variable would then misname
  the compiled programs in the compilation cache's keys);
- not where ``GEARJAX_XLA_OLDER_EMITTERS=0``; ``=1`` applies it to any jaxlib version.
"""

from __future__ import annotations

import os
import sys
from collections.abc import MutableMapping

FLAG = "--xla_cpu_use_fusion_emitters=false"
TESTED_JAXLIB = ("0.10.2",)
"""The jaxlib versions this flag was measured with (and is known to exist in)."""

ENVIRONMENT = "GEARJAX_XLA_OLDER_EMITTERS"


def prefer_older_fusion_emitters(environ: MutableMapping[str, str] | None = None,
                                 jaxlib_version: str | None = None,
                                 backend_started: bool | None = None) -> bool:
    """Add :data:`FLAG` to ``XLA_FLAGS`` where it is safe (see the module docstring); True
    where it was added. ``environ``, ``jaxlib_version`` and ``backend_started`` stand in for
    ``os.environ``, the installed jaxlib and the state of JAX's backend (tests)."""
    environ = os.environ if environ is None else environ
    chosen = environ.get(ENVIRONMENT, "").strip()
    if chosen == "0":
        return False
    flags = environ.get("XLA_FLAGS", "")
    started = _backend_started() if backend_started is None else backend_started
    if "xla_cpu_use_fusion_emitters" in flags or started:
        return False
    if jaxlib_version is None:
        try:
            from jaxlib.version import __version__ as jaxlib_version
        except ImportError:  # (no jaxlib: importing jax will say so)
            return False
    if chosen != "1" and jaxlib_version not in TESTED_JAXLIB:
        return False
    environ["XLA_FLAGS"] = f"{flags} {FLAG}".strip()
    return True


def _backend_started() -> bool:
    bridge = sys.modules.get("jax._src.xla_bridge")
    return bool(getattr(bridge, "_backends", None))
