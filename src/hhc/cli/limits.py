"""``hhc limits``: the fundamental-limits analysis of Section IV."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich import box
from rich.table import Table

from hhc.cli.common import (
    ActuatorChoice,
    JsonOption,
    MachineOption,
    PlantChoice,
    _controller_names,
    _machine,
    _print_json,
    console,
    out_option,
)

if TYPE_CHECKING:
    from hhc.params import MachineParams


def limits(
    machine: MachineOption = None,
    plant: Annotated[
        PlantChoice,
        typer.Option(
            help="Plant: auto (Eq. 20 for the paper combine's mechanics, else the nonlinear "
            "model), Eq. (20), Eqs. (17)-(19), or the nonlinear model linearized at h_set_m."
        ),
    ] = PlantChoice.auto,
    actuator: Annotated[
        ActuatorChoice,
        typer.Option(help="Actuator: pure delay (Eq. 23) or valve + delay (Eq. 22)."),
    ] = ActuatorChoice.delay,
    out: Annotated[
        Path, out_option("Directory for Figs. 10-12 and the loop's Bode plot (PNG and SVG).")
    ] = Path("hhc-out/limits"),
    controllers: Annotated[
        str | None,
        typer.Option(
            "--controllers",
            help="Also analyse these designs (comma-separated, see `hhc compare`) with the machine's delay.",
        ),
    ] = None,
    json_out: JsonOption = False,
) -> None:
    """The fundamental-limits analysis of Section IV (poles, zeros, bandwidth, margins, stability)."""
    from hhc.analysis.limits import limits_study
    from hhc.output import StagedOutput
    from hhc.plotting.limits import write_limits_figures

    params = _machine(machine)
    with StagedOutput(out) as stage:  # checked before computing; replaced only when whole
        if controllers:
            _controller_names(controllers)  # bad names are refused before anything runs
        study = limits_study(params, plant.value, actuator.value)
        designs = (
            _design_rows(controllers, study.plant, params, actuator.value) if controllers else []
        )
        figures = stage.final(write_limits_figures(study, stage.dir))
        stage.commit()
    if json_out:
        _print_json({**study.to_dict(), "designs": designs, "figures": [str(p) for p in figures]})
        return
    table = Table(
        title=f"Fundamental limits: {params.name}, plant {study.plant_label}, "
        f"actuator {actuator.value}"
    )
    for col in ("quantity", "hhc", "paper", "definition"):
        table.add_column(col, overflow="fold")
    for row in study.table_rows():
        table.add_row(*row)
    console.print(table)
    if designs:
        dt = Table(
            title=f"designed controllers, delay {params.delay_s:g} s (feedback loop)",
            box=box.SIMPLE_HEAD,
        )
        for h in ("controller", "stable", "BW 0 dB (Hz)", "BW -3 dB (Hz)", "Ms", "DM (s)"):
            dt.add_column(
                h, justify="left" if h == "controller" else "right", no_wrap=h == "controller"
            )
        for d in designs:
            fmt = lambda x, f: "-" if x is None else format(x, f)
            dt.add_row(
                d["name"],
                "yes" if d["stable"] else "NO",
                fmt(d["bandwidth_hz"], ".3f"),
                fmt(d["bandwidth_3db_hz"], ".3f"),
                fmt(d["ms"], ".2f"),
                fmt(d["delay_margin_s"], ".3f"),
            )
        console.print(dt)
    console.print(f"figures: {', '.join(str(p) for p in figures if p.suffix == '.png')}")


def _design_rows(
    names: str, tf: Any, params: MachineParams, actuator: str = "delay"
) -> list[dict[str, Any]]:
    """Limits of the designs of :mod:`hhc.controllers.design` on the chosen plant, with the
    actuator path of the limits table (the same exact-delay analysis)."""
    from hhc.controllers.design import design_controller
    from hhc.models.hydraulics import velocity_command_path

    path = velocity_command_path(params, actuator, delay_s=params.delay_s)  # type: ignore[arg-type]

    wanted = _controller_names(names)
    rows = []
    for name in wanted:
        d = design_controller(name, tf, params.delay_s)
        f = d.figures(tf, params.delay_s, actuator=path)
        finite = lambda x: float(x) if math.isfinite(x) else None
        rows.append(
            {
                "name": name,
                "description": d.description,
                "stable": f.stable,
                "bandwidth_hz": finite(f.bandwidth_hz),
                "bandwidth_3db_hz": finite(f.bandwidth_3db_hz),
                "ms": finite(f.ms),
                "delay_margin_s": finite(f.delay_margin_s),
            }
        )
    return rows
