"""Step size from a tolerance: the largest integration step whose error in h meets ``tol_m``.

``dt_s = "auto"`` (a scenario) or :class:`~hhc.sim.config.AutoStep` (:func:`hhc.sim.simulate`)
runs the whole run at the candidate steps

    dt_0 = the largest step <= the upper bound that divides the run's grid, dt_j = dt_0 / 2^j,

and compares successive runs at every sample of the finer one, the coarser series linear
between its samples: D_j = max |h_j - h_{j+1}| (height above ground, m). So the estimate
covers the series as plots and metrics read it (max error, peaks), not only its samples:
where the ground has a corner between two samples, the line between them cuts it by up to
|change of slope| dt / 4, and that, not the integration, can set the step (the blocks of
``tests/test_step_size.py`` at 1.7 m/s: 0.39 ms for 1e-4 m, while the samples alone are
within 6e-9 m). With a ratio r per halving,

    error(h_j) = sum of D_i over i >= j = D_j r / (r - 1),

the Richardson estimate of run j's error against the continuous loop (the limit dt -> 0).
The ratio is **observed**, never assumed: r = min(D_j / D_{j+1}, D_{j-1} / D_j, 2^p), the
smaller of the forward and the backward ratio around run j, capped at 2^p where p is the
highest order the loop can have:

- p = 4 (RK4) for a loop whose inputs are smooth (flat ground, a constant reference, no
  feedforward) and which has no switching inside a step;
- p = 2 where a kink falls inside a step unlocated: a current or velocity limit, the valve
  dead band, the P dead zone, the nonlinear plant's cylinder end stops, or an input read
  at the grid and linear in between (terrain, a reference step, a feedforward command),
  whose corners fall between samples.

Where the loop switches inside steps (a limit, the dead band, the dead zone), the estimate
is doubled (:data:`SWITCH_MARGIN`): a crossing shorter than a step is missed alike by the two
runs compared, so their difference cannot show it until the step resolves it (on the
nonlinear loop of the tests, a binding velocity limit and the dead band, an estimate from
the samples alone gave 9.1e-7 m against a real error of 9.8e-7 m at 3.125 ms).

An observed ratio <= 1 (no convergence: a run too coarse) gives no estimate. Differences
below :data:`ROUNDING_M` (1e-12 m) at two successive halvings are rounding: the runs agree,
the estimate is the larger difference (a sampled controller on the exact-ZOH linear plant,
a loop at rest).
The chosen step is the largest dt_j with estimate <= ``tol_m``: it needs the runs at
dt_j / 2 and dt_j / 4, so the search costs about 2 x 4 = 8 runs at the chosen step (the
series of a geometric sum), plus the run itself.

A run that diverges at a candidate step and not at the next is not accurate: the search
goes on to smaller steps. When two successive steps both diverge, at times within two
coarse steps (or 2 %) of each other, the loop itself is unstable: the finer step is
chosen and the run is reported diverged, with no error estimate.

Bounds: the upper bound is :data:`MAX_DT_S` (and the delay, for a continuous controller),
and the candidates divide the run's duration, the controller's and the sensor's periods and
a reference step's time (so that every sample and the step fall on the output grid). The
lower bound is :data:`MIN_DT_S`, or the step that keeps a candidate run at
:data:`MAX_AUTO_STEPS` steps; if the tolerance is not met there, :class:`InputError`.

The estimate is of the error of the output series (its samples t = k dt and the lines
between them, checked at the midpoints), against the continuous loop with the same inputs:
``tests/test_step_size.py`` checks it against :mod:`hhc.sim.reference`, which shares no
discretisation with the engine. It is an asymptotic estimate, not a bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from hhc.errors import InputError
from hhc.sim.config import (
    DEFAULT_TOL_M,
    TOL_RANGE_M,
    ActuatorConfig,
    AutoStep,
    ControllerConfig,
    SensorConfig,
    check_tol,
)
from hhc.sim.result import SimulationResult

__all__ = [
    "StepChoice",
    "describe_choice",
    "choose_step",
    "largest_step",
    "assumed_order",
    "switches",
    "SWITCH_MARGIN",
    "step_bounds",
    "simulate_auto",
    "DEFAULT_TOL_M",
    "TOL_RANGE_M",
    "MAX_DT_S",
    "MIN_DT_S",
    "MAX_AUTO_STEPS",
    "ROUNDING_M",
]

#: Largest candidate step, s.
MAX_DT_S = 0.05
#: Smallest candidate step, s.
MIN_DT_S = 1e-5
#: Differences between runs below this are rounding (m): runs that agree to it at two
#: successive halvings are exact (e.g. a sampled controller on the exact ZOH linear plant).
ROUNDING_M = 1e-12
#: Factor on the estimate of a loop that switches inside steps (limits, dead band, dead
#: zone): a crossing shorter than a step is missed alike by the runs it is compared between.
SWITCH_MARGIN = 2.0
#: Steps of the finest candidate run at most (bounds its memory: about 200 MB of series).
MAX_AUTO_STEPS = 2_000_000


@dataclass(frozen=True)
class StepChoice:
    """The step chosen from a tolerance and how (see the module docstring).

    Attributes
    ----------
    dt_s : float
        The chosen integration step, s.
    tol_m : float
        The tolerance on the error in h, m.
    error_estimate_m : float or None
        Richardson estimate (times ``margin``) of the chosen run's max error in h against
        the continuous loop, the series linear between samples, m (None for a loop that
        diverges at every step tried).
    observed_order : float or None
        log2 of the observed ratio used (before the cap); None when the differences were 0.
    max_order : int
        The highest order assumed (4, or 2 for a loop with unlocated kinks).
    steps_s : tuple of float
        Every step run, largest first, s.
    differences_m : tuple of float
        D_j = max |h_j - h_{j+1}| between successive runs, m (inf: one of them diverged).
    diverged : bool
        The loop diverged at two successive steps: it is unstable, not the step.
    margin : float
        The factor in the estimate: 1, or :data:`SWITCH_MARGIN` for a loop that switches
        inside steps.
    """

    dt_s: float
    tol_m: float
    error_estimate_m: float | None
    observed_order: float | None
    max_order: int
    steps_s: tuple[float, ...]
    differences_m: tuple[float, ...]
    diverged: bool = False
    margin: float = 1.0

    @property
    def runs(self) -> int:
        """Candidate runs made (the run at the chosen step is made once more)."""
        return len(self.steps_s)

    def to_dict(self) -> dict[str, Any]:
        """The choice for JSON (finite numbers or None)."""

        def num(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "dt_s": self.dt_s,
            "tol_m": self.tol_m,
            "error_estimate_m": num(self.error_estimate_m),
            "observed_order": num(self.observed_order),
            "max_order": self.max_order,
            "steps_tried_s": list(self.steps_s),
            "differences_m": [num(d) for d in self.differences_m],
            "runs": self.runs,
            "diverged": self.diverged,
            "margin": self.margin,
        }

    def describe(self) -> str:
        """One line for tables: step, estimate, tolerance (:func:`describe_choice`)."""
        return describe_choice(self.to_dict())


def describe_choice(choice: Mapping[str, Any]) -> str:
    """One line from :meth:`StepChoice.to_dict`: the step, the estimate and the tolerance."""
    steps = choice["steps_tried_s"]
    if choice["diverged"]:
        return (
            f"dt_s = auto: {choice['dt_s']:.6g} s (the loop diverges at every step from "
            f"{steps[-2]:.6g} s on; no error estimate)"
        )
    return (
        f"dt_s = auto: {choice['dt_s']:.6g} s, estimated max error in h "
        f"{choice['error_estimate_m']:.2g} m <= tol {choice['tol_m']:.2g} m (step doubling "
        f"from {steps[0]:.6g} s, {choice['runs']} runs)"
    )


def largest_step(
    upper_s: float, multiples: Mapping[str, float], *, max_divisor: int = 100_000
) -> float:
    """The largest step <= ``upper_s`` of which every value of ``multiples`` (s) is an
    integer multiple (to 1e-11 relative); :class:`InputError` naming them if none is found
    among ``min(multiples) / m`` for m <= ``max_divisor``."""
    values = {k: float(v) for k, v in multiples.items() if v is not None and v > 0.0}
    if not values:
        return float(upper_s)
    base = min(values.values())
    m = max(1, math.ceil(base / upper_s * (1.0 - 1e-12)))
    while m <= max_divisor:
        d = base / m
        if all(abs(v / d - round(v / d)) <= 1e-11 * max(1.0, v / d) for v in values.values()):
            return d
        m += 1
    named = ", ".join(f"{k} = {v:g} s" for k, v in values.items())
    raise InputError(
        f"dt_s = 'auto': no step <= {upper_s:g} s divides {named}; expected values with a "
        "common divisor (or a fixed dt_s)"
    )


def step_bounds(
    duration_s: float,
    controller: ControllerConfig,
    actuator: ActuatorConfig,
    sensor: SensorConfig,
    *,
    max_dt_s: float = MAX_DT_S,
    extra_multiples: Mapping[str, float] | None = None,
) -> tuple[float, float]:
    """(largest candidate, smallest step allowed), s, for a run of ``duration_s``.

    The largest candidate is <= ``max_dt_s``, the duration and (continuous controller) a
    positive delay, and divides the duration, the controller's and the sensor's periods and
    ``extra_multiples``. Refuses a sensor that would sample every step (noise or a
    low-pass without ``period_s``): the step would change the run itself.
    """
    if sensor.period_s is None and (
        sensor.noise_std_m > 0.0 or sensor.lowpass_cutoff_hz is not None
    ):
        raise InputError(
            f"dt_s = 'auto' with sensor.noise_std_m = {sensor.noise_std_m:g} m"
            + (
                f", lowpass_cutoff_hz = {sensor.lowpass_cutoff_hz:g} Hz"
                if sensor.lowpass_cutoff_hz is not None
                else ""
            )
            + " and no sensor.period_s: such a sensor samples every step, so the step would "
            "change the run; expected a sensor.period_s in s (or a fixed dt_s)"
        )
    period = 0.0 if controller.period_s is None else float(controller.period_s)
    upper = min(float(max_dt_s), float(duration_s))
    if period == 0.0 and actuator.delay_s > 0.0:
        upper = min(upper, float(actuator.delay_s))  # a continuous controller needs dt <= T
    multiples: dict[str, float] = {"duration_s": float(duration_s)}
    if period > 0.0:
        multiples["controller.period_s"] = period
    if sensor.period_s is not None:
        multiples["sensor.period_s"] = float(sensor.period_s)
    multiples.update(extra_multiples or {})
    top = largest_step(upper, multiples)
    low = max(MIN_DT_S, float(duration_s) / MAX_AUTO_STEPS)
    return top, low


def assumed_order(
    controller: ControllerConfig,
    actuator: ActuatorConfig,
    *,
    smooth_inputs: bool,
    nonlinear: bool,
) -> int:
    """The highest convergence order the step search assumes: 4 (RK4) for a smooth loop,
    2 where a kink falls inside a step unlocated (see the module docstring)."""
    kinks = (
        math.isfinite(actuator.current_limit_a)
        or math.isfinite(actuator.velocity_limit_m_s)
        or actuator.dead_band_a > 0.0
        or controller.dead_zone_m > 0.0
        or nonlinear
    )
    return 2 if kinks or not smooth_inputs else 4


def switches(controller: ControllerConfig, actuator: ActuatorConfig) -> bool:
    """True if the loop switches inside steps unlocated: a current or velocity limit, the
    valve dead band or the P dead zone (the estimate gets :data:`SWITCH_MARGIN`)."""
    return (
        math.isfinite(actuator.current_limit_a)
        or math.isfinite(actuator.velocity_limit_m_s)
        or actuator.dead_band_a > 0.0
        or controller.dead_zone_m > 0.0
    )


@dataclass(frozen=True)
class _Run:
    """What the search keeps of a candidate run: its heights and divergence."""

    h_m: np.ndarray
    diverged: bool
    diverged_at_s: float | None


def _difference(coarse: _Run, fine: _Run) -> float:
    """max |h_coarse - h_fine| at the fine run's samples, the coarse series linear between
    its samples (inf if only one of them diverged)."""
    if coarse.diverged != fine.diverged:
        return math.inf
    n = min(coarse.h_m.size, (fine.h_m.size + 1) // 2)
    if n == 0:
        return math.inf
    hc, hf = coarse.h_m[:n], fine.h_m[: 2 * n - 1]
    at_samples = np.max(np.abs(hc - hf[::2]))
    if n == 1:
        return float(at_samples)
    between = np.max(np.abs(0.5 * (hc[:-1] + hc[1:]) - hf[1::2]))
    return float(max(at_samples, between))


def _estimate(diffs: list[float], i: int, max_order: int) -> tuple[float, float | None]:
    """(error estimate of run i, observed order) from D_{i-1}, D_i, D_{i+1}."""
    d = diffs[i]
    if not math.isfinite(d):
        return math.inf, None
    if d <= ROUNDING_M and diffs[i + 1] <= ROUNDING_M:  # agree to rounding: no ratio to see
        return max(d, diffs[i + 1]), None
    ratios = [diffs[i] / diffs[i + 1] if diffs[i + 1] > 0.0 else math.inf]
    if i >= 1:
        ratios.append(diffs[i - 1] / d)
    r_obs = min(ratios)
    if not r_obs > 1.0:
        return math.inf, None
    observed = math.log2(r_obs) if math.isfinite(r_obs) else None
    r = min(r_obs, 2.0**max_order)
    return d * r / (r - 1.0), observed


def _both_diverged(a: _Run, b: _Run, dt_coarse: float) -> bool:
    if not (a.diverged and b.diverged) or a.diverged_at_s is None or b.diverged_at_s is None:
        return False
    return abs(a.diverged_at_s - b.diverged_at_s) <= max(2.0 * dt_coarse, 0.02 * a.diverged_at_s)


def choose_step(
    run: Callable[[float], SimulationResult],
    dt_top_s: float,
    tol_m: float = DEFAULT_TOL_M,
    *,
    max_order: int = 4,
    dt_min_s: float = MIN_DT_S,
    margin: float = 1.0,
) -> StepChoice:
    """Step doubling from ``dt_top_s`` down (see the module docstring).

    ``run(dt_s)`` is the whole run at step ``dt_s``; the Richardson estimate is multiplied
    by ``margin`` (see :func:`switches`). Returns the :class:`StepChoice`;
    raises :class:`InputError` if ``tol_m`` is not met at any step whose two halvings are
    >= ``dt_min_s``.
    """
    tol = check_tol(tol_m)
    steps: list[float] = []
    kept: list[_Run] = []
    diffs: list[float] = []
    best = (math.inf, math.nan)
    dt = float(dt_top_s)
    while dt >= dt_min_s * (1.0 - 1e-12):
        res = run(dt)
        steps.append(dt)
        kept = [*kept[-1:], _Run(np.asarray(res.h_m), bool(res.diverged), res.diverged_at_s)]
        if len(kept) == 2:
            if _both_diverged(kept[0], kept[1], steps[-2]):
                return StepChoice(
                    dt, tol, None, None, max_order, tuple(steps), tuple(diffs), True, margin
                )
            diffs.append(_difference(kept[0], kept[1]))
        if len(diffs) >= 2:
            i = len(diffs) - 2
            est, observed = _estimate(diffs, i, max_order)
            est *= margin
            if est < best[0]:
                best = (est, steps[i])
            if est <= tol:
                return StepChoice(
                    steps[i],
                    tol,
                    est,
                    observed,
                    max_order,
                    tuple(steps),
                    tuple(diffs),
                    False,
                    margin,
                )
        dt *= 0.5
    if len(steps) < 3:
        raise InputError(
            f"dt_s = 'auto': the largest step {dt_top_s:g} s leaves fewer than three steps "
            f"down to the smallest, {dt_min_s:g} s; expected a longer run (or a fixed dt_s)"
        )
    if math.isfinite(best[0]):
        at = f"; best estimate {best[0]:.2g} m at dt_s = {best[1]:g} s"
        expected = f"tol_m >= {best[0]:.2g} m"
    else:
        at, expected = "; the runs did not converge", "a larger tol_m"
    raise InputError(
        f"tol_m = {tol:g} m: not met by any step from {steps[0]:g} s down to {steps[-3]:g} s "
        f"(runs down to {steps[-1]:g} s){at}; expected {expected} (at most "
        f"{TOL_RANGE_M[1]:g} m) or a fixed dt_s"
    )


def simulate_auto(
    plant: Any,
    controller: ControllerConfig,
    actuator: ActuatorConfig | None,
    sensor: SensorConfig | None,
    step: AutoStep,
    **run_kwargs: Any,
) -> SimulationResult:
    """:func:`hhc.sim.simulate` with the step chosen for ``step.tol_m`` (module docstring).

    The reference must be a number, None or a callable of t_s (an array or a feedforward
    command is given on one grid and cannot follow the step). The result carries the
    :class:`StepChoice` as ``step_choice``.

    Examples
    --------
    >>> import hhc, numpy as np
    >>> from hhc.sim import AutoStep, ControllerConfig
    >>> res = hhc.simulate("published", ControllerConfig(), step=AutoStep(10.0, tol_m=1e-5),
    ...                    reference_m=lambda t: 0.1 * np.clip(t - 1.0, 0.0, 1.0))
    >>> res.dt_s == res.step_choice.dt_s, res.step_choice.error_estimate_m <= 1e-5
    (True, True)
    """
    from hhc.sim.engine import as_plant, prepare
    from hhc.sim.plant import NonlinearPlant

    plant = as_plant(plant)
    actuator = actuator or ActuatorConfig()
    sensor = sensor or SensorConfig()
    ref = run_kwargs.get("reference_m")
    if ref is not None and not callable(ref) and np.ndim(ref) != 0:
        raise InputError(
            "reference_m is an array with an AutoStep: expected a number or a callable of "
            "t_s (the step, and so the samples, are not known in advance)"
        )
    if run_kwargs.get("feedforward_m_s") is not None:
        raise InputError(
            "feedforward_m_s with an AutoStep: expected a fixed StepConfig (the command is "
            "given on one grid of samples)"
        )
    top, low = step_bounds(step.duration_s, controller, actuator, sensor, max_dt_s=step.max_dt_s)
    smooth = run_kwargs.get("terrain") is None and (ref is None or not callable(ref))
    order = assumed_order(
        controller, actuator, smooth_inputs=smooth, nonlinear=isinstance(plant, NonlinearPlant)
    )

    def run(dt_s: float) -> SimulationResult:
        return prepare(plant, controller, actuator, sensor, step.at(dt_s)).run(**run_kwargs)

    margin = SWITCH_MARGIN if switches(controller, actuator) else 1.0
    choice = choose_step(run, top, step.tol_m, max_order=order, dt_min_s=low, margin=margin)
    return replace(run(choice.dt_s), step_choice=choice)
