"""Identify a machine from its test logs; validation on known, non-paper machines.

The logs come from hhc's nonlinear simulator (Eqs. 1-16 with the Eq. 22 valve, a dead band
and an exact delay that is not a multiple of the 10 ms log period), recorded with 4 mm
height noise, a 20 Hz height sensor holding its readings, a 100 Hz logger with time-stamp
jitter, a height offset and quantised readings. The truth is the machine's own
linearization at the test height (:func:`hhc.identify.validate.truth`). Each tolerance is stated
where it is checked.
"""

import json
import math

import numpy as np
import pytest

from hhc.identify import identify
from hhc.identify.signals import MultisineDesign
from hhc.identify.validate import (
    KnownMachine,
    Logger,
    compare_with_truth,
    simulate_closed_loop_log,
    simulate_pulse_log,
)
from hhc.params import MachineParams
from tests.cli import assert_refused, cli_subprocess, run

#: Not the paper combine: lighter header and body, other valve, delay 0.237 s, dead band.
MACHINE_A = KnownMachine(
    MachineParams(
        name="test machine A",
        m_h_kg=4000.0,
        I_h_kg_m2=17000.0,
        m_com_kg=13000.0,
        I_com_kg_m2=58000.0,
        k_hydr_m_s_A=0.041,
        delay_s=0.237,
        valve_bandwidth_hz=7.0,
        valve_damping=0.8,
    ),
    dead_band=0.07,
)
#: A second, different machine: heavier header, softer front tires, slower delay, fast valve.
MACHINE_B = KnownMachine(
    MachineParams(
        name="test machine B",
        m_h_kg=6500.0,
        I_h_kg_m2=30000.0,
        k_f_N_m=1.0e6,
        k_hydr_m_s_A=0.025,
        delay_s=0.318,
        valve_bandwidth_hz=12.0,
        valve_damping=0.6,
    ),
    dead_band=0.12,
)


def _logs(machine, tmp, seed):
    design = MultisineDesign(k_hydr=machine.params.k_hydr_m_s_A)
    logger = Logger(seed=seed)
    p, c = tmp / "pulse.csv", tmp / "closed.csv"
    simulate_pulse_log(machine, logger=logger).to_csv(p, index=False)
    simulate_closed_loop_log(machine, design, logger).to_csv(c, index=False)
    return p, c, design


@pytest.fixture(scope="module", params=["A", "B"])
def case(request, tmp_path_factory):
    machine = MACHINE_A if request.param == "A" else MACHINE_B
    tmp = tmp_path_factory.mktemp(f"machine{request.param}")
    p, c, design = _logs(machine, tmp, seed=3 if request.param == "A" else 11)
    result = identify(p, c)
    return machine, result, compare_with_truth(result, machine, design.height_set_m), tmp


def _cancelling(result, wn_hz):
    """Does the identification flag the found mode at ``wn_hz`` as nearly cancelling?"""
    return any(f"{wn_hz:.3f} Hz" in w and "nearly cancel" in w for w in result.warnings)


def test_valve_delay_and_dead_band(case):
    machine, result, err, _ = case
    assert err["effective_delay_abs_s"] < 0.03  # delay + 2 zeta / omega within 0.03 s
    assert err["k_hydr_rel"] < 0.10
    assert err["deadband_abs"] < 0.015
    d = result.to_dict()
    lo, hi = d["k_hydr_interval"]
    assert lo < machine.params.k_hydr_m_s_A * 1.02 and hi > machine.params.k_hydr_m_s_A * 0.98


def test_poles_and_zeros(case):
    """Poles within 4 % / 0.04, zeros within 5 % / 0.05 of the linearization, for every
    pair the test can resolve: its Cramer-Rao bound at the truth (2 sigma) is inside the
    tolerance.

    NOT the full acceptance: in these machines (and in the paper's) the faster pole pair and
    a zero pair lie under 1 % apart and nearly cancel. For machine A the bound of the default
    test is 7.5 % in frequency and 0.073 in damping (1 sigma): no estimator meets the tolerance
    there from this test. Such a pair must be flagged by the identification, and its error
    must stay within 3 sigma of the bound (an error beyond it would be a bias, not the
    information limit). See the README."""
    _, result, err, _ = case
    _check_modes(result, err)


