"""Scenarios: validated, versioned TOML descriptions of simulated experiments (Section V).

``load_scenario("paper-blocks")`` finds the newest shipped version
(``data/paper-blocks-v1.toml``); ``"paper-blocks-v1"`` asks for one version; any other
string is a path to a TOML file.
"""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from hhc.errors import InputError
from hhc.io import read_text
from hhc.scenarios.case import Case, build_case, build_cases, scenario_case
from hhc.scenarios.runner import CaseResult, ScenarioResult, run_case, run_scenario
from hhc.scenarios.schema import Scenario, apply_overrides, parse_override, parse_scenario
from hhc.scenarios.sine_sweep import SineSweepResult

__all__ = [
    "Scenario",
    "ScenarioResult",
    "CaseResult",
    "SineSweepResult",
    "Case",
    "load_scenario",
    "shipped_scenarios",
    "run_scenario",
    "run_case",
    "build_case",
    "build_cases",
    "scenario_case",
    "parse_override",
]

_VERSIONED = re.compile(r"^(?P<name>[a-z0-9-]+?)-v(?P<version>\d+)$")


def shipped_scenarios() -> dict[str, dict[int, Any]]:
    """{name: {version: resource}} of the scenarios shipped with hhc."""
    out: dict[str, dict[int, Any]] = {}
    for entry in resources.files("hhc.scenarios").joinpath("data").iterdir():
        m = (
            _VERSIONED.match(entry.name.removesuffix(".toml"))
            if entry.name.endswith(".toml")
            else None
        )
        if m:
            out.setdefault(m["name"], {})[int(m["version"])] = entry
    return out


def _read(name_or_path: str) -> tuple[str, str]:
    shipped = shipped_scenarios()
    m = _VERSIONED.match(name_or_path)
    if name_or_path in shipped:
        versions = shipped[name_or_path]
        entry = versions[max(versions)]
        return entry.read_text(encoding="utf-8"), f"scenario '{entry.name.removesuffix('.toml')}'"
    if m and m["name"] in shipped and int(m["version"]) in shipped[m["name"]]:
        entry = shipped[m["name"]][int(m["version"])]
        return entry.read_text(encoding="utf-8"), f"scenario '{name_or_path}'"
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        label = f"scenario file '{path}'"
        return read_text(path, label), label  # UTF-8 (BOM accepted) or one line
    names = ", ".join(sorted(shipped))
    raise InputError(
        f"scenario {name_or_path!r}: not a shipped scenario ({names}) nor a .toml file"
    )


def _anchor_csv_paths(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``data`` with every relative CSV terrain path made relative to ``folder``: in the
    ``[terrain]`` table and in each case's ``set`` (a ``--set`` path stays relative to the
    working directory, where the user typed it)."""

    def anchor(path: Any) -> Any:
        if isinstance(path, str) and path and not Path(path).is_absolute():
            return str(folder / path)
        return path

    out = dict(data)
    terrain = out.get("terrain")
    if isinstance(terrain, dict) and terrain.get("kind") == "csv" and "path" in terrain:
        out["terrain"] = {**terrain, "path": anchor(terrain["path"])}
    cases = out.get("cases")
    if isinstance(cases, list):
        fixed = []
        for case in cases:
            keys = case.get("set") if isinstance(case, dict) else None
            if isinstance(keys, dict):
                keys = dict(keys)
                if "terrain.path" in keys:
                    keys["terrain.path"] = anchor(keys["terrain.path"])
                t = keys.get("terrain")
                if isinstance(t, dict) and t.get("kind") == "csv" and "path" in t:
                    keys["terrain"] = {**t, "path": anchor(t["path"])}
                case = {**case, "set": keys}
            fixed.append(case)
        out["cases"] = fixed
    return out


def load_scenario(
    name_or_path: str, overrides: dict[str, Any] | None = None
) -> tuple[Scenario, str]:
    """Read, override (dotted keys) and validate a scenario; returns it and its label.

    Examples
    --------
    >>> import hhc
    >>> scenario, source = hhc.load_scenario("paper-blocks", {"travel.speed_m_s": 2.0})
    >>> scenario.name, scenario.version, source
    ('paper-blocks', 2, "scenario 'paper-blocks-v2'")
    """
    text, source = _read(name_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{source}: not valid TOML ({err})") from None
    path = Path(name_or_path)
    if source.startswith("scenario file"):  # a CSV a scenario file names sits beside it
        data = _anchor_csv_paths(data, path.parent)
    if overrides:
        data = apply_overrides(data, overrides, f"{source} --set")
    return parse_scenario(data, source), source
