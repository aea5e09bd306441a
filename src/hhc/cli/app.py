"""The typer application: the commands, each from its module of :mod:`hhc.cli`."""

from __future__ import annotations

from typing import Annotated

import typer

from hhc.cli import compare, identify, limits, model, report, sensors, simulate, sweep
from hhc.cli import show as show_cmd

app = typer.Typer(
    name="hhc",
    help="Combine harvester header height control: models, fundamental limits, simulation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _print_version(value: bool) -> None:
    if value:
        from hhc import __version__

        typer.echo(f"hhc {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print hhc's version."
        ),
    ] = False,
) -> None:
    """Combine harvester header height control: models, fundamental limits, simulation."""


app.command()(model.machine)
app.command()(limits.limits)
app.command()(model.linearize)
app.command()(model.calibrate)
app.command("operating-points")(model.operating_points)
app.command()(simulate.simulate)
app.command()(show_cmd.show)
app.command()(compare.compare)
app.command()(report.report)
app.command()(sensors.sensors)
sweep.register(app)
identify.register(app)
