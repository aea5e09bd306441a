"""Running the `hhc` command line from tests: in-process (fast) or as a subprocess (exact exit codes and streams)."""

import subprocess
import sys
from pathlib import Path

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


def assert_refused(code, err, *named, out=None):
    """Bad input as hhc promises it: exit status 2, one line ``hhc: error: ...`` on stderr
    that names each of ``named``, no traceback, and nothing at ``out`` (when given)."""
    assert code == 2, err
    assert err.startswith("hhc: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for word in named:
        assert word in err, (word, err)
    if out is not None:
        assert not Path(out).exists(), f"{out} was written: {err}"
