"""Sweeps that really resume: kill -9 with the default workers, fingerprints,
the lock, orphans, the size limit and the scheduler address."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas.testing as pdt
import pytest

from hhc.errors import InputError
from hhc.sweeps import load_sweep, plan_sweep, read_table, run_sweep
from hhc.sweeps.runner import connect_scheduler
from hhc.sweeps.store import fingerprint_path, sweep_lock
from tests.cli import assert_refused

# Eq. (20) and a short block run: ~0.05 s a point, so a kill falls among many points
SWEEP = """
name = "kill"
scenario = "{scenario}"
case = "case3-combine-delay"
controller = "pi-eq30"
set = {{ "plant.kind" = "published"{extra} }}
mode = "random"
n_samples = {n}
seed = 3
[[parameters]]
path = "actuator.delay_s"
low = 0.05
high = 0.4
resolution = 0.001
[[parameters]]
path = "controller.kp_m_s_per_m"
low = 0.05
high = 0.3
"""


def _write(tmp_path: Path, n: int = 40, scenario: str = "paper-blocks", extra: str = "") -> Path:
    path = tmp_path / "kill.toml"
    path.write_text(SWEEP.format(n=n, scenario=scenario, extra=extra), encoding="utf-8")
    return path


def _hhc(*args: str) -> list[str]:
    return [sys.executable, "-m", "hhc", *args]


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    kids = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) == pid:
            kids.add(int(entry.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _raw_points(csv_path: Path) -> list[int]:
    with open(csv_path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    return [int(r[0]) for r in rows[1:]]


@pytest.mark.slow  # three killed sweeps with the default workers and a fresh one
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_kill_9_three_times_with_default_workers_then_resume_equals_fresh(tmp_path):
    n = 40
    sweep = _write(tmp_path, n)
    out = tmp_path / "killed"
    csv_path = out / "kill.csv"
    rng = np.random.default_rng(12)
    for attempt in range(3):
        before = len(_raw_points(csv_path)) if csv_path.exists() else 0
        proc = subprocess.Popen(
            _hhc("sweep", str(sweep), "--out", str(out), "--json"),  # default --workers
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        # a random moment once this run has written rows of its own
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if csv_path.exists() and len(_raw_points(csv_path)) > before:
                break
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.4))
        workers = _children(proc.pid)
        assert proc.poll() is None, f"attempt {attempt}: finished before the kill"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert workers, "the default sweep runs on worker processes"
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(p) for p in workers):
            time.sleep(0.05)
        assert not any(_alive(p) for p in workers), f"orphan workers after kill -9: {workers}"
        points = _raw_points(csv_path)
        assert len(points) == len(set(points)), "a duplicate row"
        assert before < len(points) < n, (attempt, before, len(points))
    resumed = subprocess.run(
        _hhc("sweep", str(sweep), "--out", str(out), "--json"), capture_output=True, text=True
    )
    assert resumed.returncode == 0, resumed.stderr
    points = _raw_points(csv_path)
    assert sorted(points) == list(range(n)), "missing or duplicate rows"
    fresh = run_sweep(plan_sweep(*load_sweep(sweep)), tmp_path / "fresh", workers=2).table
    pdt.assert_frame_equal(read_table(csv_path), fresh)


def test_rows_appear_while_the_default_workers_run(tmp_path):
    """Each point's row is in the file as soon as it is done, not when all are."""
    plan = plan_sweep(*load_sweep(_write(tmp_path, 12)))
    seen = []
    csv_path = tmp_path / "out" / "kill.csv"

    def progress(done: int, total: int) -> None:
        seen.append((done, len(_raw_points(csv_path))))

    run_sweep(plan, tmp_path / "out", workers=2, progress=progress)
    assert seen[-1] == (12, 12)
    assert all(done == rows for done, rows in seen), seen  # on disk when counted


def test_resume_refused_when_the_set_table_changed(tmp_path):
    plan = plan_sweep(*load_sweep(_write(tmp_path, 4)))
    run_sweep(plan, tmp_path / "out", workers=1, max_points=2)
    changed = plan_sweep(*load_sweep(_write(tmp_path, 4, extra=', "sensor.noise_std_m" = 0.002')))
    with pytest.raises(InputError, match="changed since its rows were made: the sweep's set table"):
        run_sweep(changed, tmp_path / "out", workers=1)
    # the table is untouched, and --restart starts a new one
    assert len(_raw_points(tmp_path / "out" / "kill.csv")) == 2
    new = run_sweep(changed, tmp_path / "out", workers=1, restart=True)
    assert (new.ran, new.skipped, len(new.table)) == (4, 0, 4)


