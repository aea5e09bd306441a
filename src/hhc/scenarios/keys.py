"""Dotted keys (``--set key.path=value``, a case's ``set`` table) and the one-line message
for the first error of a scenario's validation (key, value, what was expected, unit)."""

from __future__ import annotations

import copy
import tomllib
from typing import Any

from pydantic import ValidationError

from hhc.errors import InputError

__all__ = ["apply_overrides", "parse_override", "validation_message"]


_EXPECTED = {
    "greater_than": lambda c: f"a number > {c['gt']}",
    "greater_than_equal": lambda c: f"a number >= {c['ge']}",
    "less_than": lambda c: f"a number < {c['lt']}",
    "less_than_equal": lambda c: f"a number <= {c['le']}",
    "finite_number": lambda c: "a finite number",
    "float_type": lambda c: "a number",
    "float_parsing": lambda c: "a number",
    "int_type": lambda c: "a whole number",
    "int_parsing": lambda c: "a whole number",
    "int_from_float": lambda c: "a whole number",
    "bool_type": lambda c: "true or false",
    "bool_parsing": lambda c: "true or false",
    "string_type": lambda c: "a string",
    "literal_error": lambda c: f"one of {c['expected']}",
    "value_error": lambda c: str(c.get("error", "a valid value")),
    "union_tag_invalid": lambda c: f"one of {c['expected_tags']}",
    "missing": lambda c: "a value (the key is required)",
    "too_short": lambda c: f"at least {c.get('min_length', 1)} entries",
    "list_type": lambda c: "a list",
    "dict_type": lambda c: "a table",
    "model_type": lambda c: "a table",
}

_UNITS = (("_m_s", "m/s"), ("_hz", "Hz"), ("_s", "s"), ("_m", "m"), ("_a", "A"))


def _unit(key: str) -> str:
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return f" ({unit})"
    return ""


def validation_message(err: ValidationError, source: str) -> str:
    """One line for the first error: key path, value, what was expected (with unit)."""
    first = err.errors()[0]
    loc = [str(p) for p in first["loc"] if not (isinstance(p, str) and p in _TAGS)]
    key = ".".join(loc) or "<root>"
    value = first.get("input")
    shown = repr(value) if not isinstance(value, (dict, list)) else type(value).__name__
    if first["type"] == "extra_forbidden":
        return f"{source}: unknown key '{key}' (value {shown}); expected one of the documented keys"
    expected = _EXPECTED.get(first["type"], lambda c: first["msg"].lower())(first.get("ctx") or {})
    unit = _unit(loc[-1] if loc else "")
    if first["type"] == "missing":  # its input is the enclosing table, not a value of the key
        return f"{source}: key '{key}' is missing: expected {expected}{unit}"
    return f"{source}: key '{key}' = {shown}: expected {expected}{unit}"


_TAGS = {"flat", "blocks", "step", "ramp", "sine", "swept-sine", "iso8608", "csv"}


def parse_override(text: str) -> tuple[str, Any]:
    """``"key.path=value"`` -> (key path, value); the value is read as TOML (numbers,
    booleans, quoted strings, arrays), else kept as a bare string."""
    if "=" not in text:
        raise InputError(f"--set {text!r}: expected KEY=VALUE, e.g. travel.speed_m_s=2.5")
    key, raw = (part.strip() for part in text.split("=", 1))
    if not key:
        raise InputError(f"--set {text!r}: expected KEY=VALUE with a non-empty key")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def apply_overrides(data: dict[str, Any], overrides: dict[str, Any], source: str) -> dict[str, Any]:
    """A deep copy of ``data`` with each dotted key set; the result is validated later."""
    out = copy.deepcopy(data)
    for key, value in overrides.items():
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise InputError(
                    f"{source}: key '{key}': '{part}' is a value, not a table; expected a key path into a table"
                )
            node = child
        node[parts[-1]] = value
    return out
