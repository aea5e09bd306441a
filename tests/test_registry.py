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


def test_the_feedforward_defaults_live_in_the_registry(monkeypatch):
    # the look-ahead's plant inverse and filter: Design's and the scenario's
    # [controller.preview] defaults are the registry's; a registry default changed is the one
    # a design made by name uses, and its feedforward command changes with it
    import numpy as np

    import hhc
    from hhc.controllers.design import Design, design_controller
    from hhc.controllers.feedforward import lookahead_series
    from hhc.scenarios.schema import PreviewSpec
    from hhc.terrain import Step, Travel

    home = registry.FEEDFORWARD_DEFAULTS
    assert Design.__dataclass_fields__["inverse"].default == home["inverse"]
    assert Design.__dataclass_fields__["filter_s"].default == home["filter_s"]
    assert (PreviewSpec().inverse, PreviewSpec().filter_s) == (home["inverse"], home["filter_s"])
    plant = hhc.published_plant()
    t = np.arange(0.0, 6.0, 0.01)
    args = (Step(height_m=0.1, at_m=5.0), Travel(2.0, header_only=True), t, plant, 0.3, 0.0)
    before = design_controller("lookahead-map", plant, 0.3)
    assert (before.inverse, before.filter_s) == (home["inverse"], home["filter_s"])
    entry = registry.DESIGNS["lookahead-map"]
    changed = MappingProxyType({"inverse": "kinematic", "filter_s": 0.25})
    monkeypatch.setitem(
        registry.DESIGNS, "lookahead-map", dataclasses.replace(entry, defaults=changed)
    )
    after = design_controller("lookahead-map", plant, 0.3)
    assert (after.inverse, after.filter_s) == ("kinematic", 0.25)
    ff_before, ff_after = lookahead_series(before, *args), lookahead_series(after, *args)
    # another inverse and filter: another command for the same step (not a rounding apart)
    assert np.max(np.abs(ff_after - ff_before)) > 0.1 * np.max(np.abs(ff_before))
