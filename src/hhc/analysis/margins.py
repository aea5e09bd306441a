"""Gain, phase and delay margins of a loop with the delay exact (Section IV-C).

- gain margin: the smallest factor > 1 by which the loop gain can grow before a phase
  crossover (angle L = -180 deg) reaches -1; ``inf`` when there is none.
- phase margin: 180 deg + angle L(j omega_c) at the gain crossovers |L| = 1; the
  smallest is reported.
- delay margin: the extra delay the loop tolerates, min over crossovers of
  (phase margin in rad, taken in [0, 2 pi)) / omega_c: the delay that turns L(j omega_c)
  onto -1. Only meaningful for a stable loop (a negative phase margin at one crossover of
  a stable, conditionally stable loop still needs a positive extra delay to reach -1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from hhc.analysis.frequency import frequency_grid_rad_s
from hhc.models.delayed import DelayedTF

__all__ = ["Margins", "margins"]


@dataclass(frozen=True)
class Margins:
    gain_margin: float
    phase_crossover_hz: float
    phase_margin_deg: float
    gain_crossover_hz: float
    delay_margin_s: float


def _crossings(fun, w: np.ndarray) -> list[float]:
    y = fun(w)
    idx = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    return [
        brentq(lambda x: fun(np.array([x]))[0], w[i], w[i + 1], xtol=1e-13, rtol=1e-13) for i in idx
    ]


def margins(loop: DelayedTF) -> Margins:
    """Margins from the exact frequency response on a refined grid (roots by Brent's method)."""
    w = frequency_grid_rad_s(loop, f_min_hz=1e-5)
    gain_crossovers = _crossings(lambda x: np.log(np.abs(loop.freqresp(x))), w)
    # phase crossovers: Im L = 0 with Re L < 0
    phase_crossovers = [
        x
        for x in _crossings(lambda x: loop.freqresp(x).imag, w)
        if loop.freqresp(np.array([x]))[0].real < 0
    ]

    pm_deg, wc, dm = np.inf, np.nan, np.inf
    for x in gain_crossovers:
        pm = 180.0 + np.degrees(np.angle(loop.freqresp(np.array([x]))[0]))
        pm = (pm + 180.0) % 360.0 - 180.0
        dm_x = np.radians(pm % 360.0) / x
        if abs(pm) < abs(pm_deg) or not np.isfinite(pm_deg):
            pm_deg, wc = pm, x
        dm = min(dm, dm_x)

    gm, wpc = np.inf, np.nan
    for x in phase_crossovers:
        g = 1.0 / abs(loop.freqresp(np.array([x]))[0])
        if 1.0 < g < gm:
            gm, wpc = g, x
    return Margins(
        gain_margin=float(gm),
        phase_crossover_hz=float(wpc / (2 * np.pi)),
        phase_margin_deg=float(pm_deg),
        gain_crossover_hz=float(wc / (2 * np.pi)),
        delay_margin_s=float(dm),
    )
