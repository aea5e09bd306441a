"""Anti-windup of the sampled LTI designs (LQG, Smith predictor, skyhook) under a binding
cylinder velocity limit: the shipped scenario ``velocity-limit-v1`` lifts the header 0.3 m
on the published plant (Eq. 20, 0.3 s delay) with the cylinder limited to 0.03 m/s, which
the designs exceed (they ask 0.09-1.2 m/s). With ``controller.anti_windup = "none"`` the
design's state evolves linearly whatever the cylinder does; by default the applied
(limited) command drives its observer / internal model and back-calculates its integrator.

The controller's state is not recorded by the engine, so the test replays the design's
discrete matrices and anti-windup gain on the recorded measured error at every 10 ms
sample, checks that the replay gives the engine's command (to 1e-12 m/s), and reads the
state's size from the replay."""

from __future__ import annotations

import numpy as np
import pytest

from hhc.scenarios import load_scenario, run_scenario

LIMIT_M_S = 0.03


def _run(design: str, anti_windup: str) -> tuple[float, float, float]:
    """(RMS error m, max |controller state|, final |error| m) of one case."""
    spec, source = load_scenario("velocity-limit-v1", {"controller.anti_windup": anti_windup})
    assert spec.actuator.velocity_limit_m_s == LIMIT_M_S
    case = run_scenario(spec, source, only=design).cases[0]
    res = case.result
    assert res is not None and not res.diverged
    cfg = case.case.controller
    a, b, c, d = cfg.lti_matrices
    gain = cfg.anti_windup_gain()
    assert (gain.size > 0) == (anti_windup != "none")
    step = round(cfg.period_s / case.case.spec.dt_s)
    # skyhook's second input, the absolute tip velocity (level ground: dh/dt) with the
    # command's left limit at the sample (the delayed command jumps there), from the
    # recorded height by a backward difference (off by dt h'' / 2, times the 0.013 s sky
    # damping well inside 1e-5 m/s; the state, an integrator of e, does not see it)
    w = np.r_[0.0, np.diff(res.h_m) / np.diff(res.t_s)] if d.shape[1] == 2 else res.h_m * 0
    tol = 1e-5 if d.shape[1] == 2 else 1e-12
    x = np.zeros(a.shape[0])
    state_max = 0.0
    bound = 0.0
    for i in range(0, res.t_s.size - 1, step):
        e = res.h_ref_m[i] - res.h_measured_m[i]
        y = np.array([e, w[i]])[: d.shape[1]]
        u = float((c @ x)[0] + d[0] @ y)
        applied = float(np.clip(u, -LIMIT_M_S, LIMIT_M_S))
        # the engine's command held after the sample
        assert abs(applied - res.l_c_dot_cmd_m_s[i + 1]) < tol
        bound = max(bound, abs(u))
        x = a @ x + b @ y + (gain * (applied - u) if gain.size else 0.0)
        state_max = max(state_max, float(np.abs(x).max()))
    assert bound > LIMIT_M_S  # the limit binds
    rms = float(np.sqrt(np.mean(res.error_m**2)))
    return rms, state_max, float(abs(res.error_m[-1]))


@pytest.mark.parametrize("design", ["lqg", "smith", "skyhook"])
def test_anti_windup_lowers_rms_and_bounds_the_state(design):
    rms_on, state_on, final_on = _run(design, "clamping")
    rms_off, state_off, _ = _run(design, "none")
    assert rms_on < rms_off
    # no run-away: the state stays smaller than the linear (wound-up) one and the loop
    # settles on the new height within 1 mm by the end of the 20 s run
    assert state_on < state_off
    assert np.isfinite(state_on)
    assert final_on < 1e-3


def test_lqg_anti_windup_gain_is_the_observer_input_column():
    """The LQG's gain is its Kalman filter's input column B: the applied command enters the
    estimate as the plant and the delay pipe receive it (the first pipe state: 1)."""
    import hhc
    from hhc.controllers.design import design_controller
    from hhc.controllers.lqg import lqg_delayed

    plant = hhc.published_plant()
    d = design_controller("lqg", plant, 0.3)
    ref = lqg_delayed(plant, 0.3, 0.01)
    assert ref.B is not None
    np.testing.assert_array_equal(np.array(d.anti_windup_gain()), ref.B)
    n_plant = ref.B.size - ref.delay_steps
    assert ref.B[n_plant] == 1.0 and np.count_nonzero(ref.B) == 1


@pytest.mark.parametrize("design", ["lqg", "smith", "skyhook"])
def test_anti_windup_leaves_an_unlimited_loop_alone_also_with_a_dead_band(design):
    """No limit binds (100 m/s; the LQG asks up to 1.21 m/s) but the valve has a 0.1 A dead band: the anti-windup sees the
    limits only, so the run is the one without it (fed back, the dead band would hold the
    Smith predictor's integrator inside the band: a 6.7 mm offset at 20 s)."""
    out = {}
    for aw in ("clamping", "none"):
        spec, source = load_scenario(
            "velocity-limit-v1",
            {
                "controller.anti_windup": aw,
                "actuator.velocity_limit_m_s": 100.0,
                "actuator.dead_band_a": 0.1,
            },
        )
        res = run_scenario(spec, source, only=design).cases[0].result
        assert res is not None and not res.diverged
        out[aw] = res.h_m
    assert np.max(np.abs(out["clamping"] - out["none"])) < 1e-12
