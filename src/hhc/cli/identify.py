"""The ``hhc test-signal`` and ``hhc identify`` commands: parse -> :mod:`hhc.identify`
-> print/write. Registered on the typer app by :func:`register`."""

from __future__ import annotations

import json
import os
import tempfile
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from hhc.cli.common import JsonOption, out_option

__all__ = ["register"]

console = Console()


class TestKind(str, Enum):
    pulse = "pulse"
    multisine = "multisine"


def _write_csv(df: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".csv")
    os.close(fd)
    df.to_csv(tmp, index=False, float_format="%.9g")
    os.replace(tmp, path)


def test_signal(
    kind: Annotated[
        TestKind, typer.Argument(help="pulse (standing machine) or multisine (closed loop).")
    ],
    out: Annotated[
        Path | None, typer.Option("--out", help="CSV file for the program.", dir_okay=False)
    ] = None,
    max_command: Annotated[
        float, typer.Option("--max-command", help="Pulse test: largest pulse, command units.")
    ] = 1.0,
    period: Annotated[float, typer.Option("--period", help="Multisine period, s.")] = 20.0,
    periods: Annotated[
        int, typer.Option("--periods", help="Multisine periods after the first.")
    ] = 30,
    k_hydr: Annotated[
        float,
        typer.Option(
            "--k-hydr",
            help="Multisine: valve gain (m/s per command unit) from the pulse test, sizes the valve tones.",
        ),
    ] = 0.032,
    height: Annotated[
        float, typer.Option("--height", help="Multisine: reference height, m.")
    ] = 0.3,
    seed: Annotated[int, typer.Option("--seed", help="Multisine: seed of the tone phases.")] = 0,
    tone_stroke: Annotated[
        float,
        typer.Option(
            "--tone-stroke",
            help="Multisine: cylinder stroke per valve tone, m (1-3 Hz tones: 3x); lower it if the valve cannot deliver the command.",
        ),
    ] = 0.0004,
    json_out: Annotated[bool, typer.Option("--json", help="Print the design as JSON.")] = False,
) -> None:
    """Write a test program (CSV) and state its design: amplitudes, band, duration."""
    from hhc.identify.signals import MultisineDesign, PulseDesign, multisine_program, pulse_program

    if kind is TestKind.pulse:
        design: Any = PulseDesign(max_command=max_command)
        program = pulse_program(design)
    else:
        design = MultisineDesign(
            period_s=period,
            periods=periods,
            k_hydr=k_hydr,
            height_set_m=height,
            seed=seed,
            tone_stroke_m=tone_stroke,
        )
        program = multisine_program(design)
    info = design.describe()
    if kind is TestKind.multisine:
        v = program["valve_cmd"].to_numpy()
        # what the valve must deliver: state it, so the user can check the hydraulics
        info["valve_cmd_rms"] = float(v.std())
        info["valve_cmd_peak"] = float(abs(v).max())
        info["cylinder_velocity_rms_m_s"] = float(v.std() * design.k_hydr)
    path = out or Path(f"hhc-out/test-{kind.value}.csv")
    _write_csv(program, path)
    info["file"] = str(path)
    if json_out:
        typer.echo(json.dumps(info, indent=2, allow_nan=False))
        return
    table = Table(title=f"{kind.value} test program", box=box.SIMPLE_HEAD)
    table.add_column("design")
    table.add_column("value", overflow="fold")
    for key, value in info.items():
        table.add_row(key, json.dumps(value) if not isinstance(value, str) else value)
    console.print(table)


