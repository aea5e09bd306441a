"""Write a golden JSON (default golden_regression.json; pass a file name): run the commands of golden_commands.py in-process.

Run from a checkout of the code to freeze, e.g.::

    git worktree add /tmp/golden 751cf74
    PYTHONPATH=/tmp/golden/src python tests/reference/make_golden.py
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

from golden_commands import COMMANDS  # noqa: E402

import hhc  # noqa: E402
from hhc.cli import main  # noqa: E402


def run_json(argv: list[str]) -> object:
    """The JSON ``hhc ARGV`` prints (in this process), with OUT a fresh temporary directory."""
    with tempfile.TemporaryDirectory() as out:
        args = [out if a == "OUT" else a for a in argv]
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.suppress(SystemExit):
            main(args)
        return json.loads(buf.getvalue())


def main_() -> None:
    src = Path(hhc.__file__).resolve().parents[1]
    commit = subprocess.run(
        ["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()
    results = {}
    for key, argv, _slow in COMMANDS:
        t0 = time.perf_counter()
        results[key] = {"argv": argv, "output": run_json(argv)}
        print(f"{key}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    doc = {
        "note": (
            "Numbers every shipped scenario, controller and study gave before the refactor "
            "of issue 'one way through the code'. Produced by tests/reference/make_golden.py "
            f"with PYTHONPATH pointing at a worktree of commit {commit}; each entry is the "
            "--json output of `hhc ARGV` (OUT = a temporary directory)."
        ),
        "commit": commit,
        "commands": results,
    }
    name = sys.argv[1] if len(sys.argv) > 1 else "golden_regression.json"
    (HERE / name).write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main_()
