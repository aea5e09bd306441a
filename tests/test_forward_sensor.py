"""Forward sensors that see crop, lose readings, and the ground extracted from them.

Each test states what it checks and its tolerance. The field is the ground of the shipped
field-iso-c scenario (ISO 8608 class C, seed 8608) at 2.5 m/s."""

import numpy as np
import pytest

from hhc.controllers.forward_sensor import FALLBACK_CONFIDENCE, Dropouts, ForwardSensor
from hhc.scenarios import load_scenario
from hhc.scenarios.runner import run_scenario
from hhc.terrain import iso8608_profile
from hhc.terrain.crop import CropLayer

SPEED = 2.5
T = np.arange(0.0, 180.0 + 1e-9, 0.01)
X = SPEED * T


@pytest.fixture(scope="module")
def field():
    return iso8608_profile("C", 500.0, 8608, dx_m=0.05)


def _rms(sensor, field):
    est = sensor.estimate(field, T, X)
    return est.error_rms_m(field, 5.0, float(X[-1])), est


def test_lidar_on_a_crop_with_20_percent_ground_returns_is_within_2_cm(field):
    # lidar, 20 % ground returns, field-iso-c, 2.5 m/s: RMS of the
    # extracted ground against the true ground <= 2 cm (measured 0.4-0.6 cm); three crop
    # seeds, so one lucky crop does not carry it
    for seed in (0, 1, 2):
        crop = CropLayer(ground_return_share=0.2, seed=seed)
        rms, est = _rms(ForwardSensor("lidar", crop=crop, seed=seed + 10), field)
        assert rms <= 0.02, (seed, rms)
        assert np.all((est.confidence >= 0) & (est.confidence <= 1))


def test_the_extraction_finds_the_ground_not_the_canopy(field):
    # the canopy is 0.85 m up and 80 % of the returns: a plain median of the returns
    # would sit on it. The extraction's estimate stays within 10 cm of the ground at every
    # spot with a complete window (an order below the canopy; stubble up to 15 cm in a
    # dense patch pulls the line fit alone up to 5 cm)
    crop = CropLayer(ground_return_share=0.2, seed=4)
    sensor = ForwardSensor("lidar", crop=crop, seed=5)
    _, x, z = sensor.returns(field, T[:3000], X[:3000])
    assert np.median(z - field.elevation_m(x)) > 0.5  # most returns are on the crop
    rms, est = _rms(sensor, field)
    keep = (est.x_m > 5.0) & (est.x_m < X[-1])
    assert np.max(np.abs(est.z_m[keep] - field.elevation_m(est.x_m[keep]))) < 0.10


def test_the_ultrasonic_is_worse_than_the_lidar_in_crop_and_sparser_crop_is_harder(field):
    # one echo per reading sees far fewer ground returns than 60 per sweep: its ground
    # error is larger (measured 3.1 vs 0.6 cm), and both get worse as the ground share falls
    crop = CropLayer(ground_return_share=0.2, seed=3)
    sparse = CropLayer(ground_return_share=0.05, seed=3)
    lidar, _ = _rms(ForwardSensor("lidar", crop=crop, seed=1), field)
    ultra, _ = _rms(ForwardSensor("ultrasonic", crop=crop, seed=1), field)
    lidar_sparse, _ = _rms(ForwardSensor("lidar", crop=sparse, seed=1), field)
    assert ultra > 1.5 * lidar
    assert lidar_sparse > lidar


def test_bare_ground_is_read_to_the_range_noise(field):
    # no crop: every return is ground with 2 cm noise; ~600 returns per 1 m window average
    # it down: the error is set by the window's straight-line fit of the ISO ground
    # (measured 0.25 cm); bound 0.5 cm
    rms, est = _rms(ForwardSensor("lidar", seed=1), field)
    assert rms < 0.005
    assert np.all(est.confidence[(est.x_m > 5.0) & (est.x_m < X[-1])] == 1.0)


