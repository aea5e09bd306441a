"""The fixed-step closed-loop engine (hhc.sim) against an independent solver and its contracts.

Plant Eq. (20), PI of Eq. (30) (kp = 0.1482, ki = 0.018) and Eq. (31) (ki = 1), delay
T = 0.3 s (Section III-A), P control with the position dead zone of Section III-A / Fig. 7.
"""

from __future__ import annotations

import numpy as np
import pytest

from hhc import paper
from hhc.errors import InputError
from hhc.sim import (
    PLANT_LINEAR_RK4,
    ActuatorConfig,
    ControllerConfig,
    SensorConfig,
    StepConfig,
    linearized,
    prepare,
    published,
    simulate,
)
from hhc.sim.plant import actuated
from hhc.sim.reference import ReferenceLoop, reference_response
from hhc.terrain import Step, TrapezoidBlocks, Travel

#: Tolerance of the cross-check against the continuous loop (solve_ivp, method of steps)
#: where no limit or dead band switches inside a step: the engine is 4th order, 1e-10 m
#: at 1 ms (tests/test_sim_accuracy.py); 1e-8 m leaves room for the reference's rtol.
TOL_SMOOTH_M = 1e-8
#: With saturations and the valve dead band switching inside steps (not located: a kink
#: inside a step costs order): the brief's 1e-4 m.
TOL_M = 1e-4
EQ30 = ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI)
DELAY = ActuatorConfig(delay_s=paper.DELAY_S)


def _step(t, at_s=1.0, height_m=0.1):
    return np.where(np.asarray(t) >= at_s, height_m, 0.0)


def _as_engine_reads(fn, at_s, dt_s=1e-3):
    """A step reference as the engine reads it (at the grid, linear in between: a ramp
    over the step before ``at_s``), for the continuous reference; and its corners."""
    return (
        lambda t: (
            float(fn(round(t / dt_s) * dt_s))
            if abs(t - at_s) > dt_s
            else float(np.interp(t, (at_s - dt_s, at_s), (fn(at_s - dt_s), fn(at_s))))
        )
    ), (at_s - dt_s, at_s)


def test_exact_delay_step_matches_method_of_steps():
    plant = published()
    duration = 20.0
    res = simulate(
        plant, EQ30, DELAY, step=StepConfig(duration_s=duration, dt_s=1e-3), reference_m=_step
    )
    ref, corners = _as_engine_reads(_step, 1.0)
    t, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(kp=paper.EQ30_KP, ki=paper.EQ30_KI, delay_s=0.3),
        duration,
        ref,
        t_eval=res.t_s,
        corners_s=corners,
    )
    assert not res.diverged
    np.testing.assert_allclose(res.t_s, t, atol=1e-12)
    assert np.max(np.abs(res.h_m - h)) < TOL_SMOOTH_M
    # the delay is really there: nothing moves until the step plus T
    moved = np.nonzero(np.abs(res.h_m) > 1e-12)[0][0]
    assert res.t_s[moved] == pytest.approx(1.0 + 0.3 + 1e-3, abs=1.5e-3)


def test_exact_delay_blocks_match_method_of_steps():
    """Header-only block test (Section V): the ground under the header is the disturbance."""
    plant = published()
    blocks = TrapezoidBlocks(
        height_m=0.15, ramp_length_m=1.0, top_length_m=2.0, spacing_m=8.0, count=2, start_m=4.0
    )
    travel = Travel(speed_m_s=2.0, header_only=True)
    duration = 15.0
    res = simulate(
        plant,
        EQ30,
        DELAY,
        step=StepConfig(duration_s=duration),
        reference_m=0.2,
        terrain=blocks,
        travel=travel,
    )
    # the blocks' corners in time (ramps of 1 m at 2 m/s)
    corners = [x / 2.0 for x in (4.0, 5.0, 7.0, 8.0, 16.0, 17.0, 19.0, 20.0)]
    t, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(kp=paper.EQ30_KP, ki=paper.EQ30_KI),
        duration,
        lambda t: 0.2,
        lambda t: float(blocks.elevation_m(2.0 * t)),
        t_eval=res.t_s,
        corners_s=corners,
    )
    assert np.max(np.abs(res.h_m - h)) < TOL_SMOOTH_M
    assert np.max(res.ground_m) == pytest.approx(0.15)
    assert res.metrics.max_abs_error_m > 0.05  # the loop does not follow 0.15 m blocks at 2 m/s


