"""Controller designs and `hhc compare`."""

import json

import pytest

from hhc.analysis.limits import plant_tf
from hhc.controllers.design import DESIGN_NAMES, design_controller
from tests.cli import run

NOISE = ["--set", "sensor.noise_std_m=0.005", "--set", "sensor.period_s=0.01"]


@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_every_design_is_stable_on_the_nonlinear_model(name):
    tf = plant_tf("nonlinear")
    d = design_controller(name, tf, 0.3)
    f = d.figures(tf, 0.3)
    assert f.stable and f.ms <= 2.0 * 1.01
    assert (d.pid is None) != (d.statespace is None)


def test_compare_paper_blocks_case3(capsys, tmp_path):
    code, out, _ = run(
        capsys,
        "compare",
        "paper-blocks",
        "--controllers",
        "pi-eq30,pi-tuned,lookahead-sensor",
        "--robust-runs",
        "2",
        "--no-speed",
        "--out",
        str(tmp_path),
        "--json",
        *NOISE,
    )
    assert code == 0
    rows = {r["name"]: r for r in json.loads(out)}
    keys = {
        "name",
        "bandwidth_hz",
        "ms",
        "rms_error_m",
        "max_error_m",
        "strikes",
        "worst_rms_error_m",
        "max_speed_m_s",
    }
    for r in rows.values():
        assert keys <= set(r) and not r["diverged"]
    # look-ahead with the sensor 3 m ahead >= 5x lower RMS than Eq. (30)
    # on case 3 (nonlinear combine, 0.3 s delay, sensor noise on)
    assert rows["pi-eq30"]["rms_error_m"] >= 5 * rows["lookahead-sensor"]["rms_error_m"]
    assert rows["pi-tuned"]["bandwidth_hz"] >= 1.3 * rows["pi-eq30"]["bandwidth_hz"]
    for stem in ("compare_traces", "compare_error_distribution"):
        assert (tmp_path / f"{stem}.png").stat().st_size > 10000


def test_compare_bad_input(capsys, tmp_path):
    code, _, err = run(
        capsys, "compare", "paper-blocks", "--controllers", "magic", "--out", str(tmp_path / "x")
    )
    assert code == 2 and "magic" in err and not (tmp_path / "x").exists()
    code, _, err = run(
        capsys, "compare", "paper-blocks", "--budget", "0.05:7", "--out", str(tmp_path / "x")
    )
    assert code == 2 and "budget" in err


def test_compare_table_shows_the_maximum_ground_speed_in_km_h(tmp_path):
    """The km/h column is the m/s one times the shared constant (as the sweep tables)."""
    import os
    import subprocess
    import sys

    from hhc.scenarios.describe import KM_H_PER_M_S

    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hhc",
            "compare",
            "paper-blocks",
            "--controllers",
            "lookahead-sensor",
        ]
        + ["--robust-runs", "0", "--max-speed", "4", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env={**os.environ, "COLUMNS": "200"},
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    head = next(line.split() for line in lines if line.split()[:1] == ["controller"])
    row = next(line.split() for line in lines if line.split()[:1] == ["lookahead-sensor"])
    assert head[-2:] == ["m/s", "km/h"] and len(row) == 12, lines
    vmax = json.loads((tmp_path / "compare.json").read_text())["controllers"][0]["max_speed_m_s"]
    assert vmax > 1.0  # the look-ahead holds the budget well above walking speed
    assert row[-2] == f"{vmax:.2f}" and row[-1] == f"{KM_H_PER_M_S * vmax:.1f}"
