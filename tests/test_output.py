"""Checked, atomic output: a failed run leaves the previous output byte for byte."""

from __future__ import annotations

import hashlib
import json
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from hhc.errors import InputError
from hhc.output import StagedOutput, check_out_dir, dumps_json, json_safe, replace_atomically


def _snapshot(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` (hidden staging leftovers would show too)."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _hhc(*args: str, fsize: int | None = None) -> subprocess.CompletedProcess:
    def limit() -> None:  # a disk that takes no file larger than fsize bytes
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run(
        [sys.executable, "-m", "hhc", *args],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=limit if fsize else None,
    )


def _one_line_error(res: subprocess.CompletedProcess, status: int = 2) -> None:
    assert res.returncode == status, (res.returncode, res.stderr)
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr


@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("good") / "out"
    res = _hhc("simulate", "paper-step", "--out", str(out))
    assert res.returncode == 0, res.stderr
    return out


def test_a_diverging_run_leaves_the_previous_output_unchanged(good_run, tmp_path):
    before = _snapshot(good_run)
    assert {"paper-step.csv", "paper-step.parquet", "summary.json", "paper-step.png"} <= set(before)
    res = _hhc(
        "simulate", "paper-step", "--set", "controller.kp_m_s_per_m=1e308", "--out", str(good_run)
    )
    _one_line_error(res, status=1)
    assert "DIVERGED" in res.stderr and "keeps its previous files" in res.stderr
    assert "DIVERGED" in res.stdout and "nan" not in res.stdout.lower()
    assert _snapshot(good_run) == before


def test_a_run_that_cannot_write_leaves_the_previous_output_unchanged(good_run):
    before = _snapshot(good_run)
    # the run's CSV is ~0.8 MB: a 200 kB file-size limit makes its writing fail midway
    res = _hhc("simulate", "paper-step", "--out", str(good_run), fsize=200_000)
    _one_line_error(res)
    assert "File too large" in res.stderr
    assert _snapshot(good_run) == before


def test_the_diverged_run_is_json_with_null_not_inf():
    res = _hhc("simulate", "paper-blocks", "--set", "controller.kp_m_s_per_m=1e308", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert all(c["diverged"] for c in data["cases"])
    # every run says when: the engine stops a run where its height leaves the bound or a
    # recorded channel (here the overflowing command) stops being finite
    assert all(c["diverged_at_s"] is not None for c in data["cases"])
    assert "Infinity" not in res.stdout and "NaN" not in res.stdout


def test_a_report_with_a_bad_sweep_keeps_the_previous_sweep_tables(tmp_path):
    out = tmp_path / "report"
    (out / "sweeps").mkdir(parents=True)
    (out / "sweeps" / "delay-v1.csv").write_text("point,a\n0,1\n", encoding="utf-8")
    (out / "report.html").write_text("<html>earlier</html>", encoding="utf-8")
    before = _snapshot(out)
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "bad"\nscenario = "paper-blocks"\n[[parameters]]\npath = "actuator.delai_s"\n'
        "values = [0.1]\n",
        encoding="utf-8",
    )
    res = _hhc("report", "--sweep", str(bad), "--out", str(out), "--no-speed")
    _one_line_error(res)
    assert "actuator.delai_s" in res.stderr
    assert _snapshot(out) == before


@pytest.mark.slow  # five fresh interpreters
@pytest.mark.parametrize("command", ["simulate", "compare", "limits", "operating-points", "report"])
def test_out_that_is_a_file_is_refused_before_computing(tmp_path, command):
    target = tmp_path / "taken"
    target.write_text("mine", encoding="utf-8")
    args = {"simulate": ["paper-step"], "compare": ["paper-blocks"]}.get(command, [])
    for out in (target, target / "sub"):
        res = _hhc(command, *args, "--out", str(out))
        _one_line_error(res)
        assert "--out" in res.stderr and "file" in res.stderr
    assert target.read_text(encoding="utf-8") == "mine"


def test_sweep_out_that_is_a_file_is_refused(tmp_path):
    target = tmp_path / "taken"
    target.write_text("mine", encoding="utf-8")
    res = _hhc("sweep", "delay-v1", "--out", str(target / "sub"))
    _one_line_error(res)


def test_calibrate_write_to_a_directory_is_refused_before_the_fit(tmp_path):
    res = _hhc("calibrate", "--write", str(tmp_path))
    _one_line_error(res)
    assert "--write" in res.stderr


def test_staged_output_commits_only_on_success(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a", encoding="utf-8")
    (out / "sub").mkdir()
    (out / "sub" / "b.txt").write_text("old b", encoding="utf-8")
    before = _snapshot(out)
    with pytest.raises(RuntimeError):
        with StagedOutput(out) as stage:
            (stage.dir / "a.txt").write_text("new a", encoding="utf-8")
            raise RuntimeError("the computation failed")
    assert _snapshot(out) == before
    # a target that is a directory refuses the whole commit, before any file moves
    (out / "c.txt").mkdir()
    with pytest.raises(InputError, match="is a directory"):
        with StagedOutput(out) as stage:
            (stage.dir / "a.txt").write_text("new a", encoding="utf-8")
            (stage.dir / "c.txt").write_text("new c", encoding="utf-8")
            stage.commit()
    assert _snapshot(out) == before
    with StagedOutput(out) as stage:
        (stage.dir / "sub").mkdir()
        (stage.dir / "sub" / "b.txt").write_text("new b", encoding="utf-8")
        moved = stage.commit()
    assert moved == [out / "sub" / "b.txt"]
    assert (out / "sub" / "b.txt").read_text(encoding="utf-8") == "new b"
    assert (out / "a.txt").read_text(encoding="utf-8") == "old a"
    assert not [p for p in out.iterdir() if p.name.startswith(".hhc-staging")]


def test_a_failed_first_run_leaves_no_directory(tmp_path):
    with pytest.raises(RuntimeError):
        with StagedOutput(tmp_path / "new" / "out"):
            raise RuntimeError
    assert not (tmp_path / "new" / "out").exists()


def test_replace_atomically_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "t.json"
    target.write_text("old", encoding="utf-8")

    def bad(tmp: Path) -> None:
        tmp.write_text("half", encoding="utf-8")
        raise ValueError("inf is not JSON compliant")

    with pytest.raises(ValueError):
        replace_atomically(target, bad)
    assert target.read_text(encoding="utf-8") == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]


def test_check_out_dir_refuses_a_disk_without_room(tmp_path):
    with pytest.raises(InputError, match="MB free on its disk; expected at least"):
        check_out_dir(tmp_path, need_bytes=2**62)


def test_json_safe_turns_non_finite_into_null():
    import numpy as np

    data = {"a": float("inf"), "b": [np.float64("nan"), np.int64(2), np.bool_(True)], "c": 1e308}
    assert json_safe(data) == {"a": None, "b": [None, 2, True], "c": 1e308}
    assert "Infinity" not in dumps_json(data)


def test_a_killed_runs_staging_directory_is_removed_by_the_next_run(tmp_path):
    out = tmp_path / "out"
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    stale = out / f".hhc-staging-{int(dead.stdout)}-abc"
    stale.mkdir(parents=True)
    (stale / "half.csv").write_text("1,2", encoding="utf-8")
    with StagedOutput(out) as stage:
        (stage.dir / "a.txt").write_text("a", encoding="utf-8")
        stage.commit()
    assert sorted(p.name for p in out.iterdir()) == ["a.txt"]
