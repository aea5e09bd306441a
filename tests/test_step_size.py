"""The step chosen from a tolerance (``dt_s = "auto"``, :mod:`hhc.sim.step_size`).

The chosen step's real error is measured against the continuous loop
(:mod:`hhc.sim.reference`: the method of steps with ``solve_ivp``, DOP853 at rtol 1e-12 or
1e-10, restarted at every corner of the terrain and reference and their delayed images and
at every crossing of a limit or the dead band), which shares no discretisation with the
engine: max |h - h_continuous| of the chosen run's series (linear between its samples, as
plots and metrics read it), at its samples and the midpoints between them, must be <= tol_m.

Loops: (a) Eq. (20), the PI of Eq. (30), an exact delay, trapezoid blocks under the header
(corners on the grid at 2 m/s, between samples at 1.7 m/s with a delay of 0.2837 s that is
no multiple of any step); (b) the nonlinear model (Eqs. 1-16) with the valve of Eq. (22),
current and velocity limits (the velocity limit, 0.02 m/s, binds) and the valve dead band,
a 0.2 m reference ramp (the benchmark's case b with a tighter limit, 12 s instead of 60 s).
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from hhc import paper
from hhc.errors import InputError
from hhc.params.machine import MachineParams
from hhc.scenarios import parse_scenario
from hhc.scenarios.case import build_case, build_cases
from hhc.scenarios.runner import run_case
from hhc.sim import (
    ActuatorConfig,
    AutoStep,
    ControllerConfig,
    NonlinearPlant,
    published,
    simulate,
)
from hhc.sim.reference import ReferenceLoop, reference_response, reference_response_nonlinear
from hhc.sim.step_size import choose_step, largest_step
from hhc.terrain import TrapezoidBlocks, Travel
from tests.cli import run

KP, KI = paper.EQ30_KP, paper.EQ30_KI
DURATION_S = 12.0
BLOCKS = TrapezoidBlocks(
    height_m=0.15, ramp_length_m=1.0, top_length_m=3.0, spacing_m=15.0, count=3, start_m=5.0
)
MACHINE = MachineParams()
B_ACT = ActuatorConfig(
    delay_s=paper.DELAY_S,
    valve=True,
    current_limit_a=1.5,
    velocity_limit_m_s=0.02,
    dead_band_a=0.02,
)


def _halves(res) -> np.ndarray:
    """The run's samples and the midpoints between them, s."""
    return np.arange(2 * res.t_s.size - 1) * (0.5 * res.dt_s)


def _real_error(res, h_continuous: np.ndarray) -> float:
    """max |h - h_continuous| of the run's series, linear between its samples, at its
    samples and the midpoints between them (``h_continuous`` at :func:`_halves`)."""
    h = res.h_m
    at_samples = np.max(np.abs(h - h_continuous[::2]))
    between = np.max(np.abs(0.5 * (h[:-1] + h[1:]) - h_continuous[1::2]))
    return float(max(at_samples, between))


def _block_corners(travel: Travel, duration_s: float = DURATION_S) -> tuple[float, ...]:
    """Times (s) where the header tip passes a corner of BLOCKS."""
    x0 = float(travel.positions_m(np.array([0.0]))[0][0])
    x = [5.0 + 15.0 * i + d for i in range(3) for d in (0.0, 1.0, 4.0, 5.0)]
    times = ((c - x0) / travel.speed_m_s for c in x)
    return tuple(t for t in times if 0.0 < t < duration_s)


