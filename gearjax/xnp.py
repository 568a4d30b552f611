"""``jax.numpy`` where an argument is a JAX array (traced ones included), NumPy otherwise.

The geometry (:mod:`gearjax.geometry`, :mod:`gearjax.tooth`) and the potential-energy tooth
stiffness (:mod:`gearjax.stiffness.energy`) are written once with these functions. On concrete
design data (a pair made by :func:`gearjax.make_pair` holds NumPy leaves) it then runs in
NumPy, without compiling and loading a small XLA program for every operation of the checks and
the summary (about 20 of them, 0.25 s of every command with a warm cache, 0.8 s with a cold
one); under ``jit``, ``vmap`` and ``grad`` its inputs are JAX arrays, and it is traced as
before. The two agree to rounding (a few ulp).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

pi = np.pi


def namespace(*args, **kwargs):
    """``jax.numpy`` where any argument (in any container) is a JAX array, else ``numpy``."""
    jax_in = any(isinstance(leaf, jax.Array)
                 for leaf in jax.tree_util.tree_leaves((args, kwargs)))
    return jnp if jax_in else np


def eager_namespace(*args, **kwargs):
    """``numpy`` unless an argument holds a tracer (inside ``jit``, ``grad`` or ``vmap``), else
    ``jax.numpy``: for code that gets concrete JAX arrays (a compiled program's results) and
    would otherwise run every operation on them as a small XLA program of its own."""
    traced = any(isinstance(leaf, jax.core.Tracer)
                 for leaf in jax.tree_util.tree_leaves((args, kwargs)))
    return jnp if traced else np


def _either(name: str):
    def function(*args, **kwargs):
        return getattr(namespace(*args, **kwargs), name)(*args, **kwargs)

    function.__name__ = function.__qualname__ = name
    function.__doc__ = f"``jax.numpy.{name}`` for JAX arrays, ``numpy.{name}`` otherwise."
    return function


abs = _either("abs")  # noqa: A001 (the array function of that name)
arange = _either("arange")
arccos = _either("arccos")
asarray = _either("asarray")
broadcast_to = _either("broadcast_to")
clip = _either("clip")
cos = _either("cos")
hypot = _either("hypot")
maximum = _either("maximum")
minimum = _either("minimum")
mod = _either("mod")
ones_like = _either("ones_like")
sign = _either("sign")
sin = _either("sin")
sqrt = _either("sqrt")
sum = _either("sum")  # noqa: A001
tan = _either("tan")
tensordot = _either("tensordot")
