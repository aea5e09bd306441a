"""Look-ahead on the field: the commissioning test that identifies the machine's
effective delay, and the self-measured ground under the tires for the body-motion
prediction. Each test states what it checks and its tolerance."""

import math

import numpy as np
import pytest
from scipy import integrate, signal

from hhc.controllers.lookahead import SelfMeasuredGround, complementary_filters
from hhc.params.io import machine_from_mapping
from hhc.scenarios import load_scenario
from hhc.scenarios.case import build_case
from hhc.scenarios.time_run import commissioning
from hhc.studies.robustness import perturbation_samples, robustness_study, split_sample
from hhc.terrain import iso8608_profile

DT = 0.001


def _field(design, extra=None):
    spec, src = load_scenario("field-iso-c-v2")
    o = {"controller.design": design, **(extra or {})}
    name, nominal = spec.case_spec(src, o, None)
    machine = machine_from_mapping(nominal.machine, source=src)
    return spec, src, o, name, nominal, machine


def _effective_delay(build):
    m = build.machine
    return build.actuator.delay_s + 2.0 * m.valve_damping / m.valve_omega_rad_s


@pytest.mark.parametrize("seed", [1, 2])
def test_commissioning_identifies_the_perturbed_machines_effective_delay(seed):
    # the standing-machine test, with the machine's own noisy height sensor, finds the
    # transport delay plus the valve's group delay 2 zeta / omega_v on perturbed machines
    # (delays 0.2-0.4 s, valves 5-15 Hz, masses and tires +-20 %): within 35 ms on every
    # machine and 10 ms on the median one. Observed over 30 machines: mean -1 ms, std 8 ms,
    # range -29..+7 ms; the large deviations are light headers (-15 %) on stiff front tires,
    # whose response lags the nominal model differently (the fit puts that into the delay).
    spec, src, o, name, nominal, machine = _field("lookahead-sensor", {"sensor.seed": seed})
    errors = []
    nominal_case = build_case(name, nominal, src)
    for sample in perturbation_samples(8, 3, machine, DT):
        changes, delay_s, valve = split_sample(sample)
        build = nominal_case.perturbed(changes, delay_s=delay_s, valve=valve)
        assert build.basis.delay_s == pytest.approx(0.3)  # the design knows only the nominal
        ident = commissioning(build)
        errors.append(ident.delay_s - _effective_delay(build))
        assert ident.gain == pytest.approx(1.0, abs=0.05)  # the model's gain: within 5 %
        assert ident.residual_m < 0.0085  # 5 mm sensor noise plus < 7 mm of model mismatch
    assert np.max(np.abs(errors)) < 0.035
    assert np.median(np.abs(errors)) < 0.010


def test_commissioning_follows_the_machine_not_the_design():
    # two machines that differ only in their delay (0.2 vs 0.4 s, no valve): the identified
    # delays differ by 0.2 s within 5 ms, while the design delay is the same 0.3 s
    spec, src, o, name, nominal, _ = _field("lookahead-sensor")
    found = []
    nominal_case = build_case(name, nominal, src)
    for delay in (0.2, 0.4):
        build = nominal_case.perturbed(delay_s=delay)
        found.append(commissioning(build).delay_s)
    assert found[1] - found[0] == pytest.approx(0.2, abs=0.005)
    assert found[0] == pytest.approx(0.2, abs=0.005)


def test_complementary_filters_sum_to_one():
    # L + H = 1: noise-free ground passes the estimate unchanged (to 1e-9 m), and the spots
    # not yet measured fall back to the preview's reading exactly
    t = np.arange(0.0, 60.0, DT)
    x = 2.5 * t
    ground = iso8608_profile("C", 200.0, 3, dx_m=0.05)
    exact = SelfMeasuredGround(height_noise_std_m=0.0, accel_noise_m_s2_rt_hz=0.0)
    behind = x - 3.0
    truth = ground.elevation_m(behind)
    est = exact.estimate(ground, t, x, behind, truth)
    np.testing.assert_allclose(est, truth, atol=1e-9)
    ahead = x + 1.0  # ahead of the header: not measured yet
    wrong = truth + 0.1 * np.sin(t)
    np.testing.assert_allclose(exact.estimate(ground, t, x, ahead, wrong), wrong, atol=1e-9)


