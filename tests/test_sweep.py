"""What-if sweeps: table, resume after a kill, local vs Dask, bad input."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pandas.testing as pdt
import pytest

from hhc.errors import InputError
from hhc.sweeps import (
    LIMIT_METRICS,
    RUN_METRICS,
    STEP_COLUMNS,
    load_sweep,
    plan_sweep,
    read_table,
    run_sweep,
)
from tests.cli import assert_refused

GRID = """
name = "grid4"
scenario = "paper-blocks"
case = "case3-combine-delay"
controller = "pi-eq30"
[[parameters]]
path = "actuator.delay_s"
values = [0.1, 0.3]
[[parameters]]
path = "machine.m_h_kg"
start = 4000.0
stop = 5000.0
count = 2
"""

RANDOM = """
name = "rand"
scenario = "paper-blocks"
mode = "random"
n_samples = {n}
seed = 7
[[parameters]]
path = "actuator.delay_s"
low = 0.1
high = 0.4
resolution = 0.001
[[parameters]]
path = "controller.kp_m_s_per_m"
low = 0.05
high = 0.2
"""

# the CLI as it will be once app.py registers the command (the test adds it if it is missing)
_CLI = textwrap.dedent("""
    import sys
    from hhc.cli import app, main
    from hhc.cli.sweep import register
    if not any(c.name == "sweep" for c in app.registered_commands):
        register(app)
    main(sys.argv[1:])