def _check_modes(result, err):
    for kind, f_tol, z_tol in (("poles", 0.04, 0.04), ("zeros", 0.05, 0.05)):
        for m, bound in zip(err[kind], err["crb"][kind], strict=True):
            if 2 * bound["wn_rel_sd"] < f_tol and 2 * bound["zeta_sd"] < z_tol:
                assert m["wn_rel"] < f_tol, (kind, m, bound)
                assert m["zeta_abs"] < z_tol, (kind, m, bound)
            else:
                assert _cancelling(result, m["found_wn_hz"]), (kind, m, bound)
                assert m["wn_rel"] < 3 * bound["wn_rel_sd"], (kind, m, bound)
                assert m["zeta_abs"] < 3 * bound["zeta_sd"], (kind, m, bound)
    # only the nearly cancelling pair is information-limited; the other pair is resolved
    slow = err["crb"]["poles"][0]
    assert 2 * slow["wn_rel_sd"] < 0.04 and 2 * slow["zeta_sd"] < 0.04
    d, true = result.to_dict(), err["true"]
    assert abs(d["hf_gain"] / true["hf_gain"] - 1) < 0.05


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), [("A", 0), ("A", 1), ("A", 2), ("B", 0), ("B", 1)])
def test_poles_and_zeros_other_seeds(name, seed, tmp_path):
    """The same check on more noise seeds (machine A's fast pair misses by 5-20 % over
    them, always within 3 sigma of its Cramer-Rao bound)."""
    machine = MACHINE_A if name == "A" else MACHINE_B
    p, c, design = _logs(machine, tmp_path, seed)
    result = identify(p, c)
    err = compare_with_truth(result, machine, design.height_set_m)
    _check_modes(result, err)
    assert err["bandwidth_rel"] < 0.10 and err["ms_rel"] < 0.10


def test_cramer_rao_matches_the_spread_of_fits():
    """The bound (J^T J)^-1 at the truth against the spread of 40 least-squares fits to
    synthetic frequency responses with complex Gaussian noise of the stated std."""
    from scipy import optimize

    from hhc.identify.plant import FrequencyResponse, _model, _residuals, cramer_rao

    theta = np.array([3.7, 1.5, 0.08, 2.2, 0.11, 1.97, 0.10, 2.3, 0.12, 0.005])
    f = np.arange(1, 81) / 20.0
    g0 = _model(theta, f)
    std = 0.01 * np.abs(g0) + 0.01
    rng = np.random.default_rng(5)

    def frf(g):
        z = np.ones(f.size)
        return FrequencyResponse(f, g, std, z, z, 10, 20.0, (), (0, 1), (1, 2))

    sd = np.sqrt(np.diag(cramer_rao(frf(g0), theta)))
    fits = []
    for _ in range(40):
        noise = (
            std / math.sqrt(2) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
        )
        fr = frf(g0 + noise)
        fits.append(optimize.least_squares(lambda th, fr=fr: _residuals(th, fr), theta).x)
    spread = np.std(np.array(fits), axis=0, ddof=1)
    assert np.all(spread / sd > 0.6) and np.all(spread / sd < 1.5), spread / sd


def test_pi_eq30_bandwidth_and_ms(case):
    """The identified machine's PI Eq. (30) loop: bandwidth and Ms within 10 % of the true
    machine's (its linearization, its valve, the exact delay)."""
    _, _, err, _ = case
    assert err["bandwidth_rel"] < 0.10
    assert err["ms_rel"] < 0.10


def test_fit_on_held_back_data(case):
    _, result, _, _ = case
    d = result.to_dict()
    # the 4 mm sensor noise alone is about 0.1-0.3 of the height's spread
    assert 0 < d["fit"] < 0.4
    assert 0 < d["fit_pulse"] < 0.05