def test_estimate_uses_only_ground_already_driven_over():
    # changing the ground beyond x* changes no estimate made before the header reached x*
    t = np.arange(0.0, 40.0, DT)
    x = 2.5 * t
    a = iso8608_profile("C", 150.0, 3, dx_m=0.05)
    b = iso8608_profile("C", 150.0, 4, dx_m=0.05)

    class Spliced:
        def elevation_m(self, xq):
            xq = np.asarray(xq, dtype=float)
            return np.where(xq < 50.0, a.elevation_m(xq), b.elevation_m(xq))

    sensor = SelfMeasuredGround(seed=5)
    query = x - 3.0
    preview = np.zeros_like(t)
    est_a = sensor.estimate(a, t, x, query, preview)
    est_s = sensor.estimate(Spliced(), t, x, query, preview)
    before = x < 50.0 - 0.03  # the header has not reached x* = 50 m (one reading of margin)
    np.testing.assert_array_equal(est_a[before], est_s[before])
    assert np.abs(est_a[~before] - est_s[~before]).max() > 1e-3  # and the splice is seen later


def test_self_measured_ground_errors_have_the_stated_sizes():
    # the measured ground's error is the height sensor's noise: std 5 mm within 2 %
    # (400 000 readings: the std's own relative spread is 0.1 %); the inertial height's
    # error is the accelerometer's noise through G(s): its std matches
    # sqrt(int_0^inf n^2 |G(j 2 pi f)|^2 df) within 10 % (a low-frequency process, 4000 s)
    sensor = SelfMeasuredGround(
        height_noise_std_m=0.005, period_s=0.01, accel_noise_m_s2_rt_hz=1e-3, seed=2
    )
    t = np.arange(0.0, 4000.0, 0.01)
    x = 2.5 * t
    flat = iso8608_profile("A", 10010.0, 1, dx_m=0.5)
    _, x_k, z_k, e_k = sensor.readings(flat, t, x)
    assert np.std(z_k - flat.elevation_m(x_k)) == pytest.approx(0.005, rel=0.02)
    tau = 1.0 / (2 * math.pi * sensor.crossover_hz)

    def g2(f):
        s = 2j * math.pi * f
        return abs(tau**2 * (tau * s + 3) / (tau * s + 1) ** 3) ** 2

    theory = math.sqrt(integrate.quad(g2, 0.0, np.inf, limit=200)[0]) * 1e-3
    settled = e_k[5000:]
    assert np.std(settled) == pytest.approx(theory, rel=0.10)
    # the split: at the body's pitch mode (1.37 Hz) the low-pass passes under 4 % of the
    # preview's noise and the high-pass over 96 % of the self-measured ground
    low, high, _ = complementary_filters(sensor.crossover_hz, DT)
    w = 2 * math.pi * 1.37 * DT
    assert abs(signal.sosfreqz(low, [w])[1][0]) < 0.04
    assert abs(signal.sosfreqz(high, [w])[1][0]) > 0.96


def _worst_rms(design, extra=None, n=5):
    """Worst RMS error over ``n`` perturbations: the robustness study of `hhc compare`."""
    spec, src, o, *_ = _field(design, extra)
    result = robustness_study(spec, src, o, n=n, seed=0)
    assert result.unstable_share == 0.0
    return result.worst_rms_error_m


@pytest.mark.slow
def test_lookahead_worst_case_is_three_times_better_than_pi_on_field_iso_c():
    # over the 5 seeded perturbations `hhc compare --robust-runs 5` uses, the
    # look-ahead's worst RMS error is at most a third of PI's worst (observed 0.77 vs 2.85 cm)
    pi = _worst_rms("pi-eq30")
    ahead = _worst_rms("lookahead-sensor")
    assert ahead <= pi / 3.0
    # both new parts are needed: without the self-measured ground, or without the
    # commissioning test, the worst case is at least 10 % worse
    no_self = _worst_rms("lookahead-sensor", {"controller.preview.tire_ground": "preview"})
    no_ident = _worst_rms("lookahead-sensor", {"controller.preview.identify_delay": False})
    assert no_self > 1.1 * ahead and no_ident > 1.1 * ahead
