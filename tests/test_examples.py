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


def test_the_readme_python_api_block_runs(tmp_path):
    # the README's Python API section, verbatim (with the machine file it names)
    readme = (EXAMPLES.parent / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Python API") :]
    start = section.index("```python") + len("```python")
    code = section[start : section.index("```", start)]
    assert "hhc.published_plant()" in code and "hhc.analyze_loop(" in code
    assert "hhc.simulate(" in code
    (tmp_path / "my-combine.toml").write_text("m_h_kg = 4500.0\nI_h_kg_m2 = 20000.0\n")
    script = tmp_path / "api.py"
    script.write_text(code, encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"},
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("0.1759"), proc.stdout  # Eq. (30), 0.3 s: the limits table
