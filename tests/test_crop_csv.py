"""A terrain CSV that carries its crop: optional crop height, ground-return share and crop
density columns (hhc.terrain.measured, hhc.terrain.crop.CropProfile), bad values refused on
one line, and the crop reaching the forward sensor of a scenario run."""

import io

import numpy as np
import pytest

from hhc.errors import InputError
from hhc.scenarios import load_scenario
from hhc.scenarios.case import scenario_case
from hhc.terrain import read_terrain_csv
from hhc.terrain.crop import CropLayer
from tests.cli import assert_refused, run

FIELD = (
    "# a surveyed strip with the crop measured along it\n"
    "distance_m,elevation_m,crop_height_cm,ground_return_share,crop_density_plants_m2\n"
    "0,0.00,90,0.20,300\n"
    "50,0.05,110,0.05,500\n"
    "100,0.02,70,0.40,100\n"
)


def test_the_crop_columns_are_read_in_si_units_and_reach_the_crop_layer():
    terrain = read_terrain_csv(io.StringIO(FIELD))
    crop = terrain.crop
    assert crop is not None
    assert np.allclose(crop.height_m, [0.9, 1.1, 0.7])  # cm -> m
    assert np.allclose(crop.ground_return_share, [0.2, 0.05, 0.4])
    layer = CropLayer(profile=crop, length_m=200.0)
    assert layer.canopy_height_m(np.array([25.0]))[0] == pytest.approx(1.0)
    assert layer.ground_share(np.array([75.0]))[0] == pytest.approx(0.225)
    # the density (plants/m^2) standardised: the densest spot is +1.22 sigma
    assert layer.density(np.array([50.0]))[0] == pytest.approx(200 / np.std([300, 500, 100]))
    # no crop columns: no crop, as before
    assert read_terrain_csv(io.StringIO("distance_m,elevation_m\n0,0\n1,0\n")).crop is None


def test_a_density_alone_sets_the_canopy_and_the_ground_share_by_the_crop_model():
    # the file's density takes the place of the seeded deviation d: denser is taller and
    # lets fewer returns through (CropLayer's relations, its mean, spread and gain)
    text = "distance_m,elevation_m,crop_density\n0,0,1\n10,0,3\n20,0,2\n"
    layer = CropLayer(profile=read_terrain_csv(io.StringIO(text)).crop, length_m=50.0)
    d = layer.density(np.array([0.0, 10.0, 20.0]))
    assert np.allclose(d, [-1.2247449, 1.2247449, 0.0])
    h = layer.canopy_height_m(np.array([0.0, 10.0, 20.0]))
    assert np.allclose(h, 0.85 + 0.1 * d)
    share = layer.ground_share(np.array([10.0]))[0]
    assert share == pytest.approx(0.2 * (1 - 0.5 * 1.2247449))


