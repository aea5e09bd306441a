"""`hhc sensors`: the ground-estimate error per forward sensor kind and the
vibration's effect on the self-measured ground, from the command line."""

import json

from tests.cli import run


def test_sensors_command_reports_every_kind_and_writes_the_figures(capsys, tmp_path):
    # a 60 s run of the realistic field: the lidar's ground within 2 cm, the ultrasonic
    # worse than the lidar, the simple sensor on bare ground; vibration grows the
    # self-measured ground's error by less than 30 %, and the figures exist
    code, out, err = run(
        capsys,
        "sensors",
        "field-iso-c-v3",
        "--set",
        "duration_s=60",
        "--out",
        str(tmp_path),
        "--json",
    )
    assert code == 0, err
    data = json.loads(out)
    rms = {r["kind"]: r["ground_rms_m"] for r in data["sensors"]}
    assert set(rms) == {"simple", "lidar", "ultrasonic"}
    assert rms["lidar"] < 0.02 and rms["ultrasonic"] > rms["lidar"]
    assert data["vibration"]["growth_notched"] < 0.3
    assert (tmp_path / "sensors_ground_extraction.png").exists()
    assert (tmp_path / "sensors_vibration.png").exists()


def test_sensors_command_refuses_a_flat_field(capsys, tmp_path):
    code, _, err = run(capsys, "sensors", "paper-step", "--out", str(tmp_path / "x"), "--json")
    assert code == 2 and "terrain" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()
