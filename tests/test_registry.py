"""One home for each fact: the controller registry feeds the schema, the CLI help and the
report; the report's prose comes from the same definitions as its numbers."""

import dataclasses
from types import MappingProxyType

import pytest

from hhc.controllers import registry
from hhc.report.html import _mode_range_hz, designs_list
from hhc.scenarios import load_scenario
from hhc.scenarios.case import scenario_case
from hhc.studies import robustness
from tests.cli import run


@pytest.fixture
def tighter_pi_tuned(monkeypatch):
    entry = registry.DESIGNS["pi-tuned"]
    changed = dataclasses.replace(
        entry, defaults=MappingProxyType({**entry.defaults, "ms_max": 1.6})
    )
    monkeypatch.setitem(registry.DESIGNS, "pi-tuned", changed)
    return changed


def test_a_registry_default_reaches_schema_design_cli_help_and_report(tighter_pi_tuned, capsys):
    scenario, source = load_scenario("paper-blocks")
    case = scenario_case(
        scenario, source, {"controller.design": "pi-tuned", "plant.kind": "published"}
    )
    assert case.spec.controller.design_settings()["ms_max"] == 1.6  # the schema
    fig = case.design.figures(case.plant.tf, case.actuator.delay_s)
    assert 1.5 < fig.ms <= 1.6 * 1.01  # the design was tuned to the new bound (1 % grid slack)
    code, out, _ = run(capsys, "compare", "--help")
    assert code == 0 and "Ms <= 1.6" in " ".join(out.replace("│", " ").split())  # the CLI help
    assert "Ms &lt;= 1.6" in designs_list(["pi-tuned"])  # the report


def test_design_names_come_from_the_registry():
    from hhc.cli.common import DESIGNS
    from hhc.controllers.design import DESIGN_NAMES

    assert DESIGNS == DESIGN_NAMES == tuple(registry.DESIGNS)
    with pytest.raises(ValueError, match="expected one of pi-eq30, pi-tuned"):
        registry.design_entry("pid-magic")


def test_report_prose_follows_the_perturbation_set(monkeypatch):
    assert "delay 0.2-0.4 s, valve 5-15 Hz" in robustness.describe_perturbations()
    monkeypatch.setitem(robustness.PERTURBATIONS, "actuator.delay_s", ("value", 0.25, 0.35))
    assert "delay 0.25-0.35 s" in robustness.describe_perturbations()


def test_report_mode_range_follows_the_plant():
    limits = {
        "poles": [{"wn_hz": 0.0}, {"wn_hz": 1.415}, {"wn_hz": 2.064}],
        "zeros": [{"wn_hz": 1.87}, {"wn_hz": 2.067}],
    }
    assert _mode_range_hz(limits) == "1.4-2.1 Hz"  # the paper's Eq. (20)
    limits["poles"][1]["wn_hz"] = 0.9
    assert _mode_range_hz(limits) == "0.9-2.1 Hz"
