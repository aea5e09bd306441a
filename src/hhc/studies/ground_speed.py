"""The figure users care about: how fast the combine can drive and keep the header in band.

For a scenario, a controller and an error budget (by default |h - h_ref| <= 5 cm over 95 %
of the distance with no ground strike), :func:`max_ground_speed` finds the highest
ground speed that meets the budget. The distance driven is held fixed (the scenario's
duration times its speed), so a faster run is a shorter one over the same ground. The
speed range is scanned coarsely, then the first passing-to-failing bracket is bisected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from hhc.errors import InputError
from hhc.scenarios.case import Case, build_case
from hhc.scenarios.runner import run_case
from hhc.scenarios.schema import Scenario

__all__ = ["Budget", "SpeedPoint", "GroundSpeedResult", "max_ground_speed", "parse_budget"]


@dataclass(frozen=True)
class Budget:
    """Pass when the share of distance with |error| > ``band_m`` is at most
    ``1 - coverage`` and there are at most ``max_strikes`` ground strikes."""

    band_m: float = 0.05
    coverage: float = 0.95
    max_strikes: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.band_m) and self.band_m > 0):
            raise InputError(f"budget band_m = {self.band_m!r}: expected a finite number > 0 m")
        if not (0 < self.coverage <= 1):
            raise InputError(f"budget coverage = {self.coverage!r}: expected a share in (0, 1]")
        if self.max_strikes < 0:
            raise InputError(
                f"budget max_strikes = {self.max_strikes!r}: expected a whole number >= 0"
            )

    def passes(self, summary: dict[str, Any]) -> bool:
        return (
            not summary["diverged"]
            and summary["share_outside_band"] <= 1.0 - self.coverage + 1e-12
            and summary["strikes"] <= self.max_strikes
        )

    def describe(self) -> str:
        return (
            f"|h - h_ref| <= {100 * self.band_m:g} cm over {100 * self.coverage:g} % of the distance, "
            f"at most {self.max_strikes} ground strikes"
        )


def parse_budget(text: str) -> Budget:
    """``"BAND_M:COVERAGE[:STRIKES]"``, e.g. ``0.05:0.95:0``."""
    parts = text.split(":")
    try:
        band = float(parts[0])
        coverage = float(parts[1]) if len(parts) > 1 else 0.95
        strikes = int(parts[2]) if len(parts) > 2 else 0
    except (ValueError, IndexError):
        raise InputError(
            f"--budget {text!r}: expected BAND_M:COVERAGE[:STRIKES], e.g. 0.05:0.95:0"
        ) from None
    if len(parts) > 3:
        raise InputError(f"--budget {text!r}: expected BAND_M:COVERAGE[:STRIKES], e.g. 0.05:0.95:0")
    return Budget(band, coverage, strikes)


@dataclass(frozen=True)
class SpeedPoint:
    speed_m_s: float
    passed: bool
    rms_error_m: float
    share_outside_band: float
    strikes: int
    diverged: bool


@dataclass(frozen=True)
class GroundSpeedResult:
    """The highest passing speed (0 if even the slowest fails) and every run tried."""

    max_speed_m_s: float
    budget: Budget
    points: list[SpeedPoint] = field(default_factory=list)
    capped: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "max_speed_m_s": self.max_speed_m_s,
            "capped_at_max": self.capped,
            "budget": self.budget.describe(),
            "points": [p.__dict__ for p in sorted(self.points, key=lambda p: p.speed_m_s)],
        }


def _run_at(case: Case, speed: float, distance_m: float, budget: Budget) -> SpeedPoint:
    summary = run_case(case.with_speed(speed, distance_m / speed)).summary()
    return SpeedPoint(
        speed,
        budget.passes(summary),
        summary["rms_error_m"],
        summary["share_outside_band"],
        summary["strikes"],
        summary["diverged"],
    )


def max_ground_speed(
    case: Case | Scenario,
    source: str = "scenario",
    overrides: dict[str, Any] | None = None,
    budget: Budget | None = None,
    speed_range_m_s: tuple[float, float] = (0.5, 12.0),
    scan_points: int = 9,
    tolerance_m_s: float = 0.05,
    case_name: str | None = None,
) -> GroundSpeedResult:
    """Highest speed in ``speed_range_m_s`` meeting ``budget`` (coarse scan, then bisection).

    ``case`` is a built :class:`~hhc.scenarios.case.Case` of a time experiment, or a
    scenario whose case ``case_name`` (default the last, with ``overrides``) is built. The
    controller is designed once; every speed runs the same distance with it.
    """
    budget = budget or Budget()
    if isinstance(case, Scenario):
        name, spec = case.case_spec(source, dict(overrides or {}), case_name)
        if spec.experiment != "time":
            raise InputError(
                f"{source}: max ground speed needs a time experiment, not {spec.experiment!r}"
            )
        case = build_case(name, spec, source)
    if case.spec.experiment != "time":
        raise InputError(
            f"{source}: max ground speed needs a time experiment, not {case.spec.experiment!r}"
        )
    case = case.with_band(budget.band_m)
    distance = case.step.duration_s * case.travel.speed_m_s
    if distance <= 0:
        raise InputError(
            f"{source}: travel.speed_m_s * duration_s = 0 m: expected a distance > 0 to drive"
        )
    lo_v, hi_v = speed_range_m_s
    step = (hi_v - lo_v) / (scan_points - 1)
    points: list[SpeedPoint] = []
    last_pass = None
    first_fail = None
    for i in range(scan_points):
        p = _run_at(case, lo_v + i * step, distance, budget)
        points.append(p)
        if p.passed:
            last_pass = p.speed_m_s
        else:
            first_fail = p.speed_m_s
            break
    if last_pass is None:
        return GroundSpeedResult(0.0, budget, points)
    if first_fail is None:
        return GroundSpeedResult(last_pass, budget, points, capped=True)
    a, b = last_pass, first_fail
    while b - a > tolerance_m_s:
        mid = 0.5 * (a + b)
        p = _run_at(case, mid, distance, budget)
        points.append(p)
        a, b = (mid, b) if p.passed else (a, mid)
    return GroundSpeedResult(a, budget, points)
