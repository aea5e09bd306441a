"""Closed-loop stability with the exact delay: Nyquist count, Pade cross-check, exact roots."""

import control
import numpy as np
import pytest

from hhc.analysis.stability import exact_closed_loop_poles, nyquist_rhp_count, stability
from hhc.controllers import PI_EQ30, PI_EQ31, PID
from hhc.models import DelayedTF, published_plant
from tests.reference import paper_values as ref


@pytest.mark.parametrize("k", [0.5, 1.0, 1.5, 1.6, 2.0, 5.0])
def test_integrator_with_delay_analytic(k):
    # L = k e^{-sT}/s is stable iff k T < pi/2 (textbook result); T = 1 s
    loop = DelayedTF(control.tf([k], [1.0, 0.0]), 1.0)
    assert (nyquist_rhp_count(loop) == 0) == (k < np.pi / 2)


def test_unstable_open_loop_counted():
    # L = k/(s - 1): closed loop pole at 1 - k
    for k, expected in ((0.5, 1), (2.0, 0)):
        assert nyquist_rhp_count(DelayedTF(control.tf([k], [1.0, -1.0]))) == expected


@pytest.mark.parametrize("ki", [0.018, 0.1, 0.3, 0.5, 1.0, 2.0])
@pytest.mark.parametrize("delay", [0.0, 0.1, 0.3, 0.5])
def test_nyquist_agrees_with_pade_on_paper_plant(ki, delay):
    loop = DelayedTF(PID(0.1482, ki).tf() * published_plant(), delay)
    report = stability(loop, pade_order=10)
    assert report.agrees_with_pade
    # the rightmost exact root's sign agrees with the count
    assert (report.rightmost_pole.real < 0) == report.stable


def test_paper_cases():
    p = published_plant()
    assert stability(DelayedTF(PI_EQ30.tf() * p, 0.3)).stable  # case 3 of Fig. 15
    unstable = stability(DelayedTF(PI_EQ31.tf() * p, 0.3))
    assert not unstable.stable  # Section V: Eq. (30) is used "to ensure stability"
    # tests/reference/README.md: closed-loop pole at +0.53 with Pade(8); exact root within 0.01
    assert unstable.rightmost_pole.real == pytest.approx(ref.PI_EQ31_DELAY_RIGHTMOST_RE, abs=0.01)
    assert stability(DelayedTF(PI_EQ31.tf() * p, 0.0)).stable


def test_exact_roots_solve_quasi_polynomial():
    loop = DelayedTF(PI_EQ31.tf() * published_plant(), 0.3)
    num = np.asarray(loop.rational.num[0][0], dtype=float)
    den = np.asarray(loop.rational.den[0][0], dtype=float)
    for s in exact_closed_loop_poles(loop)[:6]:
        f = np.polyval(den, s) + np.polyval(num, s) * np.exp(-0.3 * s)
        assert abs(f) < 1e-8 * (abs(np.polyval(den, s)) + 1.0)


def test_delay_requires_strictly_proper():
    with pytest.raises(ValueError):
        nyquist_rhp_count(DelayedTF(control.tf([2.0, 1.0], [1.0, 1.0]), 0.1))
