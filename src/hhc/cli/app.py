"""The typer application and its commands."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich import box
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
        table.add_row(
            row["key"], f"{row['value']:.6g}", row["unit"], row["source"], row["description"]
        )
    console.print(table)


@app.command()
def limits(
    machine: MachineOption = None,
    plant: Annotated[
        PlantChoice,
        typer.Option(
            help="Plant: Eq. (20), Eqs. (17)-(19), or the nonlinear model linearized at h_set_m."
        ),
    ] = PlantChoice.published,
    actuator: Annotated[
        ActuatorChoice,
        typer.Option(help="Actuator: pure delay (Eq. 23) or valve + delay (Eq. 22)."),
    ] = ActuatorChoice.delay,
    out: Annotated[
        Path,
        typer.Option("--out", help="Directory for Figs. 10-12 (PNG and SVG).", file_okay=False),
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
    from hhc.plotting.limits import write_limits_figures

    params = _machine(machine)
    designs = _design_rows(controllers, plant.value, params) if controllers else []
    study = limits_study(params, plant.value, actuator.value)
    figures = write_limits_figures(study, out)
    if json_out:
        _print_json({**study.to_dict(), "designs": designs, "figures": [str(p) for p in figures]})
        return
    table = Table(
        title=f"Fundamental limits: {params.name}, plant {plant.value}, actuator {actuator.value}"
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


def _design_rows(names: str, plant_kind: str, params: MachineParams) -> list[dict[str, Any]]:
    """Limits of the designs of :mod:`hhc.controllers.design` on the chosen plant."""
    from hhc.analysis.limits import plant_tf
    from hhc.controllers.design import DESIGN_NAMES, design_controller
    from hhc.errors import InputError

    wanted = [n.strip() for n in names.split(",") if n.strip()]
    unknown = [n for n in wanted if n not in DESIGN_NAMES]
    if unknown:
        raise InputError(
            f"--controllers {','.join(unknown)}: unknown; expected names from {', '.join(DESIGN_NAMES)}"
        )
    tf = plant_tf(plant_kind, params)
    rows = []
    for name in wanted:
        d = design_controller(name, tf, params.delay_s)
        f = d.figures(tf, params.delay_s)
        finite = lambda x: float(x) if np.isfinite(x) else None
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


HeightOption = Annotated[
    float | None,
    typer.Option("--height", help="Header height set point, m (default: the machine's h_set_m)."),
]


@app.command()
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

    params = _machine(machine)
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


@app.command()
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

    params = _machine(machine)
    result = do_calibrate(params, height_m=height)
    table_ii = table_ii_comparison(result.params, height)
    if write is not None:
        fields = {"name": result.params.name, **FIXED_CHANGES, **result.values}
        write.parent.mkdir(parents=True, exist_ok=True)
        write.write_text(
            "".join(f"{k} = {_toml_value(v)}\n" for k, v in fields.items()), encoding="utf-8"
        )
    if json_out:
        _print_json(
            {
                "success": result.success,
                "cost": result.cost,
                "fixed": FIXED_CHANGES,
                "fitted": result.values,
                "residuals": [
                    {
                        k: (None if isinstance(v, float) and not np.isfinite(v) else v)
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
            if not np.isfinite(r["tolerance"])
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
        or not all(np.isfinite(parts))
        or parts[2] < 1
        or parts[2] != int(parts[2])
        or parts[1] < parts[0]
    ):
        raise InputError(
            f"--heights = {spec!r}: expected START:STOP:COUNT in m with STOP >= START and a whole COUNT >= 1"
        )
    return np.linspace(parts[0], parts[1], int(parts[2]))


@app.command("operating-points")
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
    from hhc.plotting.limits import save_figure
    from hhc.plotting.operating_points import plot_operating_points

    params = _machine(machine)
    study = operating_point_study(_heights(heights), params)
    rows = study.to_rows()
    out.mkdir(parents=True, exist_ok=True)
    figures = save_figure(plot_operating_points(study), out, "operating_points")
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


@app.command()
def simulate(
    scenario: Annotated[
        str,
        typer.Argument(
            help="A shipped scenario (paper-step, paper-bode, paper-blocks, field-iso-c; add -vN for a version) or a TOML file."
        ),
    ],
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Override a key: KEY=VALUE (dotted path, TOML value). Repeatable."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Directory for one CSV per case, Parquet, the figure and summary.json.",
            file_okay=False,
        ),
    ] = None,
    json_out: JsonOption = False,
) -> None:
    """Run a closed-loop scenario with the exact delay (Figs. 7, 9, 15; field runs)."""
    from hhc.plotting.limits import save_figure
    from hhc.plotting.simulation import scenario_figure
    from hhc.scenarios import load_scenario, parse_override, run_scenario

    overrides = dict(parse_override(s) for s in (set_ or []))
    spec, source = load_scenario(scenario, overrides)
    total_steps = sum(
        s.duration_s / s.dt_s if s.experiment == "time" else len(s.sweep.frequencies_hz) * 3e4
        for _, s in spec.case_specs(source, overrides)
    )
    show = not json_out and console.is_terminal and total_steps > 5e6
    with _progress(show) as progress:
        task = progress.add_task(f"simulating {spec.name}", total=None)

        def tick(case: str, done: int, of: int) -> None:
            progress.update(task, description=f"{spec.name}: {case}", completed=done, total=of)

        result = run_scenario(spec, source, progress=tick, overrides=overrides)
    summary = result.to_dict()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        files = []
        for case in result.cases:
            df = (
                case.result.to_dataframe() if case.result is not None else case.sweep.to_dataframe()
            )
            path = out / f"{case.name}.csv"
            df.to_csv(path, index=False)
            df.to_parquet(out / f"{case.name}.parquet", index=False)
            files += [str(path), str(out / f"{case.name}.parquet")]
        files += [str(p) for p in save_figure(scenario_figure(result), out, spec.name)]
        summary["files"] = files
        (out / "summary.json").write_text(
            json.dumps(summary, indent=2, allow_nan=False), encoding="utf-8"
        )
    if json_out:
        _print_json(summary)
        return
    _print_simulation_table(summary, spec)
    if out is not None:
        console.print(f"wrote {len(summary['files'])} files to {out}")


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


def _print_simulation_table(summary: dict[str, Any], spec) -> None:
    table = Table(title=f"{spec.name} v{spec.version}: {spec.description}", box=box.SIMPLE_HEAD)
    if spec.experiment == "sine-sweep":
        for col in ("f (Hz)", "sim (dB)", "linear (dB)", "sim (deg)", "linear (deg)"):
            table.add_column(col, justify="right")
        case = summary["cases"][0]
        for row in zip(
            case["frequency_hz"],
            case["sim_gain_db"],
            case["linear_gain_db"],
            case["sim_phase_deg"],
            case["linear_phase_deg"],
            strict=False,
        ):
            table.add_row(*(f"{v:.3f}" if i == 0 else f"{v:.2f}" for i, v in enumerate(row)))
        console.print(table)
        console.print(
            f"max |gain error| {case['max_gain_error_db']:.3f} dB, "
            f"max |phase error| {case['max_phase_error_deg']:.2f} deg"
        )
        return
    band_cm = 100 * summary["cases"][0]["band_m"] if summary["cases"] else 0.0
    heads = [
        "case",
        "RMS (cm)",
        "max (cm)",
        f"out of +-{band_cm:g} cm",
        "strikes",
        "peak l_c' (mm/s)",
        "status",
    ]
    for head in heads:
        table.add_column(
            head, justify="left" if head in ("case", "status") else "right", no_wrap=head == "case"
        )
    for c in summary["cases"]:
        status = f"DIVERGED at {c['diverged_at_s']:.2f} s" if c["diverged"] else "ok"
        table.add_row(
            c["name"],
            f"{100 * c['rms_error_m']:.2f}",
            f"{100 * c['max_error_m']:.2f}",
            f"{100 * c['share_outside_band']:.1f} %",
            str(c["strikes"]),
            f"{1000 * c['peak_cylinder_velocity_m_s']:.1f}",
            status,
        )
    console.print(table)


@app.command()
def compare(
    scenario: Annotated[
        str, typer.Argument(help="A shipped scenario or a TOML file (a time experiment).")
    ],
    controllers: Annotated[
        str,
        typer.Option(
            "--controllers",
            help="Comma-separated designs: " + ", ".join(DESIGNS) + ".",
        ),
    ] = ",".join(DESIGNS),
    budget: Annotated[
        str,
        typer.Option(
            "--budget", help="Error budget BAND_M:COVERAGE[:STRIKES] for the maximum ground speed."
        ),
    ] = "0.05:0.95:0",
    case: Annotated[
        str | None, typer.Option("--case", help="The scenario case to use (default: its last).")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a scenario key: KEY=VALUE. Repeatable."),
    ] = None,
    robust_runs: Annotated[
        int,
        typer.Option(
            "--robust-runs", min=0, help="Seeded perturbation runs per controller (0: skip)."
        ),
    ] = 10,
    no_speed: Annotated[
        bool, typer.Option("--no-speed", help="Skip the maximum ground speed search.")
    ] = False,
    out: Annotated[
        Path,
        typer.Option(
            "--out", help="Directory for the comparison figures and JSON.", file_okay=False
        ),
    ] = Path("hhc-out/compare"),
    json_out: JsonOption = False,
) -> None:
    """Compare controllers: bandwidth, Ms, delay margin, field errors, robustness, maximum ground speed."""
    from hhc.plotting.compare import write_compare_figures
    from hhc.scenarios import load_scenario, parse_override
    from hhc.studies.compare import compare_controllers
    from hhc.studies.ground_speed import parse_budget

    overrides = dict(parse_override(s) for s in (set_ or []))
    spec, source = load_scenario(scenario, overrides)
    names = [n.strip() for n in controllers.split(",") if n.strip()]
    show = not json_out and console.is_terminal
    with _progress(show) as progress:
        task = progress.add_task(f"comparing on {spec.name}", total=len(names))
        result = compare_controllers(
            spec,
            source,
            names,
            overrides,
            parse_budget(budget),
            case,
            robust_runs,
            speed=not no_speed,
            progress=lambda name, done, of: progress.update(
                task, description=f"{spec.name}: {name}", completed=done
            ),
        )
    data = result.to_dict()
    figures = write_compare_figures(result, out)
    data["figures"] = [str(p) for p in figures]
    (out / "compare.json").write_text(json.dumps(data, indent=2, allow_nan=False), encoding="utf-8")
    if json_out:
        _print_json(data["controllers"])
        return
    table = Table(
        title=f"{spec.name} v{spec.version}, {result.case}: budget {result.budget.describe()}",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    heads = [
        "controller",
        "BW Hz",
        "Ms",
        "DM s",
        "RMS cm",
        "max cm",
        "hits",
        "worst cm",
        "vmax m/s",
    ]
    for h in heads:
        table.add_column(
            h, justify="left" if h == "controller" else "right", no_wrap=h == "controller"
        )

    def cm(x):
        return "-" if x is None else f"{100 * x:.2f}"

    def num(x, fmt):
        return "-" if x is None else format(x, fmt)

    for c in data["controllers"]:
        rms = "DIVERGED" if c["diverged"] else cm(c["rms_error_m"])
        worst = (
            cm(c["worst_rms_error_m"])
            if c["worst_rms_error_m"] is not None or not c["unstable_share"]
            else f"{100 * c['unstable_share']:.0f} % unstable"
        )
        table.add_row(
            c["name"],
            num(c["bandwidth_hz"], ".3f"),
            num(c["ms"], ".2f"),
            num(c["delay_margin_s"], ".2f"),
            rms,
            cm(c["max_error_m"]),
            str(c["strikes"]),
            worst,
            (">= " if c["max_speed_capped"] else "") + num(c["max_speed_m_s"], ".2f"),
        )
    console.print(table)
    console.print(
        "BW: |S| = 0 dB bandwidth of the feedback loop; DM: delay margin; hits: ground strikes; "
        f"worst: RMS error in the worst of {robust_runs} seeded perturbations; vmax: highest ground "
        "speed within the budget (>=: it passed at the top of the speed scan)"
    )
    console.print(f"figures: {', '.join(str(p) for p in figures if p.suffix == '.png')}")


@app.command()
def report(
    machine: MachineOption = None,
    plant: Annotated[
        PlantChoice,
        typer.Option(
            help="Plant of the limits analysis (Eq. 20, Eqs. 17-19, or the nonlinear model at h_set_m)."
        ),
    ] = PlantChoice.published,
    scenario: Annotated[
        list[str] | None,
        typer.Option(
            "--scenario",
            help="Scenario for the controller comparison (repeatable; default paper-blocks).",
        ),
    ] = None,
    controllers: Annotated[
        str, typer.Option("--controllers", help="Comma-separated designs to compare.")
    ] = ",".join(DESIGNS),
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Override a key of the comparison scenarios: KEY=VALUE. Repeatable."
        ),
    ] = None,
    budget: Annotated[
        str,
        typer.Option(
            "--budget", help="Error budget BAND_M:COVERAGE[:STRIKES] for the maximum ground speed."
        ),
    ] = "0.05:0.95:0",
    robust_runs: Annotated[
        int,
        typer.Option(
            "--robust-runs", min=0, help="Seeded perturbation runs per controller (0: skip)."
        ),
    ] = 10,
    no_speed: Annotated[
        bool, typer.Option("--no-speed", help="Skip the maximum ground speed search.")
    ] = False,
    sweep: Annotated[
        list[str] | None,
        typer.Option(
            "--sweep",
            help="What-if sweep file or shipped sweep (repeatable; default delay-v1 and two-limits-v1).",
        ),
    ] = None,
    workers: Annotated[
        int, typer.Option("--workers", min=1, help="Worker processes for the sweeps.")
    ] = 2,
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            help="Directory for report.html, report.json, figures/ and sweeps/.",
            file_okay=False,
        ),
    ] = Path("hhc-out/report"),
) -> None:
    """The study report: machine, limits, the paper's experiments, controllers, ground speed, what-ifs (one HTML file)."""
    from hhc.report import DEFAULT_SWEEPS, ReportPlan, run_report, write_report
    from hhc.scenarios import parse_override
    from hhc.studies.ground_speed import parse_budget

    names = tuple(n.strip() for n in controllers.split(",") if n.strip())
    plan = ReportPlan(
        params=_machine(machine),
        plant=plant.value,
        scenarios=tuple(scenario or ("paper-blocks",)),
        controllers=names,
        overrides=dict(parse_override(s) for s in (set_ or [])),
        budget=parse_budget(budget),
        robust_runs=robust_runs,
        speed=not no_speed,
        sweeps=tuple(sweep or DEFAULT_SWEEPS),
        workers=workers,
    )
    with _progress(console.is_terminal) as progress:
        task = progress.add_task("report", total=None)
        result = run_report(
            plan,
            out,
            progress=lambda what, done, of: progress.update(
                task, description=f"report: {what}", completed=done, total=of
            ),
        )
        progress.update(task, description="report: figures and HTML")
        files = write_report(result, out)
    console.print(result.binding.statement())
    console.print(
        f"report: {files.html} ({len(files.figures)} figures embedded; numbers in {files.json})"
    )


def _register_commands() -> None:
    from hhc.cli.sweep import register

    register(app)


_register_commands()
