"""The ``hhc sweep`` command: parse -> :mod:`hhc.sweeps` -> print/write.

Registered on the typer app by :func:`register` (``hhc.cli.app`` calls it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from hhc.cli.common import (
    JsonOption,
    TolOption,
    WorkersOption,
    YesOption,
    out_option,
    tol_overrides,
)

__all__ = ["register", "sweep"]

#: Rows shown in the terminal table; the files hold them all.
_SHOWN_ROWS = 60


def sweep(
    file: Annotated[str, typer.Argument(help="A sweep TOML file, or a shipped sweep (delay-v1).")],
    out: Annotated[
        Path, out_option("Directory for DIR/<name>.csv (resumable), .parquet and the figure.")
    ] = Path("hhc-out/sweep"),
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            help="Run the points on a Dask distributed cluster, tcp://HOST:PORT (--workers is "
            "then ignored).",
        ),
    ] = None,
    workers: WorkersOption = 2,
    yes: YesOption = False,
    restart: Annotated[
        bool,
        typer.Option(
            "--restart",
            help="Discard the table in --out and start a new one (a resume under a changed sweep, scenario or hhc is refused).",
        ),
    ] = False,
    machine: Annotated[
        Path | None,
        typer.Option(
            "--machine",
            help="Machine file for every point (e.g. from `hhc identify`); the sweep's own keys win.",
            dir_okay=False,
        ),
    ] = None,
    tol: TolOption = None,
    json_out: JsonOption = False,
) -> None:
    """What-if sweep: limits and simulated errors over a grid or seeded random sample of scenario keys."""
    from hhc.cli.common import _progress
    from hhc.plotting.sweep import write_sweep_figure
    from hhc.sweeps import load_sweep, plan_sweep, run_sweep
    from hhc.sweeps.schema import with_fixed_keys

    step = tol_overrides(tol)  # checked before the sweep file is read
    spec, source = load_sweep(file)
    spec = with_fixed_keys(spec, step, "--tol", source)
    if machine is not None:
        from hhc.params import load_machine
        from hhc.report.study import machine_overrides

        # the machine's keys as fixed machine.<key> overrides of every point
        fixed = {**machine_overrides(load_machine(machine)), **spec.fixed}
        spec = spec.model_copy(update={"fixed": fixed})
    # every point is validated before anything is written
    plan = plan_sweep(spec, source, confirmed=yes, workers=workers)
    console = Console()
    with _progress(not json_out and console.is_terminal) as progress:
        task = progress.add_task(f"sweep {spec.name}", total=len(plan.points))
        run = run_sweep(
            plan,
            out,
            workers=workers,
            scheduler=scheduler,
            progress=lambda done, of: progress.update(task, completed=done, total=of),
            restart=restart,
        )
    from hhc.output import StagedOutput

    with StagedOutput(out) as stage:  # the figure replaces the last one only when it is whole
        figures = stage.final(write_sweep_figure(run, stage.dir))
        stage.commit()
    data = run.to_dict()
    data["figures"] = [str(p) for p in figures]
    if json_out:
        typer.echo(json.dumps(data, indent=2, allow_nan=False))
        return
    console.print(_table(data))
    console.print(
        f"{data['ran']} points run, {data['skipped']} already in {data['csv']}; "
        f"table {data['parquet']}; figure {figures[0]}"
    )


def _table(data: dict[str, Any]) -> Table:
    table = Table(
        title=f"{data['name']}: {data['scenario']}, {data['case']}"
        + (f", {data['controller']}" if data["controller"] else ""),
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    from hhc.scenarios.describe import GROUND_SPEED_KEY, KM_H_PER_M_S

    def param_heads(p: str) -> list[str]:  # the ground speed in m/s and km/h
        head = p.rsplit(".", 1)[-1].split("_")[0]
        return [head, "km/h"] if p == GROUND_SPEED_KEY else [head]

    def param_cells(p: str, v: Any) -> list[str]:
        shown = format(v, ".6g") if isinstance(v, float) else str(v)
        if p != GROUND_SPEED_KEY:
            return [shown]
        return [shown, format(KM_H_PER_M_S * v, ".1f") if isinstance(v, (int, float)) else "-"]

    # each point's integration step: a column where the points differ (dt_s = "auto"
    # chooses it per point), else one line in the caption
    steps = dict.fromkeys((r.get("dt_s"), r.get("tol_m")) for r in data["rows"])
    dt_column = len(steps) > 1 and "dt_s" not in data["parameters"]

    heads = [
        "pt",
        *(h for p in data["parameters"] for h in param_heads(p)),
        "BW Hz",
        "BW3 Hz",
        "Ms",
        "DM s",
        "RMS cm",
        "max cm",
        "out %",
        "hits",
        *(["dt ms"] if dt_column else []),
        "status",
    ]
    for h in heads:
        table.add_column(h, justify="right", no_wrap=True)

    def num(x: Any, fmt: str, scale: float = 1.0) -> str:
        return (
            "-"
            if x is None or (isinstance(x, float) and not math.isfinite(x))
            else format(scale * x, fmt)
        )

    for r in data["rows"][:_SHOWN_ROWS]:
        status = "DIVERGED" if r["diverged"] else "ok" if r["stable"] else "unstable"
        table.add_row(
            str(r["point"]),
            *(c for p in data["parameters"] for c in param_cells(p, r[p])),
            num(r["bandwidth_hz"], ".3f"),
            num(r["bandwidth_3db_hz"], ".3f"),
            num(r["ms"], ".2f"),
            num(r["delay_margin_s"], ".2f"),
            num(r["rms_error_m"], ".2f", 100),
            num(r["max_error_m"], ".2f", 100),
            num(r["share_outside_band"], ".1f", 100),
            str(r["strikes"]),
            *([num(r.get("dt_s"), ".3g", 1000)] if dt_column else []),
            status,
        )
    caption = (
        "DIVERGED: the run diverged (diverged_at_s in the files); BW: |S| = 0 dB bandwidth, BW3: |S| = -3 dB (linear loop, exact delay); DM: delay margin; "
        f"out: share outside the band; {', '.join(data['parameters'])} in SI units"
        + (", the ground speed also in km/h" if GROUND_SPEED_KEY in data["parameters"] else "")
        + _step_caption(steps, dt_column)
    )
    if len(data["rows"]) > _SHOWN_ROWS:
        caption += f"; first {_SHOWN_ROWS} of {len(data['rows'])} points shown, all are in the CSV and Parquet files"
    table.caption = caption
    return table


def _step_caption(steps: dict[tuple[Any, Any], None], dt_column: bool) -> str:
    """The integration step in the caption: one for every point, or what the dt column is."""
    tols = {tol for _, tol in steps if tol is not None}
    chosen = f", chosen for tol_m = {next(iter(tols)):g} m" if len(tols) == 1 else ""
    if dt_column:
        return "; dt: each point's integration step" + (
            chosen or ", chosen for its tol_m" if tols else ""
        )
    if len(steps) != 1:
        return ""
    ((dt, tol),) = steps
    if dt is None:
        return ""
    return f"; step dt_s = {dt:g} s at every point" + (chosen if tol is not None else "")


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app``."""
    app.command("sweep")(sweep)
