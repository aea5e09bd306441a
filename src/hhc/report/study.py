"""Everything the study report shows, computed by the same code as the commands.

:func:`run_report` runs, for one machine:

- the limits analysis of ``hhc limits`` (:func:`hhc.analysis.limits.limits_study`);
- the paper's experiments of ``hhc simulate`` (paper-step, paper-bode, paper-blocks:
  :func:`hhc.scenarios.run_scenario`);
- the controller comparison of ``hhc compare`` on each chosen scenario
  (:func:`hhc.studies.compare.compare_controllers`);
- the what-if sweeps of ``hhc sweep`` (:func:`hhc.sweeps.run_sweep`, fresh each time);
- which of the paper's two limits binds (:func:`hhc.analysis.binding.binding_limit`).

The results are the library's own objects; their ``to_dict()`` is what the commands print
with ``--json``, so the report's numbers cannot drift from the commands'. A machine file
reaches every scenario and sweep as ``machine.<key>`` overrides (the ``--set`` mechanism).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hhc.analysis.binding import BindingLimit, binding_limit
from hhc.analysis.limits import LimitsStudy, limits_study
from hhc.controllers.design import DESIGN_NAMES
from hhc.errors import InputError
from hhc.params import MachineParams
from hhc.scenarios import load_scenario, run_scenario
from hhc.scenarios.runner import ScenarioResult
from hhc.studies.compare import Comparison, compare_controllers
from hhc.studies.ground_speed import Budget
from hhc.sweeps import load_sweep, plan_sweep, run_sweep
from hhc.sweeps.runner import SweepRun
from hhc.sweeps.schema import with_fixed_keys

__all__ = [
    "PAPER_EXPERIMENTS",
    "DEFAULT_SWEEPS",
    "ReportPlan",
    "Report",
    "machine_overrides",
    "run_report",
]

#: The paper's experiments, in the order of the paper (Figs. 7, 9 and 13-15).
PAPER_EXPERIMENTS = ("paper-step", "paper-bode", "paper-blocks")
#: The what-if sweeps the report runs by default.
DEFAULT_SWEEPS = ("delay-v1", "two-limits-v1")

#: Called with (step description, steps done, steps in all).
Progress = Callable[[str, int, int], None]


def machine_overrides(params: MachineParams) -> dict[str, Any]:
    """``{"machine.<key>": value}`` for every field where ``params`` differs from the
    paper combine: how a machine file reaches a scenario."""
    base = MachineParams().model_dump()
    return {f"machine.{k}": v for k, v in params.model_dump().items() if v != base[k]}


@dataclass(frozen=True)
class ReportPlan:
    """What the report covers. The defaults are the full paper reproduction."""

    params: MachineParams = field(default_factory=MachineParams)
    plant: str = "auto"
    scenarios: tuple[str, ...] = ("paper-blocks",)
    controllers: tuple[str, ...] = DESIGN_NAMES
    overrides: dict[str, Any] = field(default_factory=dict)
    budget: Budget = field(default_factory=Budget)
    robust_runs: int = 10
    speed: bool = True
    sweeps: tuple[str, ...] = DEFAULT_SWEEPS
    workers: int = 2
    #: run a sweep of more than 1e5 points (``hhc report --yes``, as ``hhc sweep --yes``)
    confirmed: bool = False
    #: hhc version, date, command, machine file and its SHA-256 (:mod:`hhc.report.provenance`)
    provenance: dict[str, Any] | None = None
    #: keys of the integration step set on every time-domain run: the paper's time
    #: experiments (not the sine sweep of Fig. 9, whose runs take a fixed step), the
    #: comparisons and the sweeps (``hhc report --tol``: ``dt_s = "auto"`` and ``tol_m``)
    step: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = [c for c in self.controllers if c not in DESIGN_NAMES]
        if unknown:
            raise InputError(
                f"--controllers {','.join(unknown)}: unknown; expected names from {', '.join(DESIGN_NAMES)}"
            )
        if not self.controllers:
            raise InputError(
                "--controllers: empty; expected at least one of " + ", ".join(DESIGN_NAMES)
            )
        if self.robust_runs < 0:
            raise InputError(f"--robust-runs = {self.robust_runs}: expected a whole number >= 0")

    @property
    def scenario_overrides(self) -> dict[str, Any]:
        """Keys set on every comparison scenario: the machine's, ``overrides``, ``step``."""
        return {**machine_overrides(self.params), **self.overrides, **self.step}


