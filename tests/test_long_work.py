"""What users expect of long work: --version, provenance, km/h, quiet progress off a terminal."""

from __future__ import annotations

import hashlib
import subprocess
import sys

from hhc.report.provenance import provenance, provenance_html
from hhc.scenarios.describe import speed_text
from tests.cli import run


def test_version(capsys):
    from hhc import __version__

    code, out, err = run(capsys, "--version")
    assert code == 0 and out.strip() == f"hhc {__version__}", err


def test_provenance_names_the_machine_file_and_its_sha256(tmp_path):
    machine = tmp_path / "my combine.toml"
    machine.write_text('name = "mine"\ndelay_s = 0.25\n', encoding="utf-8")
    p = provenance(machine, ["report", "--machine", str(machine)])
    assert p["machine_sha256"] == hashlib.sha256(machine.read_bytes()).hexdigest()
    assert p["command"] == f"hhc report --machine '{machine}'"
    assert p["date_utc"].endswith(" UTC")
    block = provenance_html(p)
    assert p["machine_sha256"] in block and "my combine.toml" in block


def test_speeds_in_km_h_beside_m_s():
    assert speed_text(2.5) == "2.5 m/s (9.0 km/h)"


def test_no_progress_bar_when_not_on_a_terminal(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "hhc", "sweep", "delay-v1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""  # piped: no bar, no escape codes
    assert "\x1b[" not in res.stdout
