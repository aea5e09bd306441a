"""The valve of Eq. (22) in the continuous loop, and the dense output, against continuous time.

With a continuous controller and a delay, the engine runs the valve where the command is
made and reads its output (the cylinder velocity) through the delay: the valve and the
delay are linear and in series, so they commute. Its step is exact over the cubic Hermite
command between history nodes, so the valve's poles (10 Hz, damping 0.7: |lambda| = 63
rad/s, beyond RK4's stability at dt = 50 ms) no longer bound the step. References:
scipy's ``solve_ivp`` (DOP853, tight tolerances) for the valve alone, and the method of
steps of :mod:`hhc.sim.reference` (restarted at every corner, delayed corner and
saturation crossing) for the nonlinear loop; neither shares the engine's discretisation.

The dense output (:meth:`SimulationResult.h_at`) is the cubic Hermite interpolant of the
recorded h with its recorded one-sided slopes (``h_dot_m_s`` just after a sample,
``h_dot_before_m_s`` just before).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hhc import paper
from hhc.errors import InputError
from hhc.params.machine import MachineParams
from hhc.sim import (
    ActuatorConfig,
    ControllerConfig,
    NonlinearPlant,
    StepConfig,
    kernel,
    prepare,
    published,
)
from hhc.sim.reference import ReferenceLoop, reference_response, reference_response_nonlinear
from hhc.terrain import TrapezoidBlocks, Travel

MACHINE = MachineParams()
W = MACHINE.valve_omega_rad_s
ZETA = MACHINE.valve_damping


@pytest.mark.parametrize("hs", [1e-4, 1e-3, 0.0283, 0.125, 0.4])
def test_valve_step_is_exact_over_a_cubic_command(hs):
    """The valve's step over a cubic Hermite command equals solve_ivp's solution of
    q'' = w^2 (v - q) - 2 zeta w q' (rtol 1e-12) to 1e-10 of the command's scale, from
    1e-4 s to 0.4 s (25 times the valve's time constant)."""
    v0, d0, v1, d1 = 0.03, -0.2, -0.01, 0.5

    def v(s):
        x = s / hs
        return (
            (2 * x**3 - 3 * x**2 + 1) * v0
            + (x**3 - 2 * x**2 + x) * hs * d0
            + (-2 * x**3 + 3 * x**2) * v1
            + (x**3 - x**2) * hs * d1
        )

    q0, qd0 = 0.02, 0.3
    sol = solve_ivp(
        lambda s, z: [z[1], W * W * (v(s) - z[0]) - 2 * ZETA * W * z[1]],
        (0.0, hs),
        [q0, qd0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
    )
    coef = np.zeros((2, 6))
    kernel._valve_coef(W, ZETA, hs, np.empty((4, 6, 6)), coef)
    z = np.array([q0, qd0 / W])
    kernel._valve_step(coef, z, hs, v0, d0, v1, d1)
    assert z[0] == pytest.approx(sol.y[0, -1], abs=1e-10 * 0.05)
    assert z[1] * W == pytest.approx(sol.y[1, -1], abs=1e-10 * 0.5 * W)


# --- the nonlinear loop with the valve, continuous PI ----------------------------------
SPAN_S = 12.0
EVERY_S = 0.05


def _b_actuator(**limits) -> ActuatorConfig:
    return ActuatorConfig(delay_s=paper.DELAY_S, valve=True, **limits)


def _ramp(set_point: float):
    return lambda t: set_point + 0.1 * np.clip(np.asarray(t) - 1.0, 0.0, 1.0)


def _nonlinear(act: ActuatorConfig, dt_s: float):
    plant = NonlinearPlant(MACHINE)
    res = prepare(
        plant,
        ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI),
        act,
        step=StepConfig(duration_s=SPAN_S, dt_s=dt_s),
    ).run(reference_m=_ramp(plant.set_point_m))
    assert not res.diverged
    return res


def _nonlinear_reference(act: ActuatorConfig) -> np.ndarray:
    ref = _ramp(NonlinearPlant(MACHINE).set_point_m)
    grid = np.arange(int(round(SPAN_S / EVERY_S)) + 1) * EVERY_S
    return reference_response_nonlinear(
        MACHINE,
        ReferenceLoop.with_actuator(act, kp=paper.EQ30_KP, ki=paper.EQ30_KI),
        SPAN_S,
        lambda s: float(ref(s)),
        t_eval=grid,
        corners_s=(1.0, 2.0),
    )[1]


@pytest.fixture(scope="module")
def linear_range_reference():
    return _nonlinear_reference(_b_actuator())


def test_nonlinear_valve_loop_converges_at_fourth_order(linear_range_reference):
    """No limits: order >= 3.5 between dt = 20 ms and 10 ms and between 10 and 5 ms on
    the nonlinear loop with the valve and the exact 0.3 s delay; 1e-8 m at 5 ms."""
    h = linear_range_reference
    dev = {}
    for dt in (0.02, 0.01, 0.005):
        res = _nonlinear(_b_actuator(), dt)
        dev[dt] = float(np.max(np.abs(res.h_at(np.arange(h.size) * EVERY_S) - h)))
    assert np.log2(dev[0.02] / dev[0.01]) >= 3.5, dev
    assert np.log2(dev[0.01] / dev[0.005]) >= 3.5, dev
    assert dev[0.005] <= 1e-8, dev


def test_valve_no_longer_bounds_the_step():
    """With the current limit, the velocity limit and the dead band of the benchmark's
    loop (b), a step of 100 ms (twice RK4's stability limit on the valve's poles) stays
    within 1e-4 m of the continuous loop, and 12.5 ms within 1e-6 m."""
    act = _b_actuator(current_limit_a=1.5, velocity_limit_m_s=0.04, dead_band_a=0.02)
    h = _nonlinear_reference(act)
    t = np.arange(h.size) * EVERY_S
    assert np.max(np.abs(_nonlinear(act, 0.1).h_at(t) - h)) <= 1e-4
    assert np.max(np.abs(_nonlinear(act, 0.0125).h_at(t) - h)) <= 1e-6


def test_valve_with_a_delay_off_the_grid():
    """Delay 0.2837 s: the delayed images fall between grid points, so the valve also
    steps over shorter intervals (their coefficients cached per run); still order >= 3.5
    from dt = 20 ms to 10 ms and to 5 ms, and within 1e-9 m at 5 ms."""
    act = ActuatorConfig(delay_s=0.2837, valve=True)
    h = _nonlinear_reference(act)
    t = np.arange(h.size) * EVERY_S
    dev = {dt: float(np.max(np.abs(_nonlinear(act, dt).h_at(t) - h))) for dt in (0.02, 0.01, 0.005)}
    assert np.log2(dev[0.02] / dev[0.01]) >= 3.5, dev
    assert np.log2(dev[0.01] / dev[0.005]) >= 3.5, dev
    assert dev[0.005] <= 1e-9, dev


def test_linear_plant_valve_folded_too():
    """Eq. (20) with the valve and a continuous PI: the valve runs through the delay history
    for the linear plant too (not as two states of A), so a 100 ms step is stable and within
    1e-4 m of the continuous loop, and 5 ms within 1e-9 m; with a sampled controller the
    valve stays in A (two more states)."""
    plant = published()
    act = ActuatorConfig(delay_s=paper.DELAY_S, valve=True)
    grid = np.arange(int(round(SPAN_S / EVERY_S)) + 1) * EVERY_S

    def ref(t):
        return 0.1 * np.clip(np.asarray(t) - 1.0, 0.0, 1.0)

    _, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop.with_actuator(act, kp=paper.EQ30_KP, ki=paper.EQ30_KI),
        SPAN_S,
        lambda s: float(ref(s)),
        t_eval=grid,
        corners_s=(1.0, 2.0),
    )

    def loop(dt_s, period_s=None):
        return prepare(
            plant,
            ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI, period_s=period_s),
            act,
            step=StepConfig(duration_s=SPAN_S, dt_s=dt_s),
        )

    coarse, fine = (loop(dt).run(reference_m=ref) for dt in (0.1, 0.005))
    assert not coarse.diverged and np.max(np.abs(coarse.h_at(grid) - h)) <= 1e-4
    assert np.max(np.abs(fine.h_at(grid) - h)) <= 1e-9
    assert len(loop(0.1, period_s=0.1).x0) == len(loop(0.1).x0) + 2


