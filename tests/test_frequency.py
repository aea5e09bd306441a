"""Sensitivity, bandwidth, Ms and margins with the exact delay (Section IV, Figs. 11-12)."""

import control
import numpy as np
import pytest

from hhc.analysis.frequency import bandwidth_hz, peak_sensitivity, sensitivity_response
from hhc.analysis.margins import margins
from hhc.controllers import PI_EQ30, PI_EQ31, PID
from hhc.models import DelayedTF, published_plant
from tests.reference import paper_values as ref

P = published_plant()


def loop(controller, delay):
    return DelayedTF(controller.tf() * P, delay)


def test_pi_eq30_delay_bandwidth_is_017_hz():
    # Section IV-C: 0.17 Hz; |S| = 0 dB definition; issue tolerance 5 %
    assert bandwidth_hz(loop(PI_EQ30, 0.3)) == pytest.approx(
        ref.PI_EQ30_DELAY_BANDWIDTH_HZ, rel=0.05
    )


def test_pi_eq30_delay_other_quantities():
    lp = loop(PI_EQ30, 0.3)
    # tests/reference/README.md values, to their printed precision
    assert bandwidth_hz(lp, "S=-3dB") == pytest.approx(ref.PI_EQ30_BANDWIDTH_3DB_HZ, abs=0.001)
    ms, f = peak_sensitivity(lp)
    assert ms == pytest.approx(ref.PI_EQ30_MS, abs=0.005)
    assert f == pytest.approx(ref.PI_EQ30_MS_FREQ_HZ, abs=0.01)
    m = margins(lp)
    assert m.gain_margin == pytest.approx(ref.PI_EQ30_GAIN_MARGIN, abs=0.005)
    assert m.phase_margin_deg == pytest.approx(ref.PI_EQ30_PHASE_MARGIN_DEG, abs=0.05)
    assert m.gain_crossover_hz == pytest.approx(ref.PI_EQ30_CROSSOVER_HZ, abs=0.0005)


def test_p_control_no_delay():
    lp = loop(PID(0.284), 0.0)
    # tests/reference/README.md (Fig. 11): -3 dB at 0.29 Hz, 0 dB at 1.24 Hz, Ms 2.46
    assert bandwidth_hz(lp, "S=-3dB") == pytest.approx(ref.P_BANDWIDTH_3DB_HZ, abs=0.005)
    assert bandwidth_hz(lp) == pytest.approx(ref.P_BANDWIDTH_0DB_HZ, abs=0.005)
    assert peak_sensitivity(lp)[0] == pytest.approx(ref.P_MS, abs=0.005)


@pytest.mark.parametrize("controller", [PID(0.284), PI_EQ31, PI_EQ30, PID(0.05, 0.01)])
def test_margins_match_python_control_without_delay(controller):
    lp = loop(controller, 0.0)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(lp.rational)
    m = margins(lp)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert m.gain_crossover_hz == pytest.approx(wgc / (2 * np.pi), rel=1e-6)
    if np.isfinite(gm) and gm > 1:
        assert m.gain_margin == pytest.approx(gm, rel=1e-6)


def test_margins_with_delay_match_pade():
    lp = loop(PI_EQ30, 0.3)
    gm, pm, *_ = control.stability_margins(lp.pade(10))
    m = margins(lp)
    assert m.gain_margin == pytest.approx(gm, rel=1e-5)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-5)


def test_delay_margin_analytic():
    # L = k e^{-sT}/s: crossover at w = k, PM = pi/2 - kT, so the delay margin is pi/(2k) - T
    k, t = 2.0, 0.3
    m = margins(DelayedTF(control.tf([k], [1.0, 0.0]), t))
    assert m.delay_margin_s == pytest.approx(np.pi / (2 * k) - t, rel=1e-9)
    assert m.gain_margin == pytest.approx(np.pi / (2 * t) / k, rel=1e-6)


def test_sensitivity_response_identity():
    r = sensitivity_response(loop(PI_EQ30, 0.3))
    np.testing.assert_allclose(r.sensitivity + r.complementary, 1.0, atol=1e-12)
    df = r.to_dataframe()
    assert list(df.columns)[:2] == ["frequency_hz", "S_db"]
