"""Header height controllers.

``PID``, ``PI_EQ30`` and ``PI_EQ31`` are loaded on first use, so that importing a light
submodule (e.g. :mod:`hhc.controllers.registry`, read by the CLI) does not import
python-control.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = ["PID", "PI_EQ30", "PI_EQ31"]

if TYPE_CHECKING:
    from hhc.controllers.pid import PI_EQ30, PI_EQ31, PID


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module("hhc.controllers.pid"), name)
    raise AttributeError(f"module 'hhc.controllers' has no attribute {name!r}")
