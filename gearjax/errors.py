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
        super().__init__(f"{key} = {value!r}: {allowed}")


class GeometryError(GearInputError):
    """A gear pair whose design data describe teeth that cannot mesh as an involute pair."""
