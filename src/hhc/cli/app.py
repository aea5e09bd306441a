"""The typer application: the commands, each from its module of :mod:`hhc.cli`."""

from __future__ import annotations

import typer

from hhc.cli import compare, identify, limits, model, report, simulate, sweep
from hhc.cli import show as show_cmd

app = typer.Typer(
    name="hhc",
    help="Combine harvester header height control: models, fundamental limits, simulation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


app.command()(model.machine)
app.command()(limits.limits)
app.command()(model.linearize)
app.command()(model.calibrate)
app.command("operating-points")(model.operating_points)
app.command()(simulate.simulate)
app.command()(show_cmd.show)
app.command()(compare.compare)
app.command()(report.report)
sweep.register(app)
identify.register(app)
