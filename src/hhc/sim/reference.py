"""An independent reference for the engine: scipy ``solve_ivp`` with the method of steps.

The loop of Section IV (Eq. 20 or Eqs. 17-19 plant, exact delay T of Eq. 23, optional
Eq. 22 valve, P/PI control sampled every ``period_s``) is a sampled-data system with a
pure delay. Because the delay is at least one controller period, the input the plant
sees on each sampling interval [t_k, t_k + period) is a command issued one delay earlier:
it is already known when the interval starts. The method of steps therefore integrates
the delay-free ODE interval by interval with that known, constant input, using an
adaptive Runge-Kutta solver (``solve_ivp``, tight tolerances), and computes the next
command from the state at the end of the interval.

Nothing here shares code with the engine's kernel: the ODE is built from the continuous
matrices (no matrix exponential), the delay is a list of past commands indexed by time,
and the controller is written again in plain Python. It covers what the cross-checks need:
P/PI with a position dead zone, clamping anti-windup, current and velocity limits, valve
dead band and valve dynamics; no sensor noise or filter. The benchmark reuses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["ReferenceLoop", "reference_response"]


@dataclass(frozen=True)
class ReferenceLoop:
    """Settings of the reference loop (same meaning as :mod:`hhc.sim.config`)."""

    kp: float
    ki: float = 0.0
    dead_zone_m: float = 0.0
    delay_s: float = 0.3
    period_s: float = 1e-3
    k_hydr: float = 0.032
    current_limit_a: float = math.inf
    dead_band_a: float = 0.0
    velocity_limit_m_s: float = math.inf
    valve_omega_rad_s: float | None = None
    valve_damping: float = 0.7


def reference_response(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    loop: ReferenceLoop,
    duration_s: float,
    reference_m: Callable[[float], float],
    ground_m: Callable[[float], float] | None = None,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-13,
) -> tuple[np.ndarray, np.ndarray]:
    """Header height above ground at t_k = k period_s, k = 0 .. duration / period.

    Parameters
    ----------
    a, b, c : numpy.ndarray
        Continuous plant dx/dt = A x + B u, h_abs = C x (u the cylinder velocity).
    loop : ReferenceLoop
    duration_s : float
    reference_m : callable
        h_ref(t), height above ground, m.
    ground_m : callable, optional
        Ground under the header tip z_h(t), m (0 if None). The height above ground is
        h_ref(0) + z_h(0) + h_abs - z_h(t) (the engine's default datum).

    Returns
    -------
    t_s, h_m : numpy.ndarray
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float).reshape(-1)
    c = np.asarray(c, dtype=float).reshape(-1)
    n = a.shape[0]
    ground = ground_m or (lambda t: 0.0)
    period = loop.period_s
    n_samples = int(round(duration_s / period))
    delay_samples = int(round(loop.delay_s / period))
    if abs(delay_samples * period - loop.delay_s) > 1e-12:
        raise ValueError("the reference needs the delay to be a whole number of controller periods")
    h0 = reference_m(0.0) + ground(0.0)

    if loop.valve_omega_rad_s is None:
        def rhs(t, z, u):
            return a @ z + b * u
        size = n
    else:
        w, zeta = loop.valve_omega_rad_s, loop.valve_damping

        def rhs(t, z, u):
            q, q_dot, x = z[0], z[1], z[2:]
            return np.concatenate(([q_dot, w * w * (u - q) - 2 * zeta * w * q_dot], a @ x + b * q))
        size = n + 2

    def height(z: np.ndarray, t: float) -> float:
        x = z if loop.valve_omega_rad_s is None else z[2:]
        return h0 + float(c @ x) - ground(t)

    z = np.zeros(size)
    commands: list[float] = []  # velocity command issued at t_k, after limits and dead band
    integral = 0.0
    t_out = np.arange(n_samples + 1) * period
    h_out = np.empty(n_samples + 1)
    for k in range(n_samples + 1):
        t = k * period
        h = height(z, t)
        h_out[k] = h
        err = reference_m(t) - h
        in_zone = abs(err) <= loop.dead_zone_m
        u = (0.0 if in_zone else loop.kp * err) + integral
        current = max(-loop.current_limit_a, min(loop.current_limit_a, u / loop.k_hydr))
        flow_current = 0.0 if abs(current) <= loop.dead_band_a else current - math.copysign(loop.dead_band_a, current)
        v = max(-loop.velocity_limit_m_s, min(loop.velocity_limit_m_s, loop.k_hydr * flow_current))
        commands.append(v)
        if loop.ki and not in_zone:
            saturated = abs(u / loop.k_hydr) > loop.current_limit_a or abs(loop.k_hydr * current) > loop.velocity_limit_m_s
            if not (saturated and err * u > 0):
                integral += loop.ki * err * period
        if k == n_samples:
            break
        u_delayed = commands[k - delay_samples] if k >= delay_samples else 0.0
        if u_delayed == 0.0 and not np.any(z):
            continue  # at rest with no input: the state stays zero
        sol = solve_ivp(rhs, (t, t + period), z, args=(u_delayed,), method="DOP853", rtol=rtol, atol=atol)
        z = sol.y[:, -1]
    return t_out, h_out
