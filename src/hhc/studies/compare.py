"""Controllers side by side on one scenario: limits, field run, robustness and ground speed.

For every controller of :mod:`hhc.controllers.design`: the feedback loop's bandwidth, Ms
and delay margin on the plant's linear model with the exact delay; one nominal run of the
scenario (RMS and maximum error, strikes); the worst RMS error over seeded perturbations
of the machine (:mod:`hhc.studies.robustness`); and the maximum ground speed under the
error budget (:mod:`hhc.studies.ground_speed`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from hhc.controllers.design import DESIGN_NAMES
from hhc.errors import InputError
from hhc.scenarios.case import scenario_case
from hhc.scenarios.runner import CaseResult, run_case
from hhc.scenarios.schema import Scenario
from hhc.studies.ground_speed import Budget, GroundSpeedResult, max_ground_speed
from hhc.studies.robustness import RobustnessResult, robustness_study

__all__ = ["ControllerRow", "Comparison", "compare_controllers"]


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True, eq=False)
class ControllerRow:
    name: str
    description: str
    stable: bool
    bandwidth_hz: float
    bandwidth_3db_hz: float
    ms: float
    delay_margin_s: float
    run: CaseResult
    robustness: RobustnessResult | None
    speed: GroundSpeedResult | None

    def to_dict(self) -> dict[str, Any]:
        s = self.run.summary()
        return {
            "name": self.name,
            "description": self.description,
            "plant": s["plant"],
            "plant_label": s["plant_label"],
            "stable": self.stable,
            "bandwidth_hz": _finite(self.bandwidth_hz),
            "bandwidth_3db_hz": _finite(self.bandwidth_3db_hz),
            "ms": _finite(self.ms),
            "delay_margin_s": _finite(self.delay_margin_s),
            "rms_error_m": s["rms_error_m"],
            "p95_error_m": s["p95_error_m"],
            "max_error_m": s["max_error_m"],
            "share_outside_band": s["share_outside_band"],
            "share_in_band": s["share_in_band"],
            # a forward sensor's fallback and ground error, an MPC's solve times and the
            # QPs OSQP did not solve (else None)
            **{
                k: s.get(k)
                for k in (
                    "fallback_share",
                    "ground_estimate_rms_m",
                    "mpc_solve_median_s",
                    "mpc_solve_p99_s",
                    "mpc_solve_max_s",
                    "mpc_unsolved_n",
                )
            },
            "strikes": s["strikes"],
            "diverged": s["diverged"],
            "diverged_at_s": s["diverged_at_s"],
            # the integration step, and how it was chosen with dt_s = "auto" (else None)
            "dt_s": s["dt_s"],
            "step": s.get("step"),
            "worst_rms_error_m": None
            if self.robustness is None
            else _finite(self.robustness.worst_rms_error_m),
            "unstable_share": None if self.robustness is None else self.robustness.unstable_share,
            "robustness": None if self.robustness is None else self.robustness.to_dict(),
            "max_speed_m_s": None if self.speed is None else self.speed.max_speed_m_s,
            "max_speed_capped": None if self.speed is None else self.speed.capped,
            "speed_points": None if self.speed is None else self.speed.to_dict()["points"],
        }


@dataclass(frozen=True, eq=False)
class Comparison:
    scenario: Scenario
    case: str
    budget: Budget
    rows: list[ControllerRow] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario.name,
            "version": self.scenario.version,
            "case": self.case,
            "budget": self.budget.describe(),
            "controllers": [r.to_dict() for r in self.rows],
        }


def compare_controllers(
    scenario: Scenario,
    source: str = "scenario",
    controllers: Sequence[str] = DESIGN_NAMES,
    overrides: dict[str, Any] | None = None,
    budget: Budget | None = None,
    case: str | None = None,
    robust_runs: int = 10,
    robust_seed: int = 0,
    speed: bool = True,
    progress: Callable[[str, int, int], None] | None = None,
    max_speed_m_s: float = 12.0,
) -> Comparison:
    """Compare ``controllers`` on one case of ``scenario`` (default its last case); the
    ground-speed scan runs from 0.5 m/s to ``max_speed_m_s``."""
    unknown = [c for c in controllers if c not in DESIGN_NAMES]
    if unknown:
        raise InputError(
            f"--controllers {','.join(unknown)}: unknown; expected names from {', '.join(DESIGN_NAMES)}"
        )
    if scenario.experiment != "time":
        raise InputError(f"{source}: compare needs a time experiment, not {scenario.experiment!r}")
    budget = budget or Budget(band_m=scenario.band_m)
    overrides = dict(overrides or {})
    case, _ = scenario.case_spec(source, overrides, case)
    # every design is built (and so checked) once, before anything runs
    built = []
    for name in controllers:
        o = {**overrides, "controller.design": name, "band_m": budget.band_m}
        built.append(scenario_case(scenario, source, o, case))
    rows = []
    for i, (name, c) in enumerate(zip(controllers, built, strict=True)):
        assert c.design is not None
        fig = c.loop_figures()
        run = run_case(c)
        rob = (
            robustness_study(c, n=robust_runs, seed=robust_seed, nominal=run.summary())
            if robust_runs
            else None
        )
        spd = (
            max_ground_speed(c, source, budget=budget, speed_range_m_s=(0.5, max_speed_m_s))
            if speed
            else None
        )
        rows.append(
            ControllerRow(
                name,
                c.design.description,
                fig.stable,
                fig.bandwidth_hz,
                fig.bandwidth_3db_hz,
                fig.ms,
                fig.delay_margin_s,
                run,
                rob,
                spd,
            )
        )
        if progress:
            progress(name, i + 1, len(built))
    return Comparison(scenario, case, budget, rows)
