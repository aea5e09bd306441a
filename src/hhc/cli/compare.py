"""``hhc compare``: controllers side by side, robustness and ground speed."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.table import Table

from hhc.cli.common import (
    DESIGNS,
    JsonOption,
    MachineOption,
    NoSpeedOption,
    RobustRunsOption,
    TolOption,
    _controller_names,
    _print_json,
    _progress,
    console,
    machine_overrides,
    tol_overrides,
)


def compare(
    scenario: Annotated[
        str, typer.Argument(help="A shipped scenario or a TOML file (a time experiment).")
    ],
    controllers: Annotated[
        str,
        typer.Option(
            "--controllers",
            help="Comma-separated designs: pi-eq30, pi-tuned, smith, lqg, skyhook, lookahead-sensor, lookahead-map.",
        ),
    ] = ",".join(DESIGNS),
    budget: Annotated[
        str,
        typer.Option(
            "--budget", help="Error budget BAND_M:COVERAGE[:STRIKES] for the maximum ground speed."
        ),
    ] = "0.05:0.95:0",
    case: Annotated[
        str | None, typer.Option("--case", help="The scenario case to use (default: its last).")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a scenario key: KEY=VALUE. Repeatable."),
    ] = None,
    tol: TolOption = None,
    robust_runs: RobustRunsOption = 10,
    no_speed: NoSpeedOption = False,
    max_speed: Annotated[
        float,
        typer.Option(
            "--max-speed",
            min=1.0,
            max=100.0,
            help="Top of the ground-speed scan, m/s (the search starts at 0.5 m/s).",
        ),
    ] = 12.0,
    out: Annotated[
        Path,
        typer.Option(
            "--out", help="Directory for the comparison figures and JSON.", file_okay=False
        ),
    ] = Path("hhc-out/compare"),
    machine: MachineOption = None,
    json_out: JsonOption = False,
) -> None:
    """Compare controllers: bandwidth, Ms, delay margin, field errors, robustness, maximum ground speed."""
    from hhc.output import StagedOutput, check_out_dir, write_json
    from hhc.plotting.compare import write_compare_figures
    from hhc.scenarios import load_scenario, parse_override
    from hhc.scenarios.describe import KM_H_PER_M_S
    from hhc.studies.compare import compare_controllers
    from hhc.studies.ground_speed import parse_budget

    overrides = {
        **machine_overrides(machine),
        **dict(parse_override(s) for s in (set_ or [])),
        **tol_overrides(tol),
    }
    spec, source = load_scenario(scenario, overrides)
    names = _controller_names(controllers)
    check_out_dir(out)  # before computing: writable, not a file, room
    show = not json_out and console.is_terminal
    with _progress(show) as progress:
        task = progress.add_task(f"comparing on {spec.name}", total=len(names))
        result = compare_controllers(
            spec,
            source,
            names,
            overrides,
            parse_budget(budget),
            case,
            robust_runs,
            speed=not no_speed,
            max_speed_m_s=max_speed,
            progress=lambda name, done, of: progress.update(
                task, description=f"{spec.name}: {name}", completed=done
            ),
        )
    data = result.to_dict()
    with StagedOutput(out) as stage:  # the previous files stay until all are written
        figures = stage.final(write_compare_figures(result, stage.dir))
        data["figures"] = [str(p) for p in figures]
        write_json(stage.dir / "compare.json", data)
        stage.commit()
    if json_out:
        _print_json(data["controllers"])
        return
    table = Table(
        title=f"{spec.name} v{spec.version}, {result.case}: budget {result.budget.describe()}",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    heads = [
        "controller",
        "BW Hz",
        "Ms",
        "DM s",
        "RMS cm",
        "p95 cm",
        "in band %",
        "max cm",
        "hits",
        "worst cm",
        "vmax m/s",
        "km/h",
    ]
    for h in heads:
        table.add_column(
            h, justify="left" if h == "controller" else "right", no_wrap=h == "controller"
        )

    def cm(x):
        return "-" if x is None else f"{100 * x:.2f}"

    def num(x, fmt):
        return "-" if x is None else format(x, fmt)

    for c in data["controllers"]:
        rms = "DIVERGED" if c["diverged"] else cm(c["rms_error_m"])
        worst = (
            cm(c["worst_rms_error_m"])
            if c["worst_rms_error_m"] is not None or not c["unstable_share"]
            else f"{100 * c['unstable_share']:.0f} % unstable"
        )
        table.add_row(
            c["name"],
            num(c["bandwidth_hz"], ".3f"),
            num(c["ms"], ".2f"),
            num(c["delay_margin_s"], ".2f"),
            rms,
            cm(c["p95_error_m"]),
            num(None if c["share_in_band"] is None else 100 * c["share_in_band"], ".1f"),
            cm(c["max_error_m"]),
            str(c["strikes"]),
            worst,
            (">= " if c["max_speed_capped"] else "") + num(c["max_speed_m_s"], ".2f"),
            "-" if c["max_speed_m_s"] is None else f"{KM_H_PER_M_S * c['max_speed_m_s']:.1f}",
        )
    console.print(table)
    plants = dict.fromkeys(c["plant_label"] for c in data["controllers"])
    console.print(f"plant: {', '.join(plants)}")
    for c in data["controllers"]:  # dt_s = "auto": the step each controller's case chose
        if c.get("step") is not None:
            from hhc.sim.step_size import describe_choice

            console.print(f"step of {c['name']}: {describe_choice(c['step'])}")
    console.print(
        "BW: |S| = 0 dB bandwidth of the feedback loop; DM: delay margin; p95: 95th percentile of "
        "|error|; in band: share of the run within the budget's band; hits: ground strikes; "
        f"worst: RMS error in the worst of {robust_runs} seeded perturbations; vmax: highest ground "
        "speed within the budget (>=: it passed at the top of the speed scan)"
    )
    console.print(f"figures: {', '.join(str(p) for p in figures if p.suffix == '.png')}")
