"""How much a run will cost, estimated before anything is allocated.

A duration, a terrain or a sweep can ask for more memory or time than the machine has.
These checks estimate the cost from the configuration alone and refuse, with the estimate
and the limit in one line, what is past a stated limit; a sweep between the confirmation
limit and the hard limit runs only when the user confirms (``hhc sweep --yes``).

The limits are stated here, once, and the README quotes them:

- :data:`MAX_STEPS`: integration steps of one run (each step records
  :data:`BYTES_PER_STEP` bytes of series);
- :data:`MAX_TERRAIN_SAMPLES`: samples of one generated or measured profile;
- :data:`CONFIRM_SWEEP_POINTS`: sweep points that need ``--yes``;
- :data:`MAX_SWEEP_POINTS`: sweep points refused outright (the plan holds every point).
"""

from __future__ import annotations

import math
from typing import Any

from hhc.errors import InputError

__all__ = [
    "MAX_STEPS",
    "BYTES_PER_STEP",
    "MAX_TERRAIN_SAMPLES",
    "CONFIRM_SWEEP_POINTS",
    "MAX_SWEEP_POINTS",
    "SECONDS_PER_POINT",
    "SECONDS_PER_STEP",
    "AUTO_STEP_RUNS",
    "check_steps",
    "check_terrain_samples",
    "check_sweep_size",
    "estimate_sweep_seconds",
    "human_seconds",
    "check_scenario_size",
]

#: Bytes a run holds per integration step: its recorded channels, ground inputs, noise and
#: the result's series (measured: 3 block-test cases of 1e7 steps each peak at 4.0 GB,
#: about 125 bytes per step and case kept, more while a run is built).
BYTES_PER_STEP = 200
#: Integration steps of one run: 2e7 (5.6 h at 1 ms, about 4 GB), far past any field run.
MAX_STEPS = 20_000_000
#: Samples of one terrain profile (8 bytes each, several copies while it is built): 1e8.
MAX_TERRAIN_SAMPLES = 100_000_000
#: Sweep points above which ``hhc sweep`` shows the size and the time and wants ``--yes``.
CONFIRM_SWEEP_POINTS = 100_000
#: Sweep points refused outright: the plan keeps every point's keys in memory.
MAX_SWEEP_POINTS = 5_000_000
#: Time of one sweep point besides its integration steps (design, loop analysis), s, and of
#: one integration step, s; measured on this project's 2-core machine with the PI of
#: Eq. (30): 0.03 s a point; a step 0.23 us on Eq. (20) and 0.45 us on the nonlinear model
#: with the valve, limits and dead band over ISO class C terrain at 1 ms (60 s runs, the
#: median of 5), so 0.45 us, the slower; a tuned design adds its tuning to every point.
SECONDS_PER_POINT = 0.03
SECONDS_PER_STEP = 0.45e-6
#: Runs' worth of 1 ms steps a ``dt_s = "auto"`` case costs (its step search: the runs down
#: to dt/4, a geometric sum of about 8 runs at the step dt it finds, and the run), counted
#: at 1 ms: an estimate for progress bars and sweep sizes (the step found may be larger).
AUTO_STEP_RUNS = 9.0


def human_seconds(seconds: float) -> str:
    """``42 s``, ``3.5 min``, ``2.1 h``, ``4.0 days``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def check_steps(name: str, duration_s: float, dt_s: float) -> int:
    """Refuse a run of more than :data:`MAX_STEPS` steps; returns the step count."""
    steps = duration_s / dt_s
    if not math.isfinite(steps) or steps > MAX_STEPS:
        gb = steps * BYTES_PER_STEP / 1e9
        raise InputError(
            f"{name} = {duration_s:g} s at dt_s = {dt_s:g} s is {steps:.3g} steps "
            f"(about {gb:.3g} GB of series); expected at most {MAX_STEPS:.3g} steps: "
            "shorten the run or lengthen dt_s"
        )
    return int(round(steps))


def check_terrain_samples(name: str, length_m: float, dx_m: float) -> int:
    """Refuse a profile of more than :data:`MAX_TERRAIN_SAMPLES` samples."""
    samples = length_m / dx_m
    if not math.isfinite(samples) or samples > MAX_TERRAIN_SAMPLES:
        raise InputError(
            f"{name} = {length_m:g} m at dx_m = {dx_m:g} m is {samples:.3g} samples "
            f"(about {samples * 8 * 4 / 1e9:.3g} GB while it is built); expected at most "
            f"{MAX_TERRAIN_SAMPLES:.3g} samples: shorten the profile or coarsen dx_m"
        )
    return int(round(samples))


def estimate_sweep_seconds(points: int, steps_per_point: float, workers: int) -> float:
    """Wall time of a sweep, s (see :data:`SECONDS_PER_POINT`)."""
    per_point = SECONDS_PER_POINT + SECONDS_PER_STEP * steps_per_point
    return points * per_point / max(1, workers)


def check_sweep_size(
    label: str, points: int, steps_per_point: float, workers: int, confirmed: bool
) -> None:
    """Refuse a sweep past :data:`MAX_SWEEP_POINTS`, or past :data:`CONFIRM_SWEEP_POINTS`
    without ``confirmed``, with its size and estimated time."""
    seconds = estimate_sweep_seconds(points, steps_per_point, workers)
    size = (
        f"{points:,} points of {steps_per_point:.3g} steps, about {human_seconds(seconds)} "
        f"on {workers} worker{'s' if workers != 1 else ''}"
    )
    if points > MAX_SWEEP_POINTS:
        raise InputError(
            f"{label}: {size}; expected at most {MAX_SWEEP_POINTS:,} points "
            "(the plan keeps every point in memory): split the sweep"
        )
    if points > CONFIRM_SWEEP_POINTS and not confirmed:
        raise InputError(
            f"{label}: {size}; more than {CONFIRM_SWEEP_POINTS:,} points needs confirmation: "
            "pass --yes to run it"
        )


def check_scenario_size(scenario: Any, source: str) -> None:
    """Refuse a validated scenario whose run or terrain is past the limits, before anything
    is allocated: the steps of a time run, of each sine-sweep frequency and the samples of a
    generated ISO 8608 profile."""
    if scenario.experiment == "time":
        check_steps(f"{source}: key 'duration_s'", scenario.duration_s, scenario.dt_s)
    elif scenario.sweep is not None:
        sw = scenario.sweep
        for f in sw.frequencies_hz:
            duration = max(sw.settle_cycles / f, sw.settle_min_s) + sw.measure_cycles / f
            check_steps(
                f"{source}: key 'sweep.frequencies_hz' ({f:g} Hz): a run", duration, scenario.dt_s
            )
    terrain = scenario.terrain
    if getattr(terrain, "kind", None) == "iso8608":
        check_terrain_samples(f"{source}: key 'terrain.length_m'", terrain.length_m, terrain.dx_m)