@dataclass(frozen=True, eq=False)
class Report:
    """The computed report: the library's result objects, ready for :mod:`hhc.report.html`."""

    plan: ReportPlan
    limits: LimitsStudy
    experiments: list[ScenarioResult]
    comparisons: list[Comparison]
    sweeps: list[SweepRun]
    binding: BindingLimit

    def to_dict(self) -> dict[str, Any]:
        """The report's numbers as JSON: each part is its command's ``--json`` object."""
        return {
            "provenance": self.plan.provenance,
            "machine": self.plan.params.model_dump(),
            "plant": self.limits.plant_kind,
            "limits": self.limits.to_dict(),
            "experiments": [r.to_dict() for r in self.experiments],
            "comparisons": [c.to_dict() for c in self.comparisons],
            "sweeps": [s.to_dict() for s in self.sweeps],
            "binding_limit": self.binding.to_dict(),
        }


def run_report(plan: ReportPlan, out_dir: str | Path, progress: Progress | None = None) -> Report:
    """Compute every part of the report; sweep tables go to ``out_dir/sweeps``.

    Every scenario and sweep is loaded and validated first, so bad input fails before
    anything runs or is written.
    """
    machine = machine_overrides(plan.params)
    experiments = []  # (scenario, source, overrides): the step keys on the time experiments
    for name in PAPER_EXPERIMENTS:
        spec, source = load_scenario(name, machine)
        if plan.step and spec.experiment == "time":
            spec, source = load_scenario(name, {**machine, **plan.step})
            experiments.append((spec, source, {**machine, **plan.step}))
        else:
            experiments.append((spec, source, machine))
    compared = [load_scenario(name, plan.scenario_overrides) for name in plan.scenarios]
    for spec, _source in compared:
        if spec.experiment != "time":
            raise InputError(
                f"--scenario {spec.name}: a {spec.experiment!r} experiment; expected a time experiment"
            )
    sweeps = []
    for name in plan.sweeps:
        sweep_spec, sweep_source = load_sweep(name)
        sweep_spec = with_fixed_keys(sweep_spec, plan.step, "--tol", sweep_source)
        sweep_spec = sweep_spec.model_copy(update={"fixed": {**machine, **sweep_spec.fixed}})
        sweeps.append(
            plan_sweep(sweep_spec, sweep_source, confirmed=plan.confirmed, workers=plan.workers)
        )
    steps = 2 + len(experiments) + len(compared) * len(plan.controllers) + len(sweeps)
    done = 0

    def tick(what: str) -> None:
        nonlocal done
        done += 1
        if progress:
            progress(what, done, steps)

    limits = limits_study(plan.params, plan.plant)
    tick("limits")
    binding = binding_limit(limits.plant, plan.params.delay_s)
    tick("binding limit")
    results = []
    for spec, source, overrides in experiments:
        results.append(run_scenario(spec, source, overrides=overrides))
        tick(spec.name)
    comparisons = []
    for spec, source in compared:

        def compared_tick(name: str, i: int, n: int, s: str = spec.name) -> None:
            tick(f"{s}: {name}")

        comparisons.append(
            compare_controllers(
                spec,
                source,
                plan.controllers,
                plan.scenario_overrides,
                plan.budget,
                None,
                plan.robust_runs,
                speed=plan.speed,
                progress=compared_tick,
            )
        )
    runs = []
    sweep_dir = Path(out_dir) / "sweeps"
    for sp in sweeps:
        table = sweep_dir / f"{sp.spec.name}.csv"
        table.unlink(missing_ok=True)  # a report is computed afresh: no rows of another machine
        runs.append(run_sweep(sp, sweep_dir, workers=plan.workers))
        tick(sp.spec.name)
    return Report(plan, limits, results, comparisons, runs, binding)
