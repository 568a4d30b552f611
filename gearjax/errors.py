"""Exception types raised for bad input.

Every error names the parameter (a key of a gear file, a CLI option or an API argument), the
value it got and what is allowed, so the message alone tells a user what to change.
"""

from __future__ import annotations


class GearInputError(ValueError):
    """Bad user input: a gear file, a table, an option or an API argument.

    Attributes:
        key: the parameter at fault, e.g. ``"pinion.outside_diameter"``.
        value: the offending value, as given.
        allowed: a short statement of what is allowed.
    """

    def __init__(self, key: str, value: object, allowed: str):
        self.key = key
        self.value = value
        self.allowed = allowed
        shown = "" if value is None else f" = {show_value(value)}"
        super().__init__(f"{key}{shown}: {allowed}")


def check_count(key: str, value: object) -> int:
    """``value`` if it is a whole number >= 1 (a Python or NumPy integer, not a bool), else
    a :class:`GearInputError` naming ``key``."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise GearInputError(key, value, "must be a whole number >= 1")
    return int(value)


def jax_environment_error(err: ValueError) -> GearInputError | None:
    """The :class:`GearInputError` for a ``JAX_*`` environment variable that JAX refused
    while it was imported (``err``), naming the variable and its value; None for another
    error."""
    import os
    import re

    text = str(err)
    found = (re.search(r"for JAX flag (jax_\w+)", text)
             or re.search(r"for environment '(JAX_\w+)'", text))
    if found is None:
        return None
    name = found.group(1).upper()
    return GearInputError(name, os.environ.get(name), f"JAX cannot read it ({text}): set it "
                          "as JAX's documentation says, or unset it")


def show_value(value: object, limit: int = 60) -> str:
    """A value as the user typed it: strings quoted, numpy scalars as plain numbers, long
    values cut to ``limit`` characters."""
    if hasattr(value, "item") and getattr(value, "ndim", 1) == 0:  # numpy / jax scalar
        value = value.item()
    text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= limit else f"{text[:limit - 5]}...{text[-2:]}"


class OutputError(RuntimeError):
    """A result could not be written (full disk, no permission): exit status 1 in the CLI.

    Nothing partial is left behind: outputs are written to a temporary file first.
    """

    def __init__(self, path: object, reason: str):
        self.path = str(path)
        super().__init__(f"cannot write {self.path}: {reason}")


class GeometryError(GearInputError):
    """A gear pair whose design data describe teeth that cannot mesh as an involute pair."""


class SolverError(RuntimeError):
    """The solver failed (step limit, step size underflow, non-finite values): no result."""


class UnstableError(RuntimeError):
    """A parametrically unstable operating point: it has no periodic steady state."""
