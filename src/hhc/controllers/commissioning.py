"""Commissioning test: the controller measures its own machine's effective delay.

The look-ahead feedforward must issue its command the machine's delay early. The delay
of a real machine (transport delay of the hydraulics plus the valve's lag) is not the
nominal one (0.2-0.4 s in :mod:`hhc.studies.robustness`), so, as header-control systems
run a calibration routine, :func:`identify_delay` runs a short test on the standing machine
and fits the delay to what its own height sensor saw:

- the machine stands on level ground (speed 0), the feedback is off, and the valve gets a
  square wave of cylinder velocity command (``cycles`` periods of ``period_s``, sized so
  that the header swings ``swing_m`` peak to peak) after ``settle_s`` at rest;
- the height sensor (the scenario's: its noise, period and filter, seeded with ``seed``)
  records the header height, the raw readings as the controller gets them;
- the fit: the design model's response (the nominal plant, no delay) to the command,
  shifted by a delay D and scaled with an offset (least squares), D on a 2 ms grid over
  [0, ``max_delay_s``] then refined on 0.2 ms. The identified D is the delay that best
  lines the nominal model up with this machine: transport delay plus the valve's group
  delay plus the lag of the plant's own deviation from the model.

The test runs the simulated machine (:func:`hhc.sim.prepare` on the case's plant,
actuator and sensor), which is the "real" machine of the simulation: the identification
sees only the height readings, never the machine's parameters.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import control
import numpy as np

from hhc.errors import check_number

__all__ = ["DelayIdentification", "identify_delay"]


@dataclass(frozen=True)
class DelayIdentification:
    """Result of the commissioning test.

    delay_s : identified effective delay, s.
    gain : fitted scale of the design model's response (1: the model's gain is right).
    residual_m : RMS of the fit's residual, m (the sensor noise plus the model's mismatch).
    """

    delay_s: float
    gain: float
    residual_m: float


def _kinematic_gain(plant: control.TransferFunction) -> float:
    num = np.trim_zeros(np.asarray(plant.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(plant.den[0][0], dtype=float), "f")
    if abs(den[-1]) > 1e-12 * abs(den).max():
        return float(num[-1] / den[-1])  # no integrator: the static gain
    return float(num[-1] / den[-2])


def identify_delay(
    plant,
    actuator,
    sensor,
    controller_period_s: float | None,
    travel,
    height_m: float,
    design_tf: control.TransferFunction,
    dt_s: float,
    seed: int,
    *,
    period_s: float = 2.0,
    cycles: int = 4,
    swing_m: float = 0.08,
    settle_s: float = 1.0,
    max_delay_s: float = 1.0,
) -> DelayIdentification:
    """Run the commissioning test on ``plant`` / ``actuator`` / ``sensor`` (the machine as
    simulated) and fit its effective delay against ``design_tf`` (see the module)."""
    from hhc.sim import ControllerConfig, StepConfig, prepare

    check_number("period_s", period_s, low=0.0, strict=True)
    check_number("swing_m", swing_m, low=0.0, strict=True)
    check_number("max_delay_s", max_delay_s, low=0.0, strict=True)
    g = _kinematic_gain(design_tf)
    # a cylinder velocity amp for half a period moves the header g * amp * period / 2
    amp = swing_m / (abs(g) * 0.5 * period_s)
    n = int(round((settle_s + cycles * period_s + max_delay_s + 1.0) / dt_s))
    t = np.arange(n + 1) * dt_s
    on = (t >= settle_s) & (t < settle_s + cycles * period_s)
    u = np.where(on, amp * np.where(((t - settle_s) % period_s) < 0.5 * period_s, 1.0, -1.0), 0.0)
    open_loop = ControllerConfig(
        kind="pi", kp_m_s_per_m=0.0, ki_m_s_per_m_s=0.0, period_s=controller_period_s
    )
    loop = prepare(plant, open_loop, actuator, sensor, StepConfig(duration_s=n * dt_s, dt_s=dt_s))
    standing = dataclasses.replace(travel, speed_m_s=0.0)
    res = loop.run(height_m, None, standing, seed=seed, band_m=1.0, feedforward_m_s=u)
    every = max(1, int(round(sensor.period_s / dt_s))) if sensor.period_s else 1
    t_k, y_k = res.t_s[::every], res.h_measured_m[::every]
    model = np.asarray(
        control.forced_response(
            control.c2d(control.ss(design_tf), dt_s, method="zoh"), t, u
        ).outputs
    ).reshape(-1)

    def fit(d: float) -> tuple[float, np.ndarray]:
        basis = np.column_stack([np.interp(t_k - d, t, model, left=0.0), np.ones_like(t_k)])
        coef, *_ = np.linalg.lstsq(basis, y_k, rcond=None)
        r = y_k - basis @ coef
        return float(r @ r), coef

    grid = np.arange(0.0, max_delay_s + 1e-9, 0.002)
    i = int(np.argmin([fit(d)[0] for d in grid]))
    fine = np.arange(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)] + 1e-9, 0.0002)
    d = float(fine[int(np.argmin([fit(x)[0] for x in fine]))])
    sse, coef = fit(d)
    return DelayIdentification(d, float(coef[0]), float(np.sqrt(sse / t_k.size)))
