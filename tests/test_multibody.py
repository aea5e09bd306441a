"""Eqs. (10)-(16): the nonlinear dynamics of hhc.models.multibody."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hhc.analysis.equilibrium import equilibrium
from hhc.models import multibody as mb
from hhc.params.machine import MachineParams

PARAMS = MachineParams()
PACKED = mb.pack_params(PARAMS)


def test_signal_names():
    assert mb.VELOCITY_STATES == ("l_c", "theta", "v", "p_theta", "p_v")
    assert len(mb.FORCE_STATES) == 6
    assert mb.OUTPUTS[0] == "h"
    assert {"F_Ax", "F_Az", "F_l", "F_f", "F_r"} <= set(mb.OUTPUTS)
    assert len(PACKED) == len(mb.PARAM_NAMES)


def test_wrappers_and_iosystem_agree_with_kernels():
    x = np.array([1.9, 0.01, -0.05, 300.0, -200.0])
    u = np.array([0.05, 0.01, 0.1, -0.02, 0.0, 0.03, 0.2])
    ref = mb.velocity_rhs_kernel(x, u, PACKED)
    assert np.array_equal(mb.velocity_rhs(0.0, x, u, PARAMS), ref)
    sys = mb.velocity_system(PARAMS)
    assert sys.nstates == 5 and sys.ninputs == 7 and sys.noutputs == len(mb.OUTPUTS)
    assert np.allclose(sys.dynamics(0.0, x, u), ref)
    assert np.allclose(sys.output(0.0, x, u), mb.velocity_output_kernel(x, u, PACKED))
    fsys = mb.force_system(PARAMS)
    assert fsys.nstates == 6 and fsys.input_labels[0] == "F_l"


def test_momentum_equations_match_newton_euler():
    """d(M qdot)/dt of the force model equals the momentum model's dp/dt (same motion).

    The velocity model's cylinder force output at a given cylinder acceleration, fed to the
    force model, must reproduce that acceleration and the passive accelerations.
    """
    x = np.array([1.85, -0.02, -0.07, 500.0, 120.0])
    u = np.array([0.08, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4])
    qd = mb.velocity_from_momenta_kernel(x, u[0], PACKED)
    y = dict(zip(mb.OUTPUTS, mb.velocity_output_kernel(x, u, PACKED), strict=False))
    xf = np.r_[x[:3], qd]
    uf = np.array([y["F_l"], 0, 0, 0, 0, 0])
    qdd = mb.force_rhs_kernel(xf, uf, PACKED)[3:]
    assert qdd[0] == pytest.approx(0.4, rel=1e-9)
    dt = 1e-6
    p_plus = mb.momenta_kernel(x[:3] + qd * dt, qd + qdd * dt, PACKED)
    p_minus = mb.momenta_kernel(x[:3] - qd * dt, qd - qdd * dt, PACKED)
    dp = (p_plus - p_minus) / (2 * dt)
    assert np.allclose(dp[1:], mb.velocity_rhs_kernel(x, u, PACKED)[3:], rtol=1e-6, atol=1e-3)
    assert np.allclose(mb.momenta_kernel(x[:3], qd, PACKED)[1:], x[3:], rtol=1e-12)
    # the force model reports the same forces and height
    yf = mb.force_output_kernel(xf, uf, PACKED)
    assert np.allclose(yf, list(y.values()), rtol=1e-8, atol=1e-6)


def test_energy_conserved_without_dampers():
    """No tire damping, cylinder locked: total mechanical energy constant over 10 s.

    Tolerance: 0.1 % of the energy above the static equilibrium (a far stricter measure
    than 0.1 % of the total, which contains the large gravitational potential).
    """
    packed = mb.pack_params(PARAMS, dampers=False)
    eq = equilibrium(None, PARAMS)
    x0 = eq.state + np.array([0.0, 0.01, 0.02, 0.0, 0.0])
    u = np.zeros(7)

    def energy(x):
        qd = mb.velocity_from_momenta_kernel(x, 0.0, packed)
        return mb.energy_kernel(x[:3], qd, packed)

    e_eq = energy(eq.state)
    e0 = energy(x0)
    assert e0 - e_eq > 100.0  # a real oscillation
    sol = solve_ivp(
        lambda t, x: mb.velocity_rhs_kernel(x, u, packed),
        (0, 10),
        x0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-10,
        dense_output=False,
        t_eval=np.linspace(0, 10, 501),
    )
    assert sol.success
    drift = max(abs(energy(x) - e0) for x in sol.y.T)
    assert drift < 1e-3 * (e0 - e_eq)
    # with the dampers the same motion loses energy
    damped = solve_ivp(
        lambda t, x: mb.velocity_rhs_kernel(x, u, PACKED),
        (0, 10),
        x0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-10,
    )
    assert energy(damped.y[:, -1]) - e_eq < 0.05 * (e0 - e_eq)


def test_energy_conserved_force_model_constant_force():
    """Force input, constant F_l (a conservative load with potential -F_l l_c), no dampers."""
    packed = mb.pack_params(PARAMS, dampers=False)
    eq = equilibrium(None, PARAMS)
    x0 = np.r_[eq.state[:3] + np.array([0.002, 0.005, 0.01]), 0.0, 0.0, 0.0]
    u = np.array([eq.F_l_N, 0, 0, 0, 0, 0])

    def energy(x):
        return mb.energy_kernel(x[:3], x[3:], packed) - eq.F_l_N * x[0]

    e0 = energy(x0)
    sol = solve_ivp(
        lambda t, x: mb.force_rhs_kernel(x, u, packed),
        (0, 3),
        x0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
        t_eval=np.linspace(0, 3, 301),
    )
    e_eq = energy(np.r_[eq.state[:3], 0, 0, 0])
    drift = max(abs(energy(x) - e0) for x in sol.y.T)
    assert drift < 1e-3 * (e0 - e_eq)


def test_ground_under_tip_only_shifts_height():
    eq = equilibrium(None, PARAMS)
    u = np.zeros(7)
    u[5] = 0.05
    y0 = mb.velocity_output_kernel(eq.state, np.zeros(7), PACKED)
    y1 = mb.velocity_output_kernel(eq.state, u, PACKED)
    assert y1[0] == pytest.approx(y0[0] - 0.05, abs=1e-12)
    assert np.allclose(
        mb.velocity_rhs_kernel(eq.state, u, PACKED),
        mb.velocity_rhs_kernel(eq.state, np.zeros(7), PACKED),
    )


def test_front_bump_lifts_body():
    """Eq. (15): raising the ground under the front tire by 1 cm pushes the front up."""
    eq = equilibrium(None, PARAMS)
    u = np.zeros(7)
    u[1] = 0.01
    dx = mb.velocity_rhs_kernel(eq.state, u, PACKED)
    assert dx[4] == pytest.approx(PARAMS.k_f_N_m * 0.01, rel=1e-9)  # dp_v/dt = k_f dz_f
    assert dx[3] == pytest.approx(PARAMS.k_f_N_m * 0.01 * PARAMS.a_m, rel=1e-9)
