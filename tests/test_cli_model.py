"""`hhc linearize`, `hhc calibrate`, `hhc operating-points`, `hhc limits --plant nonlinear`."""

import json

import pytest

from tests.cli import run
from tests.reference import paper_values as ref


def test_linearize_json_matches_eq20(capsys, tmp_path):
    code, out, _ = run(capsys, "linearize", "--json")
    assert code == 0
    data = json.loads(out)
    assert {"poles", "zeros", "hf_gain", "operating_point"} <= set(data)
    # Eq. (20) natural frequencies within 5 %, damping within 0.02
    eq20 = json.loads(run(capsys, "limits", "--json", "--out", str(tmp_path))[1])
    for got, want in zip(
        data["poles"] + data["zeros"], eq20["poles"] + eq20["zeros"], strict=False
    ):
        assert got["wn_hz"] == pytest.approx(want["wn_hz"], rel=0.05)
        assert got["zeta"] == pytest.approx(want["zeta"], abs=0.02)
    assert data["hf_gain"] == pytest.approx(ref.EQ20_HF_GAIN, rel=0.10)  # Eq. (20), 10 %
    assert data["operating_point"]["h_m"] == pytest.approx(0.2)
    assert data["order"] == 5


def test_linearize_force_input_order_6(capsys):
    code, out, _ = run(capsys, "linearize", "--input", "force", "--json", "--height", "0.5")
    assert json.loads(out)["order"] == 6  # Section IV-A: a pressure-control valve gives order 6


def test_linearize_unreachable_height(capsys):
    code, out, err = run(capsys, "linearize", "--height", "5")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "unreachable" in err


def test_calibrate_reproduces_default_and_writes_machine(capsys, tmp_path):
    target = tmp_path / "cal.toml"
    code, out, _ = run(capsys, "calibrate", "--json", "--write", str(target))
    data = json.loads(out)
    assert data["success"] is True
    from hhc.params import MachineParams, load_machine

    # the fitted value reproduces the shipped default to 1e-5 rad
    assert data["fitted"]["gamma_0_rad"] == pytest.approx(MachineParams().gamma_0_rad, abs=1e-5)
    assert load_machine(target).gamma_0_rad == pytest.approx(data["fitted"]["gamma_0_rad"])
    assert any(r["symbol"] == "F_Az_N" for r in data["table_ii"])


def test_operating_points(capsys, tmp_path):
    code, out, _ = run(
        capsys, "operating-points", "--json", "--heights", "0.1:1.0:4", "--out", str(tmp_path)
    )
    rows = json.loads(out)["rows"]
    assert [r["height_m"] for r in rows] == pytest.approx([0.1, 0.4, 0.7, 1.0])
    assert all(r["pi_eq30_bandwidth_hz"] > 0 for r in rows)
    assert (tmp_path / "operating_points.png").stat().st_size > 10000


@pytest.mark.parametrize("spec", ["1:0:3", "a:b:c", "0.1:1.0:2.5", "0.1:1.0", "nan:1:3"])
def test_operating_points_bad_heights(capsys, spec, tmp_path):
    code, out, err = run(
        capsys, "operating-points", "--heights", spec, "--out", str(tmp_path / "no")
    )
    assert code == 2 and "--heights" in err and not (tmp_path / "no").exists()


def test_limits_nonlinear_plant(capsys, tmp_path):
    code, out, _ = run(capsys, "limits", "--plant", "nonlinear", "--json", "--out", str(tmp_path))
    cases = {c["name"]: c for c in json.loads(out)["cases"]}
    # Section IV-C on the calibrated nonlinear model: 0.17 Hz within 5 %
    assert cases["PI-eq30-delay0.3"]["bandwidth_hz"] == pytest.approx(0.17, rel=0.05)
    assert cases["PI-eq31-delay0.3"]["stable"] is False


def test_machine_cross_field_check(capsys, tmp_path):
    m = tmp_path / "m.toml"
    m.write_text("l_c_min_m = 3.0\n")
    code, _, err = run(capsys, "linearize", "--machine", str(m))
    assert code == 2 and "l_c_min_m" in err and len(err.strip().splitlines()) == 1
