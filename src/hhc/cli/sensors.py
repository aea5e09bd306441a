"""``hhc sensors``: the ground each forward sensor extracts from the crop, and the header
vibration the self-measured ground rejects (:mod:`hhc.studies.sensors`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.table import Table

from hhc.cli.common import JsonOption, _print_json, console


def sensors(
    scenario: Annotated[
        str,
        typer.Argument(help="A shipped scenario (e.g. field-iso-c-v4) or a TOML file."),
    ] = "field-iso-c-v4",
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a scenario key: KEY=VALUE. Repeatable."),
    ] = None,
    out: Annotated[
        Path,
        typer.Option("--out", help="Directory for the figures and sensors.json.", file_okay=False),
    ] = Path("hhc-out/sensors"),
    json_out: JsonOption = False,
) -> None:
    """Forward sensors in crop (ground-estimate error per kind) and header vibration rejection."""
    from hhc.output import StagedOutput, check_out_dir, write_json
    from hhc.plotting.sensors import write_sensor_figures
    from hhc.scenarios import load_scenario, parse_override
    from hhc.scenarios.case import scenario_case
    from hhc.studies.sensors import sensor_study

    overrides = dict(parse_override(s) for s in (set_ or []))
    spec, source = load_scenario(scenario, overrides)
    case = scenario_case(spec, source)
    check_out_dir(out)
    study = sensor_study(case)
    data = study.to_dict()
    with StagedOutput(out) as stage:
        figures = stage.final(write_sensor_figures(study, stage.dir))
        data["figures"] = [str(p) for p in figures]
        write_json(stage.dir / "sensors.json", data)
        stage.commit()
    if json_out:
        _print_json(data)
        return
    table = Table(
        title=f"{spec.name} v{spec.version} at {study.speed_m_s:g} m/s: ground estimates",
        box=box.SIMPLE_HEAD,
    )
    for h in ("sensor", "sees crop", "ground RMS cm", "mean confidence", "fallback spots %"):
        table.add_column(h, justify="left" if h == "sensor" else "right")
    for r in data["sensors"]:
        table.add_row(
            r["kind"],
            "yes" if r["sees_crop"] else "no (bare ground)",
            f"{100 * r['ground_rms_m']:.2f}",
            "-" if r["mean_confidence"] is None else f"{r['mean_confidence']:.2f}",
            "-" if r["fallback_share"] is None else f"{100 * r['fallback_share']:.1f}",
        )
    console.print(table)
    v = data["vibration"]
    console.print(
        f"self-measured tire ground, RMS error: {1000 * v['quiet_rms_m']:.2f} mm without vibration, "
        f"{1000 * v['vibration_rms_m']:.2f} mm with {v['knife_accel_m_s2']:g} m/s^2 at "
        f"{v['knife_frequency_hz']:g} Hz (+{100 * v['growth_vibration']:.0f} %), "
        f"{1000 * v['notched_rms_m']:.2f} mm notched (+{100 * v['growth_notched']:.0f} %)"
    )
    console.print(f"figures: {', '.join(str(p) for p in figures if p.suffix == '.png')}")
