"""Header vibration at the accelerometer and its rejection in the self-measured ground.
Each test states what it checks and its tolerance."""

import numpy as np
import pytest
from scipy import signal

from hhc.controllers.lookahead import SelfMeasuredGround
from hhc.controllers.vibration import HeaderVibration, rejection_sos
from hhc.terrain import iso8608_profile

DT = 0.001


@pytest.fixture(scope="module")
def field():
    return iso8608_profile("C", 500.0, 8608, dx_m=0.05)


def _error(field, vibration, notch_hz, seed=3):
    t = np.arange(0.0, 180.0, DT)
    x = 2.5 * t
    query = x - 3.0  # the front tire's ground
    rng = np.random.default_rng(0)
    preview = np.asarray(field.elevation_m(query)) + 0.01 * rng.standard_normal(t.size)
    g = SelfMeasuredGround(vibration=vibration, notch_hz=notch_hz, seed=seed)
    err = g.estimate(field, t, x, query, preview) - field.elevation_m(query)
    return err[t > 10.0]


def _rms(e):
    return float(np.sqrt(np.mean(e**2)))


def test_knife_vibration_grows_the_self_measured_ground_error_by_at_most_30_percent(field):
    # 8.5 Hz, 3 m/s^2 knife drive (plus 1 m/s^2 broadband) at the
    # accelerometer: the self-measured ground's RMS error grows by <= 30 % over the
    # vibration-free case (measured +10 %); two noise seeds
    vib = HeaderVibration(knife_frequency_hz=8.5, knife_accel_m_s2=3.0, seed=1)
    for seed in (3, 4):
        quiet = _rms(_error(field, None, None, seed))
        shaken = _rms(_error(field, vib, 8.5, seed))
        assert shaken <= 1.3 * quiet, (seed, quiet, shaken)


def test_the_notch_takes_the_knife_line_out_of_the_ground_error(field):
    # the error's spectrum at the knife frequency: the notch cuts it by >= 10x (a notch of
    # Q = 2 on a line that wanders +-2 %: measured >= 100x)
    vib = HeaderVibration(knife_frequency_hz=8.5, knife_accel_m_s2=3.0, broadband_rms_m_s2=0.0)
    raw = _error(field, vib, None) - _error(field, None, None)
    notched = _error(field, vib, 8.5) - _error(field, None, 8.5)
    f, p_raw = signal.welch(raw, fs=1 / DT, nperseg=8192)
    _, p_notch = signal.welch(notched, fs=1 / DT, nperseg=8192)
    band = (f > 8.0) & (f < 9.0)
    assert p_notch[band].sum() <= 0.1 * p_raw[band].sum()


def test_double_integration_already_divides_the_vibration_by_omega_squared(field):
    # 3 m/s^2 at 8.5 Hz is 3 / (2 pi 8.5)^2 = 1.05 mm of height: the unnotched error's
    # RMS from the knife alone is that amplitude / sqrt(2) with the 25 % harmonic, within 20 %
    vib = HeaderVibration(knife_frequency_hz=8.5, knife_accel_m_s2=3.0, broadband_rms_m_s2=0.0)
    e = _error(field, vib, None) - _error(field, None, None)
    w = 2 * np.pi * 8.5
    expected = np.sqrt((3.0 / w**2) ** 2 + (0.75 / (2 * w) ** 2) ** 2) / np.sqrt(2)
    assert _rms(e) == pytest.approx(expected, rel=0.2)


def test_vibration_is_seeded_and_bad_input_refused():
    t = np.arange(0.0, 10.0, 0.01)
    a = HeaderVibration(seed=2).acceleration_m_s2(t)
    assert np.array_equal(a, HeaderVibration(seed=2).acceleration_m_s2(t))
    assert not np.array_equal(a, HeaderVibration(seed=3).acceleration_m_s2(t))
    with pytest.raises(ValueError, match="knife_frequency_hz"):
        HeaderVibration(knife_frequency_hz=float("nan"))
    with pytest.raises(ValueError, match="broadband_band_hz"):
        HeaderVibration(broadband_band_hz=(20.0, 5.0))
    assert rejection_sos(8.5, 0.01).shape == (2, 6)
