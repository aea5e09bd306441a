"""The engine on the nonlinear plant (Eqs. 1-16) against its linearization, over terrain, and its contracts.

PI of Eq. (30) (kp = 0.1482, ki = 0.018) and Eq. (31) (ki = 1, unstable with the delay),
delay T = 0.3 s (Section III-A). The linearization is :func:`hhc.analysis.linearize.nonlinear_plant`
at the same set point, run on the linear (exact ZOH) path of the same engine.
"""

from __future__ import annotations

import numpy as np
import pytest

from hhc import paper
from hhc.errors import InputError
from hhc.models import multibody as mb
from hhc.params.machine import MachineParams
from hhc.sim import ActuatorConfig, ControllerConfig, SensorConfig, StepConfig, prepare
from hhc.sim.plant import LinearPlant, NonlinearPlant
from hhc.terrain import TrapezoidBlocks, Travel, iso8608_profile

MACHINE = MachineParams()
PLANT = NonlinearPlant(MACHINE)
EQ30 = ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI)
DELAY = ActuatorConfig(delay_s=paper.DELAY_S)


def _step(t, at_s=1.0, height_m=0.01):
    return np.where(np.asarray(t) >= at_s, height_m, 0.0)


@pytest.fixture(scope="module")
def linearization() -> LinearPlant:
    return LinearPlant.from_control(PLANT.linearization().to_control())


def test_scalar_kernels_match_the_array_kernels():
    p = mb.pack_params(MACHINE)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = PLANT.equilibrium.state + rng.normal(size=5) * np.array([0.05, 0.02, 0.02, 2e3, 2e3])
        u = rng.normal(size=7) * 0.1
        np.testing.assert_allclose(
            mb.velocity_rhs_scalar(*x, *u[:5], p),
            mb.velocity_rhs_kernel(x, u, p),
            rtol=1e-12,
            atol=1e-9,
        )
        assert mb.tip_height_scalar(x[0], x[1], x[2], p) == pytest.approx(
            mb.velocity_output_kernel(x, u, p)[0] + u[5], abs=1e-14
        )


def test_rests_at_the_equilibrium_of_the_set_point():
    res = prepare("nonlinear", EQ30, DELAY, step=StepConfig(duration_s=5.0)).run()
    assert res.h_ref_m[0] == pytest.approx(MACHINE.h_set_m)
    assert np.max(np.abs(res.h_m - PLANT.set_point_m)) < 1e-9
    assert np.max(np.abs(res.theta_rad - PLANT.equilibrium.theta_rad)) < 1e-9
    assert np.max(np.abs(res.heave_m - PLANT.equilibrium.v_m)) < 1e-9
    assert set(res.to_dataframe().columns) >= {"h_m", "theta_rad", "heave_m"}
    with pytest.raises(InputError):
        prepare(PLANT, EQ30, DELAY, step=StepConfig(duration_s=1.0)).run(initial_height_m=0.5)


@pytest.mark.parametrize("valve", [False, True])
def test_small_step_matches_the_linearization(linearization, valve):
    """1 cm reference step: nonlinear and linearized loops within 2 % of the peak deviation."""
    act = ActuatorConfig.from_machine(MACHINE, delay_s=paper.DELAY_S, valve=valve)
    step = StepConfig(duration_s=15.0)
    nl = prepare(PLANT, EQ30, act, step=step).run(lambda t: PLANT.set_point_m + _step(t))
    lin = prepare(linearization, EQ30, act, step=step).run(_step)
    dev = nl.h_m - PLANT.set_point_m
    peak = np.max(np.abs(lin.h_m))
    assert peak > 0.01
    assert np.max(np.abs(dev - lin.h_m)) < 0.02 * peak
    np.testing.assert_allclose(
        nl.l_c_dot_m_s, lin.l_c_dot_m_s, atol=0.02 * np.max(np.abs(lin.l_c_dot_m_s))
    )


def test_small_blocks_under_the_header_match_the_linearization(linearization):
    blocks = TrapezoidBlocks(
        height_m=0.01, ramp_length_m=0.5, top_length_m=1.0, spacing_m=6.0, count=2, start_m=2.0
    )
    travel = Travel.from_machine(MACHINE, 2.0, header_only=True)
    step = StepConfig(duration_s=12.0)
    nl = prepare(PLANT, EQ30, DELAY, step=step).run(PLANT.set_point_m, blocks, travel)
    lin = prepare(linearization, EQ30, DELAY, step=step).run(0.0, blocks, travel)
    dev = nl.h_m - PLANT.set_point_m
    peak = np.max(np.abs(lin.h_m))
    assert peak > 0.005
    assert np.max(np.abs(dev - lin.h_m)) < 0.02 * peak