@pytest.mark.slow  # identify, then limits and report on the identified machine
def test_cli_identify_then_limits_and_report_keys(case, capsys):
    machine, _, _, tmp = case
    out = tmp / "id"
    code, stdout, stderr = run(
        capsys,
        "identify",
        "--pulse",
        str(tmp / "pulse.csv"),
        "--closed-loop",
        str(tmp / "closed.csv"),
        "--out",
        str(out),
        "--json",
    )
    assert code == 0, stderr
    data = json.loads(stdout)
    for key in (
        "poles",
        "zeros",
        "hf_gain",
        "delay_s",
        "valve_hz",
        "valve_zeta",
        "k_hydr",
        "deadband",
        "fit",
        "machine_file",
    ):
        assert key in data
    for m in data["poles"] + data["zeros"]:
        assert {"wn_hz", "zeta", "wn_hz_interval", "zeta_interval"} <= set(m)
    code, stdout, stderr = run(
        capsys, "limits", "--machine", data["machine_file"], "--json", "--out", str(tmp / "lim")
    )
    assert code == 0, stderr
    lim = json.loads(stdout)
    assert lim["plant"] == "identified"
    for key in ("machine", "hf_gain", "poles", "zeros", "cases", "definitions"):
        assert key in lim
    (unc,) = lim["uncertainty"].values()
    case_pi = next(c for c in lim["cases"] if c["name"].startswith("PI-eq30"))
    lo, hi = unc["bandwidth_hz_interval"]
    assert lo <= case_pi["bandwidth_hz"] <= hi
    assert lim["identified"]["pulse_log"].endswith("pulse.csv")


def test_identify_writes_nothing_when_a_figure_fails(case, capsys, tmp_path, monkeypatch):
    # the machine file, identify.json and the figures land together or not at all; an
    # earlier machine file in --out stays as it was
    machine, _, _, tmp = case
    if machine is not MACHINE_A:
        pytest.skip("one machine shows it")
    import hhc.plotting.identify

    def no_space(result, out):
        raise OSError(28, "No space left on device", str(out))

    monkeypatch.setattr(hhc.plotting.identify, "write_identify_figures", no_space)
    out = tmp_path / "id"
    out.mkdir()
    (out / "machine.toml").write_text('name = "the old one"\n', encoding="utf-8")
    args = ("--pulse", str(tmp / "pulse.csv"), "--closed-loop", str(tmp / "closed.csv"))
    code, _, err = run(capsys, "identify", *args, "--out", str(out))
    assert_refused(code, err, "No space left on device")
    assert sorted(p.name for p in out.iterdir()) == ["machine.toml"]
    assert (out / "machine.toml").read_text(encoding="utf-8") == 'name = "the old one"\n'


def test_identified_machine_simulates_and_compares(case, capsys):
    """simulate and compare take the machine file: the identified plant is the simulated one."""
    _, result, _, tmp = case
    machine_file = result.write_machine_file(tmp / "id-sim")
    code, stdout, stderr = run(
        capsys,
        "simulate",
        "paper-blocks",
        "--machine",
        str(machine_file),
        "--set",
        "duration_s=12.0",
        "--json",
    )
    assert code == 0, stderr
    cases = json.loads(stdout)["cases"]
    assert cases and all(not c["diverged"] for c in cases)
    code, stdout, stderr = run(
        capsys,
        "compare",
        "paper-blocks",
        "--machine",
        str(machine_file),
        "--controllers",
        "pi-eq30",
        "--robust-runs",
        "0",
        "--no-speed",
        "--set",
        "duration_s=12.0",
        "--out",
        str(tmp / "cmp"),
        "--json",
    )
    assert code == 0, stderr
    (row,) = json.loads(stdout)
    assert row["name"] == "pi-eq30" and row["bandwidth_hz"] > 0
    sweep_file = tmp / "sweep.toml"
    sweep_file.write_text(
        'name = "id"\nscenario = "paper-blocks"\ncase = "case3-combine-delay"\n'
        'controller = "pi-eq30"\n[set]\nduration_s = 10.0\n[[parameters]]\n'
        'path = "actuator.delay_s"\nvalues = [0.3]\n',
        encoding="utf-8",
    )
    rows = []
    for extra in (["--machine", str(machine_file)], []):
        code, stdout, stderr = run(
            capsys,
            "sweep",
            str(sweep_file),
            "--out",
            str(tmp / f"sw{len(extra)}"),
            "--workers",
            "1",
            "--json",
            *extra,
        )
        assert code == 0, stderr
        rows.append(json.loads(stdout)["rows"][0])
    # the identified plant, not Eq. (20), sets the loop: the PI's Ms differs
    assert rows[0]["ms"] != pytest.approx(rows[1]["ms"], rel=1e-3)