def test_resume_refused_when_the_scenario_file_was_edited(tmp_path):
    from hhc.scenarios import shipped_scenarios

    versions = shipped_scenarios()["paper-blocks"]
    text = versions[max(versions)].read_text(encoding="utf-8")
    scenario = tmp_path / "blocks.toml"
    scenario.write_text(text, encoding="utf-8")
    sweep = _write(tmp_path, 4, scenario=str(scenario))
    run_sweep(plan_sweep(*load_sweep(sweep)), tmp_path / "out", workers=1, max_points=2)
    # the same file again resumes
    again = run_sweep(plan_sweep(*load_sweep(sweep)), tmp_path / "out", workers=1, max_points=1)
    assert (again.ran, again.skipped) == (1, 2)
    assert "speed_m_s = 1.5" in text
    scenario.write_text(text.replace("speed_m_s = 1.5", "speed_m_s = 1.6"), encoding="utf-8")
    with pytest.raises(InputError, match="the scenario"):
        run_sweep(plan_sweep(*load_sweep(sweep)), tmp_path / "out", workers=1)
    assert len(_raw_points(tmp_path / "out" / "kill.csv")) == 3


def test_resume_refused_for_a_table_without_fingerprint(tmp_path):
    plan = plan_sweep(*load_sweep(_write(tmp_path, 4)))
    run = run_sweep(plan, tmp_path / "out", workers=1, max_points=1)
    fingerprint_path(run.csv_path).unlink()
    with pytest.raises(InputError, match="no fingerprint file"):
        run_sweep(plan, tmp_path / "out", workers=1)


def test_second_sweep_on_a_locked_output_is_refused(tmp_path):
    sweep = _write(tmp_path, 4)
    plan = plan_sweep(*load_sweep(sweep))
    out = tmp_path / "out"
    out.mkdir()
    with sweep_lock(out / "kill.csv", "first"):
        with pytest.raises(InputError, match=f"in use by another sweep \\(process {os.getpid()}"):
            run_sweep(plan, out, workers=1)
        res = subprocess.run(
            _hhc("sweep", str(sweep), "--out", str(out)), capture_output=True, text=True
        )
        assert_refused(res.returncode, res.stderr, f"process {os.getpid()}")
    assert not (out / "kill.csv").exists()
    run = run_sweep(plan, out, workers=1)  # free again
    assert run.complete


def test_lock_dies_with_a_killed_holder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pathlib import Path; from hhc.sweeps.store import sweep_lock\n"
            "with sweep_lock(Path(sys.argv[1]), 'x'):\n print('held', flush=True); time.sleep(60)",
            str(out / "kill.csv"),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(InputError, match=f"process {holder.pid}"):
        with sweep_lock(out / "kill.csv", "second"):
            pass
    holder.kill()
    holder.wait()
    with sweep_lock(out / "kill.csv", "second"):
        pass


GRID_1E6 = """
name = "huge"
scenario = "paper-blocks"
[[parameters]]
path = "actuator.delay_s"
start = 0.0
stop = 0.5
count = 1000
[[parameters]]
path = "controller.kp_m_s_per_m"
start = 0.05
stop = 0.3
count = 1000
"""


def test_a_million_point_grid_needs_yes_and_shows_size_and_time(tmp_path):
    (tmp_path / "huge.toml").write_text(GRID_1E6, encoding="utf-8")
    t0 = time.monotonic()
    with pytest.raises(
        InputError, match=r"1,000,000 points of 3.3e\+04 steps, about .* pass --yes"
    ):
        plan_sweep(*load_sweep(tmp_path / "huge.toml"))
    assert time.monotonic() - t0 < 10  # refused before a million points are made
    res = subprocess.run(
        _hhc("sweep", str(tmp_path / "huge.toml"), "--out", str(tmp_path / "o")),
        capture_output=True,
        text=True,
    )
    assert_refused(res.returncode, res.stderr, "--yes", "h on 2 workers", out=tmp_path / "o")


def test_ten_million_samples_are_refused_even_with_yes(tmp_path):
    text = SWEEP.format(n="10000000", scenario="paper-blocks", extra="")
    (tmp_path / "big.toml").write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=r"10,000,000 points .* expected at most 5,000,000"):
        plan_sweep(*load_sweep(tmp_path / "big.toml"), confirmed=True)


@pytest.mark.parametrize(
    "address, named",
    [
        ("localhost:8786", "expected the address of a Dask scheduler"),
        ("tcp://", "expected the address of a Dask scheduler"),
        ("tcp://host name:1", "expected the address of a Dask scheduler"),
        ("tcp://127.0.0.1:1", "no Dask scheduler answered"),
    ],
)
def test_bad_scheduler_is_one_line(tmp_path, address, named, monkeypatch):
    # the unreachable address waits out the connect timeout: 1 s here instead of 10 s
    monkeypatch.setattr("hhc.sweeps.runner.SCHEDULER_TIMEOUT_S", 1.0)
    with pytest.raises(InputError, match=named):
        client = connect_scheduler(address)
        client.close()


@pytest.mark.slow  # waits out the 10 s connect timeout
def test_unreachable_scheduler_in_the_cli_is_one_line_and_writes_nothing(tmp_path):
    sweep = _write(tmp_path, 4)
    res = subprocess.run(
        _hhc("sweep", str(sweep), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert_refused(res.returncode, res.stderr, "hhc: error: --scheduler")
    assert not (tmp_path / "o" / "kill.csv").exists()
