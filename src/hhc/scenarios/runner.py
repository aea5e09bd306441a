"""Running scenarios: from a validated :class:`~hhc.scenarios.schema.Scenario` to results.

Every case is built first (:func:`hhc.scenarios.case.build_cases`, so bad input fails before
any run), then run by its experiment: ``time`` (:mod:`hhc.scenarios.time_run`) gives one
:class:`~hhc.sim.result.SimulationResult` per case, ``sine-sweep``
(:mod:`hhc.scenarios.sine_sweep`, Fig. 9) one
:class:`~hhc.scenarios.sine_sweep.SineSweepResult`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hhc.scenarios.case import Case, build_cases
from hhc.scenarios.describe import describe_case, setup
from hhc.scenarios.schema import Scenario
from hhc.scenarios.sine_sweep import SineSweepResult, run_sine_sweep
from hhc.scenarios.time_run import run_time_reported
from hhc.sim.result import SimulationResult

__all__ = ["CaseResult", "ScenarioResult", "run_case", "run_scenario"]

Progress = Callable[[str, int, int], None]


@dataclass(frozen=True, eq=False)
class CaseResult:
    """One case of a scenario: its time series (time experiments) or sine sweep (Fig. 9).

    Examples
    --------
    >>> import hhc
    >>> scenario, source = hhc.load_scenario("paper-step")
    >>> case = hhc.run_scenario(scenario, source).cases[0]
    >>> case.summary()["plant"], case.summary()["strikes"]
    ('testbed', 0)
    """

    name: str
    case: Case
    result: SimulationResult | None = None
    sweep: SineSweepResult | None = None
    #: what the preview command reports (fallback share, ground error, MPC solve times),
    #: or None (:func:`hhc.scenarios.time_run.preview_command`)
    preview: dict[str, Any] | None = None

    def summary(self) -> dict[str, Any]:
        """Metrics for JSON and tables (SI units in the keys)."""
        out: dict[str, Any] = {
            "name": self.name,
            "plant": self.case.plant.kind,
            "plant_label": self.case.plant.label,
            "delay_s": self.case.actuator.delay_s,
            "dt_s": self.case.step.dt_s,
        }
        if self.case.step_choice is not None:  # dt_s = "auto": the step, its estimate, tol
            out["step"] = self.case.step_choice.to_dict()
        # words and keys from the case as resolved and run (file, case, every --set)
        how = (self.case.spec, self.case.actuator.delay_s)
        run = {"speed_m_s": self.case.travel.speed_m_s, "duration_s": self.case.step.duration_s}
        out["description"] = describe_case(*how, **run)
        out["setup"] = setup(*how, **run)
        if self.result is not None:
            r = self.result
            m = r.metrics
            strikes = r.strikes
            u = r.l_c_dot_cmd_m_s
            out.update(
                rms_error_m=m.rms_error_m,
                max_error_m=m.max_abs_error_m,
                p95_error_m=None if r.diverged else float(np.percentile(np.abs(r.error_m), 95)),
                share_outside_band=m.share_outside_band,
                share_in_band=1.0 - m.share_outside_band,
                max_command_step_m_s=(
                    None
                    if r.diverged  # a blown-up command has no step size worth stating
                    else float(np.max(np.abs(np.diff(u))))
                    if u.size > 1
                    else 0.0
                ),
                band_m=r.band_m,
                strikes=strikes.count,
                strike_positions_m=[float(x) for x in strikes.x_m[:20]],
                peak_cylinder_velocity_m_s=m.peak_l_c_dot_m_s,
                valve_effort_a_s=m.valve_effort_a_s,
                rms_current_a=m.rms_current_a,
                valve_reversals=m.valve_reversals,
                diverged=r.diverged,
                diverged_at_s=r.diverged_at_s,
            )
            if self.preview is not None:
                out.update(self.preview)
        if self.sweep is not None:
            s = self.sweep
            out.update(
                frequency_hz=s.frequency_hz.tolist(),
                sim_gain_db=s.sim_gain_db.tolist(),
                sim_phase_deg=s.sim_phase_deg.tolist(),
                linear_gain_db=s.linear_gain_db.tolist(),
                linear_phase_deg=s.linear_phase_deg.tolist(),
                max_gain_error_db=float(np.max(np.abs(s.gain_error_db))),
                max_phase_error_deg=float(np.max(np.abs(s.phase_error_deg))),
                diverged=any(d is not None for d in s.diverged_at_s),
                diverged_at_s=next((d for d in s.diverged_at_s if d is not None), None),
            )
        return out


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    """The results of a scenario's cases, in order.

    Examples
    --------
    >>> import hhc
    >>> scenario, source = hhc.load_scenario("paper-step")
    >>> hhc.run_scenario(scenario, source).to_dict()["scenario"]
    'paper-step'
    """

    scenario: Scenario
    cases: list[CaseResult] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        cases = [c.summary() for c in self.cases]
        return {
            "scenario": self.scenario.name,
            "version": self.scenario.version,
            "experiment": self.scenario.experiment,
            "cases": cases,
            "description": " | ".join(c["description"] for c in cases),
        }


def run_case(case: Case, progress: Progress | None = None) -> CaseResult:
    """Run one built case by its scenario's experiment.

    Examples
    --------
    >>> import hhc
    >>> scenario, source = hhc.load_scenario("paper-step")
    >>> result = hhc.run_case(hhc.scenario_case(scenario, source))
    >>> result.result.diverged
    False
    """
    if case.spec.experiment == "sine-sweep":
        return CaseResult(case.name, case, sweep=run_sine_sweep(case, progress))
    run, report = run_time_reported(case)
    result = CaseResult(case.name, case, result=run, preview=report)
    if progress:
        progress(case.name, 1, 1)
    return result


def run_scenario(
    scenario: Scenario,
    source: str = "scenario",
    progress: Progress | None = None,
    overrides: dict[str, Any] | None = None,
    only: str | None = None,
) -> ScenarioResult:
    """Build every case first (so bad input fails before any run), then run them in order.

    ``overrides`` are dotted keys applied on top of every case (``hhc simulate --set``);
    ``only`` names the one case to run.

    Examples
    --------
    >>> from hhc.scenarios import load_scenario, run_scenario
    >>> scenario, source = load_scenario("paper-step")
    >>> result = run_scenario(scenario, source)
    >>> [c.name for c in result.cases], result.cases[0].result.diverged
    (['paper-step'], False)
    """
    cases = build_cases(scenario, source, overrides, only)
    return ScenarioResult(scenario, [run_case(c, progress) for c in cases])