def test_report_section_names_the_logs_and_intervals(case):
    from hhc.report.html import _identified_section

    machine, result, _, _ = case
    params = result.machine()
    html_text = _identified_section(params, {"uncertainty": None})
    assert "pulse.csv" in html_text and "closed.csv" in html_text
    assert "95 % interval" in html_text and "NRMSE" in html_text
    assert _identified_section(machine.params, {}) == ""


# --- test programs ----------------------------------------------------------------------
def test_test_signal_files(tmp_path, capsys):
    code, stdout, _ = run(
        capsys, "test-signal", "pulse", "--out", str(tmp_path / "p.csv"), "--json"
    )
    assert code == 0
    info = json.loads(stdout)
    import pandas as pd

    df = pd.read_csv(tmp_path / "p.csv")
    assert list(df.columns) == ["time_s", "valve_cmd"]
    assert abs(df["valve_cmd"].sum()) < 1e-9  # up and down pulses: net displacement ~0
    assert math.isclose(info["amplitudes"][-1], 1.0)
    code, stdout, _ = run(
        capsys, "test-signal", "multisine", "--out", str(tmp_path / "m.csv"), "--json"
    )
    assert code == 0
    df = pd.read_csv(tmp_path / "m.csv")
    info = json.loads(stdout)
    n = int(round(info["period_s"] / info["sample_period_s"]))
    x = df["valve_cmd"].to_numpy()
    assert np.allclose(x[:n], x[n : 2 * n], atol=1e-6)  # periodic
    assert info["duration_s"] == pytest.approx(df["time_s"].iloc[-1] + info["sample_period_s"])


# --- bad logs ---------------------------------------------------------------------------
GOOD = "time_s,valve_cmd,cylinder_pos_m,height_m\n" + "".join(
    f"{0.01 * i:.2f},0.0,1.9,0.3\n" for i in range(20)
)


def _bad_logs(tmp):
    lines = GOOD.splitlines()
    cases = {
        "non_monotonic.csv": "\n".join(lines[:5] + [lines[3]] + lines[5:]) + "\n",
        "nan.csv": GOOD.replace("0.05,0.0,1.9,0.3", "0.05,0.0,nan,0.3"),
        "missing_column.csv": GOOD.replace(",height_m", ",other_m"),
        "unitless.csv": GOOD.replace("time_s,", "time,"),
        "too_short.csv": "\n".join(lines[:4]) + "\n",
        "text_value.csv": GOOD.replace("0.07,0.0,1.9,0.3", "0.07,0.0,abc,0.3"),
        "empty.csv": "",
        "inf.csv": GOOD.replace("0.09,0.0,1.9,0.3", "0.09,inf,1.9,0.3"),
        "bad_unit.csv": GOOD.replace("height_m", "height [kg]"),
        "log.xyz": GOOD,
    }
    paths = {}
    for name, text in cases.items():
        paths[name] = tmp / name
        paths[name].write_text(text, encoding="utf-8")
    paths["latin1.csv"] = tmp / "latin1.csv"
    paths["latin1.csv"].write_bytes(GOOD.replace("height_m", "h\xf6he_m").encode("latin-1"))
    paths["not_parquet.parquet"] = tmp / "not_parquet.parquet"
    paths["not_parquet.parquet"].write_text(GOOD, encoding="utf-8")
    paths["not_mdf.mf4"] = tmp / "not_mdf.mf4"
    paths["not_mdf.mf4"].write_bytes(b"\x00\x01garbage")
    return paths


