"""Command-line interface: ``gearjax <command> ...``, one module per command.

The CLI only parses, calls the library and writes files. Exit status and stderr:

* 0: done;
* 1: an output could not be written (full disk, I/O error): one line naming the file;
* 2: bad input: one line naming the option or file key, the value as typed, what is allowed;
* 3: the solve failed or the point is unstable (no steady state), or a fit did not converge;
* 130: interrupted (Ctrl-C): one line.

On a terminal, a program that compiles for more than a second on its first use is announced
on stderr (``gearjax: compiling the nonlinear sweep's speed scan ...``, then how long it took),
above the progress bar where there is one; ``sweep --quiet`` leaves these out with the bar, and
``GEARJAX_COMPILE_NOTICES=1`` (or ``0``) shows (or hides) them wherever stderr goes.

No traceback in any of these cases, and no partial output file: every file is written to a
temporary name and renamed when complete (:mod:`gearjax.writing`).
"""

from __future__ import annotations

import atexit
import os
import sys

from .. import stored
from ..errors import GearInputError, OutputError, SolverError, UnstableError
from . import cache, fit, geometry, simulate, stiffness, sweep
from .cache import cache_folder as cache_folder
from .common import Parser

_COMMANDS = (geometry, stiffness, simulate, sweep, fit, cache)

_LIBRARY_KEYS = {
    "speed": "--speed-rpm", "speed_rpm": "--speed-rpm", "mu": "--mu",
    "damping_ratio": "--damping-ratio", "torque": "--torque",
    "samples_per_cycle": "--samples-per-cycle", "cycles": "--cycles", "fit": "--fit",
    "preset": "--preset", "friction_law": "--friction-law",
}
"""Library argument names and the CLI options that set them, for error messages."""


