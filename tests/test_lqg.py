"""LQR/LQG: the LQR's simulated cost equals x0' P x0; the delayed LQG is stable."""

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hhc.controllers.lqg import lqg_delayed, lqr
from hhc.models import published_plant


def test_lqr_simulated_cost_matches_riccati():
    # LQR cost on the undelayed linear plant equals x0' P x0 within 1 %
    sys = control.ss(published_plant())
    n = sys.A.shape[0]
    q = np.asarray(sys.C).T @ np.asarray(sys.C) + 1e-3 * np.eye(n)
    r = np.array([[0.05]])
    design = lqr(sys, q, r)
    a_cl = np.asarray(sys.A) - np.asarray(sys.B) @ design.K
    rng = np.random.default_rng(7)
    for _ in range(3):
        x0 = rng.normal(size=n) * 0.05

        def rhs(t, z):
            x = z[:n]
            u = -design.K @ x
            return np.concatenate([a_cl @ x, [x @ q @ x + u @ r @ u]])

        sol = solve_ivp(
            rhs, (0.0, 400.0), np.concatenate([x0, [0.0]]), rtol=1e-10, atol=1e-14, method="LSODA"
        )
        assert sol.y[n, -1] == pytest.approx(design.cost(x0), rel=0.01)


def test_lqg_delayed_closed_loop_stable_and_better_than_eq30():
    p = published_plant()
    d = lqg_delayed(p, 0.3, 0.01)
    assert d.delay_steps == 30
    pd = control.c2d(control.ss(p), 0.01) * control.tf([1], [1] + [0] * 30, dt=0.01)
    loop = d.controller * pd
    assert np.abs(control.feedback(loop, 1).poles()).max() < 1.0
    f = np.logspace(-3, np.log10(45), 4000)
    s = 1 / (1 + loop(np.exp(2j * np.pi * f * 0.01)))
    assert np.abs(s).max() < 2.0  # Ms <= 2
    bw = f[np.argmax(np.abs(s) >= 1 / np.sqrt(2))]
    assert bw > 2 * 0.105  # over twice the -3 dB bandwidth of Eq. (30) with the delay


def test_lqg_rejects_fractional_delay():
    with pytest.raises(ValueError, match="delay_s"):
        lqg_delayed(published_plant(), 0.305, 0.01)
