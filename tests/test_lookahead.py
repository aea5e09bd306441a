"""Look-ahead feedforward: preview sources and the plant inverse."""

import control
import numpy as np
import pytest

from hhc.controllers.lookahead import (
    TerrainMap,
    TerrainSensor,
    feedforward_command,
    feedforward_lead_s,
    preview_targets,
)
from hhc.models import published_plant
from hhc.terrain import TrapezoidBlocks

DT, T, V = 0.001, 0.3, 1.5
TIME = np.arange(0.0, 20.0, DT)
X = V * TIME
BLOCKS = TrapezoidBlocks(
    height_m=0.15, ramp_length_m=1.0, top_length_m=3.0, spacing_m=15.0, count=1, start_m=5.0
)
PERFECT = TerrainSensor(lead_m=3.0, noise_std_m=0.0, outlier_rate=0.0, median_window=1)


def open_loop_error(source, inverse, tau=0.02):
    plant = published_plant()
    target = preview_targets(source, BLOCKS, TIME, X, V, T + feedforward_lead_s(inverse, tau))
    u = feedforward_command(target, DT, plant, inverse, tau)
    n = round(T / DT)
    delayed = np.concatenate([np.zeros(n), u[:-n]])  # the exact 0.3 s transport delay
    h = control.forced_response(control.ss(plant), TIME, delayed).outputs
    return h - BLOCKS.elevation_m(X)


def test_full_inverse_with_perfect_preview_tracks_the_blocks():
    # an exact inverse of Eq. (20) with 2 s of preview: residual only from the 20 ms filter
    err = open_loop_error(PERFECT, "full")
    assert np.sqrt(np.mean(err**2)) < 1e-3 and np.abs(err).max() < 5e-3


def test_kinematic_inverse_is_close():
    err = open_loop_error(PERFECT, "kinematic")
    assert np.sqrt(np.mean(err**2)) < 5e-3  # ignores the lightly damped modes: a few mm


def test_short_preview_falls_behind():
    near = TerrainSensor(lead_m=0.1, noise_std_m=0.0, outlier_rate=0.0, median_window=1)
    far = np.sqrt(np.mean(open_loop_error(PERFECT, "kinematic") ** 2))
    short = np.sqrt(np.mean(open_loop_error(near, "kinematic") ** 2))
    assert short > 3 * far  # 0.1 m at 1.5 m/s is 0.07 s of preview, less than the 0.3 s delay


def test_sensor_outliers_rejected_and_seeded():
    sensor = TerrainSensor(
        lead_m=2.0,
        noise_std_m=0.0,
        outlier_rate=0.1,
        outlier_height_m=0.15,
        median_window=7,
        seed=4,
    )
    raw = TerrainSensor(
        lead_m=2.0,
        noise_std_m=0.0,
        outlier_rate=0.1,
        outlier_height_m=0.15,
        median_window=1,
        seed=4,
    )
    t1, x1, z1 = sensor.readings(BLOCKS, TIME, X)
    _, _, z_raw = raw.readings(BLOCKS, TIME, X)
    truth = BLOCKS.elevation_m(x1)
    flat = (x1 < 4.5) | (x1 > 11.5)  # away from the block edges
    raw_bad = np.mean(np.abs(z_raw[flat] - truth[flat]) > 0.01)
    clean_bad = np.mean(np.abs(z1[flat] - truth[flat]) > 0.01)
    assert raw_bad > 0.05  # about 10 % of readings hit stubble
    # a 7-sample median fails only where 4 of 7 readings are outliers (~0.3 % at a 10 % rate)
    assert clean_bad < raw_bad / 10
    np.testing.assert_array_equal(z1, sensor.readings(BLOCKS, TIME, X)[2])


def test_map_latency_shifts_the_profile():
    exact = TerrainMap(resolution_m=0.05, noise_std_m=0.0, gnss_error_std_m=0.0, latency_s=0.0)
    late = TerrainMap(resolution_m=0.05, noise_std_m=0.0, gnss_error_std_m=0.0, latency_s=0.2)
    z0 = preview_targets(exact, BLOCKS, TIME, X, V, 0.0)
    z1 = preview_targets(late, BLOCKS, TIME, X, V, 0.0)
    assert np.max(np.abs(z0 - BLOCKS.elevation_m(X))) < 0.01
    # believed position V * 0.2 = 0.3 m behind: the map shows the ramp 0.2 s late
    lag = np.argmax(z1 > 0.075) - np.argmax(z0 > 0.075)
    assert lag * DT == pytest.approx(0.2, abs=0.02)


def test_bad_settings():
    with pytest.raises(ValueError, match="median_window"):
        TerrainSensor(median_window=4)
    with pytest.raises(ValueError, match="resolution_m"):
        TerrainMap(resolution_m=0.0)
    with pytest.raises(ValueError, match="inverse"):
        feedforward_command(np.zeros(10), DT, published_plant(), "magic", 0.1)


@pytest.mark.parametrize("dt_s", [1e-3, 2.5e-4, 1e-4])
def test_full_inverse_matches_the_continuous_filter_at_any_step(dt_s):
    # the discrete inverse is the continuous filter P(s)^-1 / (tau s + 1)^2 of the
    # nonlinear combine's linearization (its pitch and bounce pairs lightly damped), run
    # on a ramped target; the reference is python-control's exact response of the
    # continuous filter (a different discretisation: input linear between samples).
    # Tustin's error is second order in the step: measured 1.3e-5 of the peak at 1 ms and
    # 1.3e-7 at 0.1 ms; the bound is 1e-4 of the peak. The polynomial form this replaced was
    # 2 % off at 1 ms and unstable below 0.3 ms
    from hhc.models.plants import make_plant
    from hhc.params import MachineParams

    plant = make_plant("nonlinear", MachineParams(), warn=False).tf
    tau = 0.1
    t = np.arange(int(round(12.0 / dt_s)) + 1) * dt_s
    target = 0.2 + 0.1 * np.clip(t - 2.0, 0.0, 1.0) - 0.1 * np.clip(t - 6.0, 0.0, 1.0)
    u = feedforward_command(target, dt_s, plant, "full", tau)
    lag = control.tf([tau, 1.0], [1.0])
    inverse = control.minreal(1 / (plant * lag * lag), verbose=False)
    ref = control.forced_response(control.ss(inverse), t, target - target[0]).outputs
    peak = np.abs(ref).max()
    assert np.abs(u - ref).max() <= 1e-4 * peak
