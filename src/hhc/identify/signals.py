"""The two standard identification tests as command programs (Sec. III-A, Figs. 6-7 and 9).

- :class:`PulseDesign`: the hydraulic test on the standing machine. Valve pulses up and
  down at rising amplitudes, each up pulse followed by an equal down pulse so that the net
  cylinder displacement stays near zero, with rests between. It shows the valve's static
  flow curve (Eq. 21 with a dead band: velocity = k_hydr (|u| - dead band) sign u), the
  transport delay (Eq. 23) and the valve's second-order dynamics (Eq. 22).
- :class:`MultisineDesign`: the closed-loop excitation test, the paper's Fig. 9 sine sweep
  done in one run. A weak P controller holds the header while a periodic multisine excites
  it: on the height reference below ``split_hz`` and added to the valve command from
  ``split_hz`` to ``f_max_hz``. All tones are harmonics of 1 / ``period_s``, so that the
  response to them is periodic too: averaging over the periods keeps only what the known
  excitation caused (the identification's instrument, :func:`hhc.identify.plant.frequency_response`).

Both programs are written in the logger's own command unit (e.g. valve current in A or a
normalised command), and a seeded random phase makes the multisine's crest factor low.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from hhc.errors import InputError, check_number

__all__ = ["PulseDesign", "MultisineDesign", "pulse_program", "multisine_program"]


@dataclass(frozen=True)
class PulseDesign:
    """The standing-machine valve pulse test.

    Attributes
    ----------
    max_command : float
        Largest pulse amplitude, in the valve command's unit (e.g. A). The amplitudes are
        ``max_command * i / n_levels`` for i = 1..n_levels, so the small ones probe the dead
        band and the large ones the flow gain.
    n_levels : int
        Number of amplitudes.
    pulse_s : float
        Duration of each up pulse and of its down pulse, s (long enough for the valve and
        the delay to settle: several times the delay).
    rest_s : float
        Rest between pulses, s (lets the header and the body settle).
    lead_s : float
        Rest at the start, s (the log's baseline).
    sample_period_s : float
        Sample period of the written program, s.
    """

    max_command: float = 1.0
    n_levels: int = 8
    pulse_s: float = 0.8
    rest_s: float = 1.5
    lead_s: float = 2.0
    sample_period_s: float = 0.01

    def __post_init__(self) -> None:
        check_number("max_command", self.max_command, low=0.0, strict=True)
        check_number("pulse_s", self.pulse_s, low=0.0, strict=True)
        check_number("rest_s", self.rest_s, low=0.0)
        check_number("lead_s", self.lead_s, low=0.0)
        check_number("sample_period_s", self.sample_period_s, low=0.0, strict=True)
        if not isinstance(self.n_levels, int) or self.n_levels < 2:
            raise InputError(f"n_levels = {self.n_levels!r}: expected an integer >= 2")

    @property
    def amplitudes(self) -> np.ndarray:
        """The pulse amplitudes, command units."""
        return self.max_command * np.arange(1, self.n_levels + 1) / self.n_levels

    @property
    def duration_s(self) -> float:
        """Length of the program, s."""
        return self.lead_s + self.n_levels * 2 * (self.pulse_s + self.rest_s) + self.rest_s

    def describe(self) -> dict[str, Any]:
        """The design as JSON-ready data (amplitudes, timing, duration)."""
        return {
            "test": "pulse",
            **asdict(self),
            "amplitudes": [float(a) for a in self.amplitudes],
            "duration_s": self.duration_s,
            "columns": ["time_s", "valve_cmd"],
        }


def pulse_program(design: PulseDesign | None = None) -> pd.DataFrame:
    """The pulse test's valve command at ``design.sample_period_s``: columns time_s, valve_cmd."""
    d = design or PulseDesign()
    t = np.arange(int(math.floor(d.duration_s / d.sample_period_s)) + 1) * d.sample_period_s
    u = np.zeros_like(t)
    start = d.lead_s
    for a in d.amplitudes:
        for sign in (1.0, -1.0):
            on = (t >= start - 1e-9) & (t < start + d.pulse_s - 1e-9)
            u[on] = sign * a
            start += d.pulse_s + d.rest_s
    return pd.DataFrame({"time_s": t, "valve_cmd": u})


@dataclass(frozen=True)
class MultisineDesign:
    """The closed-loop multisine excitation test (the paper's Fig. 9 test in one run).

    Attributes
    ----------
    period_s : float
        Period of the multisine, s; its tones are harmonics k / period_s. The
        identification needs it (``hhc identify --period``).
    periods : int
        Number of periods after the first (transient) one; ``periods + 1`` are played.
    f_min_hz, split_hz, f_max_hz : float
        Tones from f_min_hz to split_hz go on the height reference, from split_hz to
        f_max_hz on the valve command (Hz). Both sets are log-spaced harmonics.
    n_ref_tones, n_valve_tones : int
        Number of log-spaced tones of each part (fewer if two round to the same harmonic).
    mode_band_hz : tuple of float
        Band where every harmonic is excited on the valve (Hz): the lightly damped poles and
        zeros of Eq. (20) lie at 1.3-2 Hz, and a nearly cancelling pole-zero pair is only
        resolved by a dense set of tones.
    mode_band_gain : float
        Factor on the stroke of the tones inside ``mode_band_hz``.
    ref_tone_m : float
        Amplitude of each reference tone, m.
    tone_stroke_m : float
        Cylinder stroke amplitude each valve tone is sized for, m: the tone's command
        amplitude is ``tone_stroke_m * 2 pi f / k_hydr``, so the stroke per tone is flat.
    k_hydr : float
        Valve gain the valve tones are sized with, m/s per command unit (from the pulse
        test; the default is the paper's 0.032 m/s/A).
    height_set_m : float
        Reference height the multisine is added to, m.
    kp : float
        Gain of the weak P controller that holds the header, command units per m of height
        error (stated in the design; the machine's own controller runs it).
    sample_period_s : float
        Sample period of the written program, s (an integer number per period).
    seed : int
        Seed of the random tone phases.
    """

    period_s: float = 20.0
    periods: int = 30
    f_min_hz: float = 0.05
    split_hz: float = 0.5
    f_max_hz: float = 6.0
    n_ref_tones: int = 8
    n_valve_tones: int = 40
    mode_band_hz: tuple[float, float] = (1.0, 3.0)
    mode_band_gain: float = 3.0
    ref_tone_m: float = 0.004
    tone_stroke_m: float = 0.0004
    k_hydr: float = 0.032
    height_set_m: float = 0.3
    kp: float = 3.0
    sample_period_s: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("period_s", "f_min_hz", "split_hz", "f_max_hz", "sample_period_s", "k_hydr"):
            check_number(name, getattr(self, name), low=0.0, strict=True)
        for name in ("ref_tone_m", "tone_stroke_m", "kp", "mode_band_gain"):
            check_number(name, getattr(self, name), low=0.0)
        check_number("height_set_m", self.height_set_m)
        for name in ("periods", "n_ref_tones", "n_valve_tones"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 2:
                raise InputError(f"{name} = {value!r}: expected an integer >= 2")
        if not self.f_min_hz < self.split_hz < self.f_max_hz:
            raise InputError(
                f"f_min_hz, split_hz, f_max_hz = {self.f_min_hz}, {self.split_hz}, "
                f"{self.f_max_hz}: expected f_min_hz < split_hz < f_max_hz"
            )
        if self.f_max_hz >= 0.5 / self.sample_period_s:
            raise InputError(
                f"f_max_hz = {self.f_max_hz}: expected below the Nyquist frequency "
                f"{0.5 / self.sample_period_s:g} Hz of sample_period_s"
            )
        n = self.period_s / self.sample_period_s
        if abs(n - round(n)) > 1e-6:
            raise InputError(
                f"period_s = {self.period_s}: expected an integer multiple of sample_period_s "
                f"= {self.sample_period_s}"
            )
        if self.f_min_hz < 1.0 / self.period_s - 1e-12:
            raise InputError(
                f"f_min_hz = {self.f_min_hz}: expected >= 1 / period_s = {1 / self.period_s:g} Hz"
            )

    def _lines(self, lo_hz: float, hi_hz: float, n: int) -> np.ndarray:
        k = np.unique(np.round(np.geomspace(lo_hz, hi_hz, n) * self.period_s).astype(int))
        return k[k >= 1]

    @property
    def ref_lines(self) -> np.ndarray:
        """Harmonic numbers k of the reference tones (f = k / period_s)."""
        k = self._lines(self.f_min_hz, self.split_hz, self.n_ref_tones)
        return k[k < self.split_hz * self.period_s]

    @property
    def valve_lines(self) -> np.ndarray:
        """Harmonic numbers of the valve tones."""
        k = self._lines(self.split_hz, self.f_max_hz, self.n_valve_tones)
        lo, hi = self.mode_band_hz
        dense = np.arange(
            int(math.ceil(lo * self.period_s)), int(math.floor(hi * self.period_s)) + 1
        )
        k = np.union1d(
            k,
            dense[
                (dense > self.split_hz * self.period_s) & (dense <= self.f_max_hz * self.period_s)
            ],
        )
        return k[~np.isin(k, self.ref_lines)]

    @property
    def lines(self) -> np.ndarray:
        """All excited harmonic numbers, ascending."""
        return np.union1d(self.ref_lines, self.valve_lines)

    @property
    def duration_s(self) -> float:
        """Length of the program: the transient period plus ``periods``, s."""
        return (self.periods + 1) * self.period_s

    def describe(self) -> dict[str, Any]:
        """The design as JSON-ready data."""
        f_r, f_v = self.ref_lines / self.period_s, self.valve_lines / self.period_s
        return {
            "test": "multisine",
            **asdict(self),
            "reference_tones_hz": [float(f_r[0]), float(f_r[-1]), int(f_r.size)],
            "valve_tones_hz": [float(f_v[0]), float(f_v[-1]), int(f_v.size)],
            "duration_s": self.duration_s,
            "columns": ["time_s", "height_ref_m", "valve_cmd"],
            "procedure": (
                f"hold the header with a P controller of about {self.kp:g} command units per m; "
                "follow height_ref_m and add valve_cmd to the controller's valve command; "
                "log time_s, valve_cmd (the total), cylinder_pos_m, height_m, height_ref_m"
            ),
        }


def _tones(
    t: np.ndarray, lines: np.ndarray, amps: np.ndarray, period_s: float, phases
) -> np.ndarray:
    w = 2 * np.pi * lines / period_s
    return (amps[:, None] * np.cos(w[:, None] * t[None, :] + phases[:, None])).sum(axis=0)


def multisine_program(design: MultisineDesign | None = None) -> pd.DataFrame:
    """The closed-loop test program: columns time_s, height_ref_m, valve_cmd (the part to add
    to the controller's command), periodic with ``design.period_s``."""
    d = design or MultisineDesign()
    rng = np.random.default_rng(d.seed)
    n = int(round(d.duration_s / d.sample_period_s))
    t = np.arange(n) * d.sample_period_s
    kr, kv = d.ref_lines, d.valve_lines
    ph_r = rng.uniform(0, 2 * np.pi, kr.size)
    ph_v = rng.uniform(0, 2 * np.pi, kv.size)
    amp_r = np.full(kr.size, d.ref_tone_m)
    lo, hi = d.mode_band_hz
    f_v = kv / d.period_s
    boost = np.where((f_v >= lo) & (f_v <= hi), d.mode_band_gain, 1.0)
    amp_v = boost * d.tone_stroke_m * (2 * np.pi * f_v) / d.k_hydr
    ref = d.height_set_m + _tones(t, kr, amp_r, d.period_s, ph_r)
    valve = _tones(t, kv, amp_v, d.period_s, ph_v)
    return pd.DataFrame({"time_s": t, "height_ref_m": ref, "valve_cmd": valve})
