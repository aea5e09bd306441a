"""Independent references for the engine: the continuous (or ECU-sampled) loop by scipy ``solve_ivp``.

The loop of Section IV (Eq. 20 or Eqs. 17-19 plant, or the nonlinear model of Eqs. 1-16;
exact delay T of Eq. 23; optional Eq. 22 valve; P/PI control) is a delay-differential
equation. It is solved here by the **method of steps** with an adaptive Runge-Kutta
solver (``solve_ivp``, DOP853, tight tolerances, dense output): on each segment the plant
input u(t - T) is read from the dense output of segments already solved, and a segment
never reaches further than T past its start. The integration is restarted

- at every corner of the reference and of the ground (``corners_s``) and at their delayed
  images t + T, t + 2T, t + 3T (where the delayed command kinks, and then its derivatives);
- at every crossing of the dead zone, the current and velocity limits, the valve dead
  band and the clamping anti-windup's switch, located as events of the solver, and at
  their delayed images;
- for a sampled controller (``period_s > 0``), at every sample t_j and at t_j + T, where
  the held command jumps.

So no solver step straddles a kink or jump, and the result is the continuous-time loop to
the solver's tolerance (rtol 1e-12 by default), not a fixed-step discretisation of it.

Nothing here shares code with the engine's kernel: the ODE is built from the continuous
matrices, the delay is a list of solved segments, and the controller is written again in
plain Python. No sensor noise or filter: the controller reads the exact height (at its
samples for ``period_s > 0``).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.integrate import solve_ivp

from hhc.models import multibody as mb
from hhc.params.machine import MachineParams

if TYPE_CHECKING:
    from hhc.sim.config import ActuatorConfig

__all__ = ["ReferenceLoop", "reference_response", "reference_response_nonlinear"]


@dataclass(frozen=True)
class ReferenceLoop:
    """Settings of the reference loop (same meaning as :mod:`hhc.sim.config`).

    ``period_s`` 0: a continuous controller (integrator dx_i/dt = ki e); > 0: sampled
    every ``period_s`` and held, the integral summed as the engine's ECU does
    (u_j = kp e_j + I_j, I_{j+1} = I_j + ki e_j period). Anti-windup: clamping (the
    integrator stops while the actuator saturates in the direction of the error) or none.
    """

    kp: float
    ki: float = 0.0
    dead_zone_m: float = 0.0
    delay_s: float = 0.3
    period_s: float = 0.0
    k_hydr: float = 0.032
    current_limit_a: float = math.inf
    dead_band_a: float = 0.0
    velocity_limit_m_s: float = math.inf
    valve_omega_rad_s: float | None = None
    valve_damping: float = 0.7
    anti_windup: str = "clamping"

    @classmethod
    def with_actuator(
        cls, actuator: ActuatorConfig, *, kp: float, ki: float = 0.0, **settings: Any
    ) -> ReferenceLoop:
        """The reference loop of the engine's ``actuator``: its delay and valve chain (the
        valve's dynamics only if ``actuator.valve``); ``settings`` sets the other fields."""
        return cls(
            kp=kp,
            ki=ki,
            delay_s=actuator.delay_s,
            k_hydr=actuator.k_hydr_m_s_A,
            current_limit_a=actuator.current_limit_a,
            velocity_limit_m_s=actuator.velocity_limit_m_s,
            dead_band_a=actuator.dead_band_a,
            valve_omega_rad_s=actuator.valve_omega_rad_s if actuator.valve else None,
            valve_damping=actuator.valve_damping,
            **settings,
        )


def _chain(loop: ReferenceLoop, u: float) -> tuple[float, bool]:
    """Velocity command after current limit, dead band and velocity limit; saturated?"""
    i_raw = u / loop.k_hydr
    current = max(-loop.current_limit_a, min(loop.current_limit_a, i_raw))
    flow = (
        0.0
        if abs(current) <= loop.dead_band_a
        else current - math.copysign(loop.dead_band_a, current)
    )
    v = max(-loop.velocity_limit_m_s, min(loop.velocity_limit_m_s, loop.k_hydr * flow))
    saturated = (
        abs(i_raw) > loop.current_limit_a or abs(loop.k_hydr * current) > loop.velocity_limit_m_s
    )
    return v, saturated


