"""``hhc simulate``: closed-loop scenario runs."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.table import Table

from hhc.cli.common import (
    JsonOption,
    MachineOption,
    TolOption,
    _print_json,
    _progress,
    console,
    machine_overrides,
    tol_overrides,
)


def simulate(
    scenario: Annotated[
        str,
        typer.Argument(
            help="A shipped scenario (paper-step, paper-bode, paper-blocks, field-iso-c; add -vN for a version) or a TOML file."
        ),
    ],
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Override a key: KEY=VALUE (dotted path, TOML value). Repeatable."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Directory for one CSV per case, Parquet, the figure and summary.json.",
            file_okay=False,
        ),
    ] = None,
    tol: TolOption = None,
    machine: MachineOption = None,
    json_out: JsonOption = False,
) -> None:
    """Run a closed-loop scenario with the exact delay (Figs. 7, 9, 15; field runs)."""
    from hhc.output import StagedOutput, check_out_dir, flag_nonfinite, write_json
    from hhc.plotting.limits import save_figure
    from hhc.plotting.simulation import scenario_figure
    from hhc.scenarios import load_scenario, parse_override, run_scenario

    overrides = {
        **machine_overrides(machine),
        **dict(parse_override(s) for s in (set_ or [])),
        **tol_overrides(tol),
    }
    spec, source = load_scenario(scenario, overrides)
    if out is not None:
        check_out_dir(out)  # before computing: writable, not a file, room
    from hhc.resources import AUTO_STEP_RUNS, SECONDS_PER_STEP

    total_steps = sum(
        s.duration_s / s.dt_s * (AUTO_STEP_RUNS if s.dt_auto else 1.0)
        if s.experiment == "time" or s.sweep is None
        else len(s.sweep.frequencies_hz) * 3e4
        for _, s in spec.case_specs(source, overrides)
    )

    show = not json_out and total_steps * SECONDS_PER_STEP > 2.0  # a bar for runs over ~2 s
    with _progress(show) as progress:
        task = progress.add_task(f"simulating {spec.name}", total=None)

        def tick(case: str, done: int, of: int) -> None:
            progress.update(task, description=f"{spec.name}: {case}", completed=done, total=of)

        result = run_scenario(spec, source, progress=tick, overrides=overrides)
    summary = result.to_dict()
    for case_summary in summary["cases"]:
        flag_nonfinite(case_summary)  # a metric that is not finite: the run diverged
    diverged = [c for c in summary["cases"] if c.get("diverged")]
    written: list[str] = []
    if out is not None and not diverged:
        with StagedOutput(out) as stage:  # the previous files stay until all are written
            files = []
            for case in result.cases:
                series = case.result if case.result is not None else case.sweep
                assert series is not None  # a case holds its time run or its sine sweep
                df = series.to_dataframe()
                path = stage.dir / f"{case.name}.csv"
                df.to_csv(path, index=False)
                df.to_parquet(stage.dir / f"{case.name}.parquet", index=False)
                files += [path, stage.dir / f"{case.name}.parquet"]
            files += save_figure(scenario_figure(result), stage.dir, spec.name)
            written = [str(p) for p in stage.final(files)]
            summary["files"] = written
            write_json(stage.dir / "summary.json", summary)
            stage.commit()
    if json_out:
        _print_json(summary)
    else:
        _print_simulation_table(summary, spec)
        if written:
            console.print(f"wrote {len(written)} files to {out}")
    if out is not None and diverged:
        first = diverged[0]
        at = first.get("diverged_at_s")
        typer.echo(
            f"hhc: not written: case {first['name']} DIVERGED"
            + (f" at {at:.3f} s" if at is not None else "")
            + f"; {out} keeps its previous files",
            err=True,
        )
        raise typer.Exit(1)


def _print_simulation_table(summary: dict[str, Any], spec) -> None:
    cases = summary["cases"]
    title = cases[0]["description"] if len(cases) == 1 else f"{len(cases)} cases, described below"
    table = Table(title=f"{spec.name} v{spec.version}: {title}", box=box.SIMPLE_HEAD)
    if spec.experiment == "sine-sweep":
        for col in ("f (Hz)", "sim (dB)", "linear (dB)", "sim (deg)", "linear (deg)"):
            table.add_column(col, justify="right")
        case = summary["cases"][0]
        for row in zip(
            case["frequency_hz"],
            case["sim_gain_db"],
            case["linear_gain_db"],
            case["sim_phase_deg"],
            case["linear_phase_deg"],
            strict=False,
        ):
            table.add_row(
                *(
                    "DIVERGED"
                    if v is None or not math.isfinite(v)
                    else f"{v:.3f}"
                    if i == 0
                    else f"{v:.2f}"
                    for i, v in enumerate(row)
                )
            )
        console.print(table)
        _print_plants(summary)
        if case.get("diverged"):
            at = case.get("diverged_at_s")
            console.print(
                "DIVERGED"
                + (f" at {at:.2f} s" if at is not None else "")
                + ": the closed loop went unstable in the sine sweep; no gain or phase to compare"
            )
            return
        console.print(
            f"max |gain error| {case['max_gain_error_db']:.3f} dB, "
            f"max |phase error| {case['max_phase_error_deg']:.2f} deg"
        )
        return
    band_cm = 100 * summary["cases"][0]["band_m"] if summary["cases"] else 0.0
    heads = [
        "case",
        "RMS (cm)",
        "max (cm)",
        f"out of +-{band_cm:g} cm",
        "strikes",
        "peak l_c' (mm/s)",
        "status",
    ]
    for head in heads:
        table.add_column(
            head,
            justify="left" if head in ("case", "status") else "right",
            no_wrap=head in ("case", "status"),
        )

    def num(x: Any, scale: float, fmt: str) -> str:
        return "-" if x is None or not math.isfinite(x) else format(scale * x, fmt)

    for c in summary["cases"]:
        at = c.get("diverged_at_s")
        status = (
            ("DIVERGED" + (f" at {at:.2f} s" if at is not None else "")) if c["diverged"] else "ok"
        )
        if c["diverged"]:  # the metrics of a truncated, blown-up run mean nothing
            table.add_row(c["name"], "-", "-", "-", "-", "-", status)
            continue
        table.add_row(
            c["name"],
            num(c["rms_error_m"], 100, ".2f"),
            num(c["max_error_m"], 100, ".2f"),
            num(c["share_outside_band"], 100, ".1f") + " %",
            str(c["strikes"]),
            num(c["peak_cylinder_velocity_m_s"], 1000, ".1f"),
            status,
        )
    console.print(table)
    if len(summary["cases"]) > 1:
        for c in summary["cases"]:
            console.print(f"{c['name']}: {c['description']}")
    _print_plants(summary)
    _print_steps(summary)


def _print_plants(summary: dict[str, Any]) -> None:
    """Which plant each case used (the factory's label)."""
    labels = dict.fromkeys(c.get("plant_label", c["plant"]) for c in summary["cases"])
    if len(labels) == 1:
        console.print(f"plant: {next(iter(labels))}")
    else:
        for c in summary["cases"]:
            console.print(f"plant of {c['name']}: {c.get('plant_label', c['plant'])}")


def _print_steps(summary: dict[str, Any]) -> None:
    """The step each case chose from its tolerance (``dt_s = "auto"``)."""
    from hhc.sim.step_size import describe_choice

    for c in summary["cases"]:
        if c.get("step") is not None:
            label = f"step of {c['name']}" if len(summary["cases"]) > 1 else "step"
            console.print(f"{label}: {describe_choice(c['step'])}")
