"""Hostile and mistaken inputs: every one is a single line and exit status 2.

Each case runs ``hhc`` in this process (tests/cli.py) and checks the exit status, that
stderr is one line starting ``hhc: error:`` (no traceback: an uncaught exception would fail
the test) and that the line names what was wrong.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli import assert_refused, run

NOT_UTF8 = "caf\xe9".encode("latin-1")  # 0xe9: Latin-1, not UTF-8


def _scenario_text() -> str:
    from hhc.scenarios import shipped_scenarios

    versions = shipped_scenarios()["paper-step"]
    return versions[max(versions)].read_text(encoding="utf-8")


SWEEP = """name = "s"
scenario = "paper-step"
[[parameters]]
path = "controller.kp_m_s_per_m"
values = [0.2, 0.3]
"""


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    """Bad files, each named by what is wrong with it."""
    f: dict[str, Path] = {}

    def put(name: str, data: bytes | str) -> None:
        path = tmp_path / name
        path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
        f[name] = path

    put("latin1-machine.toml", b'name = "' + NOT_UTF8 + b'"\nm_h_kg = 5000.0\n')
    put(
        "latin1-scenario.toml",
        _scenario_text().encode("utf-8").replace(b"# Fig. 7", b"# " + NOT_UTF8, 1),
    )
    put(
        "latin1-sweep.toml",
        SWEEP.replace('name = "s"', 'name = "s"\n# ' + "x").encode() + b"# " + NOT_UTF8 + b"\n",
    )
    put("latin1-terrain.csv", b"distance_m,elevation_m\n0,0\n# " + NOT_UTF8 + b"\n10,0.1\n")
    put("latin1-log.csv", b"time_s,valve_cmd\n0,0\n1," + NOT_UTF8 + b"\n")
    for key, value in {
        "k_f_N_m": "0.0",
        "k_r_N_m": "0.0",
        "m_com_kg": "0.0",
        "m_h_kg": "-5.0",
        "I_com_kg_m2": "0.0",
        "b_f_N_s_m": "-1.0",
        "delay_s": "nan",
        "valve_bandwidth_hz": "0.0",
        "k_hydr_m_s_A": "inf",
        "l_c_min_m": "2.5",
        "m_h_kg_bool": "true",
        "m_h_kg_str": '"5000"',
        "I_h_kg_m2": "1000.0",
    }.items():
        put(f"{key}.toml", f"{key.removesuffix('_bool').removesuffix('_str')} = {value}\n")
    put("terrain-bad-cell.csv", "# surveyed 2026\n\ndistance_m,elevation_m\n0,0\n5,x\n")
    put("terrain-backwards.csv", "distance_m,elevation_m\n# a comment\n0,0\n5,0.1\n# again\n4,0\n")
    put("terrain-1e300.csv", "distance_m,elevation_m\n0,0\n5,1e300\n10,0\n")
    put("terrain-no-elevation.csv", "distance_m,height_m\n0,0\n5,1\n")
    put(
        "huge-grid.toml",
        SWEEP.replace("values = [0.2, 0.3]", "start = 0.1\nstop = 0.3\ncount = 200000"),
    )
    put(
        "huge-sample.toml",
        'name = "r"\nscenario = "paper-step"\nmode = "random"\nn_samples = 10000000\nseed = 1\n'
        '[[parameters]]\npath = "controller.kp_m_s_per_m"\nlow = 0.1\nhigh = 0.3\n',
    )
    put(
        "float-sample.toml",
        'name = "r"\nscenario = "paper-step"\nmode = "random"\nn_samples = 1e7\nseed = 1\n'
        '[[parameters]]\npath = "controller.kp_m_s_per_m"\nlow = 0.1\nhigh = 0.3\n',
    )
    put(
        "sweep-bool.toml",
        SWEEP.replace("controller.kp_m_s_per_m", "travel.speed_m_s").replace(
            "[0.2, 0.3]", "[true]"
        ),
    )
    return f


def _csv_terrain(path: Path) -> str:
    return f'terrain={{kind = "csv", path = "{path}"}}'


#: (argument list with {file} placeholders, words the one line must contain)
CASES = {
    # --- non-UTF-8 files, every reader and every command that reads them ---------------
    "utf8 machine: machine": (
        ["machine", "--machine", "{latin1-machine.toml}"],
        "byte 0xe9 at offset 11 (line 1)",
    ),
    "utf8 machine: limits": (["limits", "--machine", "{latin1-machine.toml}"], "not UTF-8"),
    "utf8 machine: linearize": (["linearize", "--machine", "{latin1-machine.toml}"], "0xe9"),
    "utf8 machine: calibrate": (["calibrate", "--machine", "{latin1-machine.toml}"], "not UTF-8"),
    "utf8 machine: operating-points": (
        ["operating-points", "--machine", "{latin1-machine.toml}"],
        "not UTF-8",
    ),
    "utf8 machine: report": (["report", "--machine", "{latin1-machine.toml}"], "not UTF-8"),
    "utf8 scenario: simulate": (["simulate", "{latin1-scenario.toml}"], "(line 1)"),
    "utf8 scenario: compare": (["compare", "{latin1-scenario.toml}"], "not UTF-8"),
    "utf8 scenario: report": (["report", "--scenario", "{latin1-scenario.toml}"], "not UTF-8"),
    "utf8 sweep: sweep": (["sweep", "{latin1-sweep.toml}"], "not UTF-8"),
    "utf8 sweep: report": (["report", "--sweep", "{latin1-sweep.toml}"], "not UTF-8"),
    "utf8 terrain: simulate": (
        ["simulate", "paper-step", "--set", "csv:{latin1-terrain.csv}"],
        "offset 32 (line 3)",
    ),
    "utf8 log: identify": (
        ["identify", "--pulse", "{latin1-log.csv}", "--closed-loop", "{latin1-log.csv}"],
        "UTF-8",
    ),
    # --- physical bounds of a machine file --------------------------------------------
    "front tire stiffness 0": (
        ["machine", "--machine", "{k_f_N_m.toml}"],
        "k_f_N_m' = 0.0: expected a finite number > 0",
    ),
    "rear tire stiffness 0": (["limits", "--machine", "{k_r_N_m.toml}"], "k_r_N_m"),
    "body mass 0": (["machine", "--machine", "{m_com_kg.toml}"], "m_com_kg"),
    "header mass negative": (["machine", "--machine", "{m_h_kg.toml}"], "m_h_kg"),
    "body inertia 0": (["machine", "--machine", "{I_com_kg_m2.toml}"], "I_com_kg_m2"),
    "tire damping negative": (["machine", "--machine", "{b_f_N_s_m.toml}"], "b_f_N_s_m"),
    "delay NaN": (["machine", "--machine", "{delay_s.toml}"], "delay_s"),
    "valve bandwidth 0": (
        ["machine", "--machine", "{valve_bandwidth_hz.toml}"],
        "valve_bandwidth_hz",
    ),
    "valve gain inf": (["machine", "--machine", "{k_hydr_m_s_A.toml}"], "k_hydr_m_s_A"),
    "stroke does not close": (["machine", "--machine", "{l_c_min_m.toml}"], "l_c_min_m = 2.5"),
    "mass is a boolean": (["machine", "--machine", "{m_h_kg_bool.toml}"], "m_h_kg"),
    "mass is a string": (["machine", "--machine", "{m_h_kg_str.toml}"], "m_h_kg"),
    "inertia below its parallel-axis part": (
        ["machine", "--machine", "{I_h_kg_m2.toml}"],
        "I_h_kg_m2 = 1000 must exceed m_h_kg * l_cgh_m^2 = 5000 * 2^2 = 20000",
    ),
    # --- booleans are not numbers, non-finite and unbounded runs ----------------------
    "speed true": (
        ["simulate", "paper-step", "--set", "travel.speed_m_s=true"],
        "travel.speed_m_s' = True",
    ),
    "gain true": (
        ["simulate", "paper-blocks", "--set", "controller.kp_m_s_per_m=true"],
        "kp_m_s_per_m",
    ),
    "compare speed true": (
        ["compare", "paper-blocks", "--set", "travel.speed_m_s=false"],
        "travel.speed_m_s",
    ),
    "noise inf": (["simulate", "paper-step", "--set", "sensor.noise_std_m=inf"], "noise_std_m"),
    "duration past memory": (
        ["simulate", "paper-blocks", "--set", "duration_s=1e6"],
        "1e+09 steps (about 200 GB of series); expected at most 2e+07 steps",
    ),
    "terrain past memory": (
        ["simulate", "field-iso-c", "--set", "terrain.length_m=1e9"],
        "2e+10 samples",
    ),
    "sine sweep past memory": (
        ["simulate", "paper-bode", "--set", "sweep.frequencies_hz=[1e-9]"],
        "expected at most 2e+07 steps",
    ),
    "step 0": (["simulate", "paper-step", "--set", "dt_s=0"], "dt_s"),
    # --- measured terrain CSVs: the real line ------------------------------------------
    "terrain cell not a number": (
        ["simulate", "paper-step", "--set", "csv:{terrain-bad-cell.csv}"],
        "line 5: elevation = 'x'",
    ),
    "terrain distance backwards": (
        ["simulate", "paper-step", "--set", "csv:{terrain-backwards.csv}"],
        "line 6: distance = '4'",
    ),
    "terrain elevation 1e300": (
        ["simulate", "paper-step", "--set", "csv:{terrain-1e300.csv}"],
        "line 3: elevation = '1e300'",
    ),
    "terrain without elevation": (
        ["simulate", "paper-step", "--set", "csv:{terrain-no-elevation.csv}"],
        "no elevation column",
    ),
    # --- controllers -----------------------------------------------------------------
    "controllers only a comma": (
        ["compare", "paper-blocks", "--controllers", ","],
        "no controller named",
    ),
    "controllers with an empty name": (
        ["compare", "paper-blocks", "--controllers", "pi-eq30,,lqg"],
        "(empty name): unknown",
    ),
    "controllers twice": (["compare", "paper-blocks", "--controllers", "lqg,lqg"], "lqg twice"),
    "limits controllers comma": (["limits", "--controllers", ","], "no controller named"),
    "report controllers comma": (["report", "--controllers", " , "], "no controller named"),
    # --- sweeps: size and the scheduler ------------------------------------------------
    "grid past the confirmation limit": (["sweep", "{huge-grid.toml}"], "200,000 points"),
    "sample past the hard limit": (
        ["sweep", "{huge-sample.toml}", "--yes"],
        "expected at most 5,000,000",
    ),
    "sample size not whole": (["sweep", "{float-sample.toml}"], "n_samples"),
    "swept value a boolean": (["sweep", "{sweep-bool.toml}"], "travel.speed_m_s"),
    "scheduler malformed": (["sweep", "delay-v1", "--scheduler", "not an address"], "--scheduler"),
}


def _args(template: list[str], files: dict[str, Path], tmp_path: Path) -> list[str]:
    out = []
    for a in template:
        if a.startswith("csv:{"):
            a = _csv_terrain(files[a[5:-1]])
        elif a.startswith("{") and a.endswith("}"):
            a = str(files[a[1:-1]])
        out.append(a)
    if out[0] in ("limits", "operating-points", "compare", "report", "sweep", "simulate"):
        out += ["--out", str(tmp_path / "out")]
    return out


def test_at_least_forty_bad_inputs():
    assert len(CASES) >= 40


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, files, case):
    template, words = CASES[case]
    code, _, err = run(capsys, *_args(template, files, tmp_path))
    assert_refused(code, err, words)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.csv"))


def test_a_byte_order_mark_is_accepted(capsys, tmp_path):
    machine = tmp_path / "bom.toml"
    machine.write_bytes(b'\xef\xbb\xbfname = "with BOM"\nm_h_kg = 5000.0\n')
    code, out, err = run(capsys, "machine", "--machine", str(machine), "--json")
    assert code == 0, err and '"with BOM"' in out
    terrain = tmp_path / "bom.csv"
    terrain.write_bytes(b"\xef\xbb\xbfdistance_m,elevation_m\n0,0\n100,0.05\n")
    from hhc.terrain.measured import read_terrain_csv

    assert read_terrain_csv(terrain).distance_m[-1] == 100.0


def test_non_utf8_sweep_table_names_the_offset(tmp_path):
    from hhc.errors import InputError
    from hhc.sweeps import load_sweep, plan_sweep, run_sweep

    (tmp_path / "s.toml").write_text(SWEEP, encoding="utf-8")
    plan = plan_sweep(*load_sweep(tmp_path / "s.toml"))
    run = run_sweep(plan, tmp_path / "out", workers=1, max_points=1)
    data = run.csv_path.read_bytes()
    run.csv_path.write_bytes(data[:-3] + b"\xff" + data[-2:])
    with pytest.raises(InputError, match=f"byte 0xff at offset {len(data) - 3}"):
        run_sweep(plan, tmp_path / "out", workers=1)


def test_the_cli_reports_a_non_utf8_file_without_traceback(tmp_path):
    bad = tmp_path / "m.toml"
    bad.write_bytes(b"m_h_kg = 5000.0 # " + NOT_UTF8 + b"\n")
    res = subprocess.run(
        [sys.executable, "-m", "hhc", "limits", "--machine", str(bad)],
        capture_output=True,
        text=True,
    )
    assert_refused(res.returncode, res.stderr)
    assert f"byte 0xe9 at offset {len(b'm_h_kg = 5000.0 # caf')} (line 1)" in res.stderr


def test_a_missing_key_is_named_as_missing(capsys, tmp_path):
    """A required key left out: its name and "is missing", not the enclosing table's type
    as if it were the key's value (was: key 'name' = dict)."""
    sweep = tmp_path / "noname.toml"
    sweep.write_text(
        'scenario = "paper-blocks"\n[[parameters]]\npath = "actuator.delay_s"\nvalues = [0.1]\n',
        encoding="utf-8",
    )
    code, _, err = run(capsys, "sweep", str(sweep), "--out", str(tmp_path / "out"))
    assert_refused(code, err, "key 'name' is missing: expected a value", out=tmp_path / "out")
    assert "= dict" not in err
