"""``hhc show``: every key of a scenario, with its value, unit, range and meaning."""

from __future__ import annotations

from typing import Annotated

import typer
from rich import box
from rich.table import Table

from hhc.cli.common import JsonOption, _print_json, console


def show(
    scenario: Annotated[
        str, typer.Argument(help="A shipped scenario (paper-blocks, ...) or a TOML file.")
    ],
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a key: KEY=VALUE (dotted path, TOML value)."),
    ] = None,
    json_out: JsonOption = False,
) -> None:
    """Every key of a scenario: value (as resolved, --set included), unit, range, meaning."""
    from hhc.scenarios import load_scenario, parse_override
    from hhc.scenarios.show import scenario_rows

    overrides = dict(parse_override(s) for s in (set_ or []))
    spec, source = load_scenario(scenario, overrides)
    rows = scenario_rows(spec)
    if json_out:
        _print_json({"scenario": spec.name, "version": spec.version, "keys": rows})
        return
    table = Table(title=f"{source}: every key", box=box.SIMPLE_HEAD)
    for col in ("key", "value", "unit", "range", "meaning"):
        table.add_column(col, overflow="fold", no_wrap=col == "key")
    for r in rows:
        value = r["value"]
        shown = (
            "unset"
            if value is None
            else format(value, ".6g")
            if isinstance(value, float)
            else str(value)
        )
        table.add_row(r["key"], shown, r["unit"], r["range"], r["meaning"])
    console.print(table)