def identify(
    pulse: Annotated[
        Path,
        typer.Option(
            "--pulse",
            help="Pulse-test log (CSV, Parquet, MDF4 .mf4, CAN .asc/.blf).",
            dir_okay=False,
        ),
    ],
    closed_loop: Annotated[
        Path, typer.Option("--closed-loop", help="Closed-loop multisine log.", dir_okay=False)
    ],
    out: Annotated[
        Path, out_option("Directory for machine.toml, identify.json and the figures.")
    ] = Path("hhc-out/identify"),
    columns: Annotated[
        str | None,
        typer.Option(
            "--columns",
            help="Map log names: time_s=t[ms],valve_cmd=I,cylinder_pos_m=pos[mm],height_m=h,height_ref_m=r.",
        ),
    ] = None,
    dbc: Annotated[
        Path | None, typer.Option("--dbc", help="DBC file decoding a CAN log.", dir_okay=False)
    ] = None,
    period: Annotated[
        float | None,
        typer.Option(
            "--period",
            help="Multisine period, s (default: that of `hhc test-signal multisine`, 20 s).",
        ),
    ] = None,
    name: Annotated[
        str, typer.Option("--name", help="Name of the identified machine.")
    ] = "identified machine",
    figures: Annotated[
        bool,
        typer.Option(
            "--figures/--no-figures", help="Write the Bode, time-fit and flow-curve figures."
        ),
    ] = True,
    json_out: JsonOption = False,
) -> None:
    """Identify the valve, delay and plant (Eq. 20 structure) from the two test logs; write a machine file."""
    from hhc.errors import InputError
    from hhc.identify import identify as run
    from hhc.identify.logs import parse_columns
    from hhc.output import StagedOutput

    if period is not None and not period > 0:
        raise InputError(f"--period = {period!r}: expected a number > 0 s")
    # --out is checked before the fit; its files replace the old ones only when all are written
    with StagedOutput(out) as stage:
        result = run(pulse, closed_loop, columns=parse_columns(columns), dbc=dbc, period_s=period)
        data = result.to_dict()
        machine_file = stage.moved(result.write_machine_file(stage.dir, name))
        data["machine_file"] = str(machine_file)
        if figures:
            from hhc.plotting.identify import write_identify_figures

            written = write_identify_figures(result, stage.dir)
            data["figures"] = [str(p) for p in stage.final(written)]
        (stage.dir / "identify.json").write_text(
            json.dumps(data, indent=2, allow_nan=False), encoding="utf-8"
        )
        stage.commit()
    if json_out:
        typer.echo(json.dumps(data, indent=2, allow_nan=False))
        return
    unit = data["command_unit"] or "command unit"
    table = Table(title=f"identified from {pulse.name} and {closed_loop.name}", box=box.SIMPLE_HEAD)
    for col in ("quantity", "value", "95 % interval"):
        table.add_column(col)
    iv = lambda x, f: f"{format(x[0], f)} .. {format(x[1], f)}"
    for label, key, fmt in (("pole", "poles", ".3f"), ("zero", "zeros", ".3f")):
        for i, m in enumerate(data[key], start=1):
            table.add_row(
                f"{label} {i} (Hz, zeta)",
                f"{m['wn_hz']:.3f}, {m['zeta']:.3f}",
                f"{iv(m['wn_hz_interval'], fmt)}, {iv(m['zeta_interval'], fmt)}",
            )
    table.add_row(
        "high-frequency gain (m/m)", f"{data['hf_gain']:.3f}", iv(data["hf_gain_interval"], ".3f")
    )
    table.add_row("delay (s)", f"{data['delay_s']:.3f}", iv(data["delay_s_interval"], ".3f"))
    table.add_row(
        "delay + valve lag 2 zeta/omega (s)",
        f"{data['effective_delay_s']:.3f}",
        iv(data["effective_delay_s_interval"], ".3f"),
    )
    table.add_row(
        "valve (Hz, zeta)",
        f"{data['valve_hz']:.2f}, {data['valve_zeta']:.2f}",
        f"{iv(data['valve_hz_interval'], '.2f')}, {iv(data['valve_zeta_interval'], '.2f')}",
    )
    table.add_row(
        f"k_hydr (m/s per {unit})", f"{data['k_hydr']:.4g}", iv(data["k_hydr_interval"], ".4g")
    )
    table.add_row(
        f"dead band ({unit})", f"{data['deadband']:.4g}", iv(data["deadband_interval"], ".4g")
    )
    table.add_row(
        "fit: NRMSE held back (height, pulses)", f"{data['fit']:.3f}, {data['fit_pulse']:.4f}", ""
    )
    console.print(table)
    for w in data["warnings"]:
        console.print(f"[yellow]warning:[/yellow] {w}")
    console.print(f"machine file: {machine_file} (use it with --machine)")


def register(app: typer.Typer) -> None:
    app.command("test-signal")(test_signal)
    app.command("identify")(identify)
