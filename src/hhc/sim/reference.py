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

:func:`reference_response_nonlinear` closes the same loop around the nonlinear model of
Eqs. (1)-(16) (:func:`hhc.models.multibody.velocity_rhs_kernel`), from the static
equilibrium of the set point, with the ground under the tires driving the body.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from hhc.models import multibody as mb
from hhc.params.machine import MachineParams

__all__ = ["ReferenceLoop", "reference_response", "reference_response_nonlinear"]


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
    h0 = reference_m(0.0) + ground(0.0)
    nv = 0 if loop.valve_omega_rad_s is None else 2

    def plant_rhs(t, x, l_c_dot):
        return a @ x + b * l_c_dot

    def height(z: np.ndarray, t: float) -> float:
        return h0 + float(c @ z[nv:]) - ground(t)

    return _method_of_steps(
        plant_rhs,
        np.zeros(n),
        height,
        loop,
        duration_s,
        reference_m,
        rtol,
        atol,
        rest_is_fixed=True,
    )


def _method_of_steps(
    plant_rhs: Callable[[float, np.ndarray, float], np.ndarray],
    x0: np.ndarray,
    height: Callable[[np.ndarray, float], float],
    loop: ReferenceLoop,
    duration_s: float,
    reference_m: Callable[[float], float],
    rtol: float,
    atol: float,
    rest_is_fixed: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """The sampled loop around ``plant_rhs(t, x, l_c_dot)``, valve in front if the loop has one.

    ``height(z, t)`` is the height above ground from the full state z (valve states first).
    ``rest_is_fixed``: a zero state with zero input stays zero (true for the linear plant
    in deviations), so such intervals are skipped.
    """
    period = loop.period_s
    n_samples = int(round(duration_s / period))
    delay_samples = int(round(loop.delay_s / period))
    if abs(delay_samples * period - loop.delay_s) > 1e-12:
        raise ValueError("the reference needs the delay to be a whole number of controller periods")

    if loop.valve_omega_rad_s is None:

        def rhs(t, z, u):
            return plant_rhs(t, z, u)

        z = np.array(x0, dtype=float)
    else:
        w, zeta = loop.valve_omega_rad_s, loop.valve_damping

        def rhs(t, z, u):
            q, q_dot, x = z[0], z[1], z[2:]
            return np.concatenate(
                ([q_dot, w * w * (u - q) - 2 * zeta * w * q_dot], plant_rhs(t, x, q))
            )

        z = np.concatenate(([0.0, 0.0], x0))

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
        flow_current = (
            0.0
            if abs(current) <= loop.dead_band_a
            else current - math.copysign(loop.dead_band_a, current)
        )
        v = max(-loop.velocity_limit_m_s, min(loop.velocity_limit_m_s, loop.k_hydr * flow_current))
        commands.append(v)
        if loop.ki and not in_zone:
            saturated = (
                abs(u / loop.k_hydr) > loop.current_limit_a
                or abs(loop.k_hydr * current) > loop.velocity_limit_m_s
            )
            if not (saturated and err * u > 0):
                integral += loop.ki * err * period
        if k == n_samples:
            break
        u_delayed = commands[k - delay_samples] if k >= delay_samples else 0.0
        if rest_is_fixed and u_delayed == 0.0 and not np.any(z):
            continue  # at rest with no input: the state stays zero
        sol = solve_ivp(
            rhs, (t, t + period), z, args=(u_delayed,), method="DOP853", rtol=rtol, atol=atol
        )
        z = sol.y[:, -1]
    return t_out, h_out


def reference_response_nonlinear(
    params: MachineParams,
    loop: ReferenceLoop,
    duration_s: float,
    reference_m: Callable[[float], float],
    *,
    height_m: float | None = None,
    ground_m: Callable[[float], float] | None = None,
    tire_ground_m: tuple[np.ndarray, np.ndarray] | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray]:
    """Height above ground of the loop around the nonlinear model (Eqs. 1-16), t_k = k period_s.

    The plant is :func:`hhc.models.multibody.velocity_rhs_kernel` (the array kernel, not
    the scalar one the engine uses), started at the static equilibrium of ``height_m``;
    the height is the ``h`` output of :func:`~hhc.models.multibody.velocity_output_kernel`
    with z_h = ``ground_m(t)``.

    Parameters
    ----------
    tire_ground_m : (z_front, z_rear), optional
        Ground under the tires at t_k (m, arrays of duration / period + 1 samples), linear
        in time between samples (the engine's reading of sampled ground); the body starts
        shifted rigidly onto the ground at t = 0. None: level ground under the tires.
    """
    from hhc.analysis.equilibrium import equilibrium

    packed = mb.pack_params(params)
    ground = ground_m or (lambda t: 0.0)
    period = loop.period_s
    n = int(round(duration_s / period))
    zf_s, zr_s = (
        (np.zeros(n + 1), np.zeros(n + 1))
        if tire_ground_m is None
        else map(np.asarray, tire_ground_m)
    )
    if zf_s.shape != (n + 1,) or zr_s.shape != (n + 1,):
        raise ValueError(f"tire_ground_m: expected two arrays of {n + 1} samples")
    x0 = equilibrium(height_m, params).state
    wb = params.a_m + params.b_m
    x0[1] += (zf_s[0] - zr_s[0]) / wb
    x0[2] += (params.b_m * zf_s[0] + params.a_m * zr_s[0]) / wb
    nv = 0 if loop.valve_omega_rad_s is None else 2

    def tires(t: float) -> tuple[float, float, float, float]:
        k = min(n - 1, max(0, int(math.floor(t / period + 1e-9))))
        s = t - k * period
        dzf = (zf_s[k + 1] - zf_s[k]) / period
        dzr = (zr_s[k + 1] - zr_s[k]) / period
        return zf_s[k] + s * dzf, dzf, zr_s[k] + s * dzr, dzr

    def plant_rhs(t, x, l_c_dot):
        zf, dzf, zr, dzr = tires(t)
        return mb.velocity_rhs_kernel(x, np.array([l_c_dot, zf, dzf, zr, dzr, 0.0, 0.0]), packed)

    def height(z: np.ndarray, t: float) -> float:
        u = np.array([0.0, 0.0, 0.0, 0.0, 0.0, ground(t), 0.0])
        return float(mb.velocity_output_kernel(z[nv:], u, packed)[0])

    return _method_of_steps(plant_rhs, x0, height, loop, duration_s, reference_m, rtol, atol)