def test_bad_logs_one_line_exit_2(tmp_path, capsys):
    # every bad log in this process (an uncaught exception fails the test), and the first
    # also in a fresh interpreter for the real exit status and streams
    paths = _bad_logs(tmp_path)
    good = tmp_path / "good.csv"
    good.write_text(GOOD, encoding="utf-8")
    assert len(paths) >= 10
    for i, (name, path) in enumerate(paths.items()):
        out = tmp_path / f"out-{name}"
        args = ("identify", "--pulse", str(path), "--closed-loop", str(good), "--out", str(out))
        if i == 0:
            r = cli_subprocess(*args)
            code, stderr = r.returncode, r.stderr
        else:
            code, _, stderr = run(capsys, *args)
        assert_refused(code, stderr)
        assert str(path.name) in stderr or "pulse log" in stderr, (name, stderr)
        assert not (out / "machine.toml").exists()


def test_bad_log_messages_name_the_problem(tmp_path, capsys):
    paths = _bad_logs(tmp_path)
    expect = {
        "non_monotonic.csv": "strictly increasing",
        "nan.csv": "finite",
        "missing_column.csv": "missing column 'height_m'",
        "unitless.csv": "no unit",
        "too_short.csv": "at least 10 rows",
        "latin1.csv": "not UTF-8",
        "text_value.csv": "line 9",
    }
    for name, text in expect.items():
        code, _, err = run(
            capsys,
            "identify",
            "--pulse",
            str(paths[name]),
            "--closed-loop",
            str(paths[name]),
            "--out",
            str(tmp_path / "o"),
        )
        assert code == 2 and text in err, (name, err)


def test_short_closed_loop_log_and_missing_excitation(tmp_path, capsys):
    """A closed-loop log of too few periods is refused; a multisine without valve tones
    above 1 Hz gives warnings naming the bands that lacked excitation."""
    machine = MACHINE_A
    logger = Logger(seed=5)
    p = tmp_path / "pulse.csv"
    simulate_pulse_log(machine, logger=logger).to_csv(p, index=False)
    short = MultisineDesign(periods=2, k_hydr=0.041)
    c = tmp_path / "short.csv"
    simulate_closed_loop_log(machine, short, logger).to_csv(c, index=False)
    code, _, err = run(
        capsys, "identify", "--pulse", str(p), "--closed-loop", str(c), "--out", str(tmp_path / "o")
    )
    assert code == 2 and "expected at least" in err, err
    narrow = MultisineDesign(
        periods=8, f_max_hz=1.2, mode_band_hz=(0.6, 1.2), k_hydr=0.041, tone_stroke_m=0.001
    )
    c2 = tmp_path / "narrow.csv"
    simulate_closed_loop_log(machine, narrow, logger).to_csv(c2, index=False)
    result = identify(p, c2)
    assert any("no excitation between 1.6 and 2.5 Hz" in w for w in result.warnings), (
        result.warnings
    )


