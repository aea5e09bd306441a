"""``--tol TOL`` on every command that runs closed-loop scenarios (simulate, compare, sweep,
report): one option (``hhc.cli.common.TolOption``), one meaning (``dt_s = "auto"`` and
``tol_m = TOL`` on each time-domain run), one refusal of a bad value."""

from __future__ import annotations

import json

import pytest

from tests.cli import assert_refused, run

#: Each command with the arguments it needs besides --tol and --out.
COMMANDS = {
    "simulate": ["simulate", "paper-blocks"],
    "compare": ["compare", "paper-blocks"],
    "sweep": ["sweep", "delay-v1"],
    "report": ["report"],
}

RANGE = "expected a finite number from 1e-10 to 1 m"


def _tiny_sweep(tmp_path, parameter: str = "actuator.delay_s", values: str = "[0.2, 0.3]"):
    """A two-point sweep of paper-blocks case 3, 12 s instead of 33 s."""
    path = tmp_path / "tiny.toml"
    path.write_text(
        'name = "tiny"\nscenario = "paper-blocks"\ncase = "case3-combine-delay"\n'
        'controller = "pi-eq30"\nset = { duration_s = 12.0 }\nmode = "grid"\n'
        f'[[parameters]]\npath = "{parameter}"\nvalues = {values}\n',
        encoding="utf-8",
    )
    return str(path)


def test_every_scenario_command_has_the_same_tol_option():
    import typer

    from hhc.cli import app

    command = typer.main.get_command(app)
    helps = {}
    for name in COMMANDS:
        (param,) = [p for p in command.commands[name].params if p.name == "tol"]
        assert param.opts == ["--tol"]
        helps[name] = param.help
    assert len(set(helps.values())) == 1, helps
    assert "dt_s = auto and tol_m = TOL" in helps["simulate"]


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize(
    ("value", "shown"), [("0", "0.0"), ("-1e-4", "-0.0001"), ("nan", "nan"), ("inf", "inf")]
)
def test_bad_tol_is_one_line_exit_2_no_output(capsys, tmp_path, command, value, shown):
    out = tmp_path / "out"
    code, stdout, err = run(capsys, *COMMANDS[command], "--tol", value, "--out", str(out))
    assert_refused(code, err, f"--tol = {shown}", RANGE, out=out)
    assert stdout == ""


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize(
    ("value", "named"),
    [
        ("2", f"--tol = 2.0: {RANGE}"),
        ("abc", "Invalid value for '--tol' = 'abc': Input should be a valid number"),
        ("", "Invalid value for '--tol' = '': Input should be a valid number"),
    ],
)
def test_tol_out_of_range_or_not_a_number_is_refused(capsys, tmp_path, command, value, named):
    out = tmp_path / "out"
    code, _, err = run(capsys, *COMMANDS[command], "--tol", value, "--out", str(out))
    assert_refused(code, err, named, out=out)


def test_a_bad_option_value_is_named_as_typed(capsys):
    """typer says what was expected; the one line also says what was given (the last of
    repeated options, ``--opt=value`` too), for every option, not only --tol."""
    code, _, err = run(capsys, "compare", "paper-blocks", "--robust-runs", "x")
    assert_refused(code, err, "Invalid value for '--robust-runs' = 'x': Input should be")
    code, _, err = run(capsys, "simulate", "paper-blocks", "--tol", "1", "--tol=1e-4x")
    assert_refused(code, err, "'--tol' = '1e-4x'")
    code, _, err = run(capsys, "sweep", "delay-v1", "--workers", "0")
    assert_refused(code, err, "'--workers' = '0': Input should be greater than or equal to 1")


def test_compare_tol_chooses_each_controllers_step(capsys, tmp_path):
    code, out, err = run(
        capsys,
        "compare",
        "paper-blocks",
        "--controllers",
        "pi-eq30",
        "--tol",
        "1e-5",
        "--set",
        "duration_s=12",
        "--no-speed",
        "--robust-runs",
        "0",
        "--json",
        "--out",
        str(tmp_path / "cmp"),
    )
    assert code == 0, err
    (row,) = json.loads(out)
    assert row["step"]["tol_m"] == 1e-5 and row["dt_s"] == row["step"]["dt_s"]
    assert row["step"]["error_estimate_m"] <= 1e-5


