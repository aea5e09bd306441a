"""Tuned PI/PID: the most sensitivity bandwidth a PID buys under robustness limits.

Section IV-C says the PI of Eq. (30) was "tuned to maximize bandwidth" with the 0.3 s
delay, but not under which constraints. hhc states them: maximise a sensitivity
bandwidth (by default the -3 dB one, the first frequency at which |S| reaches 1/sqrt(2))
subject to

- closed-loop stability with the exact delay,
- peak sensitivity Ms <= ``ms_max`` (2.0 by default),
- delay margin >= ``delay_margin_min_s`` (0.1 s by default: the loop stays stable for a
  delay up to 0.4 s, the top of the robustness set),
- low-frequency rejection |S(j 2 pi f_r)| <= ``rejection_max_db`` at
  f_r = ``rejection_frequency_hz`` (-20 dB at 0.01 Hz by default).

Why -3 dB by default: the 0 dB bandwidth can be gamed. A loop that barely acts, with |S|
just below 1 over a wide band (derivative action on this integrating plant does that),
has a "bandwidth" wherever |S| first touches 1. The -3 dB bandwidth measures real
attenuation; both are reported.

The search runs on a fixed frequency grid with the delay exact (a seeded differential
evolution over log-gains); the winner is then re-analysed with the exact routines of
:mod:`hhc.analysis.limits`, whose numbers are the ones reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import differential_evolution

from hhc.analysis.frequency import BANDWIDTH_DEFINITIONS
from hhc.analysis.stability import stability
from hhc.controllers.pid import PID
from hhc.models.delayed import DelayedTF

__all__ = ["TuningResult", "tune_pid", "grid_metrics"]


@dataclass(frozen=True)
class TuningResult:
    """The tuned controller and the grid estimates the search used."""

    controller: PID
    bandwidth_hz: float
    ms: float
    delay_margin_s: float
    ms_max: float
    delay_margin_min_s: float


def grid_metrics(
    l_jw: np.ndarray, omega_rad_s: np.ndarray, open_loop_rhp: int = 0, level: float = 1.0
) -> tuple[bool, float, float, float]:
    """(stable, bandwidth Hz, Ms, delay margin s) of a loop sampled on a log grid.

    The bandwidth is the first grid frequency at which |S| reaches ``level``.

    Stability is the argument principle on the grid: the contour runs up the imaginary
    axis from ``omega_rad_s[0]`` and around an integrator at the origin by a small
    right-hand half circle (a half turn clockwise). The grid must start well below the
    loop's crossover and resolve its phase (steps below pi).
    """
    f = 1.0 + l_jw
    step = np.angle(f[1:] / f[:-1])
    if np.abs(step).max() > 0.75 * np.pi:
        return False, 0.0, np.inf, 0.0
    winding = (2.0 * step.sum() - np.pi) / (2.0 * np.pi)
    stable = open_loop_rhp - round(winding) == 0  # Z = P - N (counter-clockwise turns)
    s_mag = 1.0 / np.abs(f)
    ms = float(s_mag.max())
    above = np.flatnonzero(s_mag >= level)
    bw = float(omega_rad_s[above[0]] / (2 * np.pi)) if above.size else np.inf
    mag = np.abs(l_jw)
    cross = np.flatnonzero((mag[:-1] - 1.0) * (mag[1:] - 1.0) < 0)
    dm = np.inf
    for i in cross:
        pm = (np.pi + np.angle(l_jw[i])) % (2 * np.pi)  # extra phase lag that reaches -1
        dm = min(dm, pm / omega_rad_s[i])
    return bool(stable), bw, ms, float(dm)


def tune_pid(
    plant,
    actuator: DelayedTF,
    structure: str = "PI",
    ms_max: float = 2.0,
    delay_margin_min_s: float = 0.1,
    derivative_filter_s: float = 0.02,
    rejection_frequency_hz: float = 0.01,
    rejection_max_db: float = -20.0,
    objective: str = "S=-3dB",
    seed: int = 0,
) -> TuningResult:
    """Maximise the sensitivity bandwidth ``objective`` of C(s) A(s) P(s) over PI or PID gains.

    ``plant`` is a python-control system from cylinder velocity to height, ``actuator``
    the velocity-command path with its delay. Gains are searched over
    kp in [1e-3, 10], ki in [1e-4, 10], kd in [1e-4, 1] (log scale); ``seed`` makes the
    search deterministic.
    """
    if structure not in ("PI", "PID"):
        raise ValueError(f"structure = {structure!r}: expected 'PI' or 'PID'")
    level = BANDWIDTH_DEFINITIONS[objective]
    base = actuator * control.tf(plant)
    omega = np.geomspace(2 * np.pi * 1e-4, 2 * np.pi * 50.0, 6000)
    i_rej = int(np.searchsorted(omega, 2 * np.pi * rejection_frequency_hz))
    s_rej_max = 10.0 ** (rejection_max_db / 20.0)
    l0 = base.freqresp(omega)
    s = 1j * omega
    open_rhp = int(np.sum(base.poles().real > 1e-9))

    def controller(x: np.ndarray) -> PID:
        kp, ki = 10.0 ** x[0], 10.0 ** x[1]
        kd = 10.0 ** x[2] if structure == "PID" else 0.0
        return PID(kp, ki, kd, derivative_filter_s if kd else 0.0)

    def c_jw(c: PID) -> np.ndarray:
        out = c.kp + c.ki / s
        if c.kd:
            out = out + c.kd * s / (c.derivative_filter_s * s + 1.0)
        return out

    def violation(l_jw: np.ndarray) -> tuple[bool, float, float, float, float]:
        stable, bw, ms, dm = grid_metrics(l_jw, omega, open_rhp, level)
        s_rej = 1.0 / abs(1.0 + l_jw[i_rej])
        excess = (
            max(ms - ms_max, 0.0)
            + max(delay_margin_min_s - dm, 0.0)
            + max(s_rej / s_rej_max - 1.0, 0.0)
        )
        return stable, bw, ms, dm, excess

    def cost(x: np.ndarray) -> float:
        # feasibility first: any feasible point beats every infeasible one
        stable, bw, _, _, excess = violation(c_jw(controller(x)) * l0)
        if not stable:
            return 1e3
        if excess > 0:
            return 1.0 + excess
        return -min(bw, 50.0)

    bounds = [(-3.0, 1.0), (-4.0, 1.0)] + ([(-4.0, 0.0)] if structure == "PID" else [])
    res = differential_evolution(
        cost, bounds, seed=seed, tol=1e-8, maxiter=300, popsize=25, polish=False
    )
    x = np.array(res.x)
    # the penalty optimum can sit a hair outside the constraints: scale all gains down
    # (less gain lowers Ms and raises the delay margin) until it is inside
    for _ in range(400):
        stable, bw, ms, dm, excess = violation(c_jw(controller(x)) * l0)
        if stable and excess <= 0:
            break
        x = x - np.log10(1.002)
    best = controller(x)
    if not stable or excess > 0:
        raise RuntimeError(
            "no PID gains met the constraints (Ms, delay margin, rejection) on this loop"
        )
    if not stability(
        actuator * best.tf() * control.tf(plant)
    ).stable:  # the grid count, checked exactly
        raise RuntimeError(
            "the tuned PID's loop is unstable by the exact Nyquist count (the grid missed it)"
        )
    return TuningResult(best, bw, ms, dm, ms_max, delay_margin_min_s)
