"""Controller plumbing of the engine: discrete LTI controllers, the header's absolute velocity, feedforward.

Plant Eq. (20) with the delay T = 0.3 s (Section III-A) unless stated; PI of Eq. (30)
(kp = 0.1482, ki = 0.018). The LTI kind is checked against the engine's own PI, an LQG
(:func:`hhc.controllers.lqg.lqg_delayed`) against the discrete closed loop of
python-control, the feedforward against the open-loop plant response delayed by T.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from hhc import paper
from hhc.controllers.lqg import lqg_delayed
from hhc.controllers.pid import PID
from hhc.controllers.smith import smith_predictor
from hhc.errors import InputError
from hhc.models.published import published_plant
from hhc.params.machine import MachineParams
from hhc.sim import (
    ActuatorConfig,
    ControllerConfig,
    NonlinearPlant,
    SensorConfig,
    StepConfig,
    prepare,
    published,
)
from hhc.terrain import TrapezoidBlocks, Travel

DELAY = ActuatorConfig(delay_s=paper.DELAY_S)
BLOCKS = TrapezoidBlocks(
    height_m=0.1, ramp_length_m=1.0, top_length_m=2.0, spacing_m=8.0, count=2, start_m=4.0
)
HEADER_ONLY = Travel(speed_m_s=2.0, header_only=True)
MACHINE = MachineParams()


def _step(t, at_s=0.5, height_m=0.01):
    return np.where(np.asarray(t) >= at_s, height_m, 0.0)


def _pi_as_lti(kp: float, ki: float, period_s: float) -> ControllerConfig:
    """The engine's PI as a discrete state space.

    The kernel's PI (no saturation, so no anti-windup action) at sample k outputs
    u = kp e[k] + I[k] and then integrates forward-Euler, I[k+1] = I[k] + ki e[k] T:
    A = 1, B = ki T, C = 1, D = kp with the integral term I (m/s) as the state.
    """
    return ControllerConfig.lti(
        [[1.0]], [[ki * period_s]], [[1.0]], [[kp]], period_s, name="pi-as-lti"
    )


@pytest.mark.parametrize("period_s", [1e-3, 0.01])
def test_lti_equal_to_the_pi_gives_the_pi_run(period_s):
    """Eq. (30) PI as kind "lti" (built directly and via python-control) = kind "pi", to 1e-9 m."""
    kp, ki = paper.EQ30_KP, paper.EQ30_KI
    step = StepConfig(duration_s=12.0)
    kw = dict(reference_m=0.2, terrain=BLOCKS, travel=HEADER_ONLY)
    pi = prepare(published(), ControllerConfig.pi(kp, ki, period_s=period_s), DELAY, step=step).run(
        **kw
    )
    lti_cfg = _pi_as_lti(kp, ki, period_s)
    lti = prepare(published(), lti_cfg, DELAY, step=step).run(**kw)
    sys = control.ss([[1.0]], [[ki * period_s]], [[1.0]], [[kp]], dt=period_s, name="pi_ss")
    via_ss = prepare(published(), ControllerConfig.from_statespace(sys), DELAY, step=step).run(**kw)
    assert np.ptp(pi.h_m) > 0.05  # the blocks move the loop
    assert np.max(np.abs(lti.h_m - pi.h_m)) < 1e-9
    assert np.max(np.abs(lti.l_c_dot_cmd_m_s - pi.l_c_dot_cmd_m_s)) < 1e-9
    np.testing.assert_array_equal(via_ss.h_m, lti.h_m)
    assert lti.w_abs_measured_m_s is None and "w_abs_measured_m_s" not in lti.to_dataframe().columns


@pytest.fixture(scope="module")
def lqg():
    return lqg_delayed(published_plant(), paper.DELAY_S, 0.01)


@pytest.mark.parametrize("design", ["lqg", "smith"])
def test_statespace_controllers_match_the_discrete_closed_loop(lqg, design):
    """LQG and Smith predictor (PI of Eq. 30) at 10 ms: the engine (plant exact ZOH at 1 ms,
    delay 300 steps) vs the discrete loop of python-control.

    Between controller samples the command is held, so the plant discretized by ZOH at
    0.01 s with z^-30 for T = 0.3 s is the engine's plant at the sample instants; the
    height sensor samples every step, so the controller sees h(t_j) exactly.
    """
    if design == "lqg":
        sys = lqg.controller
    else:
        sys = smith_predictor(
            published_plant(), PID(paper.EQ30_KP, paper.EQ30_KI), paper.DELAY_S, 0.01
        )
    ctrl = ControllerConfig.from_statespace(sys)
    assert ctrl.period_s == 0.01 and ctrl.n_states == sys.nstates and ctrl.name == design
    duration = 20.0
    res = prepare(published(), ctrl, DELAY, step=StepConfig(duration_s=duration)).run(
        reference_m=_step
    )
    assert not res.diverged

    t = np.arange(round(duration / 0.01) + 1) * 0.01
    p_d = control.c2d(published().to_control(), 0.01, method="zoh")
    pipe = control.ss(control.tf([1.0], np.r_[1.0, np.zeros(30)], dt=0.01))
    loop = control.feedback(control.series(sys, pipe, p_d), 1)
    h_ref = control.forced_response(loop, t, _step(t)).outputs
    h_sim = res.h_m[::10]
    np.testing.assert_allclose(res.t_s[::10], t, atol=1e-12)
    assert np.max(np.abs(h_ref)) > 0.009
    assert np.max(np.abs(h_sim - h_ref)) < 1e-6


def test_lqg_runs_stable_over_blocks(lqg):
    res = prepare(
        published(),
        ControllerConfig.from_statespace(lqg.controller),
        DELAY,
        SensorConfig(noise_std_m=0.002),
        StepConfig(duration_s=40.0),
    ).run(0.2, BLOCKS, HEADER_ONLY, seed=1)
    assert not res.diverged
    assert res.metrics.max_abs_error_m > 0.03  # the blocks are felt
    assert np.max(np.abs(res.error_m[res.t_s > 30.0])) < 0.01  # and settled after them


@pytest.mark.parametrize("period_s", [None, 0.001])
def test_feedforward_alone_is_the_plant_response_delayed_by_t(period_s):
    """Zero controller (PI kp = ki = 0): h = P applied to u_ff delayed by T = 300 samples.

    A continuous controller (period_s None) reads u_ff linear between its samples (the
    continuous python-control response, which interpolates linearly, is then exact); a
    controller sampled every step holds it (the ZOH discretization is then exact)."""
    step = StepConfig(duration_s=8.0)
    loop = prepare(published(), ControllerConfig.pi(0.0, 0.0, period_s=period_s), DELAY, step=step)
    t = loop.t_s
    u_ff = 0.05 * np.sin(2.0 * np.pi * 0.4 * t) * (t < 4.0) + 0.02 * (t >= 5.0)
    res = loop.run(feedforward_m_s=u_ff)
    plant = published().to_control()
    if period_s is not None:
        plant = control.c2d(plant, step.dt_s, method="zoh")
    shifted = np.r_[np.zeros(300), u_ff[:-300]]
    h = control.forced_response(plant, t, shifted).outputs
    assert np.max(np.abs(h)) > 0.02
    assert np.max(np.abs(res.h_m - h)) < (1e-9 if period_s else 1e-8)
    # the command is u_ff up to the current conversion k_hydr (u_ff / k_hydr)
    np.testing.assert_allclose(res.l_c_dot_cmd_m_s, u_ff, rtol=1e-15, atol=1e-18)


def test_feedforward_is_held_between_controller_samples_and_batched():
    zero = prepare(
        published(),
        ControllerConfig.pi(0.0, 0.0, period_s=0.01),
        DELAY,
        step=StepConfig(duration_s=4.0),
    )
    u_ff = 0.03 * np.cos(3.0 * zero.t_s)
    k = np.arange(u_ff.size)
    held = zero.run(feedforward_m_s=u_ff).l_c_dot_cmd_m_s
    np.testing.assert_allclose(held, u_ff[k - k % 10], rtol=1e-15, atol=1e-18)
    loop = prepare(
        published(),
        ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI, period_s=0.01),
        DELAY,
        step=StepConfig(duration_s=4.0),
    )
    res = loop.run(feedforward_m_s=u_ff)
    batch = loop.run_batch([None, BLOCKS], HEADER_ONLY, reference_m=0.0, feedforwards=[u_ff, None])
    np.testing.assert_allclose(batch.metrics[0], list(res.metrics.__dict__.values()), rtol=1e-12)
    plain = loop.run(0.0, BLOCKS, HEADER_ONLY, seed=1)
    np.testing.assert_allclose(batch.metrics[1], list(plain.metrics.__dict__.values()), rtol=1e-12)


def _skyhook(kp: float, c: float, period_s: float) -> ControllerConfig:
    """u = kp e - c w_abs: no states, two inputs (e in m, w_abs in m/s)."""
    return ControllerConfig.lti(
        np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[kp, -c]], period_s, "skyhook"
    )


def _check_w_abs(res, dt_s: float) -> None:
    """w_abs at t_k (left limit) against the backward difference of the absolute tip height.

    The backward difference is the mean of the tip velocity over [t_{k-1}, t_k], whose end
    value is w_abs(t_k) (the input is held over the step), so by Taylor
    |w_abs - diff| <= dt / 2 max |tip''|, bounded here by the largest second difference
    of the tip (times 1.5 for the estimate) plus rounding of ~1 m heights over 1 ms.
    """
    tip = res.h_m + res.ground_m  # absolute tip height (linear: plus its datum)
    diff = np.diff(tip) / dt_s
    acc = np.max(np.abs(np.diff(tip, 2))) / dt_s**2
    tol = 1.5 * 0.5 * dt_s * acc + 1e-11
    w = res.w_abs_measured_m_s[1:]
    assert np.max(np.abs(w)) > 0.02
    assert tol < 0.05 * np.max(np.abs(w))  # the check is not vacuous
    assert np.max(np.abs(w - diff)) < tol


@pytest.mark.parametrize("plant", ["linear", "nonlinear"])
def test_two_input_skyhook_runs_and_reads_the_tip_velocity(plant):
    """u = kp e - c w_abs with c = 0.02 s: |c s P(jw)| <= 0.42 for Eq. (20) (its peak is
    21 m/s per m/s near 8.7 rad/s), so the velocity path alone is small-gain stable
    with any delay; with kp of Eq. (30) the loop stays stable on both plants."""
    dt = 1e-3
    ctrl = _skyhook(paper.EQ30_KP, 0.02, dt)
    if plant == "linear":
        step = StepConfig(duration_s=15.0, dt_s=dt)
        loop = prepare(published(), ctrl, DELAY, step=step)
        args = (0.2, BLOCKS, HEADER_ONLY)
    else:
        step = StepConfig(duration_s=16.0, dt_s=dt)
        nl = NonlinearPlant(MACHINE)
        loop = prepare(
            nl,
            ctrl,
            ActuatorConfig.from_machine(MACHINE, delay_s=paper.DELAY_S, valve=True),
            step=step,
        )
        one_block = TrapezoidBlocks(
            height_m=0.1, ramp_length_m=1.0, top_length_m=2.0, count=1, start_m=4.0
        )
        args = (
            nl.set_point_m + 0.05,
            one_block,
            Travel.from_machine(MACHINE, 2.0),
        )  # tires on the block too
    res = loop.run(*args)
    assert not res.diverged
    assert res.metrics.max_abs_error_m > 0.05  # the terrain is felt
    assert np.max(np.abs(res.error_m[res.t_s > step.duration_s - 1.0])) < 0.005  # and settled
    _check_w_abs(res, dt)

    # noise: same seed same result; the velocity noise is its own stream of the seed
    noisy = prepare(
        loop.plant,
        ctrl,
        loop.actuator,
        SensorConfig(noise_std_m=0.003, velocity_noise_std_m_s=0.01),
        step,
    )
    a, b, c = (noisy.run(*args, seed=s) for s in (5, 5, 6))
    np.testing.assert_array_equal(a.h_m, b.h_m)
    np.testing.assert_array_equal(a.w_abs_measured_m_s, b.w_abs_measured_m_s)
    assert np.max(np.abs(a.h_m - c.h_m)) > 0
    height_only = prepare(
        loop.plant, ctrl, loop.actuator, SensorConfig(noise_std_m=0.003), step
    ).run(*args, seed=5)
    assert a.h_measured_m[0] - a.h_m[0] == height_only.h_measured_m[0] - height_only.h_m[0]
    assert np.std(a.w_abs_measured_m_s - res.w_abs_measured_m_s) == pytest.approx(0.01, rel=0.1)
    batch = noisy.run_batch([args[1]], args[2], reference_m=args[0], seeds=[5])
    np.testing.assert_allclose(batch.metrics[0], list(a.metrics.__dict__.values()), rtol=1e-12)


def test_lti_velocity_is_sampled_like_the_height():
    """Sensor every 10 ms: the measured w_abs is held between samples like the height."""
    step = StepConfig(duration_s=3.0)
    res = prepare(
        published(), _skyhook(0.1, 0.05, 0.01), DELAY, SensorConfig(period_s=0.01), step
    ).run(_step)
    k = np.arange(res.t_s.size)
    off = k % 10 != 0
    np.testing.assert_array_equal(
        res.w_abs_measured_m_s[off], res.w_abs_measured_m_s[k - k % 10][off]
    )
    assert np.ptp(res.w_abs_measured_m_s) > 0


def _one_line(info) -> None:
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "a, b, c, d, match",
    [
        ([[1.0, 0.0]], [[1.0]], [[1.0]], [[0.0]], "A has shape"),
        ([[1.0]], [[1.0], [2.0]], [[1.0]], [[0.0]], "B has shape"),
        ([[1.0]], [[1.0]], [[1.0, 2.0]], [[0.0]], "C has shape"),
        ([[1.0]], [[1.0]], [[1.0]], [[0.0, 1.0, 2.0]], "D has shape"),
        ([[np.nan]], [[1.0]], [[1.0]], [[0.0]], "non-finite"),
        ([[1.0]], [[1.0]], [[1.0]], [[np.inf]], "non-finite"),
    ],
)
def test_bad_lti_matrices_are_refused(a, b, c, d, match):
    with pytest.raises(InputError, match=match) as info:
        ControllerConfig.lti(a, b, c, d, 0.01)
    _one_line(info)


def test_bad_lti_settings_and_feedforward_are_refused():
    # an lti period that does not divide the step runs (sampled at its own period)
    sys = control.ss([[1.0]], [[1e-4]], [[1.0]], [[0.1]], dt=0.0015)
    prepare("published", ControllerConfig.from_statespace(sys), DELAY, step=StepConfig(dt_s=1e-3))
    with pytest.raises(InputError, match="period_s") as info:
        ControllerConfig(
            kind="lti",
            lti_a=((1.0,),),
            lti_b=((1.0,),),
            lti_c=((1.0,),),
            lti_d=((0.0,),),
            period_s=0.0,
        )
    _one_line(info)
    for bad in (
        control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
        control.tf([1.0], [1.0, 1.0], dt=0.01),
    ):
        with pytest.raises(InputError, match="discrete") as info:
            ControllerConfig.from_statespace(bad)
        _one_line(info)
    with pytest.raises(InputError, match="dead_zone_m") as info:
        ControllerConfig(
            kind="lti",
            lti_a=((1.0,),),
            lti_b=((1.0,),),
            lti_c=((1.0,),),
            lti_d=((0.0,),),
            period_s=0.01,
            dead_zone_m=0.05,
        )
    _one_line(info)
    with pytest.raises(InputError, match="period_s") as info:
        ControllerConfig(
            kind="lti", lti_a=((1.0,),), lti_b=((1.0,),), lti_c=((1.0,),), lti_d=((0.0,),)
        )
    _one_line(info)
    with pytest.raises(InputError, match="kind 'lti'"):
        ControllerConfig(kind="pi", lti_d=((1.0,),))

    loop = prepare(
        "published", ControllerConfig.pi(0.1, 0.01), DELAY, step=StepConfig(duration_s=1.0)
    )
    n = loop.step.n_steps + 1
    for ff in (np.zeros(n - 1), np.zeros((n, 1)), np.r_[np.zeros(n - 1), np.nan]):
        with pytest.raises(InputError, match="feedforward_m_s") as info:
            loop.run(feedforward_m_s=ff)
        _one_line(info)
    with pytest.raises(InputError, match="feedforwards"):
        loop.run_batch([None, None], feedforwards=[np.zeros(n)])


def test_lti_anti_windup_gain_feeds_the_applied_command_back():
    """An lti controller (a PI written as x+ = x + Ts e, u = ki x + kp e) under a binding
    0.01 m/s velocity limit: without ``lti_anti_windup`` its state winds up (large
    overshoot, as the PI without anti-windup); with the back-calculation gain
    L = Ts / (ki Tt) through which the applied command corrects the state, it does not."""
    ts, kp, ki, tt = 0.01, 0.1482, 0.05, 0.5
    act = ActuatorConfig(delay_s=0.3, velocity_limit_m_s=0.01)
    peak = {}
    for name, gain in (("none", ()), ("aw", (ts / (ki * tt),))):
        ctrl = ControllerConfig(
            kind="lti",
            kp_m_s_per_m=0.0,
            ki_m_s_per_m_s=0.0,
            period_s=ts,
            lti_a=((1.0,),),
            lti_b=((ts,),),
            lti_c=((ki,),),
            lti_d=((kp,),),
            lti_anti_windup=gain,
        )
        res = prepare("published", ctrl, act, step=StepConfig(duration_s=40.0)).run(
            reference_m=lambda t: 0.3 * (np.asarray(t) >= 1.0)
        )
        assert not res.diverged
        assert np.max(np.abs(res.l_c_dot_m_s)) <= 0.01 + 1e-15
        peak[name] = res.h_m.max() - 0.3
    assert peak["none"] > 0.1
    assert peak["aw"] < 0.03