def _blocks_run(speed_m_s: float, delay_s: float, tol_m: float, duration_s: float = DURATION_S):
    """(auto-step run, continuous reference at its samples) of loop (a)."""
    plant = published()
    travel = Travel(speed_m_s, header_only=True)
    res = simulate(
        plant,
        ControllerConfig.pi(KP, KI),
        ActuatorConfig(delay_s=delay_s),
        step=AutoStep(duration_s, tol_m=tol_m),
        reference_m=0.2,
        terrain=BLOCKS,
        travel=travel,
    )

    def ground(t: float) -> float:
        return float(BLOCKS.elevation_m(travel.positions_m(np.array([t]))[0])[0])

    _, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(kp=KP, ki=KI, delay_s=delay_s),
        duration_s,
        lambda t: 0.2,
        ground,
        t_eval=_halves(res),
        corners_s=_block_corners(travel, duration_s),
    )
    return res, h


@pytest.mark.parametrize(
    ("speed_m_s", "delay_s", "tols", "duration_s"),
    [(2.0, paper.DELAY_S, (1e-4, 1e-5), DURATION_S), (1.7, 0.2837, (1e-3, 1e-4), 6.0)],
)
def test_eq20_pi_delay_blocks_meets_the_tolerance_against_the_continuous_loop(
    speed_m_s, delay_s, tols, duration_s
):
    """Loop (a): the chosen step's max |h - h_continuous| <= tol_m, and the tighter
    tolerance picks a smaller step. At 1.7 m/s the corners of the ground fall between
    samples, where the series (linear between samples) cuts them: that, not the integration,
    sets the step there."""
    chosen = {}
    for tol in tols:
        res, h = _blocks_run(speed_m_s, delay_s, tol, duration_s)
        choice = res.step_choice
        real = _real_error(res, h)
        assert not res.diverged and res.dt_s == choice.dt_s
        assert choice.error_estimate_m <= tol and real <= tol, (choice, real)
        assert np.ptp(res.h_m) > 0.1  # the blocks were driven over
        chosen[tol] = choice.dt_s
    assert chosen[tols[1]] < chosen[tols[0]]


def test_nonlinear_loop_with_saturation_and_dead_band_meets_the_tolerance():
    """Loop (b): valve, current and velocity limits (the velocity limit binds), dead band;
    the chosen step's real error <= tol_m at 1e-4 and 1e-5 m; the kinks cap the order at 2
    and double the estimate."""
    plant = NonlinearPlant(MACHINE)
    sp = plant.set_point_m

    def ref(t):
        return sp + 0.2 * np.clip(np.asarray(t) - 1.0, 0.0, 1.0)

    loop = ReferenceLoop.with_actuator(B_ACT, kp=KP, ki=KI)
    chosen = {}
    for tol in (1e-4, 1e-5):
        res = simulate(
            plant,
            ControllerConfig.pi(KP, KI),
            B_ACT,
            step=AutoStep(DURATION_S, tol_m=tol),
            reference_m=ref,
        )
        _, h = reference_response_nonlinear(
            MACHINE,
            loop,
            DURATION_S,
            lambda s: float(ref(s)),
            t_eval=_halves(res),
            corners_s=(1.0, 2.0),
        )
        real = _real_error(res, h)
        choice = res.step_choice
        assert choice.max_order == 2 and choice.margin == 2.0
        assert np.max(np.abs(res.l_c_dot_cmd_m_s)) == pytest.approx(0.02)  # the limit binds
        assert choice.error_estimate_m <= tol and real <= tol, (choice, real)
        chosen[tol] = choice.dt_s
    assert chosen[1e-5] < chosen[1e-4]


def test_sampled_controller_steps_divide_its_period_and_meet_the_tolerance():
    """An ECU at 10 ms (delay 0.2837 s, a reference ramp; 2 s: the sampled reference restarts
    at every sample): every candidate divides the period; against a reference that samples
    the controller every 10 ms the chosen run is within tol_m."""
    plant = published()

    def ref(t):
        return np.interp(t, (0.0, 0.2, 0.7, 10.0), (0.0, 0.0, 0.1, 0.1))

    res = simulate(
        plant,
        ControllerConfig.pi(KP, KI, period_s=0.01),
        ActuatorConfig(delay_s=0.2837),
        step=AutoStep(2.0, tol_m=1e-6),
        reference_m=ref,
    )
    _, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(kp=KP, ki=KI, delay_s=0.2837, period_s=0.01),
        2.0,
        lambda t: float(ref(t)),
        t_eval=_halves(res),
        corners_s=(0.2, 0.7),
    )
    for dt in res.step_choice.steps_s:
        assert 0.01 / dt == pytest.approx(round(0.01 / dt), abs=1e-9)
    assert np.ptp(res.h_m) > 0.05
    assert _real_error(res, h) <= 1e-6