def test_valve_limits_dead_band_match_method_of_steps():
    """Linearized plant with the Eq. (22) valve, current and velocity limits, dead band."""
    plant = linearized()
    act = ActuatorConfig(
        delay_s=0.3, valve=True, current_limit_a=1.2, velocity_limit_m_s=0.03, dead_band_a=0.05
    )
    duration = 10.0
    ref = lambda t: _step(t, 0.5, 0.3)
    res = simulate(plant, EQ30, act, step=StepConfig(duration_s=duration), reference_m=ref)
    ref_c, corners = _as_engine_reads(ref, 0.5)
    t, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(
            kp=paper.EQ30_KP,
            ki=paper.EQ30_KI,
            current_limit_a=1.2,
            velocity_limit_m_s=0.03,
            dead_band_a=0.05,
            valve_omega_rad_s=act.valve_omega_rad_s,
            valve_damping=0.7,
        ),
        duration,
        ref_c,
        t_eval=res.t_s,
        corners_s=corners,
    )
    assert np.max(np.abs(res.h_m - h)) < TOL_M
    # the velocity limit is active in this run
    assert np.max(np.abs(res.l_c_dot_cmd_m_s)) == pytest.approx(0.03)


def test_rk4_path_agrees_with_exact_zoh():
    """The RK4 path (where a nonlinear plant plugs in) against the exact discretization."""
    kw = dict(reference_m=_step)
    exact = simulate("published", EQ30, DELAY, step=StepConfig(duration_s=10.0), **kw)
    rk4 = simulate(
        "published",
        EQ30,
        DELAY,
        step=StepConfig(duration_s=10.0, plant_kind=PLANT_LINEAR_RK4),
        **kw,
    )
    assert np.max(np.abs(exact.h_m - rk4.h_m)) < 1e-8


def test_p_dead_zone_settles_without_chattering():
    """Section III-A: P control with a dead zone of 10 % of a 1 m height range (+-0.05 m)."""
    noisy = SensorConfig(noise_std_m=0.005)
    step = StepConfig(duration_s=30.0)
    ref = lambda t: _step(t, 1.0, 0.3)
    dz = simulate(
        "published",
        ControllerConfig.p(0.284, dead_zone_m=0.05),
        DELAY,
        noisy,
        step,
        reference_m=ref,
        seed=3,
    )
    settled = dz.t_s >= 15.0
    assert not dz.diverged
    assert np.all(np.abs(dz.error_m[settled]) <= 0.05 + 3 * 0.005)
    assert dz.valve_reversals(after_s=15.0) == 0
    assert np.all(dz.current_a[settled] == 0.0)
    # the same noisy loop without the dead zone chatters: the check above can fail
    plain = simulate(
        "published", ControllerConfig.p(0.284), DELAY, noisy, step, reference_m=ref, seed=3
    )
    assert plain.valve_reversals(after_s=15.0) > 100


def test_periods_need_not_divide_the_step():
    """An ECU at 1.5 ms and a sensor at 2.5 ms on a 1 ms step: each holds its own period."""
    res = simulate(
        "published",
        ControllerConfig.pi(0.1482, 0.018, period_s=0.0015),
        DELAY,
        SensorConfig(period_s=0.0025),
        StepConfig(duration_s=3.0, dt_s=1e-3),
        reference_m=_step,
    )
    cmd = res.l_c_dot_cmd_m_s
    # the command recorded at t_k is the one of the last sample at or before t_k
    last = np.floor(res.t_s / 0.0015 + 1e-9)
    same = last[1:] == last[:-1]
    assert np.all(cmd[1:][same] == cmd[:-1][same])
    assert np.abs(np.diff(cmd)).max() > 0
    meas_last = np.floor(res.t_s / 0.0025 + 1e-9)
    same = meas_last[1:] == meas_last[:-1]
    assert np.all(res.h_measured_m[1:][same] == res.h_measured_m[:-1][same])


def test_controller_period_multiple_is_accepted_and_holds_the_command():
    loop = prepare(
        "published",
        ControllerConfig.pi(0.1482, 0.018, period_s=0.01),
        DELAY,
        step=StepConfig(duration_s=3.0),
    )
    res = loop.run(reference_m=_step)
    cmd = res.l_c_dot_cmd_m_s
    k = np.arange(cmd.size)
    assert np.all(cmd[k % 10 != 0] == cmd[(k - k % 10)][k % 10 != 0])
    assert np.abs(np.diff(cmd)).max() > 0


