"""`hhc limits` run through the CLI: the paper's loops and the designed controllers."""

import json

import pytest

from tests.cli import assert_refused, cli_subprocess, run
from tests.reference import paper_values as ref


@pytest.fixture(scope="module")
def limits_json(tmp_path_factory):
    out = tmp_path_factory.mktemp("limits")
    proc = cli_subprocess("limits", "--json", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout), out


def test_json_poles_and_zeros(limits_json):
    data, _ = limits_json
    # Eq. (20), Section IV-B: wn within 1 %, zeta within 0.005 (issue acceptance)
    for got, wn, zeta in zip(data["poles"], ref.EQ20_POLES_HZ, ref.EQ20_POLE_ZETA, strict=False):
        assert got["wn_hz"] == pytest.approx(wn, rel=0.01)
        assert got["zeta"] == pytest.approx(zeta, abs=0.005)
    for got, wn, zeta in zip(data["zeros"], ref.EQ20_ZEROS_HZ, ref.EQ20_ZERO_ZETA, strict=False):
        assert got["wn_hz"] == pytest.approx(wn, rel=0.01)
        assert got["zeta"] == pytest.approx(zeta, abs=0.005)


def test_json_cases(limits_json):
    data, _ = limits_json
    cases = {c["name"]: c for c in data["cases"]}
    assert set(cases) == {
        "P-0.284-nodelay",
        "PI-eq30-delay0.3",
        "PI-eq31-delay0.3",
        "PI-eq31-nodelay",
    }
    keys = {
        "name",
        "kp",
        "ki",
        "delay_s",
        "stable",
        "bandwidth_hz",
        "bandwidth_3db_hz",
        "ms",
        "gain_margin",
        "phase_margin_deg",
        "delay_margin_s",
    }
    for c in cases.values():
        assert keys <= set(c)
    # Section IV-C: stable, 0.17 Hz within 5 %
    assert cases["PI-eq30-delay0.3"]["stable"] is True
    assert cases["PI-eq30-delay0.3"]["bandwidth_hz"] == pytest.approx(
        ref.PI_EQ30_DELAY_BANDWIDTH_HZ, rel=0.05
    )
    assert cases["PI-eq31-delay0.3"]["stable"] is False
    assert cases["PI-eq31-nodelay"]["stable"] is True
    assert cases["PI-eq31-delay0.3"]["delay_margin_s"] is None


def test_figures_written(limits_json):
    _, out = limits_json
    for stem in ("fig10_root_locus", "fig11_sensitivity_p", "fig12_sensitivity_pi_delay"):
        for ext in ("png", "svg"):
            assert (out / f"{stem}.{ext}").stat().st_size > 5000


def test_table_output(capsys, tmp_path):
    code, out, _ = run(capsys, "limits", "--out", str(tmp_path / "f"), "--plant", "linearized")
    assert code == 0
    assert "PI-eq30-delay0.3" in out and "paper" in out and "definition" in out


def test_machine_file_changes_delay(capsys, tmp_path):
    m = tmp_path / "fast-valve.toml"
    m.write_text("delay_s = 0.1\n")
    code, out, _ = run(
        capsys, "limits", "--json", "--machine", str(m), "--out", str(tmp_path / "f")
    )
    cases = {c["name"]: c for c in json.loads(out)["cases"]}
    # a shorter delay lets the aggressive PI of Eq. (31) be stable (delay margin 0.14 s without delay)
    assert cases["PI-eq31-delay0.1"]["stable"] is True


@pytest.mark.parametrize(
    "content, needle",
    [
        ("m_h_kg = -5.0\n", "m_h_kg"),
        ("header_mass = 3.0\n", "header_mass"),
        ("k_f_N_m = nan\n", "k_f_N_m"),
        ("delay_s = -0.2\n", "delay_s"),
        ("valve_bandwidth_hz = 0.0\n", "valve_bandwidth_hz"),
        ('m_h_kg = "heavy"\n', "m_h_kg"),
        ("b_f_N_s_m = -1.0\n", "b_f_N_s_m"),
    ],
)
def test_bad_machine_file_exit_2_one_line_no_output(tmp_path, content, needle):
    m = tmp_path / "bad.toml"
    m.write_text(content)
    out_dir = tmp_path / "never"
    proc = cli_subprocess("limits", "--machine", str(m), "--out", str(out_dir))
    assert_refused(proc.returncode, proc.stderr, needle, out=out_dir)
    assert proc.stdout == ""


def test_bad_option_value_exit_2(capsys):
    code, _, err = run(capsys, "limits", "--plant", "magic")
    assert_refused(code, err, "--plant")


def test_machine_command_lists_units(capsys):
    code, out, _ = run(capsys, "machine", "--json")
    rows = {r["key"]: r for r in json.loads(out)["parameters"]}
    assert rows["delay_s"]["unit"] == "s" and rows["m_h_kg"]["source"] == "Table I"


def test_limits_with_designed_controllers(capsys, tmp_path):
    code, out, _ = run(
        capsys, "limits", "--json", "--out", str(tmp_path), "--controllers", "pi-eq30,pi-tuned,lqg"
    )
    designs = {d["name"]: d for d in json.loads(out)["designs"]}
    assert all(d["stable"] for d in designs.values())
    # the tuned PI reaches 1.3 times the bandwidth of Eq. (30) with Ms <= 2
    assert designs["pi-tuned"]["bandwidth_hz"] >= 1.3 * designs["pi-eq30"]["bandwidth_hz"]
    assert designs["pi-tuned"]["ms"] <= 2.0 * 1.005
    code, _, err = run(capsys, "limits", "--controllers", "magic", "--out", str(tmp_path))
    assert code == 2 and "magic" in err