def build_parser() -> Parser:
    from .. import __version__

    parser = Parser(prog="gearjax", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"gearjax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in _COMMANDS:
        command.add_parser(sub)
    parser.commands = sub.choices
    for name, sp in sub.choices.items():
        if name != "cache":
            sp.add_argument("--no-cache", action="store_true",
                            help="do not read or write the compilation cache "
                            "(default: on, in the folder 'gearjax cache' names)")
    return parser


def _message(err: GearInputError) -> str:
    key = _LIBRARY_KEYS.get(err.key)
    if key is None:
        return str(err)
    return str(GearInputError(key, err.value, err.allowed))  # the option the user typed


def use_cpu_cores() -> None:
    """One XLA CPU device per core (at most 8), so that the independent lines of a nonlinear
    sweep and the chunks of a linear one run side by side. Left alone where the user chose
    (``JAX_NUM_CPU_DEVICES``, or ``--xla_force_host_platform_device_count`` in
    ``XLA_FLAGS``) or JAX has started its backend already."""
    if ("JAX_NUM_CPU_DEVICES" in os.environ
            or "host_platform_device_count" in os.environ.get("XLA_FLAGS", "")):
        return
    import jax

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        jax.config.update("jax_num_cpu_devices", max(1, min(cores or 1, 8)))
    except RuntimeError:  # the backend is up already (the CLI called from Python)
        pass


def _environment(name: str, valid, allowed: str) -> str | None:
    """The stripped value of the environment variable ``name`` (None where unset or blank),
    refused with ``allowed`` where ``valid(value)`` is false."""
    value = os.environ.get(name)
    if value is None or not value.strip():
        return None
    if not valid(value.strip()):
        raise GearInputError(name, value, allowed)
    return value.strip()


def _check_xla_choice() -> None:
    """``GEARJAX_XLA_OLDER_EMITTERS`` (:mod:`gearjax.xla_options`) is 0, 1 or unset."""
    from ..xla_options import ENVIRONMENT

    _environment(ENVIRONMENT, lambda v: v in ("0", "1"), "must be 1 (XLA's older CPU fusion "
                 "emitters with any jaxlib), 0 (XLA's default) or unset (the older ones with the "
                 "jaxlib versions they were measured with)")


def _check_cache_limit() -> None:
    """``GEARJAX_CACHE_MAX_MB`` (:mod:`gearjax.cache_prune`) is a number >= 0 or unset."""
    from ..cache_prune import DEFAULT_LIMIT_MB, ENVIRONMENT, valid_limit

    _environment(ENVIRONMENT, valid_limit, "must be a number of megabytes >= 0 that the caches "
                 f"may hold (0: no limit; unset: {DEFAULT_LIMIT_MB})")


def _check_store_strict() -> None:
    """``GEARJAX_STORE_STRICT`` (:mod:`gearjax.stored`) is 0, 1 or unset."""
    _environment(stored.STRICT_ENVIRONMENT, lambda v: v in ("0", "1"), "must be 1 (a program "
                 "that cannot be stored is an error), 0 or unset (it runs unstored)")


def _notices_wanted(args) -> bool:
    """Compile notices on a terminal (not with ``--quiet``); ``GEARJAX_COMPILE_NOTICES=1``
    or ``0`` decides instead where set (a log file, a pipe: stderr then stays the error line
    alone)."""
    _environment("GEARJAX_COMPILE_NOTICE_AFTER", lambda v: stored.notice_delay(v) is not None,
                 "must be a number of seconds >= 0 (or unset: 1)")
    chosen = _environment("GEARJAX_COMPILE_NOTICES", lambda v: v in ("0", "1"),
                          "must be 1 (show), 0 (hide) or unset (shown on a terminal)")
    if getattr(args, "quiet", False):
        return False
    if chosen is not None:
        return chosen == "1"
    return sys.stderr.isatty()


def _notice(text: str) -> None:
    """A stage message on stderr, above a progress bar if one is shown."""
    from tqdm import tqdm

    tqdm.write(f"gearjax: {text}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit status (see the module docstring)."""
    use_cpu_cores()
    try:
        _check_xla_choice()
        _check_cache_limit()
        _check_store_strict()
        parser = build_parser()
        args, extra = parser.parse_known_args(argv)
        if extra:  # name the command's own help, not the program's
            parser.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
        if not getattr(args, "no_cache", False) and args.command != "cache":
            cache.enable_compilation_cache()
        stored.set_notice(_notice if _notices_wanted(args) else None)
        args.func(args)
    except GearInputError as err:
        print(f"gearjax: error: {_message(err)}", file=sys.stderr)
        return 2
    except (UnstableError, SolverError) as err:
        print(f"gearjax: {type(err).__name__}: {err}", file=sys.stderr)
        return 3
    except OutputError as err:
        print(f"gearjax: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("gearjax: interrupted; no partial output was left", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0
    except RuntimeError as err:
        if "Unable to initialize backend" not in str(err):
            raise
        # JAX_PLATFORMS (or a broken installation) names a backend JAX cannot start
        text = str(err).split(" (set JAX_PLATFORMS")[0].rstrip(".")
        print(f"gearjax: error: JAX_PLATFORMS = {os.environ.get('JAX_PLATFORMS', '')!r}: "
              f"{text}; unset it for the CPU", file=sys.stderr)
        return 2
    finally:
        stored.set_notice(None)
    return 0


def run() -> None:
    """The ``gearjax`` console script: :func:`main`, then exit with its status.

    The process ends with ``os._exit`` once its streams are flushed. After an interrupt or an
    output error it ends at once: tearing down the interpreter while XLA's threads are
    mid-work can crash it. Otherwise the libraries' exit handlers run first (JAX's,
    matplotlib's); the interpreter's own teardown, which a finished command does not need
    (its files are written and renamed, the figure worker closed), is skipped: it took
    0.1-0.15 s of `geometry` and `stiffness` and 0.5-0.7 s of the main job.
    """
    code = main()
    _flush()
    if code not in (1, 130):
        atexit._run_exitfuncs()
        _flush()
    os._exit(code)


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
