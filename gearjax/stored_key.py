"""The key of a stored program (:mod:`gearjax.stored`): everything its trace depends on.

The function's module, name and line, a hash of gearjax's own source files, the versions of
JAX and the libraries whose code is traced, JAX's trace settings (float64 among them), the
backend, the structure and the static values of the arguments, and each array's shape, dtype
and placement. A call that cannot be keyed (traced inputs, a static value printed by its
address, a type from outside gearjax and those libraries) has no key, and runs as the plain
jit. Module constants changed at run time are not in the key (only the source text is).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import equinox as eqx
import jax

_TRACED_LIBRARIES = ("jax", "jaxlib", "equinox", "diffrax", "optimistix", "lineax", "interpax")
_KNOWN = frozenset({"gearjax", "builtins", "numpy", *_TRACED_LIBRARIES})  # (argument types)
_keys: dict[tuple, str | None] = {}  # a call's signature -> its key


@functools.cache
def _environment() -> str:
    """What every trace depends on besides its arguments: gearjax's source and the versions
    of the traced libraries."""
    from importlib.metadata import PackageNotFoundError, version

    digest = hashlib.sha256()
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    for name in _TRACED_LIBRARIES:
        try:
            digest.update(f"{name}={version(name)};".encode())
        except PackageNotFoundError:
            digest.update(f"{name}=none;".encode())
    return digest.hexdigest()


def _node_types(treedef):
    data = treedef.node_data()
    if data is not None:
        yield data[0]
    for child in treedef.children():
        yield from _node_types(child)


def _settings() -> str:
    """JAX's settings that change a trace (those its own jit cache is keyed on), as text."""
    try:
        from jax._src.config import trace_context

        values = trace_context()
    except Exception:  # another JAX: its float64 flag, at least
        values = (jax.config.jax_enable_x64,)
    shown = (repr(v) for v in values)
    return ";".join(v for v in shown if " at 0x" not in v)


def key(name: str, args) -> tuple[str, list, bool] | None:
    """The stored program's key, the flat array arguments and whether any of them is placed
    on a device for good ("committed"); None where the call cannot be stored: traced inputs,
    a static value without a stable text, or a type defined outside gearjax and the libraries
    it traces (a user's own class: its code is not in the key)."""
    dynamic, static = eqx.partition(args, eqx.is_array)
    leaves, treedef = jax.tree_util.tree_flatten(dynamic)
    if any(isinstance(leaf, jax.core.Tracer) for leaf in leaves):
        return None
    static_leaves, static_def = jax.tree_util.tree_flatten(static)
    # (the text below takes milliseconds for a large model: once per signature in a run)
    avals = tuple((leaf.shape, leaf.dtype, getattr(leaf, "weak_type", False),
                   getattr(leaf, "sharding", None), getattr(leaf, "committed", False))
                  for leaf in leaves)
    signature = (name, treedef, static_def, tuple(static_leaves), avals)
    try:
        found = _keys[signature]
    except KeyError:
        found = _keys[signature] = _key_text(name, treedef, static_def, static_leaves, leaves)
    except TypeError:  # an unhashable static value
        found = _key_text(name, treedef, static_def, static_leaves, leaves)
    return None if found is None else (found, leaves, any(a[-1] for a in avals))


def _key_text(name, treedef, static_def, static_leaves, leaves) -> str | None:
    types = {*_node_types(treedef), *_node_types(static_def), *map(type, static_leaves)}
    if any(t.__module__.partition(".")[0] not in _KNOWN for t in types):
        return None
    parts = [name, _environment(), _settings(), jax.default_backend(), str(treedef),
             str(static_def), *(f"{type(s).__qualname__}:{s!r}" for s in static_leaves)]
    for leaf in leaves:
        sharding = getattr(leaf, "sharding", None)
        parts.append(f"{jax.typeof(leaf)!r}@{sharding!r}")
    text = "\n".join(parts)
    if " at 0x" in text:  # printed by its address: not the same in the next run
        return None
    return hashlib.sha256(text.encode()).hexdigest()
