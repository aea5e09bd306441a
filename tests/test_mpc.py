"""The preview MPC (``mpc-preview``): the QP against its unconstrained LQ-preview
twin, its constraints, and the paper's block test with a binding velocity limit. Each test
states what it checks and its tolerance."""

import json
import math

import numpy as np
import pytest

from hhc.controllers.design import DESIGN_NAMES, design_controller
from hhc.controllers.mpc import MpcSettings, PreviewMpc
from hhc.models.published import published_plant
from hhc.scenarios import load_scenario
from hhc.scenarios.runner import run_scenario
from tests.cli import run

TS = 0.01


def _blocks_targets(mpc, n_k=1500, height=0.15):
    # the header's ground: a 0.15 m block with 0.67 s ramps (1 m at 1.5 m/s)
    t = np.arange(n_k) * TS
    horizons = mpc.n_delay * TS + (np.arange(mpc.n) + 1) * mpc.step_s
    tt = t[:, None] + horizons[None, :]
    return height * (np.clip((tt - 3.0) / 0.67, 0, 1) - np.clip((tt - 6.67) / 0.67, 0, 1))


def test_the_qp_and_the_lq_preview_agree_where_no_constraint_binds():
    # same cost, no binding bound: OSQP's command equals the closed-form LQ preview's
    # within 1e-4 m/s (OSQP's eps_abs 1e-7 on a problem scaled ~1e-2)
    p = published_plant()
    qp = PreviewMpc(p, 0.3, TS, MpcSettings(), velocity_limit_m_s=1.0)
    lq = PreviewMpc(p, 0.3, TS, MpcSettings(constrained=False), velocity_limit_m_s=1.0)
    a, b = qp.run(_blocks_targets(qp)), lq.run(_blocks_targets(lq))
    assert a.n_bound == 0
    assert np.max(np.abs(a.command_m_s - b.command_m_s)) < 1e-4
    # and the preview starts the move early: the command is under way (> 1 mm/s) before
    # t = 3 s - delay, when a command would have to leave to reach the block in time
    assert np.max(np.abs(a.command_m_s[: int(2.7 / TS)])) > 1e-3


def test_the_velocity_and_stroke_limits_hold():
    # velocity: every command within velocity_share * limit (+ OSQP's tolerance);
    # stroke: the commanded stroke (the integral of the commands) within its range
    p = published_plant()
    limit = 0.02
    settings = MpcSettings(velocity_share=1.0)
    mpc = PreviewMpc(p, 0.3, TS, settings, velocity_limit_m_s=limit, stroke_m=(-0.01, 0.01))
    out = mpc.run(_blocks_targets(mpc))
    assert out.n_bound > 0
    assert np.max(np.abs(out.command_m_s)) <= limit + 1e-5
    stroke = np.cumsum(out.command_m_s) * TS
    assert stroke.max() <= 0.01 + 1e-4 and stroke.min() >= -0.01 - 1e-4
    free = PreviewMpc(p, 0.3, TS, MpcSettings(constrained=False)).run(_blocks_targets(mpc))
    assert np.max(np.abs(np.cumsum(free.command_m_s) * TS)) > 0.02  # the bound did bind


def test_an_unsolved_qp_is_not_used_and_is_counted():
    # OSQP's iterate when it stops short of convergence (an iteration budget, as an ECU
    # has) can break the velocity limit it was to keep: with 25 iterations per solve the
    # old code commanded 30.6 mm/s on this ground against 30 mm/s, with 5, 41 mm/s. A plan
    # is used only when OSQP reports it solved; otherwise the last solved plan goes on.
    # Ground (not the blocks): a 0.7 Hz sine plus a 0.23 Hz square wave, under the
    # 0.03 m/s limit and a +-2 cm stroke. Tolerances: OSQP's eps_abs (1e-7) on the
    # velocity, 1e-4 m on the stroke as in the test above.
    p = published_plant()
    limit, settings = 0.03, MpcSettings(velocity_share=1.0)

    def ground(tt):
        return 0.04 * np.sin(2 * np.pi * 0.7 * tt) + 0.03 * np.sign(np.sin(2 * np.pi * 0.23 * tt))

    def run_with(max_iter):
        mpc = PreviewMpc(p, 0.3, TS, settings, limit, stroke_m=(-0.02, 0.02), max_iter=max_iter)
        t = np.arange(1000) * TS
        horizons = mpc.n_delay * TS + (np.arange(mpc.n) + 1) * mpc.step_s
        return mpc.run(ground(t[:, None] + horizons[None, :]))

    full = run_with(4000)
    assert full.n_unsolved == 0 and full.n_bound > 0
    for budget in (5, 25):
        short = run_with(budget)
        assert short.n_unsolved > 100  # the budget does bite
        assert np.max(np.abs(short.command_m_s)) <= limit + 1e-7
        stroke = np.cumsum(short.command_m_s) * TS
        assert stroke.max() <= 0.02 + 1e-4 and stroke.min() >= -0.02 - 1e-4
    with pytest.raises(ValueError, match="max_iter"):
        PreviewMpc(p, 0.3, TS, settings, limit, max_iter=0)


