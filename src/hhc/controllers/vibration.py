"""Header vibration at the accelerometer, and the filter that rejects it.

The self-measured ground (:class:`~hhc.controllers.lookahead.SelfMeasuredGround`) integrates
a header accelerometer twice. On a real header that accelerometer rides on the cutter bar,
shaken by the knife drive and, through the feeder house, by the threshing drum and the
engine. :class:`HeaderVibration` is that acceleration at the sensor (local structural
vibration, which the height sensor does not see, so it is all error):

- the knife drive: a sickle knife reciprocating at ``knife_frequency_hz`` (8-10
  Hz; a knife drive of 1000-1200 strokes per minute, two strokes per cycle, is 8.3-10 Hz),
  amplitude ``knife_accel_m_s2`` (default 3 m/s^2, the test case), with the
  slider-crank's second harmonic at ``second_harmonic`` of it (chosen 0.25) and a slow
  wander of the drive speed (``wander_share`` +-2 % over 20 s, chosen) so a notch cannot be
  razor thin;
- broadband thresher and engine content: Gaussian noise band-limited to
  ``broadband_band_hz`` (5-45 Hz, chosen: the drum's 10-20 Hz and the engine's firing
  orders as the feeder house passes them, below the accelerometer's anti-alias filter at
  the 100 Hz sample rate), ``broadband_rms_m_s2`` RMS (1 m/s^2, chosen).

All defaults except the test case's 8.5 Hz and 3 m/s^2 are chosen, not measured: a header
maker's own accelerometer log replaces them.

Double integration already divides the vibration by (2 pi f)^2: 3 m/s^2 at 8.5 Hz is
1.05 mm of height. :func:`rejection_sos` takes out the knife line and its harmonic with two
notches (quality ``notch_q``) before the integration, since the drive's speed is known
to the machine (it is on the CAN bus).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from hhc.errors import check_number

__all__ = ["HeaderVibration", "rejection_sos"]


@dataclass(frozen=True)
class HeaderVibration:
    """Acceleration at the header accelerometer from the knife drive, thresher and engine."""

    knife_frequency_hz: float = 8.5
    knife_accel_m_s2: float = 3.0
    second_harmonic: float = 0.25
    wander_share: float = 0.02
    broadband_rms_m_s2: float = 1.0
    broadband_band_hz: tuple[float, float] = (5.0, 45.0)
    seed: int = 0

    def __post_init__(self) -> None:
        check_number("knife_frequency_hz", self.knife_frequency_hz, low=0.0, strict=True)
        check_number("knife_accel_m_s2", self.knife_accel_m_s2, low=0.0)
        check_number("second_harmonic", self.second_harmonic, low=0.0)
        check_number("wander_share", self.wander_share, low=0.0)
        check_number("broadband_rms_m_s2", self.broadband_rms_m_s2, low=0.0)
        lo, hi = self.broadband_band_hz
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise ValueError(
                f"broadband_band_hz = {self.broadband_band_hz!r}: expected 0 < low < high, Hz"
            )

    def acceleration_m_s2(self, t_s: np.ndarray) -> np.ndarray:
        """The vibration at the accelerometer at the (uniform) sample times ``t_s``, m/s^2."""
        t = np.asarray(t_s, dtype=float)
        rng = np.random.default_rng(self.seed)
        dt = float(t[1] - t[0]) if t.size > 1 else 1.0
        # drive speed wander: the engine's governor lets the knife speed swing +-wander_share
        # over a slow cycle (20 s, chosen), at a seeded phase
        swing = rng.uniform(0.0, 2 * math.pi)
        wander = self.wander_share * np.sin(2 * math.pi * t / 20.0 + swing)
        phase = 2 * math.pi * self.knife_frequency_hz * np.cumsum(1.0 + wander) * dt
        phase += rng.uniform(0.0, 2 * math.pi)
        a = self.knife_accel_m_s2 * (np.sin(phase) + self.second_harmonic * np.sin(2 * phase))
        if self.broadband_rms_m_s2 > 0 and t.size > 1:
            lo, hi = self.broadband_band_hz
            nyq = 0.5 / dt
            band = signal.butter(4, [lo / nyq, min(hi / nyq, 0.99)], "bandpass", output="sos")
            w = signal.sosfilt(band, rng.standard_normal(t.size))
            a = a + self.broadband_rms_m_s2 * w / max(float(np.std(w)), 1e-12)
        return a


def rejection_sos(knife_frequency_hz: float, dt_s: float, notch_q: float = 2.0) -> np.ndarray:
    """Second-order sections of the notches at the knife frequency and its harmonic (those
    below the Nyquist frequency), for the accelerometer signal sampled every ``dt_s``."""
    check_number("knife_frequency_hz", knife_frequency_hz, low=0.0, strict=True)
    check_number("notch_q", notch_q, low=0.0, strict=True)
    fs = 1.0 / dt_s
    sections = []
    for f in (knife_frequency_hz, 2.0 * knife_frequency_hz):
        if f < 0.45 * fs:
            b, a = signal.iirnotch(f, notch_q, fs)
            sections.append(signal.tf2sos(b, a))
    if not sections:
        return np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    return np.vstack(sections)
