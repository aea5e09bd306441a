"""The closed-loop Bode plot from simulated sine sweeps (Sec. III-B, Fig. 9).

One closed loop per frequency with a sinusoidal reference on level ground; gain and phase
of the height against the reference are fitted over whole cycles after settling and set
beside the linear closed-loop frequency response T(j omega) of the case's plant model with
the delay exact.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from hhc.controllers.pid import PID
from hhc.models.delayed import DelayedTF
from hhc.scenarios.case import Case
from hhc.sim import StepConfig, prepare

__all__ = ["SineSweepResult", "linear_loop", "loop_parts", "run_sine_sweep"]

Progress = Callable[[str, int, int], None]


@dataclass(frozen=True, eq=False)
class SineSweepResult:
    """Closed-loop gain and phase per frequency: simulated, and linear with exact delay."""

    frequency_hz: np.ndarray
    sim_gain_db: np.ndarray
    sim_phase_deg: np.ndarray
    linear_gain_db: np.ndarray
    linear_phase_deg: np.ndarray
    diverged_at_s: tuple[float | None, ...]
    curve_frequency_hz: np.ndarray
    curve_gain_db: np.ndarray
    curve_phase_deg: np.ndarray

    @property
    def gain_error_db(self) -> np.ndarray:
        return self.sim_gain_db - self.linear_gain_db

    @property
    def phase_error_deg(self) -> np.ndarray:
        return (self.sim_phase_deg - self.linear_phase_deg + 180.0) % 360.0 - 180.0

    def to_dataframe(self) -> Any:
        """A pandas frame, one row per sweep frequency."""
        import pandas as pd

        return pd.DataFrame(
            {
                "frequency_hz": self.frequency_hz,
                "sim_gain_db": self.sim_gain_db,
                "sim_phase_deg": self.sim_phase_deg,
                "linear_gain_db": self.linear_gain_db,
                "linear_phase_deg": self.linear_phase_deg,
                "gain_error_db": self.gain_error_db,
                "phase_error_deg": self.phase_error_deg,
            }
        )


def loop_parts(case: Case) -> tuple[PID, DelayedTF]:
    """The case's P/PI/PID controller and its actuator path A (delay and optional valve,
    velocity command -> cylinder velocity) for the linear analysis."""
    return case.pid, case.actuator_path


def linear_loop(case: Case) -> DelayedTF:
    """The loop C(s) A(s) P(s) the sweep is compared with (A: delay and optional valve)."""
    pid, act = loop_parts(case)
    return act * pid.tf() * case.plant.tf


def _fit_sine(t: np.ndarray, y: np.ndarray, f_hz: float) -> complex:
    w = 2 * np.pi * f_hz
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), t - t.mean()])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(coef[0], coef[1])  # y ~ Im(X e^{jwt}) with X = a + j b


def run_sine_sweep(case: Case, progress: Progress | None = None) -> SineSweepResult:
    """Run the case's ``[sweep]`` table: one closed loop per frequency (see the module)."""
    sw = case.spec.sweep
    assert sw is not None
    h0 = case.height_m
    freqs = np.asarray(sw.frequencies_hz, dtype=float)
    loop_tf = linear_loop(case)
    gains, phases, div = [], [], []
    for i, f in enumerate(freqs):
        settle = max(sw.settle_cycles / f, sw.settle_min_s)
        duration = settle + sw.measure_cycles / f
        step = StepConfig(
            duration_s=round(duration / case.step.dt_s) * case.step.dt_s, dt_s=case.step.dt_s
        )
        loop = prepare(case.sim_plant, case.controller, case.actuator, case.sensor, step)
        amp = sw.amplitude_m
        res = loop.run(
            lambda t, f=f, amp=amp: h0 + amp * np.sin(2 * np.pi * f * t),
            seed=case.seed,
            band_m=case.band_m,
        )
        if res.diverged:
            div.append(res.diverged_at_s)
            gains.append(np.nan)
            phases.append(np.nan)
        else:
            div.append(None)
            keep = res.t_s >= step.duration_s - sw.measure_cycles / f
            x_out = _fit_sine(res.t_s[keep], res.h_m[keep], f)
            x_in = _fit_sine(res.t_s[keep], res.h_ref_m[keep], f)
            ratio = x_out / x_in
            gains.append(20 * np.log10(abs(ratio)))
            phases.append(np.degrees(np.angle(ratio)))
        if progress:
            progress(case.name, i + 1, len(freqs))
    # the linear closed loop on a dense grid that contains the sweep frequencies
    dense = np.unique(np.concatenate([freqs, np.geomspace(freqs.min(), freqs.max(), 600)]))
    t_dense = loop_tf.freqresp(2 * np.pi * dense)
    t_dense = t_dense / (1 + t_dense)
    phase_dense = np.degrees(np.unwrap(np.angle(t_dense)))
    at = np.searchsorted(dense, freqs)
    lin_phase = phase_dense[at]
    # put the simulated phase on the same branch as the linear one
    sim_phase = lin_phase + ((np.asarray(phases) - lin_phase + 180.0) % 360.0 - 180.0)
    return SineSweepResult(
        freqs,
        np.asarray(gains),
        sim_phase,
        20 * np.log10(np.abs(t_dense[at])),
        lin_phase,
        tuple(div),
        dense,
        20 * np.log10(np.abs(t_dense)),
        phase_dense,
    )
