"""What the ``hhc`` commands share: the console, the common options and choices, JSON output."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from hhc.params import MachineParams, load_machine

console = Console()

#: The designs of :data:`hhc.controllers.design.DESIGN_NAMES`, spelled out so that the CLI
#: starts without importing the controllers (tests/test_compare.py checks they agree).
DESIGNS = (
    "pi-eq30",
    "pi-tuned",
    "smith",
    "lqg",
    "skyhook",
    "lookahead-sensor",
    "lookahead-map",
    "mpc-preview",
)


class PlantChoice(str, Enum):
    published = "published"
    linearized = "linearized"
    nonlinear = "nonlinear"
    identified = "identified"


class InputChoice(str, Enum):
    velocity = "velocity"
    force = "force"


class ActuatorChoice(str, Enum):
    delay = "delay"
    valve = "valve"


MachineOption = Annotated[
    Path | None,
    typer.Option(
        "--machine",
        help="TOML file overriding machine parameters (see `hhc machine`).",
        dir_okay=False,
    ),
]
JsonOption = Annotated[
    bool, typer.Option("--json", help="Print one JSON object instead of tables.")
]


HeightOption = Annotated[
    float | None,
    typer.Option("--height", help="Header height set point, m (default: the machine's h_set_m)."),
]


def _machine(path: Path | None) -> MachineParams:
    return load_machine(path) if path is not None else MachineParams()


def _print_json(obj: Any) -> None:
    from hhc.output import dumps_json

    typer.echo(dumps_json(obj))  # NaN and inf as null


def _controller_names(names: str) -> list[str]:
    """The designs of ``--controllers a,b``: at least one, each known, none twice."""
    from hhc.errors import InputError

    wanted = [n.strip() for n in names.split(",")]
    if not any(wanted):
        raise InputError(
            f"--controllers = {names!r}: no controller named; expected names from {', '.join(DESIGNS)}"
        )
    unknown = [n for n in wanted if n not in DESIGNS]
    if unknown:
        raise InputError(
            f"--controllers {','.join(n or '(empty name)' for n in unknown)}: unknown; "
            f"expected comma-separated names from {', '.join(DESIGNS)}"
        )
    twice = sorted({n for n in wanted if wanted.count(n) > 1})
    if twice:
        raise InputError(f"--controllers = {names!r}: {', '.join(twice)} twice; expected each once")
    return wanted


def _progress(show: bool):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        disable=not show,
        transient=True,
    )
