"""Reading machine parameter sets from TOML (``--machine FILE``) at the config edge."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from hhc.errors import InputError
from hhc.io import read_text
from hhc.params.machine import MachineParams, expected_range

__all__ = ["load_machine", "machine_from_mapping", "replace", "format_validation_error"]


def _show(value: Any) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, (dict, list)):
        return type(value).__name__
    return repr(value)


def format_validation_error(
    err: ValidationError, source: str, expected: Any = expected_range
) -> str:
    """One line for the first problem pydantic found: key, value, what was expected."""
    first = err.errors()[0]
    key = ".".join(str(p) for p in first["loc"]) or "<root>"
    if first["type"] == "extra_forbidden":
        return f"{source}: unknown key '{key}' (value {_show(first['input'])}); expected one of the known keys (see `hhc machine`)"
    if not first["loc"]:  # a check across fields (model validator)
        return f"{source}: {first['msg'].removeprefix('Value error, ')}"
    top = str(first["loc"][0])
    return f"{source}: key '{key}' = {_show(first['input'])}: expected {expected(top)} ({first['msg'].lower()})"


def machine_from_mapping(
    data: Mapping[str, Any], source: str = "machine", base: MachineParams | None = None
) -> MachineParams:
    """Validate overrides on top of ``base`` (the paper combine by default)."""
    base = base or MachineParams()
    merged = {**base.model_dump(), **dict(data)}
    try:
        return MachineParams.model_validate(merged)
    except ValidationError as err:
        raise InputError(format_validation_error(err, source)) from None


def replace(params: MachineParams, **changes: Any) -> MachineParams:
    """A validated copy of ``params`` with some fields changed."""
    return machine_from_mapping(changes, source="replace", base=params)


def load_machine(path: str | Path) -> MachineParams:
    """Read a TOML machine file: any subset of the keys of :class:`MachineParams`.

    Examples
    --------
    >>> import hhc, pathlib
    >>> _ = pathlib.Path("fast.toml").write_text("delay_s = 0.1")
    >>> hhc.load_machine("fast.toml").delay_s
    0.1
    """
    path = Path(path)
    source = f"machine file '{path}'"
    text = read_text(path, source)  # UTF-8 (BOM accepted) or one line naming the byte
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{source}: not valid TOML ({err})") from None
    return machine_from_mapping(data, source=source)