def test_tire_ground_drives_the_body():
    """A block reaches the front tire at 3.5 s (header lead 3 m, 2 m/s, block at 4 m)."""
    blocks = TrapezoidBlocks(
        height_m=0.05, ramp_length_m=0.5, top_length_m=1.0, spacing_m=8.0, count=1, start_m=4.0
    )
    step = StepConfig(duration_s=6.0)
    runs = {}
    for header_only in (False, True):
        travel = Travel.from_machine(MACHINE, 2.0, header_only=header_only)
        open_loop = prepare(PLANT, ControllerConfig.p(0.0), DELAY, step=step).run(
            None, blocks, travel
        )
        closed = prepare(PLANT, EQ30, DELAY, step=step).run(None, blocks, travel)
        runs[header_only] = (open_loop, closed)
    still, _ = runs[True]
    moving, _ = runs[False]
    # without control the header hangs still unless the tires move the body
    tip_still = still.h_m + still.ground_m
    tip_moving = moving.h_m + moving.ground_m
    assert (
        np.ptp(still.theta_rad) < 1e-9 and np.ptp(still.heave_m) < 1e-9 and np.ptp(tip_still) < 1e-9
    )
    assert (
        np.ptp(moving.theta_rad) > 1e-3
        and np.ptp(moving.heave_m) > 0.01
        and np.ptp(tip_moving) > 0.01
    )
    # closed loop: identical until the front tire reaches the block, then the body shows up in h
    a, b = runs[False][1], runs[True][1]
    before = a.t_s < 3.5
    np.testing.assert_allclose(a.h_m[before], b.h_m[before], atol=1e-12)
    assert np.max(np.abs(a.h_m - b.h_m)) > 0.01
    np.testing.assert_array_equal(a.ground_front_m > 0, (a.t_s > 3.5) & (a.t_s < 4.5))


def test_same_seed_same_result_and_batch_matches_single_runs():
    loop = prepare(
        PLANT,
        EQ30,
        ActuatorConfig.from_machine(MACHINE, valve=True, current_limit_a=1.0),
        SensorConfig(noise_std_m=0.005),
        StepConfig(duration_s=5.0),
    )
    travel = Travel.from_machine(MACHINE, 2.0)
    terrains = [iso8608_profile("C", 20.0, seed=i) for i in range(3)]
    r1 = loop.run(None, terrains[1], travel, seed=7)
    r2 = loop.run(None, terrains[1], travel, seed=7)
    r3 = loop.run(None, terrains[1], travel, seed=8)
    np.testing.assert_array_equal(r1.h_m, r2.h_m)
    np.testing.assert_array_equal(r1.theta_rad, r2.theta_rad)
    assert np.max(np.abs(r1.h_m - r3.h_m)) > 0
    batch = loop.run_batch(terrains, travel, seeds=[0, 7, 0])
    np.testing.assert_allclose(batch.metrics[1], list(r1.metrics.__dict__.values()), rtol=1e-12)
    assert not batch.diverged.any()


def test_unstable_pi_is_reported_diverged():
    """PI of Eq. (31) with the 0.3 s delay is unstable (closed-loop pole near +0.53)."""
    loop = prepare(
        PLANT,
        ControllerConfig.pi(paper.EQ31_KP, paper.EQ31_KI),
        DELAY,
        step=StepConfig(duration_s=40.0, divergence_bound_m=1.0),
    )
    res = loop.run(lambda t: PLANT.set_point_m + _step(t))
    assert res.diverged
    assert 1.0 < res.diverged_at_s < 40.0
    assert res.t_s.size == round(res.diverged_at_s / res.dt_s)
    for name in ("h_m", "theta_rad", "heave_m", "l_c_dot_m_s"):
        assert np.all(np.isfinite(getattr(res, name)))
    batch = loop.run_batch([None], reference_m=lambda t: PLANT.set_point_m + _step(t))
    assert batch.diverged_at_s[0] == pytest.approx(res.diverged_at_s)


def test_matches_method_of_steps_with_actuator_nonlinearities_and_tire_ground():
    """Valve, current and velocity limits, dead band, dead zone, blocks under header and tires.

    Controller sampled every 10 ms so that the solve_ivp reference stays short; block
    corners fall on the 10 ms grid, so the sampled tire ground of both is the same signal.
    """
    from hhc.sim.reference import ReferenceLoop, reference_response_nonlinear

    act = ActuatorConfig.from_machine(
        MACHINE,
        delay_s=paper.DELAY_S,
        valve=True,
        current_limit_a=1.5,
        velocity_limit_m_s=0.04,
        dead_band_a=0.02,
    )
    ctrl = ControllerConfig.pi(paper.EQ30_KP, paper.EQ30_KI, dead_zone_m=0.01, period_s=0.01)
    blocks = TrapezoidBlocks(
        height_m=0.1, ramp_length_m=0.5, top_length_m=1.0, spacing_m=8.0, count=1, start_m=4.0
    )
    travel = Travel.from_machine(MACHINE, 2.0)
    duration = 6.0

    def ref(t):
        return PLANT.set_point_m + 0.1 * (np.asarray(t) >= 0.5)

    res = prepare(PLANT, ctrl, act, step=StepConfig(duration_s=duration)).run(ref, blocks, travel)
    ground = travel.ground(blocks, np.arange(round(duration / 0.01) + 1) * 0.01)
    loop = ReferenceLoop(
        kp=paper.EQ30_KP,
        ki=paper.EQ30_KI,
        dead_zone_m=0.01,
        delay_s=paper.DELAY_S,
        period_s=0.01,
        k_hydr=act.k_hydr_m_s_A,
        current_limit_a=1.5,
        velocity_limit_m_s=0.04,
        dead_band_a=0.02,
        valve_omega_rad_s=act.valve_omega_rad_s,
        valve_damping=act.valve_damping,
    )
    t, h = reference_response_nonlinear(
        MACHINE,
        loop,
        duration,
        lambda s: float(ref(s)),
        ground_m=lambda s: float(blocks.elevation_m(travel.positions_m(s)[0])),
        tire_ground_m=(ground.z_front_m, ground.z_rear_m),
        tire_dt_s=0.01,
    )
    assert np.ptp(h) > 0.3 and np.ptp(res.theta_rad) > 0.01
    np.testing.assert_allclose(res.t_s[::10], t, atol=1e-12)
    assert np.max(np.abs(res.h_m[::10] - h)) < 1e-6