def reference_response(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    loop: ReferenceLoop,
    duration_s: float,
    reference_m: Callable[[float], float],
    ground_m: Callable[[float], float] | None = None,
    *,
    t_eval: np.ndarray | None = None,
    corners_s: Sequence[float] = (),
    rtol: float = 1e-12,
    atol: float = 1e-15,
) -> tuple[np.ndarray, np.ndarray]:
    """Header height above ground of the linear loop at ``t_eval``.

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
    t_eval : array, optional
        Output times, s (default: every 1 ms, or every ``period_s`` if larger).
    corners_s : sequence of float
        Times where h_ref or z_h have a corner or a jump (the solver restarts there).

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

    def plant_rhs(t: float, x: np.ndarray, l_c_dot: float) -> np.ndarray:
        return a @ x + b * l_c_dot

    def height(z: np.ndarray, t: float) -> float:
        return h0 + float(c @ z[nv : nv + n]) - ground(t)

    return _solve(
        plant_rhs, np.zeros(n), height, loop, duration_s, reference_m, t_eval, corners_s, rtol, atol
    )


class _History:
    """The command v(t) of the solved segments (0 before t = 0), from their dense output."""

    def __init__(self, command: Callable[[np.ndarray, float], float]) -> None:
        self.starts: list[float] = []
        self.sols: list = []
        self.command = command
        self.held: list[tuple[float, float]] = []  # sampled: (t_j, v_j)

    def add(self, t0: float, sol) -> None:
        self.starts.append(t0)
        self.sols.append(sol)

    def __call__(self, t: float) -> float:
        if t < 0.0:
            return 0.0
        if self.held:
            i = bisect.bisect_right(self.held_t, t + 1e-12) - 1
            return self.held[i][1] if i >= 0 else 0.0
        if not self.sols:
            return 0.0
        i = bisect.bisect_right(self.starts, t) - 1
        i = max(i, 0)
        return self.command(self.sols[i](t), t)

    @property
    def held_t(self) -> list[float]:
        return self._held_t

    def hold(self, t: float, v: float) -> None:
        self.held.append((t, v))
        self._held_t = [h[0] for h in self.held]


def _solve(
    plant_rhs: Callable[[float, np.ndarray, float], np.ndarray],
    x0: np.ndarray,
    height: Callable[[np.ndarray, float], float],
    loop: ReferenceLoop,
    duration_s: float,
    reference_m: Callable[[float], float],
    t_eval: np.ndarray | None,
    corners_s: Sequence[float],
    rtol: float,
    atol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The loop around ``plant_rhs(t, x, l_c_dot)``, valve in front if the loop has one.

    ``height(z, t)`` is the height above ground from the full state z = (valve states,
    plant states, integrator)."""
    T = float(loop.delay_s)
    period = float(loop.period_s)
    sampled = period > 0.0
    if t_eval is None:
        dt_out = max(1e-3, period)
        t_eval = np.arange(int(round(duration_s / dt_out)) + 1) * dt_out
    t_eval = np.asarray(t_eval, dtype=float)
    nx = len(x0)
    clamping = loop.anti_windup == "clamping"

    if loop.valve_omega_rad_s is None:
        z0 = np.concatenate([np.asarray(x0, dtype=float), [0.0]])
        nv = 0
    else:
        z0 = np.concatenate([[0.0, 0.0], np.asarray(x0, dtype=float), [0.0]])
        nv = 2
    w_v = 0.0 if loop.valve_omega_rad_s is None else loop.valve_omega_rad_s  # used when nv
    zeta_v = loop.valve_damping

    def controller(z: np.ndarray, t: float) -> tuple[float, float, bool, float, float]:
        """(v, e, in_zone, u, saturated) of the continuous controller."""
        e = reference_m(t) - height(z, t)
        in_zone = abs(e) <= loop.dead_zone_m
        u = (0.0 if in_zone else loop.kp * e) + z[-1]
        v, sat = _chain(loop, u)
        return v, e, in_zone, u, sat

    def command(z: np.ndarray, t: float) -> float:
        return controller(z, t)[0]

    hist = _History(command)

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        if sampled:
            u_p = hist(t - T) if T > 0 else hist.held[-1][1]
            dxi = 0.0
        else:
            v, e, in_zone, u, sat = controller(z, t)
            u_p = v if T == 0.0 else hist(t - T)
            if in_zone or loop.ki == 0.0:
                dxi = 0.0
            elif clamping and sat and e * u > 0.0:
                dxi = 0.0
            else:
                dxi = loop.ki * e
        if nv:
            q, qd = z[0], z[1]
            dv = [qd, w_v * w_v * (u_p - q) - 2.0 * zeta_v * w_v * qd]
            dx = plant_rhs(t, z[nv : nv + nx], q)
        else:
            dv = []
            dx = plant_rhs(t, z[:nx], u_p)
        return np.concatenate([dv, dx, [dxi]])

    # switching functions of the continuous controller: located as events
    events: list[Callable[[float, np.ndarray], float]] = []
    if not sampled:

        def _u(t: float, z: np.ndarray) -> tuple[float, float]:
            e = reference_m(t) - height(z, t)
            in_zone = abs(e) <= loop.dead_zone_m
            return e, (0.0 if in_zone else loop.kp * e) + z[-1]

        if loop.dead_zone_m > 0.0:
            events.append(lambda t, z: abs(_u(t, z)[0]) - loop.dead_zone_m)
        if math.isfinite(loop.current_limit_a):
            events.append(lambda t, z: abs(_u(t, z)[1] / loop.k_hydr) - loop.current_limit_a)
        if loop.dead_band_a > 0.0:
            events.append(
                lambda t, z: (
                    min(abs(_u(t, z)[1] / loop.k_hydr), loop.current_limit_a) - loop.dead_band_a
                )
            )
        if math.isfinite(loop.velocity_limit_m_s):

            def g_v(t: float, z: np.ndarray) -> float:
                u = _u(t, z)[1]
                cur = max(-loop.current_limit_a, min(loop.current_limit_a, u / loop.k_hydr))
                flow = (
                    0.0
                    if abs(cur) <= loop.dead_band_a
                    else cur - math.copysign(loop.dead_band_a, cur)
                )
                return abs(loop.k_hydr * flow) - loop.velocity_limit_m_s

            events.append(g_v)
        if (
            clamping
            and loop.ki != 0.0
            and (math.isfinite(loop.current_limit_a) or math.isfinite(loop.velocity_limit_m_s))
        ):
            events.append(lambda t, z: _u(t, z)[0])
    for ev in events:
        ev.terminal = True  # type: ignore[attr-defined]

    # breakpoints: corners and their delayed images; samples and their delayed images
    breaks: list[float] = []

    def add_break(t: float, generations: int) -> None:
        for j in range(generations + 1):
            tb = t + j * T
            if 0.0 < tb < duration_s:
                bisect.insort(breaks, tb)
            if T == 0.0:
                break

    for tc in corners_s:
        add_break(float(tc), 3)
    if sampled:
        n_samples = int(math.floor(duration_s / period * (1 + 1e-12))) + 1
        for j in range(n_samples):
            add_break(j * period, 1)

    # integrator of the sampled controller
    integral = 0.0
    j_next = 0
    t = 0.0
    z = z0.copy()
    seg_t0: list[float] = []
    seg_sol: list = []
    directions = [0.0] * len(events)
    muted: set[int] = set()
    while t < duration_s - 1e-12:
        if sampled and j_next * period <= t + 1e-12 and not muted:
            e = reference_m(t) - height(z, t)
            in_zone = abs(e) <= loop.dead_zone_m
            u = (0.0 if in_zone else loop.kp * e) + integral
            v, sat = _chain(loop, u)
            hist.hold(t, v)
            if loop.ki and not in_zone:
                if not (clamping and sat and e * u > 0.0):
                    integral += loop.ki * e * period
            j_next += 1
        i = bisect.bisect_right(breaks, t + 1e-12)
        t_end = breaks[i] if i < len(breaks) else duration_s
        if T > 0.0:
            t_end = min(t_end, t + T)
        live = [m for m in range(len(events)) if m not in muted]
        for m in live:
            events[m].direction = directions[m]  # type: ignore[attr-defined]
        sol = solve_ivp(
            rhs,
            (t, t_end),
            z,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            dense_output=True,
            events=[events[m] for m in live] or None,
        )
        if sol.status < 0:
            raise RuntimeError(f"reference solver failed at t = {t:.6g} s: {sol.message}")
        t_new = float(sol.t[-1])
        hit = [live[i] for i, te in enumerate(sol.t_events or []) if len(te)]
        if sol.status == 1 and t_new <= t + 1e-12 * max(1.0, t):
            # an event at the start (a switching function that starts at zero, or a
            # jump of the reference): solve this segment again without it
            if not hit or set(hit) <= muted:
                raise RuntimeError(f"reference solver stalled at an event at t = {t:.6g} s")
            muted |= set(hit)
            continue
        muted = set()
        seg_t0.append(t)
        seg_sol.append(sol.sol)
        if not sampled:
            hist.add(t, sol.sol)
        directions = [0.0] * len(events)
        if sol.status == 1:
            # an event: restart there, and at its delayed images; ignore the crossing back
            # through the same zero in the first instants of the next segment
            for m in hit:
                g_before = events[m](t_new, sol.sol(t_new - 1e-9 * max(1.0, t_new)))
                directions[m] = 1.0 if g_before > 0 else -1.0
            add_break(t_new, 3)
        t = t_new
        z = sol.y[:, -1]

    h = np.empty(t_eval.size)
    for k, tk in enumerate(t_eval):
        i = max(0, bisect.bisect_right(seg_t0, tk) - 1)
        h[k] = height(seg_sol[i](tk), tk)
    return t_eval, h


