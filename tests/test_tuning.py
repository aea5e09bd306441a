"""Tuned PI/PID: bandwidth under Ms, delay-margin and rejection constraints."""

import pytest

from hhc.analysis.limits import analyze_loop, plant_tf
from hhc.analysis.tuning import tune_pid
from hhc.controllers import PI_EQ30
from hhc.models import velocity_command_path
from hhc.params import MachineParams


@pytest.fixture(scope="module")
def setup():
    p = MachineParams()
    plant = plant_tf("published")
    act = velocity_command_path(p)
    return plant, act


@pytest.mark.parametrize("structure", ["PI", "PID"])
def test_tuned_meets_constraints_with_exact_analysis(setup, structure):
    plant, act = setup
    tuned = tune_pid(plant, act, structure, ms_max=2.0, delay_margin_min_s=0.1)
    rep = analyze_loop(plant, tuned.controller, act)
    assert rep.stable
    # grid search vs exact analysis: Ms within 0.5 % above the limit at most
    assert rep.ms <= 2.0 * 1.005
    assert rep.delay_margin_s >= 0.1
    # at least 1.3 times the bandwidth of Eq. (30), both definitions
    eq30 = analyze_loop(plant, PI_EQ30, act)
    assert rep.bandwidth_hz >= 1.3 * eq30.bandwidth_hz
    assert rep.bandwidth_3db_hz >= 1.3 * eq30.bandwidth_3db_hz


def test_tuning_is_deterministic_and_tighter_constraints_cost_bandwidth(setup):
    plant, act = setup
    a = tune_pid(plant, act, "PI", seed=3)
    b = tune_pid(plant, act, "PI", seed=3)
    assert a.controller == b.controller
    tight = tune_pid(plant, act, "PI", ms_max=1.4, seed=3)
    assert tight.ms <= 1.4
    assert tight.bandwidth_hz < a.bandwidth_hz


def test_bad_structure(setup):
    with pytest.raises(ValueError):
        tune_pid(*setup, structure="PD")