def test_gap_and_mapped_columns(tmp_path):
    """A log with a gap and other column names in mm and ms, mapped with --columns: the gap
    is found and left out, the periods with it are skipped, and the plant is still found."""
    from hhc.identify.logs import parse_columns

    design = MultisineDesign(k_hydr=0.041)
    p = tmp_path / "pulse.csv"
    simulate_pulse_log(MACHINE_A, logger=Logger(seed=7)).to_csv(p, index=False)
    df = simulate_closed_loop_log(MACHINE_A, design, Logger(seed=7, gap=(150.0, 1.3)))
    df = df.rename(
        columns={"time_s": "t [ms]", "height_m": "hgt_mm", "cylinder_pos_m": "stroke (mm)"}
    )
    for col in ("t [ms]", "hgt_mm", "stroke (mm)"):
        df[col] *= 1000
    c = tmp_path / "closed.csv"
    df.to_csv(c, index=False)
    cols = parse_columns("time_s=t [ms],height_m=hgt_mm,cylinder_pos_m=stroke (mm)")
    pulse_df = __import__("pandas").read_csv(p)
    pulse_df.rename(
        columns={"time_s": "t [ms]", "height_m": "hgt_mm", "cylinder_pos_m": "stroke (mm)"}
    ).assign(
        **{
            "t [ms]": pulse_df["time_s"] * 1000,
            "hgt_mm": pulse_df["height_m"] * 1000,
            "stroke (mm)": pulse_df["cylinder_pos_m"] * 1000,
        }
    ).to_csv(p, index=False)
    result = identify(p, c, columns=cols)
    assert any("gap" in w for w in result.warnings)
    assert result.plant.frf.periods < design.periods
    from hhc.identify.validate import truth

    slow = sorted(result.to_dict()["poles"], key=lambda m: m["wn_hz"])[0]
    true_slow = sorted(truth(MACHINE_A, design.height_set_m)["poles"], key=lambda m: m["wn_hz"])[0]
    assert abs(slow["wn_hz"] / true_slow["wn_hz"] - 1) < 0.04
    assert abs(result.valve.k_hydr / 0.041 - 1) < 0.1


# --- MDF4 and CAN logs ------------------------------------------------------------------
def _write_mdf(df, path):
    """An MDF4 file (asammdf) with the height on its own 20 Hz raster, units in metadata."""
    from asammdf import MDF, Signal

    t = df["time_s"].to_numpy()
    mdf = MDF(version="4.10")
    mdf.append(
        [
            Signal(df["valve_cmd"].to_numpy(), t, name="valve_cmd", unit="A"),
            Signal(df["cylinder_pos_m"].to_numpy(), t, name="cylinder_pos_m", unit="m"),
        ]
    )
    fresh = np.r_[True, np.diff(df["height_m"].to_numpy()) != 0]
    mdf.append([Signal(df["height_m"].to_numpy()[fresh], t[fresh], name="height_m", unit="m")])
    mdf.save(path, overwrite=True)
    mdf.close()


_DBC = """VERSION ""

NS_ :

BS_:

BU_: ECU

BO_ 256 Valve: 2 ECU
 SG_ valve_cmd : 0|16@1- (0.001,0) [-32|32] "A" ECU

BO_ 257 Cylinder: 4 ECU
 SG_ cylinder_pos_m : 0|32@1+ (1e-06,0) [0|4000] "m" ECU

BO_ 258 Height: 2 ECU
 SG_ height_mm : 0|16@1- (0.1,0) [-3000|3000] "mm" ECU
"""


def _dbc(path):
    import cantools

    path.write_text(_DBC, encoding="utf-8")
    return cantools.database.load_file(str(path))


def _write_can(df, path, db):
    import can

    writer = can.BLFWriter(str(path)) if path.suffix == ".blf" else can.ASCWriter(str(path))
    valve, cyl, hgt = (db.get_message_by_name(n) for n in ("Valve", "Cylinder", "Height"))
    h = df["height_m"].to_numpy()
    for i, row in enumerate(df.itertuples(index=False)):
        t = 1000.0 + row.time_s  # a bus log does not start at zero
        for msg, data in (
            (valve, {"valve_cmd": row.valve_cmd}),
            (cyl, {"cylinder_pos_m": row.cylinder_pos_m}),
        ):
            writer.on_message_received(
                can.Message(
                    timestamp=t,
                    arbitration_id=msg.frame_id,
                    data=msg.encode(data),
                    is_extended_id=False,
                )
            )
        if i == 0 or h[i] != h[i - 1]:  # the sensor's own 20 Hz frames
            writer.on_message_received(
                can.Message(
                    timestamp=t + 1e-4,
                    arbitration_id=hgt.frame_id,
                    data=hgt.encode({"height_mm": 1000 * row.height_m}),
                    is_extended_id=False,
                )
            )
    writer.stop()


