"""The ``hhc`` command line: parse -> call -> print/write. No numerics live here.

Bad input (a config value, a file, an option) ends with one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import sys
import warnings
from typing import Any

import typer

from hhc.cli.app import app
from hhc.cli.common import refresh_help
from hhc.errors import InputError, PlantWarning

__all__ = ["app", "main"]


def _show_warning(message: Any, category: Any, *args: Any, **kwargs: Any) -> None:
    """A plant warning as one line on stderr: ``hhc: warning: ...``; numerical warnings
    (e.g. numpy's on a diverging run, which is reported as such) are not shown."""
    if isinstance(category, type) and issubclass(category, PlantWarning):
        print(f"hhc: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``hhc`` console script."""
    command = typer.main.get_command(app)
    refresh_help(command)
    if argv is None:
        argv = sys.argv[1:]
    if not argv:
        argv = ["--help"]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", PlantWarning)
            warnings.showwarning = _show_warning
            # the command line as typed, for the report's provenance (ctx.obj)
            status = command.main(
                args=argv, prog_name="hhc", standalone_mode=False, obj={"argv": list(argv)}
            )
        if isinstance(status, int) and status:  # typer.Exit(code) returns its code here
            sys.exit(status)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        print("hhc: aborted", file=sys.stderr)
        sys.exit(1)
    except InputError as exc:
        print(f"hhc: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except OSError as exc:  # a file that cannot be read or written (disk full, ...): one line
        where = f"'{exc.filename}': " if exc.filename else ""
        print(f"hhc: error: {where}{exc.strerror or exc}", file=sys.stderr)
        sys.exit(2)
    except Exception as exc:
        # typer's usage errors (bad option value, missing argument) carry exit code 2 and
        # format_message(); typer vendors click, so they are matched by shape, not by class
        if getattr(exc, "exit_code", None) == 2 and hasattr(exc, "format_message"):
            message = " ".join(exc.format_message().split())
            print(f"hhc: error: {_with_value(message, exc, argv)}", file=sys.stderr)
            sys.exit(2)
        raise


def _with_value(message: str, exc: Any, argv: list[str]) -> str:
    """A bad option value's message with the value as typed (typer's says only what was
    expected): ``Invalid value for '--tol' = 'abc': Input should be a valid number, ...``."""
    opts = [o for o in getattr(getattr(exc, "param", None), "opts", []) if o.startswith("--")]
    value = None
    for i, token in enumerate(argv):  # the last one given wins, as when parsed
        for opt in opts:
            if token == opt and i + 1 < len(argv):
                value = argv[i + 1]
            elif token.startswith(opt + "="):
                value = token[len(opt) + 1 :]
    head = f"Invalid value for '{opts[0]}':" if opts else None
    if value is None or head is None or not message.startswith(head) or repr(value) in message:
        return message
    return f"Invalid value for '{opts[0]}' = {value!r}:" + message[len(head) :]
