"""Running the `hhc` command line from tests: in-process (fast) or as a subprocess (exact exit codes and streams)."""

import subprocess
import sys

import pytest

from hhc.cli import main


def run(capsys, *args):
    """(exit code, stdout, stderr) of ``hhc ARGS`` run in this process."""
    with pytest.raises(SystemExit) as info:
        main(list(args))
        raise SystemExit(0)
    out = capsys.readouterr()
    return info.value.code or 0, out.out, out.err


def cli_subprocess(*args):
    """``hhc ARGS`` in a fresh interpreter (a CompletedProcess with text streams)."""
    return subprocess.run(
        [sys.executable, "-c", "from hhc.cli import main; main()", *args],
        capture_output=True,
        text=True,
    )