def test_unstable_loop_is_reported_diverged():
    """PI of Eq. (31) (ki = 1) with the 0.3 s delay is unstable; without delay it is stable."""
    eq31 = ControllerConfig.pi(paper.EQ31_KP, paper.EQ31_KI)
    res = simulate(
        "published",
        eq31,
        DELAY,
        step=StepConfig(duration_s=60.0, divergence_bound_m=10.0),
        reference_m=_step,
    )
    assert res.diverged
    assert 1.0 < res.diverged_at_s < 60.0
    assert res.t_s[-1] < res.diverged_at_s
    assert all(np.all(np.isfinite(getattr(res, c))) for c in res.to_dataframe().columns)
    stable = simulate(
        "published",
        eq31,
        ActuatorConfig(delay_s=0.0),
        step=StepConfig(duration_s=20.0),
        reference_m=_step,
    )
    assert not stable.diverged and abs(stable.error_m[-1]) < 1e-4  # settling, 20 s


def test_a_run_whose_command_overflows_is_diverged_when_it_does():
    """kp = 1e308: the command overflows at the reference step (t = 1 s), before the delayed
    command reaches the plant (the height is still at rest). The run is diverged at that
    instant (not flagged later from non-finite numbers without a time), single and batch,
    and every recorded sample is finite."""
    loop = prepare(
        "published",
        ControllerConfig.pi(1e308, paper.EQ30_KI),
        DELAY,
        step=StepConfig(duration_s=10.0, dt_s=0.01),
    )
    res = loop.run(reference_m=lambda t: 0.1 * (t >= 1.0))
    assert res.diverged and res.diverged_at_s == pytest.approx(1.0, abs=1e-9)
    assert res.t_s[-1] < res.diverged_at_s and np.all(res.h_m == 0.0)
    assert all(np.all(np.isfinite(getattr(res, c))) for c in res.to_dataframe().columns)
    batch = loop.run_batch([None], reference_m=lambda t: 0.1 * (t >= 1.0))
    assert batch.diverged_at_s[0] == pytest.approx(1.0, abs=1e-9)
    fine = loop.run(reference_m=lambda t: 0.1 * (t >= 20.0))  # no step within the run
    assert not fine.diverged


def test_same_seed_same_result_and_batch_matches_single_runs():
    loop = prepare(
        "published",
        EQ30,
        DELAY,
        SensorConfig(noise_std_m=0.01, period_s=0.01, lowpass_cutoff_hz=2.0),
        StepConfig(duration_s=8.0),
    )
    terrains = [TrapezoidBlocks(height_m=h, count=1, start_m=3.0) for h in (0.1, 0.2, 0.3)]
    travel = Travel(2.0, header_only=True)
    a = loop.run(0.25, terrains[0], travel, seed=7)
    b = loop.run(0.25, terrains[0], travel, seed=7)
    c = loop.run(0.25, terrains[0], travel, seed=8)
    np.testing.assert_array_equal(a.h_m, b.h_m)
    assert np.max(np.abs(a.h_m - c.h_m)) > 0
    batch = loop.run_batch(terrains, travel, reference_m=0.25, seeds=[7, 1, 2])
    for i, terrain in enumerate(terrains):
        single = loop.run(0.25, terrain, travel, seed=[7, 1, 2][i]).metrics
        np.testing.assert_allclose(
            batch.metrics[i], np.array(list(single.__dict__.values()), dtype=float)
        )
    assert list(batch.to_dataframe().columns[:2]) == ["rms_error_m", "max_abs_error_m"]


def test_ground_strikes_located_in_time_and_distance():
    """A 0.3 m step reaches the header (set 0.2 m above ground) at x = 10 m, t = 10 / 4 s."""
    res = simulate(
        "published",
        EQ30,
        DELAY,
        step=StepConfig(duration_s=8.0),
        reference_m=0.2,
        terrain=Step(0.3, at_m=10.0),
        travel=Travel(4.0, header_only=True),
    )
    strikes = res.strikes
    assert strikes.count == 1 == res.metrics.ground_strikes
    assert strikes.t_s[0] == pytest.approx(2.5, abs=1e-3)
    assert strikes.x_m[0] == pytest.approx(10.0, abs=4e-3)
    assert res.metrics.min_height_m == pytest.approx(-0.1, abs=0.02)
    df = res.to_dataframe()
    for col in ("t_s", "h_m", "h_ref_m", "ground_m", "error_m", "l_c_dot_m_s", "current_a"):
        assert col in df.columns
    np.testing.assert_allclose(df["error_m"], df["h_ref_m"] - df["h_m"])


def test_valve_series_has_unit_static_gain():
    sys = actuated(published(), 2 * np.pi * 10.0, 0.7)
    # the valve output (second output) settles to the command: C_v (-A)^-1 B restricted to the valve
    av = sys.a[:2, :2]
    bv = sys.b[:2, 0]
    assert (sys.c_out[1, :2] @ np.linalg.solve(-av, bv)) == pytest.approx(1.0)


