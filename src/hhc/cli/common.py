"""What the ``hhc`` commands share: the console, the common options and choices, JSON output."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console

from hhc.controllers.registry import describe_designs, design_names

if TYPE_CHECKING:  # hhc.params (pydantic) is imported when a command runs: not for --help
    from hhc.params import MachineParams

console = Console()

#: The designs of the registry (:mod:`hhc.controllers.registry` imports nothing heavy).
DESIGNS = design_names()


def designs_help(prefix: str = "Comma-separated designs") -> str:
    """The help of a ``--controllers`` option: every design with its registry defaults."""
    return f"{prefix}: " + "; ".join(f"{name}: {text}" for name, text in describe_designs()) + "."


def refresh_help(command: Any) -> None:
    """Set the ``--controllers`` help of every command from the registry as it is now
    (the typer declarations are read once, at import)."""
    for name, sub in getattr(command, "commands", {}).items():
        for param in sub.params:
            if param.name == "controllers":
                prefix = (
                    "Also analyse these designs (comma-separated) with the machine's delay"
                    if name == "limits"
                    else "Comma-separated designs"
                )
                param.help = designs_help(prefix)


class PlantChoice(str, Enum):
    auto = "auto"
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

#: The study options that ``compare`` and ``report`` share.
RobustRunsOption = Annotated[
    int,
    typer.Option("--robust-runs", min=0, help="Seeded perturbation runs per controller (0: skip)."),
]
NoSpeedOption = Annotated[
    bool, typer.Option("--no-speed", help="Skip the maximum ground speed search.")
]


#: The sweep options that ``sweep`` and ``report`` share.
WorkersOption = Annotated[
    int,
    typer.Option("--workers", min=1, help="Local worker processes that run the sweep points."),
]
YesOption = Annotated[
    bool,
    typer.Option(
        "--yes", help="Run a sweep of more than 100 000 points (its size and time are shown first)."
    ),
]


#: ``--tol TOL``: the step chosen from a tolerance, for every command that runs scenarios
#: (``simulate``, ``compare``, ``sweep``, ``report``); merged by :func:`tol_overrides`.
TolOption = Annotated[
    float | None,
    typer.Option(
        "--tol",
        help="Choose the step from a tolerance: the largest dt_s whose estimated max "
        "error in h (m, against the continuous loop) is <= TOL, by step doubling; sets "
        "dt_s = auto and tol_m = TOL (dt_s = auto alone: 1e-4 m).",
    ),
]


def tol_overrides(tol: float | None) -> dict[str, Any]:
    """The scenario keys ``--tol TOL`` sets: ``dt_s = "auto"`` and ``tol_m = TOL`` (none
    without it). TOL is checked first, as the scenario key ``tol_m`` is (a finite number
    in its range), so a bad value is one line naming ``--tol`` before anything runs."""
    if tol is None:
        return {}
    from hhc.sim.config import check_tol

    return {"dt_s": "auto", "tol_m": check_tol(tol, "--tol")}


def out_option(help: str) -> Any:
    """The ``--out DIR`` option of a command that writes files (a directory, never a file);
    ``help`` says what goes in it."""
    return typer.Option("--out", help=help, file_okay=False)


HeightOption = Annotated[
    float | None,
    typer.Option("--height", help="Header height set point, m (default: the machine's h_set_m)."),
]


def _machine(path: Path | None) -> MachineParams:
    from hhc.params import MachineParams, load_machine

    return load_machine(path) if path is not None else MachineParams()


def _physical_machine(path: Path | None, command: str) -> MachineParams:
    """The machine for a command that needs the physical model (Eqs. 1-16): an identified
    machine (``hhc identify``) has none, so it is refused with one line."""
    params = _machine(path)
    if params.identified is not None:
        from hhc.errors import InputError

        raise InputError(
            f"machine file '{path}': an identified machine has no physical model for "
            f"`hhc {command}` (its plant is the identified one); expected a machine file "
            "of physical parameters, or use limits/simulate/compare/sweep/report"
        )
    return params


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


def progress_wanted(show: bool) -> bool:
    """A progress bar only where someone watches: both stdout and stderr a terminal (quiet
    when either is piped or redirected, and with ``--json``, which callers pass as ``show``)."""
    import sys

    return bool(show) and sys.stdout.isatty() and sys.stderr.isatty()


def _progress(show: bool):
    """A rich progress bar on stderr (elapsed and remaining time), shown when
    :func:`progress_wanted`, removed when done."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        disable=not progress_wanted(show),
        transient=True,
    )


def machine_overrides(path: Path | None) -> dict[str, Any]:
    """Scenario overrides that put the machine file ``path`` in place of the scenario's
    ``[machine]`` table (checked first, so a bad file gives its own one-line error)."""
    if path is None:
        return {}
    import tomllib

    from hhc.params import load_machine

    load_machine(path)
    return {"machine": tomllib.loads(path.read_text(encoding="utf-8"))}
