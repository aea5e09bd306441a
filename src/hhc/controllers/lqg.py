"""LQR and LQG header height control on the delayed plant (the paper's ref. [3]).

- :func:`lqr` is continuous-time state feedback u = -K x for a python-control state
  space, with the Riccati solution P so that the optimal cost from x0 is x0' P x0.
- :func:`lqg_delayed` designs a sampled LQG for the plant with its transport delay made
  exact by augmentation: at controller period Ts the delay T = N Ts becomes a shift
  register of the last N commands. The terrain under the header (the disturbance the
  loop must follow) is modelled as an integrated random walk on the output, slightly
  discounted so the design problem is well posed. A Kalman filter estimates plant,
  disturbance and the commands still in the pipe; the controller is returned as a
  discrete python-control ``StateSpace`` from the height error e = h_ref - h_measured (m)
  to the cylinder velocity command (m/s): the same convention as the PI of Eq. (30), so
  L = C P in both cases.
- Anti-windup: the Kalman filter is driven by the command the cylinder really got (after
  the current and velocity limits) through the observer's input column B
  (:attr:`LQGDesign.B`, the engine's ``lti_anti_windup`` gain), so a binding limit does
  not corrupt the estimate of the plant and of the commands still in the pipe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy.linalg import expm

__all__ = ["LQRDesign", "lqr", "lqg_delayed", "LQGDesign"]


@dataclass(frozen=True)
class LQRDesign:
    """u = -K x; cost J = int x'Qx + u'Ru dt; optimal J(x0) = x0' P x0."""

    K: np.ndarray
    P: np.ndarray
    closed_loop_poles: np.ndarray

    def cost(self, x0: np.ndarray) -> float:
        x0 = np.asarray(x0, dtype=float)
        return float(x0 @ self.P @ x0)


def lqr(sys: control.StateSpace, Q: np.ndarray, R: np.ndarray | float) -> LQRDesign:
    """Continuous LQR by python-control's ``lqr`` (the Riccati equation via scipy)."""
    r = np.atleast_2d(R)
    k, p, e = control.lqr(sys.A, sys.B, Q, r)
    return LQRDesign(np.asarray(k), np.asarray(p), np.asarray(e))


@dataclass(frozen=True)
class LQGDesign:
    """A sampled LQG controller for the delayed plant, and the pieces it was built from."""

    controller: control.StateSpace
    period_s: float
    delay_steps: int
    K: np.ndarray
    L: np.ndarray
    #: The observer's input column B (na,): through it the applied (saturated) command,
    #: not the controller's own, drives the estimate of the plant and of the commands in
    #: the delay pipe (anti-windup: x+ = ... + B (u_applied - u)).
    B: np.ndarray | None = None


def _zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * dt
    big[:n, n:] = b * dt
    e = expm(big)
    return e[:n, :n], e[:n, n:]


def lqg_delayed(
    plant: control.StateSpace | control.TransferFunction,
    delay_s: float,
    period_s: float = 0.01,
    error_weight: float = 1.0,
    effort_weight: float = 0.05,
    terrain_rate_noise: float = 0.05,
    measurement_noise_m: float = 0.005,
    disturbance_time_constant_s: float = 50.0,
) -> LQGDesign:
    """Design the LQG of the module docstring.

    Parameters
    ----------
    plant : SISO system from cylinder velocity (m/s) to header height (m).
    delay_s : transport delay T, s; rounded to a whole number of periods (must be exact
        to 1e-9 s).
    period_s : controller period Ts, s.
    error_weight, effort_weight : LQ weights on the height error (1/m^2) and the velocity
        command (s^2/m^2).
    terrain_rate_noise : intensity of the white noise driving the terrain slope state,
        m/s^2 per sqrt(Hz): larger trusts the measurement more.
    measurement_noise_m : standard deviation of the height sensor noise, m.
    disturbance_time_constant_s : discount on the terrain model's two integrators.
    """
    n_delay = round(delay_s / period_s)
    if abs(n_delay * period_s - delay_s) > 1e-9:
        raise ValueError(
            f"delay_s = {delay_s!r}: expected a whole multiple of period_s = {period_s!r}"
        )
    ss = control.ss(plant)
    a, b, c = np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C)
    n = a.shape[0]
    lam = 1.0 / disturbance_time_constant_s
    # terrain w with slope: w' = s_w - lam w ; s_w' = -lam s_w + noise
    ad_w = np.array([[-lam, 1.0], [0.0, -lam]])
    a_c = np.block([[a, np.zeros((n, 2))], [np.zeros((2, n)), ad_w]])
    b_c = np.vstack([b, np.zeros((2, 1))])
    ad, bd = _zoh(a_c, b_c, period_s)
    # process noise of the terrain slope, discretised to first order
    qw = np.zeros((n + 2, n + 2))
    qw[n + 1, n + 1] = terrain_rate_noise**2 * period_s
    qw += 1e-10 * np.eye(n + 2)  # keeps the plant modes observable-detectable numerically
    # augment with the command pipeline: d[k+1] = [u[k], d_0..d_{N-2}], plant sees d_{N-1}
    na = n + 2 + n_delay
    A = np.zeros((na, na))
    B = np.zeros((na, 1))
    A[: n + 2, : n + 2] = ad
    if n_delay:
        A[: n + 2, na - 1 : na] = bd
        B[n + 2, 0] = 1.0
        for i in range(1, n_delay):
            A[n + 2 + i, n + 2 + i - 1] = 1.0
    else:
        B[: n + 2] = bd
    # measured error e = C x - w
    C = np.zeros((1, na))
    C[0, :n] = c[0]
    C[0, n] = -1.0
    Q = error_weight * (C.T @ C) + 1e-9 * np.eye(na)
    R = np.array([[effort_weight]])
    K, _, _ = control.dlqr(A, B, Q, R)
    W = np.zeros((na, na))
    W[: n + 2, : n + 2] = qw
    W[n + 2 :, n + 2 :] = 1e-10 * np.eye(n_delay)
    V = np.array([[measurement_noise_m**2]])
    # predictor-form Kalman gain: x+ = A x + B u + Lp (y - C x)
    Lp, _, _ = control.dlqe(A, np.eye(na), C, W, V)
    Lp = A @ np.asarray(Lp)
    K = np.asarray(K)
    # controller: xh+ = (A - B K - Lp C) xh + Lp y ; u = -K xh, with y = C x - w the measured
    # height minus its target; the input is e = -y (h_ref - h_measured)
    ctrl = control.ss(
        A - B @ K - Lp @ C,
        -Lp,
        -K,
        np.zeros((1, 1)),
        dt=period_s,
        inputs="e",
        outputs="l_c_dot_cmd",
        name="lqg",
    )
    if not np.all(np.abs(np.linalg.eigvals(A - B @ K)) < 1.0) or not math.isfinite(
        float(np.abs(Lp).max())
    ):
        raise RuntimeError("LQG design failed: closed loop not stable")
    return LQGDesign(ctrl, period_s, n_delay, K, Lp, B[:, 0].copy())
