"""The Bode sensitivity integral: numeric integral against the theorem (waterbed)."""

import control
import numpy as np
import pytest

from hhc.analysis.bode_integral import bode_sensitivity_integral
from hhc.controllers import PI_EQ30, PI_EQ31, PID
from hhc.models import DelayedTF, published_plant


@pytest.mark.parametrize(
    "controller, delay",
    [(PID(0.284), 0.0), (PI_EQ31, 0.0), (PI_EQ30, 0.3), (PID(0.284), 0.3)],
)
def test_integral_matches_theory(controller, delay):
    b = bode_sensitivity_integral(DelayedTF(controller.tf() * published_plant(), delay))
    # open loop stable: integral = -(pi/2) lim sL(s) without delay, 0 with delay; 1e-5 abs
    assert b.value == pytest.approx(b.theory, abs=1e-5)
    assert b.reduction_area > 0 and b.amplification_area > 0


def test_delay_balances_areas():
    # with a delay the theorem gives 0: reduction and amplification areas are equal
    b = bode_sensitivity_integral(DelayedTF(PI_EQ30.tf() * published_plant(), 0.3))
    assert b.theory == 0.0
    assert b.reduction_area == pytest.approx(b.amplification_area, rel=1e-3)


def test_unstable_open_loop_pole_raises_the_integral():
    # L = 8 / ((s - 1)(s + 5)): closed loop stable for gains > 5; relative degree 2: integral = pi * 1
    lp = DelayedTF(control.tf([8.0], np.polymul([1, -1], [1, 5])), 0.0)
    b = bode_sensitivity_integral(lp)
    assert b.theory == pytest.approx(np.pi)
    assert b.value == pytest.approx(np.pi, abs=1e-3)
