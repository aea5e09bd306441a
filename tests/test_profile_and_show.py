"""A measured profile driven to its end, CSV paths beside the scenario, ``hhc show``, and
titles from the resolved keys."""

from __future__ import annotations

import json
import typing

import numpy as np
import pytest

from hhc.errors import InputError
from hhc.scenarios import load_scenario, run_scenario
from tests.cli import run

FIELD = """name = "my-field"
version = 1
description = "my field at 3 m/s"
duration_s = {duration}
[plant]
kind = "published"
[terrain]
kind = "csv"
path = "{path}"
{extra}
[travel]
speed_m_s = 3.0
header_only = true
"""


@pytest.fixture
def field(tmp_path):
    """A 300 m measured profile in tmp/data/field.csv (a 1 cm random walk every 0.5 m)."""
    rng = np.random.default_rng(5)
    x = np.arange(0.0, 300.0 + 1e-9, 0.5)
    z = np.cumsum(rng.normal(0.0, 0.01, x.size))
    (tmp_path / "data").mkdir()
    lines = ["distance_m,elevation_m"] + [f"{a:.1f},{b:.5f}" for a, b in zip(x, z, strict=True)]
    (tmp_path / "data" / "field.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return tmp_path


def _scenario(folder, duration='"profile"', extra="", path="field.csv"):
    p = folder / "data" / "field.toml"
    p.write_text(FIELD.format(duration=duration, extra=extra, path=path), encoding="utf-8")
    return p


def test_profile_duration_drives_a_300_m_csv_at_3_m_s_for_100_s(field, monkeypatch):
    monkeypatch.chdir(field)  # the CSV path is relative to the scenario file, not here
    spec, source = load_scenario(str(_scenario(field)))
    assert spec.duration_s == pytest.approx(100.0, abs=1e-12)
    res = run_scenario(spec, source)
    t = res.cases[0].result.t_s
    assert t[-1] == pytest.approx(100.0, abs=1e-9)
    assert not res.cases[0].result.diverged


def test_running_past_the_end_of_the_profile_is_an_error_with_the_fix(field):
    path = _scenario(field, duration="180.0")
    with pytest.raises(InputError) as info:
        run_scenario(*load_scenario(str(path)))
    msg = str(info.value)
    assert "would reach 540 m" in msg and "ends at 300 m" in msg
    assert "expected duration_s <= 100 s" in msg and 'beyond_end = "hold"' in msg
    held = _scenario(field, duration="180.0", extra='beyond_end = "hold"')
    res = run_scenario(*load_scenario(str(held)))
    assert res.cases[0].result.t_s[-1] == pytest.approx(180.0)


def test_the_cli_refuses_a_run_past_the_end(capsys, field):
    code, _, err = run(capsys, "simulate", str(_scenario(field, duration="180.0")))
    assert code == 2 and err.count("\n") == 1 and "ends at 300 m" in err


def test_profile_duration_follows_a_speed_set_on_the_command_line(field):
    path = _scenario(field)
    spec, _ = load_scenario(str(path), {"travel.speed_m_s": 1.5})
    assert spec.duration_s == pytest.approx(200.0)
    # and an explicit duration still wins
    spec, _ = load_scenario(str(path), {"duration_s": 20.0})
    assert spec.duration_s == 20.0


def test_profile_duration_per_case(field):
    text = FIELD.format(duration='"profile"', extra="", path="field.csv")
    text += '[[cases]]\nname = "slow"\nset = { "travel.speed_m_s" = 1.0 }\n'
    text += '[[cases]]\nname = "fast"\nset = { "travel.speed_m_s" = 6.0 }\n'
    path = field / "data" / "cases.toml"
    path.write_text(text, encoding="utf-8")
    spec, source = load_scenario(str(path))
    durations = {name: s.duration_s for name, s in spec.case_specs(source)}
    assert durations == pytest.approx({"slow": 300.0, "fast": 50.0})


def test_profile_duration_needs_a_csv_terrain(capsys):
    code, _, err = run(capsys, "simulate", "paper-blocks", "--set", 'duration_s="profile"')
    assert code == 2 and "expected a CSV terrain" in err and err.count("\n") == 1


def test_show_lists_every_key_with_value_unit_range_and_meaning(capsys, field):
    from pydantic import BaseModel

    from hhc.params import MachineParams
    from hhc.scenarios.schema import Scenario

    code, out, err = run(capsys, "show", str(_scenario(field)), "--json")
    assert code == 0, err
    rows = {r["key"]: r for r in json.loads(out)["keys"]}

    def leaves(model: type[BaseModel], prefix: str = ""):
        for key, info in model.model_fields.items():
            if key in ("cases", "machine", "terrain"):
                continue
            sub = [
                a
                for a in (typing.get_args(info.annotation) or (info.annotation,))
                if isinstance(a, type) and issubclass(a, BaseModel)
            ]
            if sub and key != "sweep":
                yield from leaves(sub[0], f"{prefix}{key}.")
            else:
                yield prefix + key

    expected = set(leaves(Scenario)) | {
        f"machine.{k}" for k in MachineParams.model_fields if k not in ("name", "identified")
    }
    expected |= {"terrain.kind", "terrain.path", "terrain.beyond_end"}
    assert expected <= set(rows), sorted(expected - set(rows))
    assert all(r["meaning"] for r in rows.values()), [
        k for k, r in rows.items() if not r["meaning"]
    ]
    assert rows["duration_s"]["value"] == pytest.approx(100.0) and rows["duration_s"]["unit"] == "s"
    assert rows["travel.speed_m_s"]["range"] == "a number >= 0"
    assert rows["machine.k_f_N_m"]["range"].startswith("a finite number > 0")
    assert rows["terrain.beyond_end"]["range"] == "one of 'error', 'hold'"
    code, out, _ = run(capsys, "show", "paper-blocks")
    assert code == 0 and "machine.m_h_kg" in out and "cases.case1-testbed-nodelay" in out


def test_titles_and_summary_come_from_the_resolved_keys(capsys, tmp_path):
    args = [
        "simulate",
        "field-iso-c",
        "--set",
        "travel.speed_m_s=3",
        "--set",
        "terrain.length_m=40",
    ]
    args += ["--set", "duration_s=10", "--out", str(tmp_path / "o")]
    code, out, err = run(capsys, *args)
    assert code == 0, err
    flat = " ".join(out.split())
    assert "3 m/s (10.8 km/h)" in flat and "40 m of ISO 8608 class C" in flat
    assert "2.5 m/s" not in flat and "500 m" not in flat
    summary = json.loads((tmp_path / "o" / "summary.json").read_text(encoding="utf-8"))
    case = summary["cases"][0]
    assert "2.5 m/s" not in summary["description"] and "3 m/s (10.8 km/h)" in summary["description"]
    assert case["setup"]["speed_m_s"] == 3.0 and case["setup"]["speed_km_h"] == pytest.approx(10.8)
