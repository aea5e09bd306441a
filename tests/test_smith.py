"""Smith predictor: with a perfect model the loop is the delay-free loop, delayed."""

import control
import numpy as np
import pytest

from hhc.controllers import PID
from hhc.controllers.smith import smith_predictor, tune_smith
from hhc.models import published_plant

TS = 0.01


def discrete_loop(sp, plant, n):
    pd = control.c2d(control.ss(plant), TS) * control.tf([1], [1] + [0] * n, dt=TS)
    return sp * pd


def test_perfect_model_gives_delayed_delay_free_response():
    p = published_plant()
    c = PID(0.2, 0.2)
    sp = smith_predictor(p, c, 0.3, TS)
    t_sp = control.feedback(discrete_loop(sp, p, 30), 1)
    t0 = control.feedback(
        control.c2d(c.tf(), TS, method="tustin") * control.c2d(control.ss(p), TS), 1
    )
    f = np.array([0.05, 0.2, 0.5, 1.0, 2.0])
    z = np.exp(2j * np.pi * f * TS)
    # T_smith(z) = T0(z) z^-30 exactly (same discretization), to numerical precision
    np.testing.assert_allclose(t_sp(z), t0(z) * z**-30, rtol=1e-6, atol=1e-9)


def test_tuned_smith_meets_ms():
    p = published_plant()
    c = tune_smith(p, 0.3, ms_max=2.0, grid=20)
    loop = discrete_loop(smith_predictor(p, c, 0.3, TS), p, 30)
    f = np.logspace(-3, np.log10(45), 3000)
    s = 1 / (1 + loop(np.exp(2j * np.pi * f * TS)))
    assert np.abs(s).max() <= 2.0 * 1.02  # grid design vs sampled loop: 2 % slack at most
    poles = control.feedback(loop, 1).poles()
    # the model's integrator stays as a hidden marginal mode (|z| = 1); all others inside
    assert np.sort(np.abs(poles))[-2] < 1.0


def test_fractional_delay_refused():
    with pytest.raises(ValueError, match="delay_s"):
        smith_predictor(published_plant(), PID(0.1, 0.1), 0.305, TS)
