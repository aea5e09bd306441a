"""The engine's accuracy against the continuous-time loop.

The reference (:mod:`hhc.sim.reference`) solves the delay-differential loop by the method
of steps with ``solve_ivp`` (DOP853, rtol 1e-12), restarted at every corner of the
reference and its delayed images: it shares no discretisation with the engine. Loop: the
plant of Eq. (20), the PI of Eq. (30) (kp = 0.1482, ki = 0.018), an exact delay that is
not a multiple of the step (0.2837 s), a piecewise-linear reference (ramps up 0.1 m and
down to 0.03 m) without saturation.
"""

from __future__ import annotations

import numpy as np
import pytest

from hhc import paper
from hhc.errors import InputError
from hhc.sim import ActuatorConfig, ControllerConfig, StepConfig, published, simulate
from hhc.sim.reference import ReferenceLoop, reference_response

DELAY_S = 0.2837
CORNERS_S = (1.0, 2.0, 6.0, 7.0)
DURATION_S = 10.0
PLANT = published()


def _ref(t):
    return np.interp(t, (0.0, *CORNERS_S, 100.0), (0.0, 0.0, 0.1, 0.1, 0.03, 0.03))


def _reference(period_s: float = 0.0, delay_s: float = DELAY_S) -> tuple[np.ndarray, np.ndarray]:
    return reference_response(
        PLANT.a,
        PLANT.b,
        PLANT.c,
        ReferenceLoop(kp=paper.EQ30_KP, ki=paper.EQ30_KI, delay_s=delay_s, period_s=period_s),
        DURATION_S,
        lambda t: float(_ref(t)),
        t_eval=np.arange(int(round(DURATION_S / 0.004)) + 1) * 0.004,
        corners_s=CORNERS_S,
    )


def _run(dt_s: float, period_s: float | None = None, delay_s: float = DELAY_S):
    ctrl = ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI, period_s=period_s)
    res = simulate(
        PLANT,
        ctrl,
        ActuatorConfig(delay_s=delay_s),
        step=StepConfig(duration_s=DURATION_S, dt_s=dt_s),
        reference_m=_ref,
    )
    every = int(round(0.004 / dt_s))
    return res.h_m[::every]


@pytest.fixture(scope="module")
def continuous_reference():
    return _reference()


def test_reference_is_converged(continuous_reference):
    """The reference at rtol 1e-12 against rtol 1e-10: its own error is far below what the
    engine's tests resolve (1e-11 m)."""
    _, h = continuous_reference
    _, h_loose = reference_response(
        PLANT.a,
        PLANT.b,
        PLANT.c,
        ReferenceLoop(kp=paper.EQ30_KP, ki=paper.EQ30_KI, delay_s=DELAY_S),
        DURATION_S,
        lambda t: float(_ref(t)),
        t_eval=np.arange(int(round(DURATION_S / 0.004)) + 1) * 0.004,
        corners_s=CORNERS_S,
        rtol=1e-10,
        atol=1e-13,
    )
    assert np.max(np.abs(h)) > 0.09
    assert np.max(np.abs(h - h_loose)) < 1e-10


def test_continuous_controller_converges_at_fourth_order(continuous_reference):
    """Order >= 3.5 between dt = 2 ms and 1 ms (4 ms -> 2 ms too), delay 0.2837 s."""
    _, h = continuous_reference
    dev = {dt: float(np.max(np.abs(_run(dt) - h))) for dt in (0.004, 0.002, 0.001)}
    order_fine = np.log2(dev[0.002] / dev[0.001])
    order_coarse = np.log2(dev[0.004] / dev[0.002])
    assert order_fine >= 3.5, dev
    assert order_coarse >= 3.5, dev


def test_continuous_controller_at_1ms_within_1e7(continuous_reference):
    """Max |dh| <= 1e-7 m at dt = 1 ms with a delay that is not a multiple of dt."""
    _, h = continuous_reference
    assert np.max(np.abs(_run(0.001) - h)) <= 1e-7


def test_default_controller_is_continuous(continuous_reference):
    """period_s None (the default) is the continuous controller, period_s = 0 the same."""
    assert np.array_equal(_run(0.002), _run(0.002, period_s=0.0))


@pytest.mark.parametrize("period_s", [0.01, 0.0123])
def test_sampled_controller_matches_sampled_reference(period_s):
    """With controller.period_s = 0.01 (and 0.0123, not a multiple of dt) the
    engine agrees within 1e-7 m with a reference that samples the controller at that
    period; the step does not change the result (the ECU's period is its own)."""
    _, h = _reference(period_s=period_s)
    for dt in (0.002, 0.001):
        assert np.max(np.abs(_run(dt, period_s=period_s) - h)) <= 1e-7


def test_sampling_costs_accuracy_the_continuous_loop_does_not(continuous_reference):
    """The sampled ECU at 10 ms is a different loop from the continuous one: it differs
    from it by far more than the engine's error (the old engine's only mode, sampling at
    every step, was this kind of first-order difference)."""
    _, h = continuous_reference
    assert np.max(np.abs(_run(0.001, period_s=0.01) - h)) > 1e-5


def test_continuous_controller_refuses_a_delay_below_the_step():
    with pytest.raises(InputError, match="delay_s"):
        simulate(
            PLANT,
            ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI),
            ActuatorConfig(delay_s=0.0005),
            step=StepConfig(duration_s=1.0, dt_s=0.001),
        )