def _fake(h):
    return SimpleNamespace(h_m=h, diverged=False, diverged_at_s=None)


@pytest.mark.parametrize("order", [1, 2, 4])
def test_the_estimate_follows_the_observed_order(order):
    """Runs with error exactly C dt^p on a linear truth: the estimate equals the true error
    (observed ratio), whatever p; with the cap at 2 a 4th-order sequence is over-estimated,
    never under."""

    def runner(dt):
        n = int(round(1.0 / dt))
        tt = np.arange(n + 1) * dt
        return _fake(0.3 * tt + 0.5 * dt**order)

    choice = choose_step(runner, 0.05, 1e-6, max_order=4, dt_min_s=1e-7)
    real = 0.5 * choice.dt_s**order
    assert choice.observed_order == pytest.approx(order, abs=1e-6)
    assert choice.error_estimate_m == pytest.approx(real, rel=1e-6)
    assert real <= 1e-6
    if choice.dt_s < 0.05:  # the largest step that meets it: twice the step does not
        assert 0.5 * (2 * choice.dt_s) ** order > 1e-6
    if order == 4:
        capped = choose_step(runner, 0.05, 1e-6, max_order=2, dt_min_s=1e-7)
        assert capped.dt_s <= choice.dt_s


def test_a_run_that_diverges_only_at_the_coarse_step_is_not_accurate():
    def runner(dt):
        n = int(round(1.0 / dt))
        h = 1e-3 * (np.arange(n + 1) * dt) ** 2 * dt**2
        if dt > 0.03:  # the coarsest step blows up
            return SimpleNamespace(h_m=h[:5], diverged=True, diverged_at_s=0.2)
        return _fake(h)

    choice = choose_step(runner, 0.05, 1e-9, max_order=2, dt_min_s=1e-6)
    assert math.isinf(choice.differences_m[0]) and choice.dt_s < 0.05


def test_an_unstable_loop_is_reported_diverged_not_refused():
    """P control far above the delay's limit: every step diverges at the same time; the run
    is reported diverged, with its time, and no error estimate."""
    res = simulate(
        "published",
        ControllerConfig.p(20.0),
        ActuatorConfig(delay_s=0.3),
        step=AutoStep(30.0, tol_m=1e-4),
        reference_m=lambda t: 0.1 * np.clip(t - 1.0, 0.0, 1.0),
    )
    assert res.diverged and res.diverged_at_s is not None and res.diverged_at_s < 30.0
    assert res.step_choice.diverged and res.step_choice.error_estimate_m is None


def test_a_tolerance_not_met_at_the_smallest_step_is_refused():
    """A reference step is read as a ramp over one step (order 1): 1e-10 m is out of reach
    before the smallest step."""
    with pytest.raises(InputError, match=r"tol_m = 1e-10 m: not met by any step"):
        simulate(
            "published",
            ControllerConfig(),
            step=AutoStep(1.0, tol_m=1e-10),
            reference_m=lambda t: 0.1 * (t >= 0.25),
        )


@pytest.mark.parametrize("tol", [0.0, -1e-4, math.nan, math.inf, 1e-12, 2.0])
def test_bad_tolerances_are_refused_by_the_api(tol):
    with pytest.raises(InputError, match=r"tol_m = .*expected a finite number from 1e-10 to 1 m"):
        AutoStep(10.0, tol_m=tol)


