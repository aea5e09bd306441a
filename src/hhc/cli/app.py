"""The typer application and its commands."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, Optional

import typer
from rich.console import Console
from rich.table import Table

from hhc.params import MachineParams, load_machine

app = typer.Typer(
    name="hhc",
    help="Combine harvester header height control: models, fundamental limits, simulation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()


class PlantChoice(str, Enum):
    published = "published"
    linearized = "linearized"


class ActuatorChoice(str, Enum):
    delay = "delay"
    valve = "valve"


MachineOption = Annotated[
    Optional[Path],
    typer.Option("--machine", help="TOML file overriding machine parameters (see `hhc machine`).",
                 dir_okay=False),
]
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]


def _machine(path: Path | None) -> MachineParams:
    return load_machine(path) if path is not None else MachineParams()


def _print_json(obj: Any) -> None:
    typer.echo(json.dumps(obj, indent=2, allow_nan=False))


@app.command()
def machine(machine: MachineOption = None, json_out: JsonOption = False) -> None:
    """List the machine parameters with their units and sources."""
    params = _machine(machine)
    rows = [{**row, "value": getattr(params, row["key"])} for row in MachineParams.describe()]
    if json_out:
        _print_json({"name": params.name, "parameters": rows})
        return
    table = Table(title=f"machine: {params.name}")
    for col in ("key", "value", "unit", "source", "description"):
        table.add_column(col)
    for row in rows:
        table.add_row(row["key"], f"{row['value']:.6g}", row["unit"], row["source"], row["description"])
    console.print(table)


@app.command()
def limits(
    machine: MachineOption = None,
    plant: Annotated[PlantChoice, typer.Option(help="Plant model: Eq. (20) or Eqs. (17)-(19).")] = PlantChoice.published,
    actuator: Annotated[ActuatorChoice, typer.Option(help="Actuator: pure delay (Eq. 23) or valve + delay (Eq. 22).")] = ActuatorChoice.delay,
    out: Annotated[Path, typer.Option("--out", help="Directory for Figs. 10-12 (PNG and SVG).", file_okay=False)] = Path("hhc-out/limits"),
    json_out: JsonOption = False,
) -> None:
    """The fundamental-limits analysis of Section IV (poles, zeros, bandwidth, margins, stability)."""
    from hhc.analysis.limits import limits_study
    from hhc.plotting.limits import write_limits_figures

    params = _machine(machine)
    study = limits_study(params, plant.value, actuator.value)
    figures = write_limits_figures(study, out)
    if json_out:
        _print_json({**study.to_dict(), "figures": [str(p) for p in figures]})
        return
    table = Table(title=f"Fundamental limits: {params.name}, plant {plant.value}, actuator {actuator.value}")
    for col in ("quantity", "hhc", "paper", "definition"):
        table.add_column(col, overflow="fold")
    for row in study.table_rows():
        table.add_row(*row)
    console.print(table)
    console.print(f"figures: {', '.join(str(p) for p in figures if p.suffix == '.png')}")
