"""``hhc simulate``: closed-loop scenario runs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.table import Table

from hhc.cli.common import (
    JsonOption,
    _print_json,
    _progress,
    console,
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
    json_out: JsonOption = False,
) -> None:
    """Run a closed-loop scenario with the exact delay (Figs. 7, 9, 15; field runs)."""
    from hhc.plotting.limits import save_figure
    from hhc.plotting.simulation import scenario_figure
    from hhc.scenarios import load_scenario, parse_override, run_scenario

    overrides = dict(parse_override(s) for s in (set_ or []))
    spec, source = load_scenario(scenario, overrides)
    total_steps = sum(
        s.duration_s / s.dt_s if s.experiment == "time" else len(s.sweep.frequencies_hz) * 3e4
        for _, s in spec.case_specs(source, overrides)
    )
    show = not json_out and console.is_terminal and total_steps > 5e6
    with _progress(show) as progress:
        task = progress.add_task(f"simulating {spec.name}", total=None)

        def tick(case: str, done: int, of: int) -> None:
            progress.update(task, description=f"{spec.name}: {case}", completed=done, total=of)

        result = run_scenario(spec, source, progress=tick, overrides=overrides)
    summary = result.to_dict()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        files = []
        for case in result.cases:
            df = (
                case.result.to_dataframe() if case.result is not None else case.sweep.to_dataframe()
            )
            path = out / f"{case.name}.csv"
            df.to_csv(path, index=False)
            df.to_parquet(out / f"{case.name}.parquet", index=False)
            files += [str(path), str(out / f"{case.name}.parquet")]
        files += [str(p) for p in save_figure(scenario_figure(result), out, spec.name)]
        summary["files"] = files
        (out / "summary.json").write_text(
            json.dumps(summary, indent=2, allow_nan=False), encoding="utf-8"
        )
    if json_out:
        _print_json(summary)
        return
    _print_simulation_table(summary, spec)
    if out is not None:
        console.print(f"wrote {len(summary['files'])} files to {out}")


def _print_simulation_table(summary: dict[str, Any], spec) -> None:
    table = Table(title=f"{spec.name} v{spec.version}: {spec.description}", box=box.SIMPLE_HEAD)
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
            table.add_row(*(f"{v:.3f}" if i == 0 else f"{v:.2f}" for i, v in enumerate(row)))
        console.print(table)
        _print_plants(summary)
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
            head, justify="left" if head in ("case", "status") else "right", no_wrap=head == "case"
        )
    for c in summary["cases"]:
        status = f"DIVERGED at {c['diverged_at_s']:.2f} s" if c["diverged"] else "ok"
        table.add_row(
            c["name"],
            f"{100 * c['rms_error_m']:.2f}",
            f"{100 * c['max_error_m']:.2f}",
            f"{100 * c['share_outside_band']:.1f} %",
            str(c["strikes"]),
            f"{1000 * c['peak_cylinder_velocity_m_s']:.1f}",
            status,
        )
    console.print(table)
    _print_plants(summary)


def _print_plants(summary: dict[str, Any]) -> None:
    """Which plant each case used (the factory's label)."""
    labels = dict.fromkeys(c.get("plant_label", c["plant"]) for c in summary["cases"])
    if len(labels) == 1:
        console.print(f"plant: {next(iter(labels))}")
    else:
        for c in summary["cases"]:
            console.print(f"plant of {c['name']}: {c.get('plant_label', c['plant'])}")