def test_largest_step_divides_every_period():
    assert largest_step(0.05, {"duration_s": 33.0}) == pytest.approx(0.05)
    assert largest_step(0.05, {"duration_s": 12.3, "p": 0.0123}) == pytest.approx(0.0123)
    assert largest_step(0.05, {"duration_s": 60.0, "p": 0.0123}) == pytest.approx(0.0003)
    d = largest_step(0.05, {"duration_s": 60.0, "controller": 0.01, "sensor": 0.04})
    assert d == pytest.approx(0.01)
    with pytest.raises(InputError, match="no step <= 0.05 s divides"):
        largest_step(0.05, {"duration_s": 60.0, "sensor.period_s": math.pi / 100}, max_divisor=2000)


SCENARIO = {
    "name": "auto-blocks",
    "version": 1,
    "duration_s": DURATION_S,
    "dt_s": "auto",
    "tol_m": 1e-5,
    "plant": {"kind": "published"},
    "actuator": {"delay_s": 0.2837},
    "controller": {"kind": "pi", "kp_m_s_per_m": KP, "ki_m_s_per_m_s": KI},
    "reference": {"height_m": 0.2},
    "terrain": {
        "kind": "blocks",
        "height_m": 0.15,
        "ramp_length_m": 1.0,
        "top_length_m": 3.0,
        "spacing_m": 15.0,
        "count": 3,
        "start_m": 5.0,
    },
    "travel": {"speed_m_s": 2.0, "header_only": True, "header_lead_m": 0.0},
}


def test_the_case_builder_chooses_the_step_once_and_reports_it(monkeypatch):
    """Through the scenario: the case carries the chosen step; its run and summary report
    it; a variant keeps it (no second search); the run is within tol_m of the continuous loop."""
    import hhc.sim.step_size as step_size

    calls = []
    real_choose = step_size.choose_step
    monkeypatch.setattr(
        step_size, "choose_step", lambda *a, **k: calls.append(1) or real_choose(*a, **k)
    )
    spec = parse_scenario(dict(SCENARIO), "test")
    case = build_case(spec.name, spec, "test")
    assert len(calls) == 1 and case.step.dt_s == case.step_choice.dt_s
    result = run_case(case)
    faster = case.with_speed(2.5)
    assert len(calls) == 1 and faster.step is case.step and faster.step_choice is case.step_choice
    summary = result.summary()
    assert summary["dt_s"] == case.step.dt_s and summary["step"]["tol_m"] == 1e-5
    assert summary["step"]["error_estimate_m"] <= 1e-5
    res = result.result
    assert res.step_choice is case.step_choice and res.dt_s == case.step.dt_s
    travel = case.travel

    def ground(t: float) -> float:
        return float(BLOCKS.elevation_m(travel.positions_m(np.array([t]))[0])[0])

    plant = published()
    _, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(kp=KP, ki=KI, delay_s=0.2837),
        DURATION_S,
        lambda t: 0.2,
        ground,
        t_eval=_halves(res),
        corners_s=_block_corners(travel),
    )
    assert _real_error(res, h) <= 1e-5


def test_cases_override_auto_and_keep_it():
    """A case that fixes dt_s runs at it; the others choose theirs."""
    data = {
        **SCENARIO,
        "tol_m": None,
        "duration_s": 4.0,
        "cases": [
            {"name": "auto"},
            {"name": "fixed", "set": {"dt_s": 0.002}},
        ],
    }
    data = {k: v for k, v in data.items() if v is not None}
    cases = build_cases(parse_scenario(data, "test"), "test")
    assert cases[0].step_choice is not None and cases[0].step_choice.tol_m == 1e-4
    assert cases[1].step_choice is None and cases[1].step.dt_s == 0.002


