"""DelayedTF: exact delay in frequency responses, composition and Pade."""

import control
import numpy as np
import pytest

from hhc.models import DelayedTF, actuator, velocity_command_path
from hhc.params import MachineParams


def test_exact_delay_phase():
    g = DelayedTF(control.tf([1.0], [1.0, 1.0]), 0.3)
    w = np.array([0.1, 1.0, 10.0, 100.0])
    resp = g.freqresp(w)
    plain = 1.0 / (1j * w + 1.0)
    np.testing.assert_allclose(np.abs(resp), np.abs(plain), rtol=1e-12)
    np.testing.assert_allclose(np.angle(resp / plain), np.angle(np.exp(-1j * w * 0.3)), atol=1e-12)


def test_series_adds_delays_and_pade_converges():
    a = DelayedTF(control.tf([2.0], [1.0, 1.0]), 0.1)
    b = DelayedTF(control.tf([1.0], [1.0, 0.0]), 0.2)
    ab = a * b
    assert ab.delay_s == pytest.approx(0.3)
    w = np.linspace(0.1, 5.0, 50)
    exact = ab.freqresp(w)
    err = np.abs(np.array([ab.pade(n)(1j * w) for n in (2, 6)]) - exact).max(axis=1)
    assert err[1] < err[0] and err[1] < 1e-6


def test_actuators():
    p = MachineParams()
    eq23 = actuator(p, "delay")
    assert eq23.delay_s == 0.3
    assert abs(eq23.freqresp(np.array([1.0]))[0]) == pytest.approx(0.032)
    valve = actuator(p, "valve")
    # Eq. (22): unit static gain, -90 deg at omega_v
    assert abs(valve.rational(0j)) == pytest.approx(0.032)
    w_v = 2 * np.pi * p.valve_bandwidth_hz
    assert np.angle(valve.rational(1j * w_v)) == pytest.approx(-np.pi / 2)
    cmd = velocity_command_path(p)
    assert abs(cmd.freqresp(np.array([3.0]))[0]) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        actuator(p, "magic")
    with pytest.raises(ValueError):
        DelayedTF(control.tf([1.0], [1.0, 1.0]), -0.1)


def test_actuators_compose_with_both_plants():
    from hhc.analysis.limits import plant_tf

    p = MachineParams()
    for kind in ("delay", "valve"):
        for plant in ("published", "linearized"):
            g = actuator(p, kind) * plant_tf(plant, p)
            assert g.delay_s == p.delay_s
            w = np.array([0.5, 5.0])
            expected = actuator(p, kind).freqresp(w) * plant_tf(plant, p)(1j * w)
            np.testing.assert_allclose(g.freqresp(w), expected, rtol=1e-10)
