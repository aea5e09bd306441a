"""Scenarios and `hhc simulate`: the paper's experiments, bad input, contracts."""

import json

import numpy as np
import pytest

from hhc.errors import InputError
from hhc.scenarios import load_scenario, run_scenario, shipped_scenarios
from tests.cli import cli_subprocess, run


def test_shipped_scenarios_are_versioned():
    shipped = shipped_scenarios()
    assert {"paper-step", "paper-bode", "paper-blocks", "field-iso-c"} <= set(shipped)
    for name, versions in shipped.items():
        for version in versions:
            spec, _ = load_scenario(f"{name}-v{version}")
            assert (spec.name, spec.version) == (name, version)


def test_paper_blocks_three_cases_ordered(capsys):
    # RMS error case 1 < case 2 < case 3 (Fig. 15's ordering)
    code, out, _ = run(capsys, "simulate", "paper-blocks", "--json")
    data = json.loads(out)
    assert data["scenario"] == "paper-blocks"
    cases = {c["name"]: c for c in data["cases"]}
    assert list(cases) == ["case1-testbed-nodelay", "case2-combine-nodelay", "case3-combine-delay"]
    for c in cases.values():
        assert {
            "name",
            "rms_error_m",
            "max_error_m",
            "strikes",
            "peak_cylinder_velocity_m_s",
        } <= set(c)
        assert not c["diverged"]
    rms = [c["rms_error_m"] for c in cases.values()]
    assert rms[0] < rms[1] < rms[2]


def test_paper_step_settles_in_dead_zone_without_chattering():
    spec, src = load_scenario("paper-step")
    case = run_scenario(spec, src).cases[0]
    r = case.result
    dz = case.case.controller.dead_zone_m
    settled = r.t_s > 3.0  # step at 1 s; the P loop with 0.3 s delay settles within 2 s
    assert np.all(np.abs(r.error_m[settled]) <= dz)
    # no chattering: the valve is shut once inside the band and does not reverse
    assert np.all(r.current_a[settled] == 0.0)
    assert r.valve_reversals(after_s=1.0) == 0


def test_paper_bode_matches_linear_closed_loop():
    spec, src = load_scenario("paper-bode")
    sweep = run_scenario(spec, src).cases[0].sweep
    below = sweep.frequency_hz < 3.0 + 1e-9
    # within 1 dB and 10 degrees below 3 Hz (Fig. 9)
    assert np.max(np.abs(sweep.gain_error_db[below])) < 1.0
    assert np.max(np.abs(sweep.phase_error_deg[below])) < 10.0


