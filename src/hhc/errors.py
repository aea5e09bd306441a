"""Errors that hhc reports to users as one line (the CLI turns them into exit status 2)."""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input: a config, data file or argument outside what hhc accepts.

    The message is one line that names the field, the value and what was expected.
    """

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))