BAD = {
    # (file body, the words the one line must contain)
    "nan height": (
        "distance_m,elevation_m,crop_height_m\n0,0,0.9\n5,0,nan\n",
        "line 3, column 'crop_height_m': value = 'nan'; expected a crop height in [0, 5] m",
    ),
    "negative height": (
        "distance_m,elevation_m,crop_height_m\n0,0,-0.2\n5,0,0.9\n",
        "line 2, column 'crop_height_m': value = '-0.2'; expected a crop height in [0, 5] m",
    ),
    "share above one": (
        "distance_m,elevation_m,ground_return_share\n0,0,0.2\n5,0,1.5\n",
        "column 'ground_return_share': value = '1.5'; expected a ground-return share in [0, 1]",
    ),
    "share below zero": (
        "distance_m,elevation_m,ground_return_share\n0,0,-0.01\n5,0,0.5\n",
        "value = '-0.01'; expected a ground-return share in [0, 1]",
    ),
    "empty share": (
        "distance_m,elevation_m,ground_return_share\n0,0,0.2\n5,0,\n",
        "line 3, column 'ground_return_share': value = ''",
    ),
    "negative density": (
        "distance_m,elevation_m,crop_density_kg_m2\n0,0,1\n5,0,-1\n",
        "column 'crop_density_kg_m2': value = '-1'; expected a crop density >= 0",
    ),
    "height without unit": (
        "distance_m,elevation_m,crop_height\n0,0,1\n5,0,1\n",
        "column 'crop_height' has no unit; expected crop_height_<unit>",
    ),
    "share with a unit": (
        "distance_m,elevation_m,ground_return_share_pct\n0,0,20\n5,0,20\n",
        "a share has no unit",
    ),
    "two heights": (
        "distance_m,elevation_m,crop_height_m,crop_height_cm\n0,0,1,100\n5,0,1,100\n",
        "both give crop_height",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_crop_values_are_one_line_naming_file_line_column_value_and_range(tmp_path, case):
    text, words = BAD[case]
    path = tmp_path / "field.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_terrain_csv(path)
    message = str(info.value)
    assert "\n" not in message and f"terrain CSV '{path}'" in message
    assert words in message, message


def test_a_crop_cell_that_is_not_utf8_names_its_line_and_column(tmp_path):
    path = tmp_path / "field.csv"
    path.write_bytes(b"distance_m,elevation_m,crop_height_m\n0,0,0.9\n5,0,0.\xe9\n")
    with pytest.raises(InputError) as info:
        read_terrain_csv(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert "line 3, column 'crop_height_m': value '0.\\xe9' is not UTF-8" in message
    assert "expected a crop height in [0, 5] m" in message


def _csv_case(path, **more):
    scenario, source = load_scenario("field-iso-c-v2")
    overrides = {
        "terrain": {"kind": "csv", "path": str(path)},
        "duration_s": 20.0,
        "controller.design": "lookahead-sensor",
        "controller.preview.forward_sensor": "lidar",
        **more,
    }
    return scenario_case(scenario, source, overrides)


def test_a_scenario_on_a_csv_with_crop_columns_has_that_crop_without_a_crop_table(tmp_path):
    path = tmp_path / "field.csv"
    path.write_text(FIELD)
    case = _csv_case(path)
    assert case.spec.crop is None  # field-iso-c v2 has no [crop] table
    crop = case.design.preview.crop
    assert crop is not None and crop.profile is not None
    # the lidar's canopy returns lie on the file's canopy (0.9-1.1 m over the first 50 m)
    sensor = case.design.preview
    t = np.arange(0.0, 20.0, 0.01)
    x = case.travel.positions_m(t)[0]
    _, xr, zr = sensor.returns(case.terrain, t, x)
    lift = zr - case.terrain.elevation_m(xr)
    canopy = lift > 0.5
    assert 0.5 < canopy.mean() < 0.95  # most returns on the crop, 5-20 % through it
    expected = crop.canopy_height_m(xr[canopy])
    assert np.all(lift[canopy] <= expected + 0.1) and np.all(lift[canopy] >= 0.9 * expected - 0.1)
    # a [crop] table sets what the file does not give (here: the stubble)
    tall = _csv_case(path, **{"crop.stubble_height_m": 0.3}).design.preview.crop
    assert tall.stubble_height_m == 0.3 and tall.profile is not None


def test_the_cli_refuses_a_bad_crop_csv_with_exit_2_and_no_output(capsys, tmp_path):
    path = tmp_path / "field.csv"
    path.write_text("distance_m,elevation_m,ground_return_share\n0,0,0.2\n50,0,1.2\n100,0,0.2\n")
    out = tmp_path / "out"
    for extra in ([], ["--set", "controller.design=lookahead-sensor"]):
        code, _, err = run(
            capsys,
            "simulate",
            "field-iso-c-v2",
            "--set",
            f'terrain={{kind = "csv", path = "{path}"}}',
            "--set",
            "duration_s=20",
            *extra,
            "--out",
            str(out),
        )
        assert_refused(code, err, "line 3, column 'ground_return_share': value = '1.2'", out=out)


def test_the_shipped_example_carries_its_crop():
    # examples/field-crop.csv, the README's example: 100 m, canopy 0.75-1.1 m, 5-30 % ground
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "field-crop.csv"
    terrain = read_terrain_csv(path)
    crop = terrain.crop
    assert terrain.distance_m[-1] == 100.0 and crop is not None and crop.density is None
    assert crop.height_m.min() == 0.75 and crop.height_m.max() == 1.10
    assert crop.ground_return_share.min() == 0.05 and crop.ground_return_share.max() == 0.30