def test_dropouts_cover_their_share_in_gaps_no_longer_than_the_maximum():
    # alternating renewal: share 10 % +- 3 % over an hour, no gap longer than 1 s (+ one
    # sample), and the same seed gives the same gaps
    t = np.arange(0.0, 3600.0, 0.04)
    d = Dropouts(0.1, 1.0, seed=3)
    lost = d.lost(t)
    assert abs(lost.mean() - 0.1) < 0.03
    edges = np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0]))
    lengths = (edges[1::2] - edges[::2]) * 0.04
    assert lengths.max() <= 1.0 + 0.04
    assert np.array_equal(lost, Dropouts(0.1, 1.0, seed=3).lost(t))
    assert not np.array_equal(lost, Dropouts(0.1, 1.0, seed=4).lost(t))


def test_a_dropout_gives_zero_confidence_and_the_stretch_is_filled_once_seen_past(field):
    # the spots inside a gap have no returns (confidence 0); a held stretch reaches over its
    # edges to full confidence (its edge windows overlap the gap); once the far edge is
    # known the stretch is a straight line between its edges, known then and not before
    sensor = ForwardSensor("lidar", crop=CropLayer(seed=1), dropouts=Dropouts(0.1, 1.0, 7), seed=2)
    est = sensor.estimate(field, T, X)
    stretch = est.filled_at_s > est.known_at_s
    assert stretch.any()
    assert np.all(est.confidence[stretch] < 1.0)
    assert np.all(est.stretch_m[stretch] > 0) and np.all(est.stretch_m[~stretch] == 0)
    edges = np.flatnonzero(np.diff(np.r_[0, stretch.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        assert est.confidence[a:b].min() < FALLBACK_CONFIDENCE
    assert np.all(np.diff(est.known_at_s[np.isfinite(est.known_at_s)]) >= 0)
    # before its fill is known, a stretch spot reads the held value
    j = np.flatnonzero(stretch)[len(np.flatnonzero(stretch)) // 2]
    early = est.known_at_s[j] + 1e-3
    z, _, fb = est.at(np.array([est.x_m[j]]), np.array([early]), 1.0)
    if early < est.filled_at_s[j]:
        assert z[0] == pytest.approx(est.held_m[j], abs=1e-9) and fb[0]
    z, _, fb = est.at(np.array([est.x_m[j]]), np.array([est.filled_at_s[j] + 1.0]), 1.0)
    assert z[0] == pytest.approx(est.z_m[j], abs=1e-9) and not fb[0]


def test_same_seed_same_estimate_and_bad_input_is_refused(field):
    a = ForwardSensor("lidar", crop=CropLayer(seed=1), seed=2).estimate(field, T[:2000], X[:2000])
    b = ForwardSensor("lidar", crop=CropLayer(seed=1), seed=2).estimate(field, T[:2000], X[:2000])
    assert np.array_equal(a.z_m, b.z_m)
    with pytest.raises(ValueError, match="sensor kind"):
        ForwardSensor("radar")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="ground_return_share"):
        CropLayer(ground_return_share=1.5)
    with pytest.raises(ValueError, match="dropout share"):
        Dropouts(share=1.0)


def _field_run(design, dropout_share):
    # the idealised field (v2: no vibration, no dropouts of its own) with the lidar over a
    # crop, so that the dropouts are the only difference
    spec, src = load_scenario("field-iso-c-v2")
    o = {
        "controller.design": design,
        "controller.preview.forward_sensor": "lidar",
        "crop.ground_return_share": 0.2,
        "controller.preview.dropout_share": dropout_share,
        "duration_s": 90.0,
    }
    return run_scenario(spec, src, overrides=o).cases[0].summary()


@pytest.fixture(scope="module", params=["lookahead-sensor", "mpc-preview"])
def dropout_runs(request):
    return request.param, _field_run(request.param, 0.0), _field_run(request.param, 0.1)


@pytest.mark.slow
def test_dropouts_fall_back_to_feedback_and_report_the_share(dropout_runs):
    # lidar look-ahead and MPC on field-iso-c (v2, 90 s) over a crop
    # with 20 % ground returns: with 10 % dropouts in gaps up to 1 s the RMS error grows by
    # <= 50 % (measured +10 % and +11 %), and the run reports its share of time in fallback
    # (measured 14 % and 10 %: the time the preview reads a held stretch, widened to the
    # windows overlapping a gap, reached before it is seen past; the MPC reads its preview
    # at a shorter horizon)
    _, clean, lossy = dropout_runs
    assert clean["fallback_share"] == 0.0
    assert 0.02 < lossy["fallback_share"] < 0.4
    assert lossy["rms_error_m"] <= 1.5 * clean["rms_error_m"]
    assert lossy["ground_estimate_rms_m"] <= 0.02


@pytest.mark.slow
def test_dropouts_add_no_command_step_larger_than_without(dropout_runs):
    # no command step (between samples) exceeds the largest step
    # without dropouts. Measured: look-ahead 7.93 vs 8.13 mm/s per 10 ms (before the preview
    # took up the re-acquisition jump after a gap as a fading offset: 8.34), MPC 15.4 vs
    # 27.9 mm/s (its rate cost smooths the return from a fallback)
    _, clean, lossy = dropout_runs
    assert lossy["max_command_step_m_s"] <= clean["max_command_step_m_s"]


# other ground, speeds and seeds than the slow runs: (ISO class, terrain seed, speed m/s,
# dropout seed, crop seed)
PREVIEW_CASES = [
    ("C", 1, 2.5, 7, 1),
    ("D", 5, 3.5, 11, 4),
    ("B", 9, 2.0, 5, 6),
    ("C", 3, 4.0, 8, 3),
]


@pytest.mark.parametrize("road_class,terrain_seed,speed,dropout_seed,crop_seed", PREVIEW_CASES)
def test_the_preview_falls_back_and_returns_without_a_step(
    road_class, terrain_seed, speed, dropout_seed, crop_seed
):
    # the preview the feedforward acts on (the ground 0.5 s ahead, read every 10 ms) with
    # 10 % dropouts in gaps up to 1 s: no step of it exceeds the largest step without
    # dropouts, and the steps where it differs from the run without (held, re-acquired,
    # fading back) stay below that too. Measured 0.5-0.7 of the largest step without (before
    # the fading offset and the widened stretches: up to 1.9x, the re-acquisition jump). The
    # preview falls back a share of the time (5-14 %) and comes back: it is not just held.
    ground = iso8608_profile(road_class, 400.0, terrain_seed, dx_m=0.05)
    t = np.arange(0.0, 60.0 + 1e-9, 0.01)
    x = speed * t
    crop = CropLayer(ground_return_share=0.2, seed=crop_seed)
    reads = []
    for dropouts in (Dropouts(), Dropouts(0.1, 1.0, dropout_seed)):
        sensor = ForwardSensor("lidar", crop=crop, dropouts=dropouts, seed=crop_seed + 1)
        reads.append(sensor.estimate(ground, t, x).at(x + 0.5 * speed, t, sensor.blend_m))
    (z0, _, fb0), (z1, _, fb1) = reads
    keep = t > 2.0  # the first window filled
    largest = np.max(np.abs(np.diff(z0[keep])))
    steps = np.abs(np.diff(z1[keep]))
    differs = (z1 != z0)[keep]
    degraded = differs[1:] | differs[:-1]
    assert not fb0.any() and 0.02 < fb1.mean() < 0.3
    assert degraded.mean() > 0.05
    assert steps.max() <= largest
    assert steps[degraded].max() < largest
    # and it comes back: where the dropouts' effect has faded the preview is the same
    assert np.count_nonzero(~differs) > 0.5 * differs.size


def _worst_rms(version, design, n=10):
    from hhc.studies.robustness import robustness_study

    spec, src = load_scenario(f"field-iso-c-v{version}")
    return robustness_study(spec, src, {"controller.design": design}, n=n, seed=0).worst_rms_error_m


@pytest.mark.slow
def test_realistic_field_best_preview_worst_case_is_three_times_better_than_pi():
    # the realistic field (v4: crop, lidar with dropouts, vibration) at
    # 2.5 m/s over the 10 seeded perturbations of `hhc compare`: the best look-ahead or MPC
    # design's worst RMS error is at most a third of PI Eq. (30)'s (measured: look-ahead
    # 0.88 vs 2.85 cm, 3.2x; v3, with the bare-ground crossover of 0.1 Hz, misses: 0.99 cm, 2.9x)
    pi = _worst_rms(4, "pi-eq30")
    best = min(_worst_rms(4, d) for d in ("lookahead-sensor", "mpc-preview"))
    assert best <= pi / 3.0