def test_simulate_writes_csv_per_case(tmp_path):
    proc = cli_subprocess(
        "simulate", "paper-blocks", "--out", str(tmp_path / "o"), "--set", "duration_s=5"
    )
    assert proc.returncode == 0, proc.stderr
    import pandas as pd

    for name in ("case1-testbed-nodelay", "case2-combine-nodelay", "case3-combine-delay"):
        df = pd.read_csv(tmp_path / "o" / f"{name}.csv")
        assert {"t_s", "h_m", "h_ref_m", "ground_m"} <= set(df.columns)
        assert df["t_s"].iloc[-1] == pytest.approx(5.0)
        assert pd.read_parquet(tmp_path / "o" / f"{name}.parquet").shape == df.shape
    assert (tmp_path / "o" / "paper-blocks.png").stat().st_size > 10000


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--set", "foo=1"], "unknown key 'foo'"),
        (["--set", "travel.speed_m_s=-2"], "travel.speed_m_s"),
        (["--set", "duration_s=nan"], "duration_s"),
        (["--set", "terrain.height_m=inf"], "terrain.height_m"),
        (["--set", "controller.period_s=-0.01"], "period_s"),
        (["--set", "noequals"], "KEY=VALUE"),
    ],
)
def test_bad_scenario_input_exit_2(tmp_path, args, needle):
    out = tmp_path / "never"
    proc = cli_subprocess("simulate", "paper-blocks", "--out", str(out), *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr
    assert proc.stdout == "" and not out.exists()


def test_bad_scenario_files(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nversion = 1\nspeed = 3\n')
    code, _, err = run(capsys, "simulate", str(bad))
    assert code == 2 and "unknown key 'speed'" in err
    bad.write_text('name = "x"\nversion = 1\n[travel]\nspeed_m_s = -1.0\n')
    code, _, err = run(capsys, "simulate", str(bad))
    assert code == 2 and "travel.speed_m_s" in err and "-1.0" in err
    bad.write_text('name = "x"\nversion = 1\nduration_s = nan\n')
    code, _, err = run(capsys, "simulate", str(bad))
    assert code == 2 and "duration_s" in err
    code, _, err = run(capsys, "simulate", "no-such-scenario")
    assert code == 2 and "paper-blocks" in err


@pytest.mark.parametrize(
    "csv_text, needle",
    [
        ("distance_m,elevation_m\n0,0\n2,0.1\n1,0.2\n", "strictly increasing"),
        ("distance_m,height_m\n0,0\n1,0.1\n", "elevation"),
    ],
)
def test_bad_terrain_csv_exit_2(tmp_path, capsys, csv_text, needle):
    f = tmp_path / "field.csv"
    f.write_text(csv_text)
    code, out, err = run(
        capsys, "simulate", "paper-blocks", "--set", f'terrain={{kind = "csv", path = "{f}"}}'
    )
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_measured_csv_terrain_runs(tmp_path, capsys):
    f = tmp_path / "field.csv"
    x = np.arange(0.0, 60.0, 0.5)
    f.write_text(
        "distance_cm,elevation_mm\n" + "".join(f"{100 * a},{50 * np.sin(a / 3)}\n" for a in x)
    )
    code, out, _ = run(
        capsys,
        "simulate",
        "field-iso-c",
        "--json",
        "--set",
        f'terrain={{kind = "csv", path = "{f}"}}',
        "--set",
        "duration_s=20",
    )
    assert code == 0
    assert json.loads(out)["cases"][0]["rms_error_m"] > 0


def test_diverged_loop_reported_with_time(capsys):
    # PI of Eq. (31) with the 0.3 s delay is unstable (Section IV-C)
    code, out, _ = run(
        capsys,
        "simulate",
        "paper-blocks",
        "--json",
        "--set",
        "controller.ki_m_s_per_m_s=1.0",
        "--set",
        "actuator.delay_s=0.3",
    )
    case3 = json.loads(out)["cases"][2]
    assert case3["diverged"] is True and 0 < case3["diverged_at_s"] < 33.0


TERRAINS = [
    {"kind": "flat"},
    {"kind": "blocks"},
    {"kind": "step", "height_m": 0.1, "at_m": 3.0},
    {"kind": "ramp", "height_m": 0.2, "length_m": 5.0, "start_m": 2.0},
    {"kind": "sine", "amplitude_m": 0.05, "wavelength_m": 4.0},
    {
        "kind": "swept-sine",
        "amplitude_m": 0.03,
        "start_cycles_m": 0.05,
        "end_cycles_m": 1.0,
        "length_m": 20.0,
    },
    {"kind": "iso8608", "road_class": "D", "length_m": 50.0, "seed": 3},
]
CONTROLLERS = [
    {"kind": "p", "kp_m_s_per_m": 0.2, "dead_zone_m": 0.01},
    {"kind": "pi", "kp_m_s_per_m": 0.1482, "ki_m_s_per_m_s": 0.018},
    {"kind": "pid", "kp_m_s_per_m": 0.2, "ki_m_s_per_m_s": 0.01, "kd_m_s_per_m_per_s": 0.01},
]


def _contract_run(name, terrain=None, controller=None, seed=0):
    overrides = {"duration_s": 6.0, "sensor.noise_std_m": 0.003, "sensor.seed": seed}
    if terrain is not None:
        overrides["terrain"] = terrain
    if controller is not None:
        overrides["controller"] = controller
    if name == "paper-bode":
        overrides = {
            "sweep.frequencies_hz": [0.5, 1.0],
            "sweep.settle_min_s": 2.0,
            "sensor.seed": seed,
        }
    spec, src = load_scenario(name, overrides)
    return run_scenario(spec, src, overrides=overrides)


def _arrays(result):
    out = []
    for case in result.cases:
        df = case.result.to_dataframe() if case.result is not None else case.sweep.to_dataframe()
        out.append(df.to_numpy())
    return out


@pytest.mark.parametrize("name", sorted(shipped_scenarios()))
def test_contract_every_scenario(name):
    a, b = _arrays(_contract_run(name)), _arrays(_contract_run(name))
    for x, y in zip(a, b, strict=False):
        assert np.all(np.isfinite(x))
        np.testing.assert_array_equal(x, y)  # same seed, same result


@pytest.mark.parametrize("terrain", TERRAINS, ids=[t["kind"] for t in TERRAINS])
@pytest.mark.parametrize("controller", CONTROLLERS, ids=[c["kind"] for c in CONTROLLERS])
def test_contract_terrain_and_controller(terrain, controller):
    a = _arrays(_contract_run("field-iso-c", terrain, controller, seed=5))
    b = _arrays(_contract_run("field-iso-c", terrain, controller, seed=5))
    c = _arrays(_contract_run("field-iso-c", terrain, controller, seed=6))
    assert np.all(np.isfinite(a[0]))
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[0], c[0])  # the noise seed matters


def test_set_overrides_win_over_cases():
    spec, src = load_scenario("paper-blocks")
    res = run_scenario(spec, src, overrides={"actuator.delay_s": 0.1, "duration_s": 2.0})
    assert all(c.case.actuator.delay_s == 0.1 for c in res.cases)


def test_load_scenario_errors():
    with pytest.raises(InputError, match="not a shipped scenario"):
        load_scenario("nope")


def test_overrides_apply_to_scenarios_without_cases():
    spec, src = load_scenario("field-iso-c")
    res = run_scenario(spec, src, overrides={"duration_s": 2.0, "travel.speed_m_s": 1.0})
    assert res.cases[0].result.t_s[-1] == pytest.approx(2.0)
    assert res.cases[0].case.travel.speed_m_s == 1.0


def test_simulation_result_plot(tmp_path):
    spec, src = load_scenario("paper-step")
    r = run_scenario(spec, src).cases[0].result
    fig = r.plot("step")
    axes = fig.get_axes()
    assert len(axes) == 3 and axes[-1].get_xlabel() == "time (s)"
    assert all(a.get_ylabel() for a in axes)  # every axis names its quantity and unit
    fig.savefig(tmp_path / "run.png")
