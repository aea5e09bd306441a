"""Maximum ground speed and robustness studies."""

import pytest

from hhc.errors import InputError
from hhc.params import MachineParams
from hhc.scenarios import load_scenario, run_scenario
from hhc.studies.ground_speed import Budget, max_ground_speed, parse_budget
from hhc.studies.robustness import PERTURBATIONS, perturbation_samples, robustness_study

FAST = {
    "plant.kind": "published",
    "travel.header_only": True,
    "terrain.length_m": 200.0,
    "duration_s": 40.0,
    "terrain.road_class": "E",
}


def test_budget_parsing():
    b = parse_budget("0.05:0.95:0")
    assert (b.band_m, b.coverage, b.max_strikes) == (0.05, 0.95, 0)
    for bad in ("x", "0.05:2", "-1:0.9", "0.05:0.9:1:2"):
        with pytest.raises(InputError, match="budget"):
            parse_budget(bad)


def test_max_speed_brackets_the_budget():
    spec, src = load_scenario("field-iso-c-v2", FAST)
    budget = Budget()
    res = max_ground_speed(spec, src, FAST, budget, speed_range_m_s=(0.5, 8.0), tolerance_m_s=0.1)
    assert 0.5 <= res.max_speed_m_s < 8.0 and not res.capped
    distance = 40.0 * spec.travel.speed_m_s

    def passes(v):
        o = {**FAST, "travel.speed_m_s": v, "duration_s": distance / v}
        return budget.passes(run_scenario(spec, src, overrides=o).cases[0].summary())

    # the bisection's answer passes and a speed one tolerance above fails
    assert passes(res.max_speed_m_s)
    assert not passes(res.max_speed_m_s + 0.1)


def test_robustness_samples_are_seeded_and_physical():
    m = MachineParams()
    a = perturbation_samples(20, 3, m, 1e-3)
    assert a == perturbation_samples(20, 3, m, 1e-3)
    assert a != perturbation_samples(20, 4, m, 1e-3)
    for s in a:
        assert 0.2 <= s["actuator.delay_s"] <= 0.4 and 5 <= s["machine.valve_bandwidth_hz"] <= 15
        assert 0.8 * m.m_h_kg <= s["machine.m_h_kg"] <= 1.2 * m.m_h_kg
        assert 0.8 * m.k_f_N_m <= s["machine.k_f_N_m"] <= 1.2 * m.k_f_N_m
        # the perturbed header stays physical: I_h about A exceeds its parallel-axis part
        assert s["machine.I_h_kg_m2"] > s["machine.m_h_kg"] * m.l_cgh_m**2
    assert set(PERTURBATIONS) >= {
        "machine.m_h_kg",
        "actuator.delay_s",
        "machine.valve_bandwidth_hz",
    }


def test_robustness_study_reports_nominal_median_worst():
    spec, src = load_scenario("paper-blocks")
    r = robustness_study(spec, src, {"duration_s": 15.0}, n=4, seed=1)
    d = r.to_dict()
    assert d["n_runs"] == 4 and 0.0 <= d["unstable_share"] <= 1.0
    rms = d["rms_error_m"]
    assert rms["worst"] >= rms["median"] > 0 and rms["nominal"] > 0


@pytest.mark.slow
def test_lookahead_doubles_the_ground_speed_of_eq30_on_field_iso_c():
    """On field-iso-c at the default budget (|e| <= 5 cm over 95 % of the distance,
    no strike) the look-ahead's maximum ground speed is at least twice the PI of Eq. (30)'s
    (observed 1.98 m/s against >= 12 m/s, the top of the scan)."""
    spec, src = load_scenario("field-iso-c-v2")
    pi = max_ground_speed(spec, src, {"controller.design": "pi-eq30"}, Budget())
    ahead = max_ground_speed(spec, src, {"controller.design": "lookahead-sensor"}, Budget())
    assert 0.5 < pi.max_speed_m_s < 6.0 and not pi.capped
    assert ahead.max_speed_m_s >= 2.0 * pi.max_speed_m_s
