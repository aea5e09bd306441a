"""Ground profiles (hhc.terrain): ISO 8608 roughness, measured CSV, travel time shifts."""

from __future__ import annotations

import io

import numpy as np
import pytest
from scipy.signal import welch

from hhc.errors import InputError
from hhc.params.machine import MachineParams
from hhc.terrain import (
    ISO8608_GD_N0_M3,
    Ramp,
    Sine,
    Step,
    SweptSine,
    TrapezoidBlocks,
    Travel,
    iso8608_profile,
    iso8608_psd_m3,
    read_terrain_csv,
)


@pytest.mark.parametrize("road_class", ["A", "C", "E"])
def test_iso8608_reproduces_class_psd(road_class):
    """Welch estimate over 0.05-1 cycles/m within 5 % of G_d(n0) (n/n0)^-2 (ISO 8608).

    The estimate averages about 100 half-overlapping segments and 390 bins, so its random
    error on the fitted level is about 1 % (measured: 0.4 %); 5 % leaves room for window leakage.
    """
    dx = 0.05
    prof = iso8608_profile(road_class, 20000.0, seed=42, dx_m=dx)
    n, psd = welch(prof.elevations_m[:-1], fs=1.0 / dx, nperseg=8192)
    band = (n >= 0.05) & (n <= 1.0)
    ratio = psd[band] / iso8608_psd_m3(n[band], road_class)
    level = np.exp(np.mean(np.log(ratio)))  # fitted level relative to the class's G_d(n0)
    assert level == pytest.approx(1.0, rel=0.05)
    slope = np.polyfit(np.log(n[band]), np.log(psd[band]), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.1)
    # variance = integral of G_d over the band
    gd0 = ISO8608_GD_N0_M3[road_class]
    var = gd0 * 0.1**2 * (1 / 0.011 - 1 / 2.83)
    assert np.var(prof.elevations_m) == pytest.approx(var, rel=0.03)


def test_iso8608_seeded():
    a = iso8608_profile("C", 200.0, seed=1)
    b = iso8608_profile("C", 200.0, seed=np.random.default_rng(1))
    c = iso8608_profile("C", 200.0, seed=2)
    np.testing.assert_array_equal(a.elevations_m, b.elevations_m)
    assert np.max(np.abs(a.elevations_m - c.elevations_m)) > 1e-3
    with pytest.raises(InputError, match="road_class"):
        iso8608_profile("Z", 100.0, seed=0)


def test_csv_reads_units_and_rejects_bad_input(tmp_path):
    path = tmp_path / "track.csv"
    path.write_text("distance_mm,elevation_mm,note\n0,0,a\n1000,50,b\n2000,20,c\n")
    prof = read_terrain_csv(path)
    assert prof.elevation_m(1.5) == pytest.approx(0.035)
    plain = read_terrain_csv(
        io.StringIO("distance,elevation\n0,0\n1,0.1\n"), distance_unit="m", elevation_unit="m"
    )
    assert plain.elevation_m(0.5) == pytest.approx(0.05)
    bad = {
        "distance_m,elevation_m\n0,0\n1,0.1\n1,0.2\n": "strictly increasing",
        "distance_m,elevation_m\n0,0\n2,0.1\n1,0.2\n": "strictly increasing",
        "distance_m,height_m\n0,0\n1,0.1\n": "no elevation column",
        "elevation_m\n0\n0.1\n": "no distance column",
        "distance,elevation_m\n0,0\n1,0.1\n": "no unit",
        "distance_m,elevation_m\n0,0\n1,x\n": "elevation = 'x'",
        "distance_m,elevation_m\n0,0\n": "at least 2",
    }
    for text, message in bad.items():
        with pytest.raises(InputError, match=message) as info:
            read_terrain_csv(io.StringIO(text))
        assert "\n" not in str(info.value)


def test_travel_header_then_front_then_rear_tire():
    params = MachineParams()
    travel = Travel.from_machine(params, speed_m_s=2.0, header_lead_m=3.0)
    t = np.arange(0, 20.0, 1e-3)
    g = travel.ground(Step(0.1, at_m=20.0), t)
    first = [t[np.argmax(z > 0)] for z in (g.z_header_m, g.z_front_m, g.z_rear_m)]
    assert first[0] == pytest.approx(20.0 / 2.0, abs=1e-3)
    assert first[1] - first[0] == pytest.approx(3.0 / 2.0, abs=1e-3)
    assert first[2] - first[1] == pytest.approx(params.wheelbase_m / 2.0, abs=1e-3)
    header_only = Travel(2.0, header_only=True).ground(Step(0.1, at_m=5.0), t)
    assert header_only.z_header_m.max() == 0.1
    assert not header_only.z_front_m.any() and not header_only.z_rear_m.any()


def test_trapezoid_blocks_geometry():
    blocks = TrapezoidBlocks(
        height_m=0.2, ramp_length_m=1.0, top_length_m=2.0, spacing_m=10.0, count=3, start_m=5.0
    )
    x = np.array([4.9, 5.5, 6.0, 7.5, 8.5, 9.1, 15.5, 25.5, 35.5])
    np.testing.assert_allclose(blocks.elevation_m(x), [0, 0.1, 0.2, 0.2, 0.1, 0, 0.1, 0.1, 0])
    assert blocks.end_m == pytest.approx(29.0)
    with pytest.raises(InputError, match="spacing_m"):
        TrapezoidBlocks(spacing_m=3.0)


def test_shapes_are_vectorized_and_zero_before_start():
    x = np.linspace(-5, 50, 1001)
    for terrain in (
        Step(0.1, 2.0),
        Ramp(0.2, 4.0, 1.0),
        Sine(0.05, 5.0, 1.0),
        SweptSine(0.05, 0.1, 1.0, 30.0, 1.0),
    ):
        z = terrain.elevation_m(x)
        assert z.shape == x.shape and np.all(np.isfinite(z))
        assert np.all(z[x < 0] == 0.0)
    chirp = SweptSine(1.0, 0.1, 1.0, 30.0)
    # instantaneous wavenumber at the end is end_cycles_m: zero crossings ~ 2 per metre there
    xe = np.linspace(28.0, 30.0, 20001)
    crossings = np.sum(np.diff(np.sign(chirp.elevation_m(xe))) != 0)
    assert crossings == pytest.approx(2 * 2 * 0.97, abs=1)
