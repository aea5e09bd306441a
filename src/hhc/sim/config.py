"""Frozen settings of a closed-loop run: controller, actuator (Eqs. 21-23), sensor, stepping.

Each setting carries its SI unit in its name. Choices the paper leaves open (valve current
limits, cylinder velocity limit, dead band, sensor rate and noise) are documented defaults
that switch the feature off, so that the default loop is the paper's linear loop of
Section IV: controller -> exact delay T -> plant.

- :class:`ControllerConfig`: P with the position dead zone of Section III-A / Fig. 7,
  PI / PID (Eqs. 30-31) with anti-windup, and any discrete LTI controller (LQG, Smith
  predictor, skyhook: kind "lti", from matrices or a python-control ``StateSpace``). The
  output is the cylinder velocity command in m/s (the gains of Eqs. (30)-(31) act on
  P_com directly); the valve current is that command divided by k_hydr.
- :class:`ActuatorConfig`: Eq. (23) k_hydr and delay T, the Eq. (22) valve, limits.
- :class:`SensorConfig`: sample period, seeded Gaussian noise, first-order low-pass; noise
  of the header's absolute vertical velocity (IMU) read by two-input LTI controllers.
- :class:`StepConfig`: integration step, duration, divergence bound.
- :class:`AutoStep`: the same with the step chosen from a tolerance on the error in h
  (:mod:`hhc.sim.step_size`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from hhc.errors import InputError, check_number
from hhc.params.machine import MachineParams

__all__ = [
    "ControllerConfig",
    "ActuatorConfig",
    "SensorConfig",
    "StepConfig",
    "AutoStep",
    "DEFAULT_TOL_M",
    "TOL_RANGE_M",
    "check_tol",
    "integer_ratio",
    "CONTROLLER_KINDS",
    "ANTI_WINDUP_KINDS",
]

CONTROLLER_KINDS = {"p": 0, "pi": 1, "pid": 2, "lti": 3}
ANTI_WINDUP_KINDS = {"none": 0, "clamping": 1, "back-calculation": 2}

#: Default tolerance of ``dt_s = "auto"``: max error in h against the continuous loop, m.
DEFAULT_TOL_M = 1e-4
#: Accepted tolerances, m: from the continuous reference's own accuracy to 1 m.
TOL_RANGE_M = (1e-10, 1.0)


def check_tol(tol_m: object, name: str = "tol_m") -> float:
    """``tol_m`` as a float in :data:`TOL_RANGE_M`, or a one-line :class:`InputError`."""
    lo, hi = TOL_RANGE_M
    ok = (
        isinstance(tol_m, (int, float))
        and not isinstance(tol_m, bool)
        and math.isfinite(tol_m)
        and lo <= tol_m <= hi
    )
    if not ok:
        raise InputError(
            f"{name} = {tol_m!r}: expected a finite number from {lo:g} to {hi:g} m (the max "
            "error in h that dt_s = 'auto' may leave)"
        )
    return float(tol_m)  # type: ignore[arg-type]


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

    Kind "lti" is a discrete state space sampled every ``period_s``::

        x_c[k+1] = A x_c[k] + B y_c[k],    u[k] = C x_c[k] + D y_c[k],

    with ``y_c = [e]`` (one input) or ``y_c = [e, w_abs]`` (two inputs), e = h_ref -
    h_measured (m) and w_abs the measured absolute vertical velocity of the header tip
    (m/s, an IMU on the header; see :class:`SensorConfig`). x_c starts at zero. Build it
    with :meth:`lti` or :meth:`from_statespace`. It has no dead zone; without
    ``lti_anti_windup`` its state evolves linearly whatever the actuator does.

    Attributes
    ----------
    kind : {"p", "pi", "pid", "lti"}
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
        Controller timing, s. None or 0 (kinds p, pi, pid): a continuous controller, its
        integrator and derivative filter integrated with the plant (the default: the
        continuous loop the paper analyses). > 0: sampled every ``period_s`` and held,
        as on an ECU (typically 0.01-0.02 s); need not be a multiple of the step.
        Required for kind "lti" (the period of its matrices).
    lti_a, lti_b, lti_c, lti_d : tuple of tuple of float
        Kind "lti" only: the discrete matrices A (n, n), B (n, m), C (1, n), D (1, m),
        m = 1 or 2 inputs, n >= 0 states; units: u in m/s, e in m, w_abs in m/s.
        Empty for the other kinds. Stored as tuples so the settings stay hashable.
    name : str
        A label (kind "lti": e.g. "lqg", "smith"); empty: the kind.
    lti_anti_windup : tuple of float
        Kind "lti" only: the gain L (n) through which the applied command (after the
        current and velocity limits; the dead band is left out, as it would hold an
        integrator inside the band) corrects the state at each
        sample, x+ = A x + B y + L (u_applied - u): the input column of the controller's
        own command in its observer or predictor, plus any back-calculation of its
        integrator. Empty: none (the state evolves linearly whatever the actuator does).

    The gains, derivative filter, anti-windup and tracking time are ignored by kind "lti".

    Examples
    --------
    >>> from hhc.sim import ControllerConfig
    >>> c = ControllerConfig()  # the PI of Eq. (30)
    >>> c.kind, c.kp_m_s_per_m, c.ki_m_s_per_m_s
    ('pi', 0.1482, 0.018)
    """

    kind: Literal["p", "pi", "pid", "lti"] = "pi"
    kp_m_s_per_m: float = 0.1482
    ki_m_s_per_m_s: float = 0.018
    kd_m_s_per_m_per_s: float = 0.0
    derivative_filter_s: float = 0.01
    dead_zone_m: float = 0.0
    anti_windup: Literal["clamping", "back-calculation", "none"] = "clamping"
    tracking_time_s: float = 1.0
    period_s: float | None = None
    lti_a: tuple[tuple[float, ...], ...] = ()
    lti_b: tuple[tuple[float, ...], ...] = ()
    lti_c: tuple[tuple[float, ...], ...] = ()
    lti_d: tuple[tuple[float, ...], ...] = ()
    name: str = ""
    lti_anti_windup: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise InputError(
                f"controller kind = {self.kind!r}: expected one of {sorted(CONTROLLER_KINDS)}"
            )
        if self.anti_windup not in ANTI_WINDUP_KINDS:
            raise InputError(
                f"anti_windup = {self.anti_windup!r}: expected one of {sorted(ANTI_WINDUP_KINDS)}"
            )
        check_number("kp_m_s_per_m", self.kp_m_s_per_m)
        check_number("ki_m_s_per_m_s", self.ki_m_s_per_m_s)
        check_number("kd_m_s_per_m_per_s", self.kd_m_s_per_m_per_s)
        check_number("derivative_filter_s", self.derivative_filter_s, low=0.0)
        check_number("dead_zone_m", self.dead_zone_m, low=0.0)
        check_number("tracking_time_s", self.tracking_time_s, low=0.0, strict=True)
        if self.period_s is not None:
            check_number("controller period_s", self.period_s, low=0.0)
        if self.kind == "lti":
            self._check_lti()
        elif self.lti_a or self.lti_b or self.lti_c or self.lti_d:
            raise InputError(
                f"controller kind = {self.kind!r} with lti_a/lti_b/lti_c/lti_d: expected kind 'lti'"
            )

    def _check_lti(self) -> None:
        label = f"lti controller {self.name!r}" if self.name else "lti controller"
        if self.dead_zone_m > 0.0:
            raise InputError(
                f"{label}: dead_zone_m = {self.dead_zone_m!r}; expected 0 (no dead zone with kind 'lti')"
            )
        if self.period_s is None or self.period_s <= 0.0:
            raise InputError(
                f"{label}: period_s = {self.period_s!r}; expected the sample period of its discrete "
                "matrices, s (> 0)"
            )
        mats = {}
        for key in ("a", "b", "c", "d"):
            raw = getattr(self, f"lti_{key}")
            try:
                m = np.array(raw, dtype=float)
            except (TypeError, ValueError):
                raise InputError(
                    f"{label}: matrix {key.upper()} = {raw!r}; expected a 2-D array of numbers"
                ) from None
            if m.ndim == 1 and m.size == 0:
                m = m.reshape(0, 0)  # no rows: A and B of a controller without states
            if m.ndim != 2:
                raise InputError(f"{label}: matrix {key.upper()} has shape {m.shape}; expected 2-D")
            if not np.all(np.isfinite(m)):
                raise InputError(
                    f"{label}: matrix {key.upper()} has non-finite entries; expected finite"
                )
            mats[key] = m
        d = mats["d"]
        if d.shape not in ((1, 1), (1, 2)):
            raise InputError(
                f"{label}: D has shape {d.shape}; expected (1, 1) (input e) or (1, 2) (inputs e, w_abs)"
            )
        n, m_in = mats["a"].shape[0], d.shape[1]
        for key, shape in (("a", (n, n)), ("b", (n, m_in)), ("c", (1, n))):
            got = mats[key].shape
            if got != shape and not (n == 0 and key == "b" and got == (0, 0)):
                raise InputError(
                    f"{label}: {key.upper()} has shape {got}; expected {shape} (A n x n, B n x m, C 1 x n, D 1 x m)"
                )

    def anti_windup_gain(self) -> np.ndarray:
        """Kind "lti": the anti-windup gain L as an array (n,), or an empty array."""
        if self.kind != "lti" or not self.lti_anti_windup:
            return np.zeros(0)
        gain = np.array(self.lti_anti_windup, dtype=float)
        if gain.shape != (self.n_states,) or not np.all(np.isfinite(gain)):
            raise InputError(
                f"lti controller {self.name!r}: lti_anti_windup has {gain.size} entries (or "
                f"non-finite ones); expected {self.n_states} finite numbers"
            )
        return gain

    @property
    def lti_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Kind "lti": (A, B, C, D) as float arrays of shapes (n, n), (n, m), (1, n), (1, m)."""
        if self.kind != "lti":
            raise InputError(f"controller kind = {self.kind!r}: only kind 'lti' has matrices")
        m = len(self.lti_d[0])
        n = len(self.lti_a)
        a = np.array(self.lti_a, dtype=float).reshape(n, n)
        b = np.array(self.lti_b, dtype=float).reshape(n, m)
        c = np.array(self.lti_c, dtype=float).reshape(1, n)
        d = np.array(self.lti_d, dtype=float).reshape(1, m)
        return a, b, c, d

    @property
    def n_inputs(self) -> int:
        """Controller inputs: 1 (e), or 2 (e, w_abs) for a two-input kind "lti"."""
        return len(self.lti_d[0]) if self.kind == "lti" else 1

    @property
    def n_states(self) -> int:
        """Kind "lti": number of controller states n (0 for the other kinds)."""
        return len(self.lti_a) if self.kind == "lti" else 0

    @classmethod
    def lti(
        cls,
        a: object,
        b: object,
        c: object,
        d: object,
        period_s: float,
        name: str = "lti",
    ) -> ControllerConfig:
        """A discrete LTI controller (kind "lti", see the class docstring).

        Parameters
        ----------
        a, b, c, d : array_like
            Discrete matrices, shapes (n, n), (n, m), (1, n), (1, m); m = 1 input (e, m)
            or 2 (e in m, w_abs in m/s); output the velocity command, m/s. A 1-D ``b``
            is a column, a 1-D ``c`` or ``d`` a row.
        period_s : float
            Sample period of the matrices, s (independent of the integration step).
        name : str
            A label.
        """

        def rows(x: object, column: bool = False) -> tuple[tuple[float, ...], ...]:
            try:
                arr = np.asarray(x, dtype=float)
            except (TypeError, ValueError):
                raise InputError(
                    f"lti controller {name!r}: matrix {x!r}; expected an array of numbers"
                ) from None
            if arr.ndim == 0:
                arr = arr.reshape(1, 1)
            elif arr.ndim == 1:
                arr = arr.reshape(-1, 1) if column else arr.reshape(1, -1)
            if arr.ndim != 2:
                raise InputError(
                    f"lti controller {name!r}: a matrix has shape {arr.shape}; expected 2-D"
                )
            return tuple(tuple(float(v) for v in row) for row in arr)

        return cls(
            kind="lti",
            kp_m_s_per_m=0.0,
            ki_m_s_per_m_s=0.0,
            period_s=period_s,
            lti_a=rows(a),
            lti_b=rows(b, column=True),
            lti_c=rows(c),
            lti_d=rows(d),
            name=name,
        )

    @classmethod
    def from_statespace(cls, sys: object, name: str | None = None) -> ControllerConfig:
        """Kind "lti" from a discrete python-control ``StateSpace`` (inputs e[, w_abs]; output m/s).

        Its ``dt`` (a number > 0) is the controller period (sampled at its own times,
        independent of the integration step). ``name`` defaults to the system's.
        """
        import control

        if not isinstance(sys, control.StateSpace):
            raise InputError(
                f"controller system = {type(sys).__name__}: expected a discrete python-control StateSpace"
            )
        dt = sys.dt
        if dt is None or isinstance(dt, bool) or not (isinstance(dt, (int, float)) and dt > 0):
            raise InputError(
                f"controller system {sys.name}: dt = {dt!r}; expected a discrete system with its sample period in s"
            )
        if sys.noutputs != 1 or sys.ninputs not in (1, 2):
            raise InputError(
                f"controller system {sys.name}: {sys.ninputs} inputs, {sys.noutputs} outputs; expected inputs e "
                "[, w_abs] and one output"
            )
        n = sys.nstates
        a = np.asarray(sys.A, dtype=float).reshape(n, n)
        b = np.asarray(sys.B, dtype=float).reshape(n, sys.ninputs)
        return cls.lti(
            a,
            b,
            np.asarray(sys.C).reshape(1, n),
            np.asarray(sys.D).reshape(1, sys.ninputs),
            float(dt),
            name=str(sys.name) if name is None else name,
        )

    @classmethod
    def p(
        cls, kp_m_s_per_m: float, dead_zone_m: float = 0.0, period_s: float | None = None
    ) -> ControllerConfig:
        """P control with a position dead zone (Section III-A, Fig. 7)."""
        return cls(
            kind="p",
            kp_m_s_per_m=kp_m_s_per_m,
            ki_m_s_per_m_s=0.0,
            dead_zone_m=dead_zone_m,
            period_s=period_s,
        )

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
                self.ki_m_s_per_m_s if self.kind in ("pi", "pid") else 0.0,
                self.kd_m_s_per_m_per_s if self.kind == "pid" else 0.0,
                self.derivative_filter_s,
                self.dead_zone_m,
                ANTI_WINDUP_KINDS[self.anti_windup],
                self.tracking_time_s,
            ],
            dtype=np.float64,
        )

    def packed_lti(self) -> np.ndarray | None:
        """Kind "lti": [n, m, A (n*n), B (n*m), C (n), D (m)] row-major for the kernel; else None."""
        if self.kind != "lti":
            return None
        a, b, c, d = self.lti_matrices
        head = [float(a.shape[0]), float(d.shape[1])]
        return np.ascontiguousarray(
            np.concatenate([head, a.ravel(), b.ravel(), c.ravel(), d.ravel()]), dtype=np.float64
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
        Transport delay T, s (Section III-A: 0.3); any value >= 0 (continuous controller: 0 or >= dt_s).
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
        check_number("k_hydr_m_s_A", self.k_hydr_m_s_A, low=0.0, strict=True)
        check_number("delay_s", self.delay_s, low=0.0)
        check_number("valve_bandwidth_hz", self.valve_bandwidth_hz, low=0.0, strict=True)
        check_number("valve_damping", self.valve_damping, low=0.0, strict=True)
        check_number("current_limit_a", self.current_limit_a, low=0.0, strict=True, allow_inf=True)
        check_number(
            "velocity_limit_m_s", self.velocity_limit_m_s, low=0.0, strict=True, allow_inf=True
        )
        check_number("dead_band_a", self.dead_band_a, low=0.0)

    @classmethod
    def from_machine(cls, params: MachineParams, **overrides: object) -> ActuatorConfig:
        """k_hydr, T, valve bandwidth and damping from a :class:`MachineParams`."""
        base: dict[str, Any] = dict(
            k_hydr_m_s_A=params.k_hydr_m_s_A,
            delay_s=params.delay_s,
            valve_bandwidth_hz=params.valve_bandwidth_hz,
            valve_damping=params.valve_damping,
        )
        base.update(overrides)
        return cls(**base)

    @property
    def valve_omega_rad_s(self) -> float:
        """Valve natural frequency, rad/s."""
        return 2.0 * math.pi * self.valve_bandwidth_hz

    def packed(self) -> np.ndarray:
        """Flat array for the kernel: k_hydr, current limit, dead band, velocity limit."""
        return np.array(
            [self.k_hydr_m_s_A, self.current_limit_a, self.dead_band_a, self.velocity_limit_m_s],
            dtype=np.float64,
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
    velocity_noise_std_m_s : float
        Standard deviation of white noise on the measured absolute vertical velocity of the
        header tip, m/s (an IMU on the header; chosen: 0, off). Sampled with the height, at
        ``period_s``, not filtered; its noise comes from the run's seed in a stream
        independent of the height noise. Read only by two-input "lti" controllers.
    """

    period_s: float | None = None
    noise_std_m: float = 0.0
    lowpass_cutoff_hz: float | None = None
    velocity_noise_std_m_s: float = 0.0

    def __post_init__(self) -> None:
        if self.period_s is not None:
            check_number("sensor period_s", self.period_s, low=0.0, strict=True)
        check_number("noise_std_m", self.noise_std_m, low=0.0)
        check_number("velocity_noise_std_m_s", self.velocity_noise_std_m_s, low=0.0)
        if self.lowpass_cutoff_hz is not None:
            check_number("lowpass_cutoff_hz", self.lowpass_cutoff_hz, low=0.0, strict=True)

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

    Examples
    --------
    >>> from hhc.sim import StepConfig
    >>> StepConfig(duration_s=2.0).n_steps
    2000
    """

    duration_s: float = 60.0
    dt_s: float = 1e-3
    divergence_bound_m: float = 10.0
    plant_kind: int = 0

    def __post_init__(self) -> None:
        check_number("duration_s", self.duration_s, low=0.0, strict=True)
        check_number("dt_s", self.dt_s, low=0.0, strict=True)
        check_number("divergence_bound_m", self.divergence_bound_m, low=0.0, strict=True)
        if self.duration_s / self.dt_s > 5e8:
            raise InputError(
                f"duration_s / dt_s = {self.duration_s / self.dt_s:.3g}: expected at most 5e8 steps"
            )

    @property
    def n_steps(self) -> int:
        """Number of integration steps (the series have n_steps + 1 samples)."""
        return int(round(self.duration_s / self.dt_s))


@dataclass(frozen=True)
class AutoStep:
    """Time stepping with the step chosen from a tolerance (:mod:`hhc.sim.step_size`).

    Give it to :func:`hhc.sim.simulate` in place of a :class:`StepConfig`: the largest step
    whose estimated max error in h (against the continuous loop, at the output samples) is
    <= ``tol_m`` is found by step doubling over the whole run; the result carries the
    choice as ``step_choice``.

    Attributes
    ----------
    duration_s : float
        Simulated time, s.
    tol_m : float
        Max error in h, m (default 1e-4; from 1e-10 to 1).
    divergence_bound_m, plant_kind
        As in :class:`StepConfig`.
    max_dt_s : float
        The largest step tried, s (0.05 by default).

    Examples
    --------
    >>> from hhc.sim import AutoStep
    >>> AutoStep(10.0).at(0.0125).n_steps
    800
    """

    duration_s: float = 60.0
    tol_m: float = DEFAULT_TOL_M
    divergence_bound_m: float = 10.0
    plant_kind: int = 0
    max_dt_s: float = 0.05

    def __post_init__(self) -> None:
        check_number("duration_s", self.duration_s, low=0.0, strict=True)
        check_tol(self.tol_m)
        check_number("divergence_bound_m", self.divergence_bound_m, low=0.0, strict=True)
        check_number("max_dt_s", self.max_dt_s, low=0.0, strict=True)

    def at(self, dt_s: float) -> StepConfig:
        """The fixed stepping at ``dt_s``."""
        return StepConfig(self.duration_s, dt_s, self.divergence_bound_m, self.plant_kind)
