"""Look-ahead feedforward against delay errors and sensor lag: the centred
median of the terrain sensor and the hedged preview target."""

import dataclasses

import numpy as np
import pytest

from hhc.controllers.lookahead import TerrainSensor, hedged_target, preview_targets
from hhc.scenarios import load_scenario
from hhc.scenarios.case import build_case
from hhc.scenarios.time_run import feedforward_series, reference_signal
from hhc.sim import prepare
from hhc.terrain import TrapezoidBlocks

DT, V = 0.001, 1.5
TIME = np.arange(0.0, 20.0, DT)
X = V * TIME
BLOCKS = TrapezoidBlocks(
    height_m=0.15, ramp_length_m=1.0, top_length_m=3.0, spacing_m=15.0, count=1, start_m=5.0
)


def test_median_readings_are_registered_where_they_were_taken():
    # no noise: the 7-sample median of a ramp is the ramp itself, at the measured spot
    sensor = TerrainSensor(lead_m=2.0, noise_std_m=0.0, outlier_rate=0.0, median_window=7)
    _, x, z = sensor.readings(BLOCKS, TIME, X)
    inside = (x > 0.5) & (x < 25.0)
    np.testing.assert_allclose(z[inside], BLOCKS.elevation_m(x[inside]), atol=1e-9)


def test_median_value_is_used_only_once_the_window_is_complete():
    # a horizon beyond the sensor's spot: the preview holds the newest *cleaned* reading,
    # the one half a window (3 readings) before the newest reading
    sensor = TerrainSensor(lead_m=0.3, noise_std_m=0.0, outlier_rate=0.0, median_window=7)
    t_read, x_read, z_read = sensor.readings(BLOCKS, TIME, X)
    est = preview_targets(sensor, BLOCKS, TIME, X, V, horizon_s=1.0)
    k = np.searchsorted(t_read, TIME + 1e-12, side="right") - 1 - 3
    ok = k >= 0
    np.testing.assert_allclose(est[ok], z_read[k[ok]])


def _residual(target: np.ndarray, true: np.ndarray) -> float:
    return float(np.sqrt(np.mean((target - true) ** 2) / np.mean(true**2)))


def test_hedge_minimizes_the_worst_timing_residual():
    f_hz, big_d, horizon = 1.37, 0.1, 0.5  # the body's pitch mode, +-0.1 s of delay error
    t = np.arange(0.0, 20.0 / f_hz, DT)  # whole cycles
    w = 2 * np.pi * f_hz

    def target_at(h):
        return np.sin(w * (t + h))

    hedged = hedged_target(target_at, horizon, big_d)
    exact = hedged_target(target_at, horizon, 0.0)
    np.testing.assert_array_equal(exact, target_at(horizon))
    # zero-phase gain cos(omega D) against the nominal target
    np.testing.assert_allclose(hedged, np.cos(w * big_d) * target_at(horizon), atol=1e-12)
    errors = np.linspace(-big_d, big_d, 41)
    worst_hedged = max(_residual(hedged, target_at(horizon + d)) for d in errors)
    worst_exact = max(_residual(exact, target_at(horizon + d)) for d in errors)
    assert worst_hedged == pytest.approx(np.sin(w * big_d), rel=1e-3)
    assert worst_exact == pytest.approx(2 * np.sin(w * big_d / 2), rel=1e-3)
    assert worst_hedged < 0.92 * worst_exact
    with pytest.raises(ValueError, match="hedge_s"):
        hedged_target(target_at, 0.05, 0.1)


# the design delay and the preview's tire ground (no commissioning test, no self-measured
# ground, one filter): the hedge over the nominal delay's uncertainty alone
FIELD = {
    "controller.design": "lookahead-sensor",
    "duration_s": 60.0,
    "terrain.length_m": 200.0,
    "controller.preview.identify_delay": False,
    "controller.preview.tire_ground": "preview",
    "controller.preview.body_filter_s": 0.1,
}


@pytest.mark.parametrize("delay_s, valve_hz", [(0.2, 15.0), (0.4, 5.0)])
def test_hedged_feedforward_beats_the_unhedged_at_the_delay_extremes(delay_s, valve_hz):
    # the controller is designed for the nominal 0.3 s; the machine has the extreme delay
    spec, src = load_scenario("field-iso-c-v2")
    name, nominal = spec.case_spec(src, FIELD, None)
    build = build_case(name, nominal, src).perturbed(
        {"valve_bandwidth_hz": valve_hz}, delay_s=delay_s, valve=True
    )
    assert build.design.timing_hedge_s == 0.1 and build.basis.delay_s == 0.3
    loop = prepare(build.sim_plant, build.controller, build.actuator, build.sensor, build.step)

    def rms(b):
        r = loop.run(
            reference_signal(b.spec.reference),
            b.terrain,
            b.travel,
            seed=b.seed,
            band_m=b.band_m,
            feedforward_m_s=feedforward_series(b),
        )
        return float(np.sqrt(np.mean(r.error_m**2)))

    unhedged = dataclasses.replace(
        build, design=dataclasses.replace(build.design, timing_hedge_s=0.0)
    )
    assert rms(build) < 0.97 * rms(unhedged)