# --- dense output on Eq. (20) ------------------------------------------------------------
#: On the grids below (0.1 s and finer), as are the block corners: an image of a corner
#: between two samples is a break the integrator steps to but the interpolant spans, and
#: there (a jump in h'') the dense output is second order only.
DELAY_S = 0.3
BLOCKS = TrapezoidBlocks(
    height_m=0.1, ramp_length_m=1.0, top_length_m=2.0, spacing_m=10.0, count=1, start_m=2.0
)
SPEED = 2.0
CORNERS_S = tuple(x / SPEED for x in (2.0, 3.0, 5.0, 6.0))
DENSE_SPAN_S = 8.0


@pytest.fixture(scope="module")
def fine_reference():
    plant = published()
    t = np.arange(int(round(DENSE_SPAN_S / 0.001)) + 1) * 0.001
    _, h = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(kp=paper.EQ30_KP, ki=paper.EQ30_KI, delay_s=DELAY_S),
        DENSE_SPAN_S,
        lambda s: 0.2,
        lambda s: float(BLOCKS.elevation_m(SPEED * s)),
        t_eval=t,
        corners_s=CORNERS_S,
    )
    return t, h


def _eq20(dt_s: float):
    return prepare(
        published(),
        ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI),
        ActuatorConfig(delay_s=DELAY_S),
        step=StepConfig(duration_s=DENSE_SPAN_S, dt_s=dt_s),
    ).run(0.2, BLOCKS, Travel(SPEED, header_only=True))


