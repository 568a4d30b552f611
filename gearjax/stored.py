"""Traced programs kept between runs, so that a second run skips Python's tracing and lowering.

JAX's persistent compilation cache (:func:`gearjax.enable_compilation_cache`) keeps the
*compiled* XLA programs, but each run still traces the Python code and lowers it to StableHLO
before it can find them: for the nonlinear sweep's scan that is about 3 s of every run
(``experiments/benchmarks/RESULTS.md``). :func:`stored_jit` is ``equinox.filter_jit`` that
also keeps the lowered program on disk (``jax.export``) and, in a later run with the same
inputs, calls the stored one instead of tracing again.

A stored program is found by a key (:mod:`gearjax.stored_key`) that holds everything the
trace depends on: the function's module, name and line, a hash of gearjax's own source files,
the versions of JAX and the libraries whose code is traced (equinox, diffrax, optimistix,
lineax, interpax), JAX's trace settings (float64 among them), the backend, the structure and
the static values of the arguments, and each array's shape, dtype and placement. Where a
static value has no stable text (a function or object printed by its address), an argument's
type comes from outside gearjax and those libraries (a user's class: its code is not in the
key), the inputs are being traced (under ``jax.grad``, ``jax.vmap`` or another ``jit``), the
function is not gearjax's own, or anything goes wrong in exporting, the plain ``filter_jit``
runs: the results never depend on the store. Exported programs are bit-for-bit the traced
ones (``tests/test_stored.py``).

The store is on where the compilation cache is on (the CLI, unless ``--no-cache``; a script
after :func:`gearjax.enable_compilation_cache`), in ``cache_dir("programs")``;
``gearjax cache clear`` empties it.

A program that can be keyed but not exported runs as the plain jit (traced in every run);
``GEARJAX_STORE_STRICT=1`` makes that an error (:class:`NotStorableError`), as the test suite
does, so that a change that makes a solver's program unstorable fails the tests.

A first call that traces and compiles (nothing stored for it yet, or no store) and takes
longer than :data:`NOTICE_AFTER` seconds is announced through :func:`set_notice`'s callback:
``compiling the nonlinear sweep's speed scan ...`` when it passes that time, and how long it
took when it is done. The CLI prints these on stderr when it is a terminal, so that a
progress bar does not sit at 0 % without a word while the first chunk compiles. A program
loaded from the store is not announced (its XLA program comes from the compilation cache).
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import functools
import importlib
import json
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from .cache_prune import touch
from .stored_key import key as _key

_folder: Path | None = None
_loaded: dict[str, tuple | None] = {}  # key -> (program, results' layout); None: not storable
# (a key is here once its first call is done)
_locks: dict[str, threading.Lock] = {}  # key -> the lock of its first call
_locks_lock = threading.Lock()
_notice: Callable[[str], None] | None = None


def notice_delay(text: str | None) -> float | None:
    """``GEARJAX_COMPILE_NOTICE_AFTER``'s seconds (default 1), None where it is not a finite
    number >= 0 (the CLI refuses it then)."""
    try:
        value = float("1.0" if text is None else text)
    except ValueError:
        return None
    return value if 0 <= value < float("inf") else None


_delay = notice_delay(os.environ.get("GEARJAX_COMPILE_NOTICE_AFTER"))
NOTICE_AFTER = 1.0 if _delay is None else _delay
"""Seconds a first call may trace and compile before it is announced (the environment
variable ``GEARJAX_COMPILE_NOTICE_AFTER`` sets it; 0 announces every one)."""



def enable(folder: str | os.PathLike | None) -> None:
    """Keep programs in ``folder`` (None: keep none)."""
    global _folder
    _folder = None if folder is None else Path(folder)


def set_notice(callback: Callable[[str], None] | None) -> None:
    """Announce slow first calls (tracing and compiling) to ``callback(text)``; None: not at
    all (the default). The callback may be called from a timer thread."""
    global _notice
    _notice = callback


class _Announced:
    """``with _Announced(label): ...`` tells :data:`_notice` about the block once it has run
    for :data:`NOTICE_AFTER` seconds, and again when it ends."""

    def __init__(self, label: str):
        self.label, self.shown = label, False

    def _show(self):
        self.shown = True
        self.callback(f"compiling {self.label} (first use of these settings and shapes) ...")

    def __enter__(self):
        self.callback = _notice
        if self.callback is not None:
            self.start = time.monotonic()
            self.timer = threading.Timer(NOTICE_AFTER, self._show)
            self.timer.daemon = True
            self.timer.start()
        return self

    def __exit__(self, *exc):
        if self.callback is None:
            return
        self.timer.cancel()
        self.timer.join()
        if self.shown and exc[0] is None:
            self.callback(f"compiled {self.label} in {time.monotonic() - self.start:.1f} s")


def stored_jit(fun: Callable | None = None, *, label: str | None = None) -> Callable:
    """``equinox.filter_jit(fun)`` whose traced program is kept between runs (module
    docstring). Array arguments are the program's inputs; everything else is static. The
    results may be arrays, Python numbers, tuples, lists, dicts and equinox modules. ``fun``
    must be a function of gearjax's own (elsewhere this is plain ``filter_jit``). ``label``
    names the program in the compile notices (default: the function's name);
    ``@stored_jit(label=...)`` decorates with one.

    The result has ``precompile(*args, **kwargs)``: the first call's loading or tracing and
    its compile, for arguments of the call's shapes and placement, without running it; a
    caller runs it in a thread beside other work, and joins the thread before the call."""
    if fun is None:
        return functools.partial(stored_jit, label=label)
    jitted = eqx.filter_jit(fun)
    code = getattr(fun, "__code__", None)
    if code is None or not getattr(fun, "__module__", "").startswith("gearjax."):
        return jitted  # only gearjax's own functions: their code is in the key
    name = f"{fun.__module__}.{fun.__qualname__}:{code.co_firstlineno}"  # (lambdas apart)
    label = label or fun.__name__.strip("_").replace("_", " ")

    def first(args, kwargs, run: bool):
        """A call (``run``), or its program made ready without running it."""
        found = None if _folder is None and _notice is None else _key(name, (args, kwargs))
        if found is None:  # no store and no notices, or a call that cannot be keyed
            return jitted(*args, **kwargs) if run else _ready(None, (), jitted, args, kwargs)
        key, leaves, committed = found
        if key not in _loaded:
            # the first call of a key, one thread at a time: threads that need the same
            # program (the torque study's LTCA beside the sweep's) wait for one export and one
            # compile, and find it in _loaded once that first call is done
            with _first_call_lock(key):
                if key not in _loaded:
                    entry = _load(key) if _folder is not None else None
                    with _Announced(label) if entry is None else contextlib.nullcontext():
                        if entry is None and _folder is not None:
                            entry = _export(fun, (args, kwargs), leaves, key)
                        if not run:
                            _loaded[key] = _ready(entry, leaves, jitted, args, kwargs)
                            return None
                        results, _loaded[key] = _run(entry, leaves, committed, jitted, args,
                                                     kwargs)
                    return results
        if not run:
            return None
        results, _loaded[key] = _run(_loaded[key], leaves, committed, jitted, args, kwargs)
        return results

    @functools.wraps(fun)
    def call(*args, **kwargs):
        return first(args, kwargs, True)

    def precompile(*args, **kwargs) -> None:
        """Load or trace, and compile, the program for these arguments without running it,
        so that a later call with arguments of the same shapes and placement only runs.
        Safe in a thread beside other work: XLA compiles without holding Python's lock."""
        first(args, kwargs, False)

    call.precompile = precompile
    return call


def _first_call_lock(key: str) -> threading.Lock:
    with _locks_lock:
        return _locks.setdefault(key, threading.Lock())


def _ready(entry, leaves, jitted, args, kwargs):
    """:func:`_run` without running: the stored program ``entry`` compiled for ``leaves``
    (kept by JAX for the next call), else the plain jit compiled for ``args``; the entry to
    keep, as :func:`_run` gives it."""
    if entry is not None:
        try:
            entry[0].lower(*leaves).compile()
            return entry
        except Exception:  # as in _run: the plain jit then
            pass
    jitted.lower(*args, **kwargs).compile()
    return None


def _run(entry, leaves, committed, jitted, args, kwargs):
    """The results of the stored program ``entry`` on ``leaves``, and the entry to keep: the
    plain jit's results and None where there is no program or it does not fit this run."""
    if entry is None:
        return jitted(*args, **kwargs), None
    program, layout = entry
    try:
        results = program(*leaves)
        if not committed:
            # a stored program's results are placed on its device for good ("committed"),
            # where the plain jit's follow their uncommitted inputs (and may then meet
            # arrays on other devices): give them back as the plain jit would
            results = [jax.device_put(np.asarray(r)) for r in results]
        return _rebuild(layout, results), entry
    except Exception:  # a stored program that does not fit this run: trace afresh
        return jitted(*args, **kwargs), None


def _path(key: str, suffix: str) -> Path:
    return _folder / f"{key}{suffix}"


def _load(key: str):
    from jax import export

    try:
        layout = json.loads(_path(key, ".json").read_text())
        exported = export.deserialize(bytearray(_path(key, ".jaxexport").read_bytes()))
    except Exception:  # none yet, or a damaged or foreign file: export it (again)
        return None
    touch(_path(key, ".json"))  # (used now: gearjax.cache_prune keeps what is used)
    return jax.jit(exported.call), layout


def _export(fun: Callable, args, leaves: list, key: str):
    """Trace ``fun`` on ``args``, keep the program and return it with the results' layout;
    None where it cannot be exported (then the caller runs the plain ``filter_jit``)."""
    from jax import export

    dynamic, static = eqx.partition(args, eqx.is_array)
    treedef = jax.tree_util.tree_structure(dynamic)
    layout = []

    def flat(*arrays):
        a, k = eqx.combine(jax.tree_util.tree_unflatten(treedef, arrays), static)
        results = []
        layout.append(_describe(fun(*a, **k), results))
        return results

    try:
        exported = export.export(jax.jit(flat))(*leaves)
        data = exported.serialize()
    except Exception as exc:
        if os.environ.get(STRICT_ENVIRONMENT, "").strip() == "1":
            raise NotStorableError(f"{fun.__module__}.{fun.__qualname__}: its traced program "
                                   f"cannot be stored ({type(exc).__name__}: {exc})") from exc
        return None
    try:
        _folder.mkdir(parents=True, exist_ok=True)
        for suffix, content in ((".json", json.dumps(layout[0]).encode()), (".jaxexport", data)):
            tmp = _path(key, f".{os.getpid()}.tmp")
            tmp.write_bytes(content)
            os.replace(tmp, _path(key, suffix))
    except OSError:  # a read-only cache: use it in this run only
        pass
    return jax.jit(exported.call), layout[0]


class _NotStorable(Exception):
    pass


STRICT_ENVIRONMENT = "GEARJAX_STORE_STRICT"
"""1: a program that cannot be stored is an error (:class:`NotStorableError`); 0 or unset: it
runs as the plain jit."""


class NotStorableError(RuntimeError):
    """With ``GEARJAX_STORE_STRICT=1`` (the test suite sets it): a program of gearjax's own
    that could be keyed but not exported (a host callback, or a custom call without
    ``jax.export``'s compatibility guarantee, such as a LAPACK QR). Without it such a program
    runs as the plain ``filter_jit``, traced and compiled in every run: silently slow."""


def _describe(tree, arrays: list):
    """A JSON description of the results ``tree`` with its arrays appended to ``arrays``."""
    if isinstance(tree, jax.Array | np.ndarray | jax.core.Tracer):
        arrays.append(tree)
        return {"a": len(arrays) - 1}
    if tree is None:
        return None
    if type(tree) in (bool, int, float, str):  # (not NumPy's scalars: their text differs)
        return {"v": repr(tree)}
    if isinstance(tree, tuple | list):
        return {"t" if isinstance(tree, tuple) else "l": [_describe(x, arrays) for x in tree]}
    if isinstance(tree, dict) and all(isinstance(k, str) for k in tree):
        return {"d": {k: _describe(v, arrays) for k, v in tree.items()}}
    if isinstance(tree, eqx.Module) and "<locals>" not in type(tree).__qualname__:
        return {"m": f"{type(tree).__module__}:{type(tree).__qualname__}",
                "f": {f.name: _describe(getattr(tree, f.name), arrays)
                      for f in dataclasses.fields(tree)}}
    raise _NotStorable(type(tree).__qualname__)


def _rebuild(layout, arrays: list):
    """The results that :func:`_describe` described."""
    if layout is None:
        return None
    if "m" in layout:
        module, qualname = layout["m"].split(":")
        cls = importlib.import_module(module)
        for part in qualname.split("."):
            cls = getattr(cls, part)
        tree = object.__new__(cls)  # as equinox rebuilds a module from its leaves
        for name, field in layout["f"].items():
            object.__setattr__(tree, name, _rebuild(field, arrays))
        return tree
    ((kind, value),) = layout.items()
    if kind == "a":
        return arrays[value]
    if kind == "v":
        return ast.literal_eval(value)
    if kind in ("t", "l"):
        items = [_rebuild(x, arrays) for x in value]
        return tuple(items) if kind == "t" else items
    return {k: _rebuild(v, arrays) for k, v in value.items()}
