"""Frozen settings of a closed-loop run: controller, actuator (Eqs. 21-23), sensor, stepping.

Each setting carries its SI unit in its name. Choices the paper leaves open (valve current
limits, cylinder velocity limit, dead band, sensor rate and noise) are documented defaults
that switch the feature off, so that the default loop is the paper's linear loop of
Section IV: controller -> exact delay T -> plant.

- :class:`ControllerConfig`: P with the position dead zone of Section III-A / Fig. 7, and
  PI / PID (Eqs. 30-31) with anti-windup. The output is the cylinder velocity command in
  m/s (the gains of Eqs. (30)-(31) act on P_com directly); the valve current is that
  command divided by k_hydr.
- :class:`ActuatorConfig`: Eq. (23) k_hydr and delay T, the Eq. (22) valve, limits.
- :class:`SensorConfig`: sample period, seeded Gaussian noise, first-order low-pass.
- :class:`StepConfig`: integration step, controller period, duration, divergence bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hhc.errors import InputError
from hhc.params.machine import MachineParams

__all__ = [
    "ControllerConfig",
    "ActuatorConfig",
    "SensorConfig",
    "StepConfig",
    "integer_ratio",
    "CONTROLLER_KINDS",
    "ANTI_WINDUP_KINDS",
]

CONTROLLER_KINDS = {"p": 0, "pi": 1, "pid": 2}
ANTI_WINDUP_KINDS = {"none": 0, "clamping": 1, "back-calculation": 2}


def _check(name: str, value: float, *, lo: float | None = None, lo_open: bool = False, allow_inf: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and not math.isnan(value)
    ok = ok and (allow_inf or math.isfinite(value))
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if not ok:
        rel = ">" if lo_open else ">="
        bound = f" {rel} {lo:g}" if lo is not None else ""
        raise InputError(f"{name} = {value!r}: expected a {'' if allow_inf else 'finite '}number{bound}")


def integer_ratio(name: str, period_s: float, dt_s: float) -> int:
    """``period_s / dt_s`` as an int >= 1, or :class:`InputError` if it is not an integer."""
    ratio = period_s / dt_s
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise InputError(
            f"{name} = {period_s!r} s: expected an integer multiple (>= 1) of the integration step dt_s = {dt_s!r} s"
        )
    return k


@dataclass(frozen=True)
class ControllerConfig:
    """Height controller; output = cylinder velocity command (m/s).

    Attributes
    ----------
    kind : {"p", "pi", "pid"}
    kp_m_s_per_m : float
        Proportional gain, (m/s) per m of height error (Eq. 30: 0.1482).
    ki_m_s_per_m_s : float
        Integral gain, (m/s) per (m s) (Eq. 30: 0.018, Eq. 31: 1.0).
    kd_m_s_per_m_per_s : float
        Derivative gain on the measurement, (m/s) per (m/s).
    derivative_filter_s : float
        Time constant of the derivative's first-order filter, s.
    dead_zone_m : float
        Half-width of the position dead zone: |error| <= dead_zone_m gives zero output
        (Section III-A: a dead zone of 10 % of the height range, i.e. 0.05 m for a 1 m
        range and a 0.1 m wide zone). Applies to every kind; for PI/PID the integrator
        holds inside the zone.
    anti_windup : {"clamping", "back-calculation", "none"}
        Clamping stops integrating while the actuator saturates in the direction of the
        error; back-calculation feeds (u_sat - u) / tracking_time_s into the integral.
    tracking_time_s : float
        Back-calculation tracking time constant, s.
    period_s : float or None
        Controller sample period, s; None means the integration step. Must be an integer
        multiple of the step.
    """

    kind: Literal["p", "pi", "pid"] = "pi"
    kp_m_s_per_m: float = 0.1482
    ki_m_s_per_m_s: float = 0.018
    kd_m_s_per_m_per_s: float = 0.0
    derivative_filter_s: float = 0.01
    dead_zone_m: float = 0.0
    anti_windup: Literal["clamping", "back-calculation", "none"] = "clamping"
    tracking_time_s: float = 1.0
    period_s: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise InputError(f"controller kind = {self.kind!r}: expected one of {sorted(CONTROLLER_KINDS)}")
        if self.anti_windup not in ANTI_WINDUP_KINDS:
            raise InputError(f"anti_windup = {self.anti_windup!r}: expected one of {sorted(ANTI_WINDUP_KINDS)}")
        _check("kp_m_s_per_m", self.kp_m_s_per_m)
        _check("ki_m_s_per_m_s", self.ki_m_s_per_m_s)
        _check("kd_m_s_per_m_per_s", self.kd_m_s_per_m_per_s)
        _check("derivative_filter_s", self.derivative_filter_s, lo=0.0)
        _check("dead_zone_m", self.dead_zone_m, lo=0.0)
        _check("tracking_time_s", self.tracking_time_s, lo=0.0, lo_open=True)
        if self.period_s is not None:
            _check("controller period_s", self.period_s, lo=0.0, lo_open=True)

    @classmethod
    def p(cls, kp_m_s_per_m: float, dead_zone_m: float = 0.0, period_s: float | None = None) -> ControllerConfig:
        """P control with a position dead zone (Section III-A, Fig. 7)."""
        return cls(kind="p", kp_m_s_per_m=kp_m_s_per_m, ki_m_s_per_m_s=0.0, dead_zone_m=dead_zone_m, period_s=period_s)

    @classmethod
    def pi(cls, kp_m_s_per_m: float, ki_m_s_per_m_s: float, **kwargs: object) -> ControllerConfig:
        """PI control (Eqs. 30-31)."""
        return cls(kind="pi", kp_m_s_per_m=kp_m_s_per_m, ki_m_s_per_m_s=ki_m_s_per_m_s, **kwargs)  # type: ignore[arg-type]

    def packed(self) -> np.ndarray:
        """Flat array for the kernel (order fixed by :mod:`hhc.sim.kernel`)."""
        return np.array(
            [
                CONTROLLER_KINDS[self.kind],
                self.kp_m_s_per_m,
                self.ki_m_s_per_m_s if self.kind != "p" else 0.0,
                self.kd_m_s_per_m_per_s if self.kind == "pid" else 0.0,
                self.derivative_filter_s,
                self.dead_zone_m,
                ANTI_WINDUP_KINDS[self.anti_windup],
                self.tracking_time_s,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class ActuatorConfig:
    """Valve and cylinder: Eq. (23) with the optional Eq. (22) valve and limits.

    The chain from controller command to cylinder velocity is: current = command / k_hydr,
    clipped to +-current_limit_a; valve dead band (|I| <= dead_band_a gives no flow, outside
    the flow starts from zero: k_hydr sign(I) (|I| - dead_band_a)); velocity clipped to
    +-velocity_limit_m_s; exact transport delay T; then the valve dynamics of Eq. (22) if
    ``valve`` (unit static gain). The memoryless nonlinearities commute with the pure delay;
    placing the velocity limit before the valve dynamics is a modelling choice (the pump's
    flow limit acts on the commanded flow) that keeps the delay-to-plant path linear, so it
    is integrated exactly.

    Attributes
    ----------
    k_hydr_m_s_A : float
        Eq. (23) gain, m/s per A (Table I: 0.032).
    delay_s : float
        Transport delay T, s (Section III-A: 0.3). Must be an integer multiple of dt_s.
    valve : bool
        Include the Eq. (22) valve dynamics.
    valve_bandwidth_hz, valve_damping : float
        Valve natural frequency (Hz) and damping ratio.
    current_limit_a : float
        Valve current limit, A (inf: none; chosen per scenario).
    velocity_limit_m_s : float
        Cylinder velocity limit, m/s (inf: none).
    dead_band_a : float
        Valve dead band half-width, A (0: none).
    """

    k_hydr_m_s_A: float = 0.032
    delay_s: float = 0.3
    valve: bool = False
    valve_bandwidth_hz: float = 10.0
    valve_damping: float = 0.7
    current_limit_a: float = math.inf
    velocity_limit_m_s: float = math.inf
    dead_band_a: float = 0.0

    def __post_init__(self) -> None:
        _check("k_hydr_m_s_A", self.k_hydr_m_s_A, lo=0.0, lo_open=True)
        _check("delay_s", self.delay_s, lo=0.0)
        _check("valve_bandwidth_hz", self.valve_bandwidth_hz, lo=0.0, lo_open=True)
        _check("valve_damping", self.valve_damping, lo=0.0, lo_open=True)
        _check("current_limit_a", self.current_limit_a, lo=0.0, lo_open=True, allow_inf=True)
        _check("velocity_limit_m_s", self.velocity_limit_m_s, lo=0.0, lo_open=True, allow_inf=True)
        _check("dead_band_a", self.dead_band_a, lo=0.0)

    @classmethod
    def from_machine(cls, params: MachineParams, **overrides: object) -> ActuatorConfig:
        """k_hydr, T, valve bandwidth and damping from a :class:`MachineParams`."""
        base = dict(
            k_hydr_m_s_A=params.k_hydr_m_s_A,
            delay_s=params.delay_s,
            valve_bandwidth_hz=params.valve_bandwidth_hz,
            valve_damping=params.valve_damping,
        )
        base.update(overrides)
        return cls(**base)  # type: ignore[arg-type]

    @property
    def valve_omega_rad_s(self) -> float:
        """Valve natural frequency, rad/s."""
        return 2.0 * math.pi * self.valve_bandwidth_hz

    def packed(self) -> np.ndarray:
        """Flat array for the kernel: k_hydr, current limit, dead band, velocity limit."""
        return np.array(
            [self.k_hydr_m_s_A, self.current_limit_a, self.dead_band_a, self.velocity_limit_m_s], dtype=np.float64
        )


@dataclass(frozen=True)
class SensorConfig:
    """Header height sensor: sample-and-hold, Gaussian noise, first-order low-pass.

    Attributes
    ----------
    period_s : float or None
        Sample period, s; None means the integration step. Integer multiple of dt_s.
    noise_std_m : float
        Standard deviation of white measurement noise, m (drawn from the run's seed).
    lowpass_cutoff_hz : float or None
        Cut-off of a first-order low-pass on the samples (exact discretization), Hz.
    """

    period_s: float | None = None
    noise_std_m: float = 0.0
    lowpass_cutoff_hz: float | None = None

    def __post_init__(self) -> None:
        if self.period_s is not None:
            _check("sensor period_s", self.period_s, lo=0.0, lo_open=True)
        _check("noise_std_m", self.noise_std_m, lo=0.0)
        if self.lowpass_cutoff_hz is not None:
            _check("lowpass_cutoff_hz", self.lowpass_cutoff_hz, lo=0.0, lo_open=True)

    def filter_coefficient(self, period_s: float) -> float:
        """a in y_k = a y_{k-1} + (1 - a) m_k; 0 without filter."""
        if self.lowpass_cutoff_hz is None:
            return 0.0
        return math.exp(-2.0 * math.pi * self.lowpass_cutoff_hz * period_s)


@dataclass(frozen=True)
class StepConfig:
    """Time stepping.

    Attributes
    ----------
    duration_s : float
        Simulated time, s.
    dt_s : float
        Integration step, s (1 ms by default).
    divergence_bound_m : float
        A run whose header height deviation leaves +-bound is stopped and reported diverged.
    plant_kind : int
        :data:`hhc.sim.plant.PLANT_LINEAR_ZOH` (exact, default) or ``PLANT_LINEAR_RK4``.
    """

    duration_s: float = 60.0
    dt_s: float = 1e-3
    divergence_bound_m: float = 10.0
    plant_kind: int = 0

    def __post_init__(self) -> None:
        _check("duration_s", self.duration_s, lo=0.0, lo_open=True)
        _check("dt_s", self.dt_s, lo=0.0, lo_open=True)
        _check("divergence_bound_m", self.divergence_bound_m, lo=0.0, lo_open=True)
        if self.duration_s / self.dt_s > 5e8:
            raise InputError(f"duration_s / dt_s = {self.duration_s / self.dt_s:.3g}: expected at most 5e8 steps")

    @property
    def n_steps(self) -> int:
        """Number of integration steps (the series have n_steps + 1 samples)."""
        return int(round(self.duration_s / self.dt_s))
