"""Every script and notebook in examples/ runs to the end.

Each ``examples/*.py`` runs as ``python SCRIPT`` in a fresh interpreter, in an empty
working directory (whatever it writes lands there), with matplotlib's Agg backend; each
``examples/*.ipynb`` has its code cells run in order in one namespace. A failure shows the
example's output. The folder must hold at least one example.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FOUND = sorted(
    p for p in EXAMPLES.glob("*") if p.suffix in (".py", ".ipynb") and not p.name.startswith("_")
)


def test_there_are_examples():
    assert FOUND, f"no examples in {EXAMPLES}"


def _notebook_code(path: Path) -> str:
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    code = []
    for cell in cells:
        if cell.get("cell_type") == "code":
            src = cell["source"]
            lines = "".join(src) if isinstance(src, list) else src
            # IPython magics and shell lines are not Python
            code.append(
                "\n".join(ln for ln in lines.splitlines() if not ln.lstrip().startswith(("%", "!")))
            )
    return "\n\n".join(code)


@pytest.mark.parametrize("path", FOUND, ids=[p.name for p in FOUND])
def test_example_runs(path, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    if path.suffix == ".py":
        argv = [sys.executable, str(path)]
    else:
        script = tmp_path / f"{path.stem}.py"
        script.write_text(_notebook_code(path), encoding="utf-8")
        argv = [sys.executable, str(script)]
    proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, (
        f"{path.name} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    )
