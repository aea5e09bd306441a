"""``hhc report``: the study report."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer

from hhc.cli.common import (
    DESIGNS,
    MachineOption,
    NoSpeedOption,
    PlantChoice,
    RobustRunsOption,
    TolOption,
    WorkersOption,
    YesOption,
    _controller_names,
    _machine,
    _progress,
    console,
    out_option,
    tol_overrides,
)


def report(
    ctx: typer.Context,
    machine: MachineOption = None,
    plant: Annotated[
        PlantChoice,
        typer.Option(
            help="Plant of the limits analysis: auto (Eq. 20 for the paper combine's mechanics, "
            "else the nonlinear model), Eq. (20), Eqs. (17)-(19), or the nonlinear model at h_set_m."
        ),
    ] = PlantChoice.auto,
    scenario: Annotated[
        list[str] | None,
        typer.Option(
            "--scenario",
            help="Scenario for the controller comparison (repeatable; default paper-blocks).",
        ),
    ] = None,
    controllers: Annotated[
        str, typer.Option("--controllers", help="Comma-separated designs to compare.")
    ] = ",".join(DESIGNS),
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Override a key of the comparison scenarios: KEY=VALUE. Repeatable."
        ),
    ] = None,
    budget: Annotated[
        str,
        typer.Option(
            "--budget", help="Error budget BAND_M:COVERAGE[:STRIKES] for the maximum ground speed."
        ),
    ] = "0.05:0.95:0",
    tol: TolOption = None,
    robust_runs: RobustRunsOption = 10,
    no_speed: NoSpeedOption = False,
    sweep: Annotated[
        list[str] | None,
        typer.Option(
            "--sweep",
            help="What-if sweep file or shipped sweep (repeatable; default delay-v1 and two-limits-v1).",
        ),
    ] = None,
    workers: WorkersOption = 2,
    yes: YesOption = False,
    out: Annotated[
        Path, out_option("Directory for report.html, report.json, figures/ and sweeps/.")
    ] = Path("hhc-out/report"),
) -> None:
    """The study report: machine, limits, the paper's experiments, controllers, ground speed, what-ifs (one HTML file)."""
    from hhc.output import StagedOutput
    from hhc.report import DEFAULT_SWEEPS, ReportPlan, run_report, write_report
    from hhc.report.provenance import provenance
    from hhc.scenarios import parse_override
    from hhc.studies.ground_speed import parse_budget

    step = tol_overrides(tol)
    names = tuple(_controller_names(controllers))
    plan = ReportPlan(
        params=_machine(machine),
        plant=plant.value,
        scenarios=tuple(scenario or ("paper-blocks",)),
        controllers=names,
        overrides=dict(parse_override(s) for s in (set_ or [])),
        step=step,
        budget=parse_budget(budget),
        robust_runs=robust_runs,
        speed=not no_speed,
        sweeps=tuple(sweep or DEFAULT_SWEEPS),
        workers=workers,
        confirmed=yes,
        provenance=provenance(machine, (ctx.obj or {}).get("argv")),
    )
    stage = StagedOutput(out)  # checked before computing; replaced only when whole
    with stage, _progress(console.is_terminal) as progress:
        task = progress.add_task("report", total=None)
        result = run_report(
            plan,
            stage.dir,
            progress=lambda what, done, of: progress.update(
                task, description=f"report: {what}", completed=done, total=of
            ),
        )
        # the sweep tables are read from where they will be once committed
        result.sweeps[:] = [
            replace(r, csv_path=stage.moved(r.csv_path), parquet_path=stage.moved(r.parquet_path))
            for r in result.sweeps
        ]
        progress.update(task, description="report: figures and HTML")
        files = write_report(result, stage.dir)
        stage.commit()
    html_path, json_path = stage.moved(files.html), stage.moved(files.json)
    console.print(result.binding.statement())
    console.print(
        f"report: {html_path} ({len(files.figures)} figures embedded; numbers in {json_path})"
    )