def _toml(tmp_path) -> str:
    lines = [
        'name = "auto-blocks"',
        "version = 1",
        f"duration_s = {DURATION_S}",
        'dt_s = "auto"',
        '[plant]\nkind = "published"',
        "[actuator]\ndelay_s = 0.2837",
        '[terrain]\nkind = "blocks"\nheight_m = 0.15',
        "[travel]\nspeed_m_s = 2.0",
        "[reference]\nheight_m = 0.2\nstep_at_s = 0.25",
    ]
    path = tmp_path / "auto.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_cli_reports_the_chosen_step(capsys, tmp_path):
    path = _toml(tmp_path)
    code, out, err = run(capsys, "simulate", path, "--tol", "1e-5", "--json")
    assert code == 0, err
    case = json.loads(out)["cases"][0]
    assert case["step"]["tol_m"] == 1e-5 and case["dt_s"] == case["step"]["dt_s"]
    assert case["step"]["error_estimate_m"] <= 1e-5
    code, out, err = run(capsys, "simulate", path)
    assert code == 0, err
    assert "dt_s = auto:" in " ".join(out.split()) and "tol 0.0001 m" in " ".join(out.split())


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (
            ["--set", "dt_s=fast"],
            "key 'dt_s' = 'fast': expected a step in s (a number > 0) or 'auto'",
        ),
        (["--tol", "0"], "--tol = 0.0: expected a finite number from 1e-10 to 1 m"),
        (["--tol", "-1e-4"], "--tol = -0.0001: expected a finite number from 1e-10 to 1 m"),
        (["--tol", "nan"], "--tol = nan: expected a finite number from 1e-10 to 1 m"),
        (["--tol", "inf"], "--tol = inf: expected a finite number from 1e-10 to 1 m"),
        (
            ["--set", "tol_m=1e-5"],
            "key 'tol_m' = 1e-05 with dt_s = 0.001 s: expected dt_s = 'auto'",
        ),
        (
            ["--tol", "1e-10", "--set", "duration_s=1.0", "--set", "reference.step_to_m=0.3"],
            "tol_m = 1e-10 m: not met by any step",
        ),
        (
            ["--set", "dt_s=auto", "--set", "sensor.noise_std_m=0.01"],
            "no sensor.period_s",
        ),
    ],
)
def test_cli_bad_step_input_is_one_line_exit_2_no_output(capsys, tmp_path, args, words):
    scenario = _toml(tmp_path) if "1e-10" in args else "paper-blocks"
    out_dir = tmp_path / "out"
    code, _, err = run(capsys, "simulate", scenario, *args, "--out", str(out_dir))
    assert code == 2, err
    assert err.startswith("hhc: error: ") and err.count("\n") == 1, err
    assert words in err and "Traceback" not in err, err
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_show_describes_auto():
    from hhc.scenarios.show import scenario_rows

    rows = {r["key"]: r for r in scenario_rows(parse_scenario(dict(SCENARIO), "test"))}
    assert rows["dt_s"]["value"] == "auto" and "'auto'" in rows["dt_s"]["range"]
    assert "tol_m" in rows["dt_s"]["meaning"] and rows["tol_m"]["value"] == 1e-5


def test_compare_reports_each_controllers_step(capsys, tmp_path):
    """hhc compare builds its cases the same way: each row carries its chosen step."""
    code, out, err = run(
        capsys,
        "compare",
        _toml(tmp_path),
        "--controllers",
        "pi-eq30",
        "--set",
        "tol_m=1e-5",
        "--no-speed",
        "--robust-runs",
        "0",
        "--json",
        "--out",
        str(tmp_path / "cmp"),
    )
    assert code == 0, err
    row = json.loads(out)[0]
    assert row["step"]["tol_m"] == 1e-5 and row["dt_s"] == row["step"]["dt_s"]
    assert row["step"]["error_estimate_m"] <= 1e-5


def test_prepare_refuses_an_unresolved_step():
    from hhc.sim import prepare

    with pytest.raises(InputError, match="expected a StepConfig"):
        prepare("published", ControllerConfig(), step=AutoStep(1.0))  # type: ignore[arg-type]