def test_sweep_tol_runs_each_point_as_simulate_tol_does(capsys, tmp_path):
    """A swept point with --tol is the scenario run by `hhc simulate --tol` with the point's
    keys: the same chosen step, so the same metrics to the last bit."""
    code, out, err = run(
        capsys, "sweep", _tiny_sweep(tmp_path), "--tol", "1e-4", "--json", "--out", str(tmp_path)
    )
    assert code == 0, err
    rows = json.loads(out)["rows"]
    assert [r["actuator.delay_s"] for r in rows] == [0.2, 0.3]
    for r in rows:
        code, out, err = run(
            capsys,
            "simulate",
            "paper-blocks",
            *("--set", "duration_s=12.0", "--set", "controller.design=pi-eq30"),
            *("--set", f"actuator.delay_s={r['actuator.delay_s']}", "--tol", "1e-4", "--json"),
        )
        assert code == 0, err
        case = json.loads(out)["cases"][-1]
        assert case["name"] == "case3-combine-delay" and case["step"]["tol_m"] == 1e-4
        for key in ("rms_error_m", "max_error_m", "share_outside_band", "strikes"):
            assert r[key] == case[key], key
        assert (r["dt_s"], r["tol_m"]) == (case["dt_s"], 1e-4)  # the row states its step
    # the fixed-step sweep is another table (its step is 1 ms, not the one chosen)
    code, out, err = run(
        capsys, "sweep", _tiny_sweep(tmp_path), "--json", "--out", str(tmp_path / "fixed")
    )
    assert code == 0, err
    assert [r["rms_error_m"] for r in json.loads(out)["rows"]] != [r["rms_error_m"] for r in rows]
    # a table made under one --tol is not resumed under another (the fingerprint's set part)
    code, _, err = run(
        capsys, "sweep", _tiny_sweep(tmp_path), "--tol", "1e-5", "--out", str(tmp_path)
    )
    assert_refused(code, err, "cannot resume", "the sweep's set table")


def test_sweep_tol_refuses_a_sweep_of_the_step(capsys, tmp_path):
    out = tmp_path / "out"
    sweep = _tiny_sweep(tmp_path, "tol_m", "[1e-4, 1e-5]")
    code, _, err = run(capsys, "sweep", sweep, "--tol", "1e-4", "--out", str(out))
    assert_refused(code, err, "--tol", "tol_m = 0.0001", "already sweeps or sets", out=out)


def test_report_tol_reaches_every_time_domain_run(capsys, tmp_path):
    out = tmp_path / "rep"
    code, _, err = run(
        capsys,
        "report",
        *("--controllers", "pi-eq30", "--robust-runs", "0", "--no-speed"),
        *("--sweep", _tiny_sweep(tmp_path), "--tol", "1e-4", "--out", str(out)),
    )
    assert code == 0, err
    data = json.loads((out / "report.json").read_text(encoding="utf-8"))
    steps = {
        (e["scenario"], c["name"]): c.get("step") for e in data["experiments"] for c in e["cases"]
    }
    for (scenario, case), step in steps.items():
        if scenario == "paper-bode":  # a sine sweep's runs take a fixed step (dt_s = 1 ms)
            assert step is None, case
        else:
            assert step["tol_m"] == 1e-4 and step["error_estimate_m"] <= 1e-4, case
    (row,) = data["comparisons"][0]["controllers"]
    assert row["step"]["tol_m"] == 1e-4
    # the page says which step the experiments ran at (no longer "fixed 1 ms step")
    page = " ".join((out / "report.html").read_text(encoding="utf-8").split())
    assert (
        "step chosen for a max error in h of 0.0001 m; fixed 1 ms step in the sine sweeps" in page
    )
    assert "fixed 1 ms step)" not in page
    # the sweep's rows are those of `hhc sweep --tol` (the same points, the same step)
    code, sweep_out, err = run(
        capsys, "sweep", _tiny_sweep(tmp_path), "--tol", "1e-4", "--json", "--out", str(tmp_path)
    )
    assert code == 0, err
    assert data["sweeps"][0]["rows"] == json.loads(sweep_out)["rows"]


def test_sweep_size_counts_the_step_search_of_tol(capsys, tmp_path):
    """A sweep too big to run unasked shows its time with the step search's runs counted
    (resources.AUTO_STEP_RUNS runs of 1 ms steps a point), not as fixed 1 ms runs."""
    from hhc.resources import AUTO_STEP_RUNS

    path = tmp_path / "huge.toml"
    path.write_text(
        'name = "huge"\nscenario = "paper-blocks"\n'
        '[[parameters]]\npath = "actuator.delay_s"\nstart = 0.0\nstop = 0.5\ncount = 1000\n'
        '[[parameters]]\npath = "controller.kp_m_s_per_m"\nstart = 0.05\nstop = 0.3\ncount = 200\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    code, _, err = run(capsys, "sweep", str(path), "--out", str(out))
    assert_refused(code, err, "200,000 points of 3.3e+04 steps", "pass --yes", out=out)
    code, _, err = run(capsys, "sweep", str(path), "--tol", "1e-4", "--out", str(out))
    steps = f"{33_000 * AUTO_STEP_RUNS:.3g}"
    assert_refused(code, err, f"200,000 points of {steps} steps", "pass --yes", out=out)