""")


def _plan(tmp_path: Path, text: str, name: str = "sweep.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return plan_sweep(*load_sweep(path))


def _cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", _CLI, *args], capture_output=True, text=True, timeout=120, **kw
    )


def test_grid_sweep_table_and_files(tmp_path):
    plan = _plan(tmp_path, GRID)
    run = run_sweep(plan, tmp_path / "out", workers=2)
    t = run.table
    assert list(t.columns) == [
        "point",
        "actuator.delay_s",
        "machine.m_h_kg",
        *LIMIT_METRICS,
        *RUN_METRICS,
        *STEP_COLUMNS,
    ]
    assert t["point"].tolist() == [0, 1, 2, 3]
    # each row states its step: the scenario's fixed 1 ms, no tolerance
    assert t["dt_s"].tolist() == [0.001] * 4 and t["tol_m"].isna().all()
    # the first parameter varies slowest
    assert t["actuator.delay_s"].tolist() == [0.1, 0.1, 0.3, 0.3]
    assert t["machine.m_h_kg"].tolist() == [4000.0, 5000.0, 4000.0, 5000.0]
    assert t["stable"].all() and not t["diverged"].any()
    # a longer delay costs bandwidth and RMS error at either header mass
    for mass in (4000.0, 5000.0):
        at = t[t["machine.m_h_kg"] == mass].set_index("actuator.delay_s")
        assert at.loc[0.3, "bandwidth_hz"] < at.loc[0.1, "bandwidth_hz"]
        assert at.loc[0.3, "rms_error_m"] > at.loc[0.1, "rms_error_m"]
    pdt.assert_frame_equal(pd.read_parquet(run.parquet_path), t)

    from hhc.plotting.sweep import write_sweep_figure

    figures = write_sweep_figure(run, tmp_path / "out")
    assert sorted(p.name for p in figures) == ["grid4.png", "grid4.svg"]
    assert all(p.stat().st_size > 0 for p in figures)


def test_resume_after_limit_and_partial_row_equals_fresh_run(tmp_path):
    plan = _plan(tmp_path, GRID)
    fresh = run_sweep(plan, tmp_path / "fresh", workers=1).table
    part = run_sweep(plan, tmp_path / "resumed", workers=1, max_points=2)
    assert (part.ran, part.parquet_path, len(part.table)) == (2, None, 2)
    csv_path = part.csv_path
    with open(csv_path, "a", encoding="utf-8") as fh:  # a kill in the middle of a row
        fh.write("2,0.3,4000.0,True,0.17")
    done = run_sweep(plan, tmp_path / "resumed", workers=2)
    assert (done.ran, done.skipped) == (2, 2)
    pdt.assert_frame_equal(done.table, fresh)
    pdt.assert_frame_equal(pd.read_parquet(done.parquet_path), fresh)
    assert len(csv_path.read_text().splitlines()) == 5  # header + 4 whole rows


@pytest.mark.slow
def test_sweep_killed_and_restarted_gives_the_same_table(tmp_path):
    n = 40
    (tmp_path / "rand.toml").write_text(RANDOM.format(n=n), encoding="utf-8")
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            _CLI,
            "sweep",
            str(tmp_path / "rand.toml"),
            "--out",
            str(out),
            "--workers",
            "1",
            "--json",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    csv_path = out / "rand.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if csv_path.exists() and csv_path.read_text().count("\n") >= 1 + 4:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    rows = csv_path.read_text().count("\n") - 1
    assert 4 <= rows < n, f"the sweep was not killed halfway ({rows} rows): {proc.stderr.read()!r}"
    assert not (out / "rand.parquet").exists()
    resumed = _cli("sweep", str(tmp_path / "rand.toml"), "--out", str(out), "--json")
    assert resumed.returncode == 0, resumed.stderr
    plan = plan_sweep(*load_sweep(tmp_path / "rand.toml"))
    fresh = run_sweep(plan, tmp_path / "fresh", workers=2).table
    pdt.assert_frame_equal(read_table(csv_path), fresh)
    pdt.assert_frame_equal(pd.read_parquet(out / "rand.parquet"), fresh)
    # seeded: the sample is the same every time and inside the ranges, on the 1 ms grid
    assert fresh["actuator.delay_s"].between(0.1, 0.4).all()
    assert ((fresh["actuator.delay_s"] * 1000).round() / 1000 == fresh["actuator.delay_s"]).all()


@pytest.mark.slow
def test_local_and_dask_cluster_give_the_same_table(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    plan = _plan(tmp_path, GRID)
    local = run_sweep(plan, tmp_path / "local", workers=1).table
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        on_dask = run_sweep(plan, tmp_path / "dask", scheduler=cluster.scheduler_address).table
    pdt.assert_frame_equal(on_dask, local)


BAD = {
    "unknown path": ('path = "actuator.delai_s"\nvalues = [0.1]', "actuator.delai_s"),
    "unknown machine key": ('path = "machine.m_hh_kg"\nvalues = [5000.0]', "m_hh_kg"),
    "empty values": ('path = "actuator.delay_s"\nvalues = []', "parameters.0.values"),
    "count 0": (
        'path = "actuator.delay_s"\nstart = 0.0\nstop = 0.5\ncount = 0',
        "parameters.0.count",
    ),
    "NaN bound": (
        'path = "actuator.delay_s"\nstart = nan\nstop = 0.5\ncount = 3',
        "parameters.0.start",
    ),
    "inf value": ('path = "actuator.delay_s"\nvalues = [0.1, inf]', "parameters.0.values.1"),
    "bad value": ('path = "actuator.delay_s"\nvalues = [-0.1]', "actuator.delay_s"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_grid_input_is_one_line_exit_2_and_writes_nothing(tmp_path, case):
    body, named = BAD[case]
    text = f'name = "bad"\nscenario = "paper-blocks"\n[[parameters]]\n{body}\n'
    with pytest.raises(InputError, match=named.replace(".", r"\.")):
        _plan(tmp_path, text)
    if case in ("unknown path", "NaN bound"):  # the CLI too (a subprocess costs ~3 s)
        out = tmp_path / "out"
        res = _cli("sweep", str(tmp_path / "sweep.toml"), "--out", str(out))
        assert_refused(res.returncode, res.stderr, out=out)


@pytest.mark.parametrize(
    "ranges, named",
    [
        ("low = 0.4\nhigh = 0.4", "parameters.0.high"),
        ("low = 0.1\nhigh = inf", "parameters.0.high"),
        ("values = [0.1]", "parameters.0"),
    ],
)
def test_bad_random_input(tmp_path, ranges, named):
    text = (
        f'name = "bad"\nscenario = "paper-blocks"\nmode = "random"\nn_samples = 3\nseed = 1\n'
        f'[[parameters]]\npath = "actuator.delay_s"\n{ranges}\n'
    )
    with pytest.raises(InputError, match=named.replace(".", r"\.")):
        _plan(tmp_path, text)


def test_resume_refuses_another_sweeps_table(tmp_path):
    plan = _plan(tmp_path, GRID)
    run_sweep(plan, tmp_path / "out", workers=1, max_points=1)
    other = _plan(
        tmp_path, GRID.replace("values = [0.1, 0.3]", "values = [0.2, 0.3]"), "other.toml"
    )
    with pytest.raises(
        InputError, match="changed since its rows were made: the sweep's parameters"
    ):
        run_sweep(other, tmp_path / "out", workers=1)


def test_shipped_delay_sweep_is_valid():
    plan = plan_sweep(*load_sweep("delay-v1"))
    assert plan.case == "case3-combine-delay" and plan.spec.controller == "pi-eq30"
    assert [p["actuator.delay_s"] for p in plan.points] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]


def test_two_limits_sweep_sets_the_published_plant_and_its_zero_damping(tmp_path):
    """The shipped two-limits sweep: the ``set`` table puts every point on Eq. (20), whose
    zeros take the swept damping; the loop is re-tuned per point (pi-tuned, Ms <= 2)."""
    plan = plan_sweep(*load_sweep("two-limits-v1"))
    assert plan.fixed_overrides == {"plant.kind": "published", "controller.design": "pi-tuned"}
    assert len(plan.points) == 24
    small = GRID.replace(
        'controller = "pi-eq30"', 'controller = "pi-tuned"\nset = { "plant.kind" = "published" }'
    ).replace(
        'path = "machine.m_h_kg"\nstart = 4000.0\nstop = 5000.0\ncount = 2',
        'path = "plant.zero_damping"\nvalues = [0.09, 0.2]',
    )
    run = run_sweep(_plan(tmp_path, small), tmp_path / "out", workers=1)
    t = run.table
    assert t["stable"].all()
    # Ms <= 2 is the tuning constraint (its grid is finer than 1e-3 in |S|)
    assert (t["ms"] <= 2.0 + 1e-3).all()
    # a what-if changes the loop: the tuned bandwidths differ between the zero dampings
    at = t.set_index(["actuator.delay_s", "plant.zero_damping"])
    assert (
        abs(at.loc[(0.3, 0.2), "bandwidth_3db_hz"] - at.loc[(0.3, 0.09), "bandwidth_3db_hz"]) > 1e-3
    )


@pytest.mark.parametrize(
    "body, named",
    [
        ('set = { "plant.kind" = "nonlinar" }', "'nonlinar': expected one of"),
        ('set = { "actuator.delay_s" = 0.2 }', "set.actuator.delay_s"),
        ('set = { "plant.zero_damping" = 0.3 }', "plant.zero_damping"),
    ],
)
def test_bad_set_table(tmp_path, body, named):
    text = (
        f'name = "bad"\nscenario = "paper-blocks"\ncase = "case3-combine-delay"\n{body}\n'
        '[[parameters]]\npath = "actuator.delay_s"\nvalues = [0.1]\n'
    )
    with pytest.raises(InputError, match=named.replace(".", r"\.")):
        _plan(tmp_path, text)


def _speed_sweep_data() -> dict:
    row = {
        "point": 0,
        "travel.speed_m_s": 2.5,
        "stable": True,
        "diverged": False,
        "bandwidth_hz": 0.178,
        "bandwidth_3db_hz": 0.107,
        "ms": 1.33,
        "delay_margin_s": 1.21,
        "rms_error_m": 0.0499,
        "max_error_m": 0.1526,
        "share_outside_band": 0.216,
        "strikes": 0,
        "dt_s": 0.001,
        "tol_m": None,
    }
    return {
        "name": "speed",
        "scenario": "paper-blocks",
        "case": "case3-combine-delay",
        "controller": "pi-eq30",
        "parameters": ["travel.speed_m_s"],
        "rows": [row, {**row, "point": 1, "travel.speed_m_s": 4.0}],
    }


def test_sweep_tables_show_the_ground_speed_in_km_h_beside_m_s(tmp_path):
    # the terminal table (as hhc compare: a km/h column beside the speed) and the report's
    # table (the km/h cell carries the m/s value it shows, 3.6 km/h per m/s)
    from rich.console import Console

    from hhc.cli.sweep import _table
    from hhc.report.html import _sweep_section

    console = Console(record=True, width=200)
    console.print(_table(_speed_sweep_data()))
    lines = console.export_text().splitlines()
    head = next(line for line in lines if " pt " in f" {line} ")
    assert head.split()[:3] == ["pt", "speed", "km/h"]
    assert next(line for line in lines if line.split()[:1] == ["0"]).split()[:3] == [
        "0",
        "2.5",
        "9.0",
    ]
    assert next(line for line in lines if line.split()[:1] == ["1"]).split()[:3] == [
        "1",
        "4",
        "14.4",
    ]
    (tmp_path / "speed.png").write_bytes(b"not drawn here")
    page = _sweep_section([_speed_sweep_data()], {"sweep-speed": tmp_path / "speed.png"})
    assert "travel.speed_m_s (m/s)</th><th>(km/h)" in page.replace("\n", "")
    assert 'data-key="rows.0.travel.speed_m_s" data-value="2.5" class="num">9.0<' in page
    # a sweep over another key has no km/h column
    other = _speed_sweep_data()
    other["parameters"] = ["actuator.delay_s"]
    for r in other["rows"]:
        r["actuator.delay_s"] = r.pop("travel.speed_m_s")
    console = Console(record=True, width=200)
    console.print(_table(other))
    assert "km/h" not in console.export_text()


def test_rows_state_the_step_chosen_per_point(tmp_path):
    """dt_s = "auto" chooses each point's step: the row carries it and its tolerance; a
    swept tol_m is its parameter's column (once), and the terminal table shows a dt column."""
    text = GRID.replace(
        'controller = "pi-eq30"',
        'controller = "pi-eq30"\nset = { duration_s = 12.0, dt_s = "auto" }',
    )
    text = (
        text.split("[[parameters]]")[0] + '[[parameters]]\npath = "tol_m"\nvalues = [1e-3, 1e-5]\n'
    )
    run = run_sweep(_plan(tmp_path, text), tmp_path / "out", workers=1)
    t = run.table
    assert list(t.columns).count("tol_m") == 1 and list(t.columns)[-1] == "dt_s"
    assert t["tol_m"].tolist() == [1e-3, 1e-5]
    # a tighter tolerance, a smaller step; both are steps the search tries (0.05 s / 2^k)
    assert t["dt_s"][1] < t["dt_s"][0] <= 0.05
    for dt in t["dt_s"]:
        assert 0.05 / dt == 2 ** round(math.log2(0.05 / dt))
    from rich.console import Console

    from hhc.cli.sweep import _table

    console = Console(record=True, width=200)
    console.print(_table(run.to_dict()))
    text = console.export_text()
    assert " dt ms " in text and f" {1000 * t['dt_s'][1]:.3g} " in text
    assert "dt: each point's integration step, chosen for its tol_m" in " ".join(text.split())


def test_resume_of_a_table_without_the_step_columns_is_refused(tmp_path):
    """A table an hhc before the dt_s/tol_m columns wrote (same version, same fingerprint)
    cannot say its rows' step: resuming it is one line naming --restart, and the file stays."""
    path = tmp_path / "grid.toml"
    path.write_text(GRID, encoding="utf-8")
    out = tmp_path / "out"
    run_sweep(plan_sweep(*load_sweep(path)), out, workers=1, max_points=2)
    csv_path = out / "grid4.csv"
    old = "".join(
        ",".join(line.split(",")[: -len(STEP_COLUMNS)]) + "\n"
        for line in csv_path.read_text().splitlines()
    )
    csv_path.write_text(old, encoding="utf-8")
    proc = _cli("sweep", str(path), "--out", str(out), "--workers", "1")
    assert_refused(proc.returncode, proc.stderr, "older hhc", "dt_s, tol_m", "--restart")
    assert proc.stdout == "" and csv_path.read_text() == old
    assert not (out / "grid4.parquet").exists()
    proc = _cli("sweep", str(path), "--out", str(out), "--workers", "1", "--restart", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)["rows"]
    assert [r["dt_s"] for r in rows] == [0.001] * 4 and all(r["tol_m"] is None for r in rows)