def test_anti_windup_limits_overshoot_under_velocity_saturation():
    """A 0.3 m step with a 0.01 m/s cylinder limit: the integrator winds up without anti-windup."""
    act = ActuatorConfig(delay_s=0.3, velocity_limit_m_s=0.01)
    peak = {}
    for aw in ("none", "clamping", "back-calculation"):
        ctrl = ControllerConfig.pi(0.1482, 0.05, anti_windup=aw, tracking_time_s=0.5)
        res = simulate(
            "published",
            ctrl,
            act,
            step=StepConfig(duration_s=40.0),
            reference_m=lambda t: _step(t, 1.0, 0.3),
        )
        assert np.max(np.abs(res.l_c_dot_m_s)) <= 0.01 + 1e-15
        peak[aw] = res.h_m.max() - 0.3
    assert peak["none"] > 0.1  # windup: a large overshoot
    assert peak["clamping"] < 0.03 and peak["back-calculation"] < 0.03


def test_sensor_sample_and_hold_and_pid_runs():
    sensor = SensorConfig(period_s=0.01, noise_std_m=0.002, lowpass_cutoff_hz=5.0)
    pid = ControllerConfig(
        kind="pid", kp_m_s_per_m=0.1482, ki_m_s_per_m_s=0.018, kd_m_s_per_m_per_s=0.02
    )
    res = simulate(
        "published",
        pid,
        DELAY,
        sensor,
        StepConfig(duration_s=20.0),
        reference_m=lambda t: _step(t, 1.0, 0.3),
    )
    k = np.arange(res.t_s.size)
    held = res.h_measured_m[k % 10 != 0] == res.h_measured_m[k - k % 10][k % 10 != 0]
    assert np.all(held)
    assert not res.diverged and abs(res.error_m[-2000:]).max() < 0.01
    # the filter smooths the noise: measured minus true height has a std below the raw 2 mm
    assert np.std((res.h_measured_m - res.h_m)[-5000:]) < 0.002


def test_delay_below_the_step_is_refused_for_a_continuous_controller():
    with pytest.raises(InputError, match="delay_s") as info:
        prepare("published", EQ30, ActuatorConfig(delay_s=0.0005), step=StepConfig(dt_s=1e-3))
    assert "\n" not in str(info.value)
    # any delay >= dt runs, and a sampled controller takes any delay
    prepare("published", EQ30, ActuatorConfig(delay_s=0.3005), step=StepConfig(dt_s=1e-3))
    prepare(
        "published",
        ControllerConfig.pi(0.1482, 0.018, period_s=0.01),
        ActuatorConfig(delay_s=0.0005),
        step=StepConfig(dt_s=1e-3),
    )


def test_to_control_accepts_labels_with_dots():
    """python-control rejects '.' in system names; the label stays in LinearPlant.name."""
    from hhc.models.published import published_plant

    plant = published()
    assert plant.name == "published Eq. (20)"
    sys = plant.to_control()
    assert "." not in sys.name
    assert sys.input_labels == ["l_c_dot"] and sys.output_labels == ["h"]
    for w in (0.1, 7.0, 12.9):
        assert complex(sys(1j * w)) == pytest.approx(complex(published_plant()(1j * w)), rel=1e-9)


def test_benchmark_script_runs_a_tiny_version():
    """benchmarks/bench_simulate.py is a script; its cases run on 2 s and report the keys
    the speed aims need, hhc reaching 1e-4 m against the continuous reference."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_simulate.py"
    spec = importlib.util.spec_from_file_location("bench_simulate", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    a = bench.case_a(1, 2.0, (1e-4,))
    b = bench.case_b(1, 2.0, (1e-4,))
    c = bench.case_c(2, 0.5)
    for case in (a, b):
        assert {
            "hhc_s",
            "hhc_max_dev_m",
            "baselines",
            "ratio_fastest",
            "ratio_iosys_python",
        } <= set(case)
        assert case["hhc_reached"] and case["hhc_max_dev_m"] <= 1e-4
        for row in case["baselines"]:
            assert {"name", "time_s", "max_dev_m", "reached"} <= set(row)
        assert "input_output_response_python_rhs" in {r["name"] for r in case["baselines"]}
    assert "forced_response_pade" in {r["name"] for r in a["baselines"]}
    assert c["runs_per_s"] > 0 and c["run0_matches_batch"] and c["diverged_runs"] == 0
    assert bench.machine()["numba_threads"] >= 1
