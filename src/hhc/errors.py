"""Errors that hhc reports to users as one line (the CLI turns them into exit status 2)."""

from __future__ import annotations

import math

__all__ = ["InputError", "PlantWarning", "check_number"]


class InputError(ValueError):
    """Bad input: a config, data file or argument outside what hhc accepts.

    The message is one line that names the field, the value and what was expected.
    """

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


class PlantWarning(UserWarning):
    """The chosen plant ignores machine keys that the machine changes (defined here, with the
    errors, so that the CLI can route it without importing the plant factory)."""


def check_number(
    name: str,
    value: object,
    *,
    low: float | None = None,
    strict: bool = False,
    allow_inf: bool = False,
) -> None:
    """Refuse ``value`` unless it is a real number (not NaN; finite unless ``allow_inf``)
    above ``low`` (``strict``: > low, else >= low), with a one-line :class:`InputError`."""
    if not _acceptable(value, low, strict, allow_inf):
        bound = f" {'>' if strict else '>='} {low:g}" if low is not None else ""
        raise InputError(
            f"{name} = {value!r}: expected a {'' if allow_inf else 'finite '}number{bound}"
        )


def _acceptable(value: object, low: float | None, strict: bool, allow_inf: bool) -> bool:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or math.isnan(value):
        return False
    if not (allow_inf or math.isfinite(value)):
        return False
    if low is None:
        return True
    return value > low if strict else value >= low
