"""The scripts in examples/ run (non-interactive backend, output in a temporary directory)
and print and write what they say they do."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: script -> (text it prints, files it writes)
EXPECTED = {
    "paper_in_ten_lines.py": ("bandwidth 0.176 Hz", ["sensitivity.png", "blocks_case3.png"]),
    "your_own_machine.py": ("plant: nonlinear", ["my-combine.toml"]),
    "field_csv.py": (
        "field CSV: RMS error",
        ["field.csv", "field_run.png", "field_time_response.png"],
    ),
    "delay_sweep.py": ("delay 0.5 s: bandwidth", ["delay_sweep.png"]),
}


def test_every_example_is_checked():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_example_runs(script, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    text, files = EXPECTED[script]
    assert text in proc.stdout, proc.stdout
    for name in files:
        assert (tmp_path / name).stat().st_size > 0, name