def test_solve_times_are_reported_for_every_controller_sample():
    # the run reports the thread CPU time and the wall time of every solve (the
    # real-time figures are measured by benchmarks/mpc_solve.py, not asserted here)
    p = published_plant()
    mpc = PreviewMpc(p, 0.3, TS, MpcSettings(), velocity_limit_m_s=0.02)
    out = mpc.run(_blocks_targets(mpc, n_k=200))
    stats = out.solve_stats()
    assert stats["n"] == 200 and 0 < stats["median_s"] <= stats["p99_s"] <= stats["max_s"]
    assert out.wall_stats()["n"] == 200


def test_mpc_preview_is_a_design_name_with_a_stable_feedback():
    assert "mpc-preview" in DESIGN_NAMES
    d = design_controller("mpc-preview", published_plant(), 0.3)
    assert d.mpc is not None and d.preview is not None
    assert d.figures(published_plant(), 0.3).stable
    with pytest.raises(ValueError, match="velocity_share"):
        MpcSettings(velocity_share=0.0)


#: The velocity limit at which the comparison is made, m/s: the look-ahead feedforward asks
#: 0.053 m/s at its peak on the blocks without a limit, so 0.03 m/s binds on every ramp.
BINDING_LIMIT_M_S = 0.03


def _blocks(design, limit):
    spec, src = load_scenario("paper-blocks")
    o = {"controller.design": design}
    if limit is not None:
        o["actuator.velocity_limit_m_s"] = limit
    return run_scenario(spec, src, overrides=o, only="case3-combine-delay").cases[0].summary()


@pytest.mark.slow  # three nonlinear block runs, one with a QP per controller sample
@pytest.mark.slow
def test_mpc_beats_the_lookahead_by_1_3x_where_the_velocity_limit_binds():
    # paper-blocks case 3 (nonlinear combine, 0.3 s delay) with the
    # cylinder velocity limited to 0.03 m/s: mpc-preview's RMS error >= 1.3x lower than the
    # look-ahead feedforward's (measured 0.624 vs 0.416 cm, 1.50x)
    free = _blocks("lookahead-sensor", None)
    assert free["peak_cylinder_velocity_m_s"] > 1.5 * BINDING_LIMIT_M_S  # the limit binds
    la = _blocks("lookahead-sensor", BINDING_LIMIT_M_S)
    mpc = _blocks("mpc-preview", BINDING_LIMIT_M_S)
    assert la["rms_error_m"] >= 1.3 * mpc["rms_error_m"]
    assert mpc["mpc_bound_share"] > 0.05  # the MPC planned at the limit
    assert math.isfinite(mpc["mpc_solve_max_s"])


@pytest.mark.slow  # the three paper-blocks cases with a QP per controller sample
def test_simulate_takes_the_design_name_from_the_command_line(capsys):
    code, out, err = run(
        capsys,
        "simulate",
        "paper-blocks",
        "--set",
        "controller.design=mpc-preview",
        "--set",
        "duration_s=12",
        "--json",
    )
    assert code == 0, err
    cases = json.loads(out)["cases"]
    assert len(cases) == 3 and all(c["mpc_solve_n"] == 1201 for c in cases)
