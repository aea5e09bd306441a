"""``hhc machine``, ``hhc linearize``, ``hhc calibrate`` and ``hhc operating-points``: the machine and its model."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich import box
from rich.table import Table

from hhc.cli.common import (
    HeightOption,
    InputChoice,
    JsonOption,
    MachineOption,
    _machine,
    _physical_machine,
    _print_json,
    console,
)

if TYPE_CHECKING:  # numpy is imported when a command runs: not for --help
    import numpy as np


def machine(machine: MachineOption = None, json_out: JsonOption = False) -> None:
    """List the machine parameters with their units and sources."""
    from hhc.params import MachineParams

    params = _machine(machine)
    rows = [{**row, "value": getattr(params, row["key"])} for row in MachineParams.describe()]
    ident = None if params.identified is None else params.identified.model_dump()
    if json_out:
        out: dict = {"name": params.name, "parameters": rows}
        if ident is not None:
            out["identified"] = ident
        _print_json(out)
        return
    table = Table(title=f"machine: {params.name}")
    for col in ("key", "value", "unit", "source", "description"):
        table.add_column(col)
    for row in rows:
        table.add_row(
            row["key"], f"{row['value']:.6g}", row["unit"], row["source"], row["description"]
        )
    console.print(table)
    if ident is not None:
        console.print(
            f"identified plant (hhc identify) from {ident['pulse_log']} and "
            f"{ident['closed_loop_log']}: see `hhc limits --machine`; the physical keys above "
            "are the paper's defaults, not used by that plant"
        )


def _modes_table(title: str, poles, zeros) -> Table:
    table = Table(title=title)
    for col in ("", "wn (Hz)", "zeta", "s (1/s)"):
        table.add_column(col)
    for label, modes in (("pole", poles), ("zero", zeros)):
        for i, m in enumerate(modes, start=1):
            table.add_row(
                f"{label} {i}",
                f"{m['wn_hz']:.4f}",
                f"{m['zeta']:.4f}",
                f"{m['re']:.4f} +- {abs(m['im']):.4f}i",
            )
    return table


def linearize(
    height: HeightOption = None,
    machine: MachineOption = None,
    actuator: Annotated[
        InputChoice,
        typer.Option(
            "--input",
            help="Actuator input: cylinder velocity (flow valve) or force (pressure valve).",
        ),
    ] = InputChoice.velocity,
    json_out: JsonOption = False,
) -> None:
    """Linearize the nonlinear model (Eqs. 1-16) at a header height: poles, zeros, gains, operating point."""
    from hhc.analysis.linearize import linearize as do_linearize

    params = _physical_machine(machine, "linearize")
    lin = do_linearize(height, params, actuator=actuator.value)
    data = lin.to_dict()
    if json_out:
        _print_json(data)
        return
    op = data["operating_point"]
    unit = "m/s" if actuator is InputChoice.velocity else "N"
    console.print(
        _modes_table(
            f"linearization at h = {op['h_m']:.3f} m (input: cylinder {actuator.value}, {unit})",
            data["poles"],
            data["zeros"],
        )
    )
    gains = f"order {data['order']}, high-frequency gain {data['hf_gain']:.4f}"
    if data["lf_gain"] is not None:
        gains += (
            f" (Eq. 20: 3.5832), low-frequency gain of sP(s) {data['lf_gain']:.4f} (Eq. 20: 6.27)"
        )
    console.print(gains)
    table = Table(title="operating point (static equilibrium)")
    table.add_column("quantity")
    table.add_column("value")
    for key, value in op.items():
        if isinstance(value, float):
            table.add_row(key, f"{value:.6g}")
    console.print(table)


def _toml_value(value: Any) -> str:
    return json.dumps(value) if isinstance(value, str) else repr(float(value))


def calibrate(
    machine: MachineOption = None,
    height: HeightOption = None,
    write: Annotated[
        Path | None,
        typer.Option(
            "--write", help="Write the calibrated machine as a TOML file.", dir_okay=False
        ),
    ] = None,
    json_out: JsonOption = False,
) -> None:
    """Re-run the geometry fit of the nonlinear model to Eq. (20) and report its residuals."""
    from hhc.analysis.calibration import (
        FIXED_CHANGES,
        table_ii_comparison,
    )
    from hhc.analysis.calibration import calibrate as do_calibrate
    from hhc.output import check_out_file, replace_atomically

    params = _physical_machine(machine, "calibrate")
    if write is not None:
        check_out_file(write, "--write")  # before the fit: writable, not a directory
    result = do_calibrate(params, height_m=height)
    table_ii = table_ii_comparison(result.params, height)
    if write is not None:
        fields = {"name": result.params.name, **FIXED_CHANGES, **result.values}
        text = "".join(f"{k} = {_toml_value(v)}\n" for k, v in fields.items())
        write.parent.mkdir(parents=True, exist_ok=True)
        replace_atomically(write, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    if json_out:
        _print_json(
            {
                "success": result.success,
                "cost": result.cost,
                "fixed": FIXED_CHANGES,
                "fitted": result.values,
                "residuals": [
                    {
                        k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                        for k, v in r.items()
                    }
                    for r in result.to_rows()
                ],
                "table_ii": table_ii,
            }
        )
        return
    console.print(f"fixed departures from Table I: {FIXED_CHANGES}")
    console.print(
        f"fitted: {', '.join(f'{k} = {v:.6g}' for k, v in result.values.items())} "
        f"(cost {result.cost:.4g}, {'converged' if result.success else 'NOT within tolerance'})"
    )
    table = Table(title="residuals against Eq. (20)")
    for col in ("target", "Eq. (20)", "model", "error", "tolerance", "ok"):
        table.add_column(col)
    for r in result.to_rows():
        rel = r["kind"] == "relative"
        err = f"{100 * r['error']:+.2f} %" if rel else f"{r['error']:+.4f}"
        tol = (
            "not fitted"
            if not math.isfinite(r["tolerance"])
            else (f"{100 * r['tolerance']:.0f} %" if rel else f"{r['tolerance']:.3f}")
        )
        table.add_row(
            r["name"], f"{r['eq20']:.4f}", f"{r['model']:.4f}", err, tol, "yes" if r["ok"] else "NO"
        )
    console.print(table)
    table = Table(title="Table II (printed) against the model's equilibrium")
    for col in ("symbol", "Table II", "model", "difference"):
        table.add_column(col)
    for r in table_ii:
        fmt = lambda v: "-" if v is None else f"{v:.6g}"
        table.add_row(r["symbol"], fmt(r["table_ii"]), fmt(r["model"]), fmt(r["difference"]))
    console.print(table)
    if write is not None:
        console.print(f"calibrated machine written to {write}")


def _heights(spec: str) -> np.ndarray:
    from hhc.errors import InputError

    try:
        parts = [float(p) for p in spec.split(":")]
    except ValueError:
        raise InputError(
            f"--heights = {spec!r}: expected START:STOP:COUNT in m, e.g. 0.1:1.0:10"
        ) from None
    if (
        len(parts) != 3
        or not all(math.isfinite(p) for p in parts)
        or parts[2] < 1
        or parts[2] != int(parts[2])
        or parts[1] < parts[0]
    ):
        raise InputError(
            f"--heights = {spec!r}: expected START:STOP:COUNT in m with STOP >= START and a whole COUNT >= 1"
        )
    import numpy as np

    return np.linspace(parts[0], parts[1], int(parts[2]))


def operating_points(
    machine: MachineOption = None,
    heights: Annotated[
        str, typer.Option(help="Header heights START:STOP:COUNT, m.")
    ] = "0.1:1.0:10",
    out: Annotated[
        Path, typer.Option("--out", help="Directory for the figure (PNG and SVG).", file_okay=False)
    ] = Path("hhc-out/operating-points"),
    json_out: JsonOption = False,
) -> None:
    """How poles, zeros, gains and the limits move with header height (nonlinear model)."""
    from hhc.analysis.operating_points import operating_point_study
    from hhc.output import StagedOutput
    from hhc.plotting.limits import save_figure
    from hhc.plotting.operating_points import plot_operating_points

    params = _physical_machine(machine, "operating-points")
    wanted = _heights(heights)
    with StagedOutput(out) as stage:  # checked before computing; replaced only when whole
        study = operating_point_study(wanted, params)
        rows = study.to_rows()
        figures = stage.final(
            save_figure(plot_operating_points(study), stage.dir, "operating_points")
        )
        stage.commit()
    if json_out:
        _print_json({"rows": rows, "figures": [str(p) for p in figures]})
        return
    mode_cols = [
        ("height_m", "h (m)"),
        ("pole1_hz", "p1 Hz"),
        ("pole1_damping", "p1 zeta"),
        ("pole2_hz", "p2 Hz"),
        ("pole2_damping", "p2 zeta"),
        ("zero1_hz", "z1 Hz"),
        ("zero1_damping", "z1 zeta"),
        ("zero2_hz", "z2 Hz"),
        ("zero2_damping", "z2 zeta"),
    ]
    limit_cols = [
        ("height_m", "h (m)"),
        ("l_c_m", "l_c (m)"),
        ("hf_gain", "hf gain"),
        ("lf_gain", "lf gain"),
        ("pi_eq30_bandwidth_hz", "BW 0 dB (Hz)"),
        ("pi_eq30_bandwidth_3db_hz", "BW -3 dB (Hz)"),
        ("pi_eq30_ms", "Ms"),
        ("pi_eq30_delay_margin_s", "DM (s)"),
    ]
    for title, cols in (
        ("poles (p) and zeros (z) of P(s), slowest pair first", mode_cols),
        ("gains of sP(s) and the limits of the PI of Eq. (30) with the delay", limit_cols),
    ):
        table = Table(title=title, box=box.SIMPLE_HEAD)
        for _, head in cols:
            table.add_column(head, justify="right")
        for r in rows:
            table.add_row(*(f"{r[c]:.3f}" for c, _ in cols))
        console.print(table)
    console.print(f"figure: {figures[0]}")