def test_dense_output_is_fourth_order_between_samples(fine_reference):
    """h_at between the samples (every 1 ms) against the continuous loop: order >= 3.5
    from dt = 0.1 s to 0.05 s and to 0.025 s, block corners included (they fall on the
    grids); at the samples it returns the samples."""
    t, h = fine_reference
    dev = {dt: float(np.max(np.abs(_eq20(dt).h_at(t) - h))) for dt in (0.1, 0.05, 0.025)}
    assert np.log2(dev[0.1] / dev[0.05]) >= 3.5, dev
    assert np.log2(dev[0.05] / dev[0.025]) >= 3.5, dev
    res = _eq20(0.05)
    assert np.array_equal(res.h_at(res.t_s[::3]), res.h_m[::3])


def test_height_rates_match_the_continuous_loop(fine_reference):
    """h_dot_m_s against the reference's central difference (away from corners and their
    delayed images, where the difference is off by the jump in h'') within
    1e-6 m/s at dt = 10 ms; at a block corner the two one-sided rates differ by the
    ground's slope jump (0.1 m over 1 m at 2 m/s: 0.2 m/s)."""
    t, h = fine_reference
    res = _eq20(0.01)
    rate = np.gradient(h, 0.001)
    on = np.isin(np.round(t, 9), np.round(res.t_s, 9))
    kinks = np.array([c + j * DELAY_S for c in CORNERS_S for j in range(4)])
    far = np.min(np.abs(t[on, None] - kinks[None, :]), axis=1) > 0.02  # (and their images)
    far &= t[on] < DENSE_SPAN_S - 0.01  # (the difference is one-sided at the end)
    assert np.max(np.abs(res.h_dot_m_s[far] - rate[on][far])) <= 1e-6
    k = int(round(CORNERS_S[0] / 0.01))  # the foot of the first ramp
    assert res.h_dot_before_m_s[k] - res.h_dot_m_s[k] == pytest.approx(0.2, abs=1e-9)
    np.testing.assert_allclose(
        res.h_dot_m_s[k + 5 : k + 20], res.h_dot_before_m_s[k + 5 : k + 20], rtol=0, atol=1e-12
    )  # on the ramp: no corner, one rate


@pytest.mark.parametrize("bad", [-0.01, 8.5, float("nan"), float("inf")])
def test_dense_output_refuses_times_outside_the_run(bad):
    res = _eq20(0.1)
    with pytest.raises(InputError, match=r"t_s = .*expected finite times in \[0, 8\] s"):
        res.h_at([1.0, bad])
