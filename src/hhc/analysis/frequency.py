"""Frequency responses of loops with an exact delay: S, T, bandwidth and peak sensitivity.

Section IV-B/C read the closed-loop bandwidth off the sensitivity function S = 1/(1 + L).
Two definitions are offered and always named:

- ``"S=0dB"`` (the default): the first frequency at which |S(j omega)| reaches 1. It
  reproduces the paper's 0.17 Hz for the PI of Eq. (30) with the 0.3 s delay.
- ``"S=-3dB"``: the first frequency at which |S(j omega)| reaches 1/sqrt(2), the usual
  disturbance-rejection bandwidth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from hhc.models.delayed import DelayedTF

__all__ = [
    "BANDWIDTH_DEFINITIONS",
    "frequency_grid_rad_s",
    "SensitivityResponse",
    "sensitivity_response",
    "bandwidth_hz",
    "peak_sensitivity",
]

#: Bandwidth definitions: name -> the |S| level whose first crossing defines it.
BANDWIDTH_DEFINITIONS = {"S=0dB": 1.0, "S=-3dB": 1.0 / np.sqrt(2.0)}


def frequency_grid_rad_s(
    loop: DelayedTF, f_min_hz: float = 1e-4, f_max_hz: float | None = None, n: int = 6000
) -> np.ndarray:
    """A log grid in rad/s, refined around every pole and zero of the loop's rational part."""
    roots = np.concatenate([loop.poles(), loop.zeros()])
    mags = np.abs(roots[np.abs(roots) > 1e-9])
    top = max(mags.max() if mags.size else 1.0, 1.0 / max(loop.delay_s, 1e-3))
    if f_max_hz is None:
        f_max_hz = 100.0 * top / (2 * np.pi)
    grid = [np.logspace(np.log10(2 * np.pi * f_min_hz), np.log10(2 * np.pi * f_max_hz), n)]
    for r in roots:
        wn = abs(r)
        if wn > 1e-9:
            width = max(abs(r.real), 1e-3 * wn)
            grid.append(wn + width * np.linspace(-20, 20, 201))
    w = np.concatenate(grid)
    return np.unique(w[(w > 0) & (w <= 2 * np.pi * f_max_hz)])


@dataclass(frozen=True)
class SensitivityResponse:
    """S(j omega) and T(j omega) of a loop on a frequency grid (Hz)."""

    frequency_hz: np.ndarray
    sensitivity: np.ndarray
    complementary: np.ndarray
    label: str = ""
    marks: dict[str, Any] = field(default_factory=dict)

    @property
    def sensitivity_db(self) -> np.ndarray:
        return 20.0 * np.log10(np.abs(self.sensitivity))

    @property
    def complementary_db(self) -> np.ndarray:
        return 20.0 * np.log10(np.abs(self.complementary))

    def to_dataframe(self):
        import pandas as pd

        return pd.DataFrame(
            {
                "frequency_hz": self.frequency_hz,
                "S_db": self.sensitivity_db,
                "T_db": self.complementary_db,
                "S_phase_deg": np.degrees(np.angle(self.sensitivity)),
            }
        )

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """|S| and |T| in dB against frequency in Hz (see :mod:`hhc.plotting.limits`);
        returns the matplotlib ``Figure``, as every ``.plot()`` of hhc does.

        Examples
        --------
        >>> import hhc
        >>> report = hhc.analyze_loop(hhc.published_plant(), hhc.PI_EQ30,
        ...                           hhc.velocity_command_path(hhc.MachineParams()), "Eq. 30")
        >>> type(report.sensitivity.plot()).__name__
        'Figure'
        """
        from hhc.plotting.limits import plot_sensitivity

        return plot_sensitivity(self, ax=ax, **kwargs).figure


def sensitivity_response(
    loop: DelayedTF, frequency_hz: np.ndarray | None = None, label: str = "", **marks: Any
) -> SensitivityResponse:
    """S = 1/(1+L) and T = L/(1+L) with the delay exact."""
    if frequency_hz is None:
        frequency_hz = np.logspace(-2, np.log10(20.0), 2000)
    frequency_hz = np.asarray(frequency_hz, dtype=float)
    l_jw = loop.freqresp(2 * np.pi * frequency_hz)
    s = 1.0 / (1.0 + l_jw)
    return SensitivityResponse(frequency_hz, s, l_jw * s, label, dict(marks))


def _abs_s(loop: DelayedTF, w: np.ndarray | float) -> np.ndarray:
    return np.abs(1.0 / (1.0 + loop.freqresp(np.atleast_1d(w))))


def bandwidth_hz(loop: DelayedTF, definition: str = "S=0dB") -> float:
    """First frequency (Hz) at which |S| reaches the level of ``definition``.

    Returns 0.0 when |S| is already at or above the level at the lowest frequency, and
    ``nan`` when it never reaches it.
    """
    try:
        level = BANDWIDTH_DEFINITIONS[definition]
    except KeyError:
        raise ValueError(
            f"bandwidth definition = {definition!r}: expected one of {sorted(BANDWIDTH_DEFINITIONS)}"
        ) from None
    w = frequency_grid_rad_s(loop)
    mag = _abs_s(loop, w)
    above = np.flatnonzero(mag >= level)
    if above.size == 0:
        return float("nan")
    i = above[0]
    if i == 0:
        return 0.0
    root = brentq(lambda x: _abs_s(loop, x)[0] - level, w[i - 1], w[i], xtol=1e-12, rtol=1e-12)
    return root / (2 * np.pi)


def peak_sensitivity(loop: DelayedTF) -> tuple[float, float]:
    """(Ms, frequency in Hz): the maximum of |S(j omega)| over frequency."""
    w = frequency_grid_rad_s(loop)
    mag = _abs_s(loop, w)
    i = int(np.argmax(mag))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
    if hi > lo:
        res = minimize_scalar(
            lambda x: -_abs_s(loop, x)[0],
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-10 * hi},
        )
        if -res.fun > mag[i]:
            return float(-res.fun), float(res.x / (2 * np.pi))
    return float(mag[i]), float(w[i] / (2 * np.pi))