def reference_response_nonlinear(
    params: MachineParams,
    loop: ReferenceLoop,
    duration_s: float,
    reference_m: Callable[[float], float],
    *,
    height_m: float | None = None,
    ground_m: Callable[[float], float] | None = None,
    tire_ground_m: tuple[np.ndarray, np.ndarray] | None = None,
    tire_dt_s: float = 1e-3,
    t_eval: np.ndarray | None = None,
    corners_s: Sequence[float] = (),
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray]:
    """Height above ground of the loop around the nonlinear model (Eqs. 1-16) at ``t_eval``.

    The plant is :func:`hhc.models.multibody.velocity_rhs_kernel` (the array kernel, not
    the scalar one the engine uses), started at the static equilibrium of ``height_m``;
    the height is the ``h`` output of :func:`~hhc.models.multibody.velocity_output_kernel`
    with z_h = ``ground_m(t)``.

    Parameters
    ----------
    tire_ground_m : (z_front, z_rear), optional
        Ground under the tires at t_k = k ``tire_dt_s`` (m), linear in time between
        samples (the engine's reading of sampled ground); the body starts shifted rigidly
        onto the ground at t = 0. None: level ground under the tires.
    """
    from hhc.analysis.equilibrium import equilibrium

    packed = mb.pack_params(params)
    ground = ground_m or (lambda t: 0.0)
    x0 = equilibrium(height_m, params).state
    wb = params.a_m + params.b_m
    if tire_ground_m is not None:
        zf_s, zr_s = (np.asarray(v, dtype=float) for v in tire_ground_m)
        n_t = zf_s.size - 1
        x0[1] += (zf_s[0] - zr_s[0]) / wb
        x0[2] += (params.b_m * zf_s[0] + params.a_m * zr_s[0]) / wb

        def tires(t: float) -> tuple[float, float, float, float]:
            k = min(n_t - 1, max(0, int(math.floor(t / tire_dt_s + 1e-9))))
            s = t - k * tire_dt_s
            dzf = (zf_s[k + 1] - zf_s[k]) / tire_dt_s
            dzr = (zr_s[k + 1] - zr_s[k]) / tire_dt_s
            return zf_s[k] + s * dzf, dzf, zr_s[k] + s * dzr, dzr
    else:

        def tires(t: float) -> tuple[float, float, float, float]:
            return 0.0, 0.0, 0.0, 0.0

    u_buf = np.zeros(7)

    def plant_rhs(t: float, x: np.ndarray, l_c_dot: float) -> np.ndarray:
        zf, dzf, zr, dzr = tires(t)
        u_buf[:5] = (l_c_dot, zf, dzf, zr, dzr)
        return mb.velocity_rhs_kernel(x, u_buf, packed)

    nx = len(x0)
    nv = 0 if loop.valve_omega_rad_s is None else 2

    def height(z: np.ndarray, t: float) -> float:
        u = np.array([0.0, 0.0, 0.0, 0.0, 0.0, ground(t), 0.0])
        return float(mb.velocity_output_kernel(z[nv : nv + nx], u, packed)[0])

    return _solve(
        plant_rhs, x0, height, loop, duration_s, reference_m, t_eval, corners_s, rtol, atol
    )