@pytest.mark.slow  # writes and reads MDF4 and two CAN formats
def test_mdf4_and_can_logs(tmp_path, capsys):
    """The same identification from an MDF4 pulse log with a CAN .blf closed-loop log, and
    from a .asc pulse log; DBC-decoded signals carry their units (height in mm)."""
    logger = Logger(seed=21)
    design = MultisineDesign(k_hydr=MACHINE_B.params.k_hydr_m_s_A, periods=12)
    pulse = simulate_pulse_log(MACHINE_B, logger=logger)
    closed = simulate_closed_loop_log(MACHINE_B, design, logger)
    _write_mdf(pulse, tmp_path / "pulse.mf4")
    db = _dbc(tmp_path / "header.dbc")
    _write_can(closed, tmp_path / "closed.blf", db)
    _write_can(pulse, tmp_path / "pulse.asc", db)
    closed.to_parquet(tmp_path / "closed.parquet", index=False)
    results = []
    for p, c, extra in (
        ("pulse.mf4", "closed.parquet", []),
        (
            "pulse.asc",
            "closed.blf",
            ["--dbc", str(tmp_path / "header.dbc"), "--columns", "height_m=height_mm"],
        ),
    ):
        code, stdout, stderr = run(
            capsys,
            "identify",
            "--pulse",
            str(tmp_path / p),
            "--closed-loop",
            str(tmp_path / c),
            "--out",
            str(tmp_path / f"out-{p}"),
            "--no-figures",
            "--json",
            *extra,
        )
        assert code == 0, stderr
        results.append(json.loads(stdout))
    for d in results:
        assert abs(d["k_hydr"] / MACHINE_B.params.k_hydr_m_s_A - 1) < 0.1
        assert abs(d["deadband"] - MACHINE_B.dead_band) < 0.015
    code, _, err = run(
        capsys,
        "identify",
        "--pulse",
        str(tmp_path / "pulse.asc"),
        "--closed-loop",
        str(tmp_path / "closed.blf"),
        "--out",
        str(tmp_path / "x"),
    )
    assert code == 2 and "--dbc" in err


def test_valve_without_dead_band_other_rates(tmp_path):
    """A valve with no dead band (the fit sits on its bound), a 200 Hz logger and a 25 Hz
    sensor: finite intervals, the dead band's interval starts at 0, the effective delay holds."""
    import math as m

    from hhc.identify.logs import read_log, tidy
    from hhc.identify.valve import fit_valve

    machine = KnownMachine(
        MachineParams(
            m_com_kg=18000.0,
            I_com_kg_m2=80000.0,
            m_h_kg=4500.0,
            I_h_kg_m2=20000.0,
            k_hydr_m_s_A=0.05,
            delay_s=0.183,
            valve_bandwidth_hz=9.0,
            valve_damping=0.5,
        ),
        dead_band=0.0,
    )
    logger = Logger(seed=2, log_period_s=0.005, height_period_s=0.04, jitter_s=0.0003)
    simulate_pulse_log(machine, logger=logger).to_csv(tmp_path / "p.csv", index=False)
    log = tidy(read_log(tmp_path / "p.csv"))
    assert log.height_every == 8
    v = fit_valve(log)
    d = v.to_dict()
    assert all(m.isfinite(x) for key, val in d.items() if key.endswith("_interval") for x in val)
    assert d["deadband_interval"][0] == 0.0 and d["deadband"] < 0.015
    true_eff = 0.183 + 2 * 0.5 / (2 * m.pi * 9.0)
    assert abs(v.effective_delay_s - true_eff) < 0.03
    assert abs(v.k_hydr / 0.05 - 1) < 0.1


def test_identified_machine_in_machine_and_model_commands(case, capsys, tmp_path):
    """`hhc machine` shows the identified section; commands that need the physical model
    (linearize, calibrate, operating-points) refuse an identified machine in one line."""
    _, result, _, _ = case
    path = result.write_machine_file(tmp_path)
    code, stdout, _ = run(capsys, "machine", "--machine", str(path), "--json")
    assert code == 0 and json.loads(stdout)["identified"]["pulse_log"].endswith("pulse.csv")
    for cmd in ("linearize", "calibrate", "operating-points"):
        code, _, err = run(capsys, cmd, "--machine", str(path))
        assert_refused(code, err, "identified machine")
