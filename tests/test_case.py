"""A case is built once: the controller is designed once per controller and scenario, and
studies vary the built case (speed, perturbed machine) without redesigning it."""

import json

import pytest

import hhc.scenarios.parts as case_module
from hhc.scenarios import load_scenario
from hhc.scenarios.case import scenario_case
from hhc.studies.robustness import perturbed_cases
from tests.cli import run


@pytest.fixture
def design_calls(monkeypatch):
    calls: list[str] = []
    real = case_module.design_controller

    def counting(name, *args, **kwargs):
        calls.append(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(case_module, "design_controller", counting)
    return calls


def test_compare_designs_each_controller_once(capsys, tmp_path, design_calls):
    # one controller, robustness over 10 samples and the ground-speed search: one design
    code, out, err = run(
        capsys,
        "compare",
        "paper-blocks",
        "--controllers",
        "pi-tuned",
        "--robust-runs",
        "10",
        "--set",
        "duration_s=12",
        "--budget",
        "0.05:0.5",
        "--out",
        str(tmp_path),
        "--json",
    )
    assert code == 0, err
    row = json.loads(out)[0]
    assert row["robustness"]["n_runs"] == 10
    assert len(row["speed_points"]) >= 2  # the speed search ran several speeds
    assert design_calls == ["pi-tuned"]


def test_perturbed_and_faster_cases_keep_the_nominal_design(design_calls):
    scenario, source = load_scenario("paper-blocks")
    nominal = scenario_case(scenario, source, {"controller.design": "smith"})
    samples, cases = perturbed_cases(nominal, 3, seed=0)
    faster = nominal.with_speed(3.0, 10.0)
    assert design_calls == ["smith"]
    for sample, c in zip(samples, cases, strict=True):
        assert c.design is nominal.design and c.controller is nominal.controller
        assert c.basis is nominal.basis  # designed for the nominal plant and delay
        assert c.actuator.delay_s == sample["actuator.delay_s"] and c.actuator.valve
        assert c.machine.m_h_kg == pytest.approx(sample["machine.m_h_kg"])
        assert c.machine.m_h_kg != nominal.machine.m_h_kg
    assert faster.design is nominal.design and faster.travel.speed_m_s == 3.0
    assert faster.step.duration_s == 10.0 and nominal.step.duration_s == 33.0


def test_one_analysis_path_for_a_design_the_scenario_gains_and_limits():
    # the PI of Eq. (30) as a named design and as the scenario's own gains: the loop figures
    # are the exact-delay numbers of `hhc limits` (analyze_loop), bit for bit
    from hhc.analysis.limits import analyze_loop
    from hhc.controllers.pid import PI_EQ30

    scenario, source = load_scenario("paper-blocks")
    designed = scenario_case(scenario, source, {"controller.design": "pi-eq30"})
    gains = scenario_case(scenario, source)
    assert gains.design is None and gains.pid == PI_EQ30
    ref = analyze_loop(designed.plant.tf, PI_EQ30, designed.actuator_path)
    for case in (designed, gains):
        f = case.loop_figures()
        assert f.stable and f.bandwidth_hz == ref.bandwidth_hz
        assert f.bandwidth_3db_hz == ref.bandwidth_3db_hz
        assert f.ms == ref.ms and f.delay_margin_s == ref.delay_margin_s
