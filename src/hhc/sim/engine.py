"""Closed-loop simulation with an exact delay: the runner of Section III-A and Section V tests.

:func:`prepare` turns a plant (Eq. 20, Eqs. 17-19 or any linear SISO system) and the
frozen settings into a :class:`Loop` (the model: packed, read-only arrays). ``Loop.run``
simulates one run over a reference and a terrain and returns a
:class:`~hhc.sim.result.SimulationResult`; ``Loop.run_batch`` runs many in parallel and
returns their metrics. :func:`simulate` does both steps in one call.

Terrain in the linear loop: Eq. (20) and Eqs. (17)-(19) have the cylinder velocity as
their only input; the plant output is the header tip height deviation h_abs in a level
frame. The ground under the header tip z_h(t) (from :class:`hhc.terrain.Travel`) enters as
the reference/disturbance

    h_above_ground(t) = initial_height_m + h_abs(t) - z_h(t),

which is what the height sensor measures and the controller regulates to ``reference_m``.
Tire ground inputs are recorded and fed to plants that declare them (``LinearPlant.e``);
for the two paper plants they have no effect (no body excitation), which is exactly the
paper's block test (Fig. 13: the wheels stay on level concrete).

The nonlinear plant (:class:`~hhc.sim.plant.NonlinearPlant`, Eqs. 1-16) is simulated in
absolute coordinates: it starts at the static equilibrium of its set point, the ground
under the front and rear tires drives the body (``Travel(header_only=False)``), and the
height above ground is the header tip height minus z_h(t).

Controllers: P/PI/PID of Section III-A and Eqs. (30)-(31), or any discrete LTI controller
(``ControllerConfig.from_statespace``: LQG, Smith predictor) from the error e = h_ref -
h_measured and optionally the measured absolute vertical velocity of the header tip
w_abs (an IMU; for skyhook damping): on a linear plant w_abs = d/dt (C x) = C (A x + B u +
E w), exact; on the nonlinear plant the chain rule on the tip height (Eqs. 1-9) with the
state's rates. Both are taken at the sample instant with the input of the step before.
A precomputed feedforward command (look-ahead, m/s) adds to the controller's output.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import control
import numpy as np

from hhc.errors import InputError
from hhc.sim import kernel
from hhc.sim.config import ActuatorConfig, AutoStep, ControllerConfig, SensorConfig, StepConfig
from hhc.sim.plant import (
    PLANT_LINEAR_RK4,
    PLANT_LINEAR_ZOH,
    LinearPlant,
    NonlinearPlant,
    actuated,
    as_plant,
    discretize,
    pack_nonlinear,
)
from hhc.sim.result import BatchResult, SimulationResult
from hhc.terrain.profiles import Terrain
from hhc.terrain.travel import GroundSeries, Travel

__all__ = [
    "Loop",
    "prepare",
    "simulate",
    "as_plant",
    "Reference",
    "controller_period_s",
    "sensor_period_s",
]

Reference = float | np.ndarray | Callable[[np.ndarray], np.ndarray]


Plant = LinearPlant | NonlinearPlant


@dataclass(frozen=True, eq=False)
class Loop:
    """A closed loop ready to run: the plant and settings, packed for the kernel.

    Build it with :func:`prepare`. It holds no run state: every call of :meth:`run` or
    :meth:`run_batch` starts from rest (zero deviation states for a linear plant, the static
    equilibrium of the set point for a nonlinear one; empty delay buffer and controller
    memory), so runs are independent and repeatable.
    """

    plant: Plant
    controller: ControllerConfig
    actuator: ActuatorConfig
    sensor: SensorConfig
    step: StepConfig
    plant_rec: kernel.PlantRec
    controller_rec: kernel.ControllerRec
    actuator_rec: kernel.ActuatorRec
    initial_state: tuple[float, ...]

    # --- inputs -----------------------------------------------------------------------
    @cached_property
    def t_s(self) -> np.ndarray:
        """Sample times 0, dt, ..., n_steps dt, s (read-only; computed once per loop)."""
        t = np.arange(self.step.n_steps + 1) * self.step.dt_s
        t.setflags(write=False)
        return t

    @property
    def x0(self) -> tuple[float, ...]:
        """Initial state as a tuple (the kernel specializes on its length): zero deviations
        for a linear plant; valve at rest and the set point's equilibrium for a nonlinear one."""
        return self.initial_state

    @property
    def nonlinear(self) -> bool:
        """True for the nonlinear plant (Eqs. 1-16)."""
        return isinstance(self.plant, NonlinearPlant)

    def default_reference_m(self) -> float:
        """Reference used when none is given: 0 (deviation form) for a linear plant, the
        set point for a nonlinear one, m."""
        plant = self.plant
        return plant.set_point_m if isinstance(plant, NonlinearPlant) else 0.0

    def _initial_height(self, initial_height_m: float | None) -> None:
        if self.nonlinear and initial_height_m is not None:
            raise InputError(
                "initial_height_m is set by the nonlinear plant's equilibrium: give "
                "NonlinearPlant(params, height_m=...) instead"
            )

    @property
    def continuous(self) -> bool:
        """True if the controller is continuous (its states integrated with the plant)."""
        return self.controller_rec.period == 0.0

    @property
    def sensor_period_s(self) -> float:
        """The height sensor's sample period, s (0: exact and continuous)."""
        return self.actuator_rec.sensor_period

    @property
    def n_sensor_samples(self) -> int:
        """Noise samples a run draws: one per sensor sample (plus one spare)."""
        ps = self.actuator_rec.sensor_period
        if ps == 0.0:
            return 1
        return int(math.floor(self.step.n_steps * self.step.dt_s / ps * (1 + 1e-12))) + 2

    def reference_series(self, reference_m: Reference | None) -> np.ndarray:
        """The reference height above ground at every sample, m (None: :meth:`default_reference_m`)."""
        t = self.t_s
        if reference_m is None:
            reference_m = self.default_reference_m()
        if callable(reference_m):
            ref = np.asarray(reference_m(t), dtype=float)
        else:
            ref = np.asarray(reference_m, dtype=float)
            if ref.ndim == 0:
                ref = np.full(t.size, float(ref))
        if ref.shape != t.shape or not np.all(np.isfinite(ref)):
            raise InputError(
                f"reference_m has shape {ref.shape} (or non-finite values); expected a finite number, a callable "
                f"of t_s or an array of {t.size} finite samples"
            )
        return np.ascontiguousarray(ref)

    def ground_series(self, terrain: Terrain | None, travel: Travel | None) -> GroundSeries:
        """Ground under header tip and tires at every sample (flat if ``terrain`` is None)."""
        t = self.t_s
        if terrain is None:
            travel = travel or Travel(0.0)
            x_h = travel.positions_m(t)[0]
            zeros = np.zeros_like(t)
            return GroundSeries(t, x_h, zeros, zeros, zeros)
        if travel is None:
            raise InputError(
                "travel = None with a terrain: expected a hhc.terrain.Travel (ground speed and geometry)"
            )
        return travel.ground(terrain, t)

    def _ground_inputs(self, ground: GroundSeries) -> np.ndarray:
        cols = {"z_front": ground.z_front_m, "z_rear": ground.z_rear_m}
        n = ground.t_s.size
        w = np.zeros((n, len(self.plant.ground_inputs)))
        for j, name in enumerate(self.plant.ground_inputs):
            w[:, j] = cols[name]
        return w

    @property
    def measures_velocity(self) -> bool:
        """True if the controller reads the header tip's absolute vertical velocity (two-input lti)."""
        return self.controller.n_inputs == 2

    def _noise(
        self, seed: int | np.random.Generator | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Sensor noise of one run: height (m) and, for a loop that measures it, absolute tip
        velocity (m/s; else None). Both come from ``seed``; the velocity noise from
        a child stream (``Generator.spawn``), so the height noise is the same as without it."""
        n = self.n_sensor_samples
        std_h = self.sensor.noise_std_m
        std_w = self.sensor.velocity_noise_std_m_s if self.measures_velocity else 0.0
        if std_h == 0.0 and std_w == 0.0:  # noise-free: no generator (nothing is drawn)
            return np.zeros(n), (np.zeros(n) if self.measures_velocity else None)
        rng = np.random.default_rng(seed)  # no draw is made from it for a noise-free sensor
        height = std_h * rng.standard_normal(n) if std_h > 0.0 else np.zeros(n)
        if not self.measures_velocity:
            return height, None
        velocity = std_w * rng.spawn(1)[0].standard_normal(n) if std_w > 0.0 else np.zeros(n)
        return height, velocity

    def feedforward_series(self, feedforward_m_s: np.ndarray | None) -> np.ndarray | None:
        """The feedforward command as the kernel reads it: n_steps + 1 finite values (m/s), or None."""
        if feedforward_m_s is None:
            return None
        ff = np.asarray(feedforward_m_s, dtype=float)
        n = self.step.n_steps + 1
        if ff.shape != (n,) or not np.all(np.isfinite(ff)):
            raise InputError(
                f"feedforward_m_s has shape {ff.shape} (or non-finite values); expected {n} finite samples "
                "(one per step, m/s) or None"
            )
        return np.ascontiguousarray(ff)

    def run_record(
        self,
        h_ref: np.ndarray,
        ground_h: np.ndarray,
        ground_w: np.ndarray,
        noise: np.ndarray,
        noise_w: np.ndarray | None,
        ff: np.ndarray | None,
        h0: float,
    ) -> kernel.RunRec:
        """The kernel's record of one run's inputs (:class:`hhc.sim.kernel.RunRec`)."""
        return kernel.writable(
            kernel.RunRec(
                int(self.step.n_steps),
                float(self.step.dt_s),
                h_ref,
                ground_h,
                np.ascontiguousarray(ground_w, dtype=np.float64),
                np.ascontiguousarray(noise, dtype=np.float64),
                np.zeros(0) if noise_w is None else np.ascontiguousarray(noise_w, dtype=np.float64),
                np.zeros(0) if ff is None else ff,
                float(h0),
                np.asarray(self.initial_state, dtype=np.float64),
                float(self.step.divergence_bound_m),
            )
        )

    # --- runs -------------------------------------------------------------------------
    def run(
        self,
        reference_m: Reference | None = None,
        terrain: Terrain | None = None,
        travel: Travel | None = None,
        *,
        initial_height_m: float | None = None,
        seed: int | np.random.Generator | None = 0,
        band_m: float = 0.05,
        feedforward_m_s: np.ndarray | None = None,
    ) -> SimulationResult:
        """Simulate one run.

        Parameters
        ----------
        reference_m : float, array, callable or None
            Desired height above ground, m: a constant, one value per sample, or
            ``f(t_s) -> array``; None: 0 for a linear plant (deviation form), the set point
            for the nonlinear plant.
        terrain, travel : Terrain, Travel, optional
            Ground profile and how the machine moves over it (flat ground if no terrain).
        initial_height_m : float, optional
            Linear plants: height of the header tip above the level datum at rest (plant
            deviation 0), m; default: reference plus ground at t = 0, so the run starts with
            zero error. Must be None for the nonlinear plant, which starts at the static
            equilibrium of its set point (body shifted onto the tire ground at t = 0).
        seed : int or numpy.random.Generator
            Seed of the sensor noise (same seed, same result).
        band_m : float
            Half-width of the error band for ``share_outside_band``, m.
        feedforward_m_s : array of n_steps + 1 floats, optional
            Cylinder velocity command added to the controller output, m/s (a look-ahead
            feedforward, positive raises the header): sample ``k`` (t = k dt) is read at
            each controller sample and held until the next, added before the current
            conversion, current limit, dead band, velocity limit and the delay T, so it
            reaches the plant T later. The P dead zone silences only the feedback part;
            PI/PID anti-windup sees the sum.
        """
        self._initial_height(initial_height_m)
        h_ref = self.reference_series(reference_m)
        ground = self.ground_series(terrain, travel)
        h0 = (
            float(h_ref[0] + ground.z_header_m[0])
            if initial_height_m is None
            else float(initial_height_m)
        )
        n = self.step.n_steps
        out = np.empty((kernel.N_CHANNELS, n + 1))
        ff = self.feedforward_series(feedforward_m_s)
        noise_h, noise_w = self._noise(seed)
        rec = self.run_record(
            h_ref,
            np.ascontiguousarray(ground.z_header_m),
            self._ground_inputs(ground),
            noise_h,
            noise_w,
            ff,
            h0,
        )
        n_rec, div = kernel.run_loop(
            self.plant_rec, self.controller_rec, self.actuator_rec, rec, out
        )
        return SimulationResult(
            t_s=ground.t_s[:n_rec],
            h_m=out[kernel.CH_H, :n_rec],
            h_ref_m=out[kernel.CH_H_REF, :n_rec],
            ground_m=out[kernel.CH_GROUND, :n_rec],
            error_m=out[kernel.CH_ERROR, :n_rec],
            h_measured_m=out[kernel.CH_H_MEAS, :n_rec],
            l_c_dot_cmd_m_s=out[kernel.CH_V_CMD, :n_rec],
            l_c_dot_m_s=out[kernel.CH_V, :n_rec],
            current_a=out[kernel.CH_CURRENT, :n_rec],
            x_header_m=ground.x_header_m[:n_rec],
            ground_front_m=ground.z_front_m[:n_rec],
            ground_rear_m=ground.z_rear_m[:n_rec],
            h_dot_m_s=out[kernel.CH_H_DOT_R, :n_rec],
            h_dot_before_m_s=out[kernel.CH_H_DOT_L, :n_rec],
            theta_rad=out[kernel.CH_THETA, :n_rec] if self.nonlinear else None,
            heave_m=out[kernel.CH_HEAVE, :n_rec] if self.nonlinear else None,
            w_abs_measured_m_s=out[kernel.CH_W_MEAS, :n_rec] if self.measures_velocity else None,
            diverged=bool(div),
            diverged_at_s=float(n_rec * self.step.dt_s) if div else None,
            dt_s=self.step.dt_s,
            band_m=band_m,
            plant=self.plant.name,
        )

    def run_batch(
        self,
        terrains: Sequence[Terrain | None],
        travel: Travel | None = None,
        *,
        reference_m: Reference | None = None,
        seeds: Sequence[int] | None = None,
        initial_height_m: float | None = None,
        band_m: float = 0.05,
        chunk_runs: int = 64,
        feedforwards: Sequence[np.ndarray | None] | None = None,
    ) -> BatchResult:
        """Many runs (one per terrain), in parallel threads; returns their metrics.

        ``seeds[i]`` seeds run i's sensor noise (default: i). ``initial_height_m`` as in
        :meth:`run` (default: reference plus each run's ground at t = 0). ``feedforwards[i]``
        is run i's ``feedforward_m_s`` of :meth:`run` (None: none; default: none for all).
        Runs are done in chunks of ``chunk_runs`` to bound memory.
        """
        self._initial_height(initial_height_m)
        n_runs = len(terrains)
        seeds = tuple(range(n_runs)) if seeds is None else tuple(seeds)
        if len(seeds) != n_runs:
            raise InputError(f"seeds has {len(seeds)} entries; expected one per terrain ({n_runs})")
        if feedforwards is not None and len(feedforwards) != n_runs:
            raise InputError(
                f"feedforwards has {len(feedforwards)} entries; expected one per terrain ({n_runs}) or None"
            )
        has_ff = feedforwards is not None and any(f is not None for f in feedforwards)
        h_ref = self.reference_series(reference_m)
        n = self.step.n_steps
        metrics = np.empty((n_runs, len(kernel.METRIC_NAMES)))
        diverged_at = np.empty(n_runs)
        n_w = len(self.plant.ground_inputs)
        chunk = max(1, min(chunk_runs, n_runs))
        g_h_buf = np.empty((chunk, n + 1))
        g_w_buf = np.empty((chunk, n + 1, n_w))
        noise_buf = np.empty((chunk, self.n_sensor_samples))
        noise_w_buf = np.empty((chunk, self.n_sensor_samples if self.measures_velocity else 0))
        ff_buf = np.empty((chunk, n + 1 if has_ff else 0))
        h0_buf = np.empty(chunk)
        shared = self.run_record(h_ref, h_ref, np.zeros((n + 1, n_w)), np.zeros(1), None, None, 0.0)
        for lo in range(0, n_runs, chunk):
            hi = min(n_runs, lo + chunk)
            g_h, g_w, noise, noise_w, ff, h0s = (
                g_h_buf[: hi - lo],
                g_w_buf[: hi - lo],
                noise_buf[: hi - lo],
                noise_w_buf[: hi - lo],
                ff_buf[: hi - lo],
                h0_buf[: hi - lo],
            )
            for i in range(lo, hi):
                ground = self.ground_series(terrains[i], travel)
                g_h[i - lo] = ground.z_header_m
                g_w[i - lo] = self._ground_inputs(ground)
                noise[i - lo], noise_w_i = self._noise(seeds[i])
                if noise_w_i is not None:
                    noise_w[i - lo] = noise_w_i
                if has_ff and feedforwards is not None:
                    f = feedforwards[i]
                    ff[i - lo] = 0.0 if f is None else self.feedforward_series(f)
                if self.nonlinear:
                    h0s[i - lo] = 0.0  # the kernel takes its datum from the plant's equilibrium
                else:
                    h0s[i - lo] = (
                        h_ref[0] + ground.z_header_m[0]
                        if initial_height_m is None
                        else initial_height_m
                    )
            m, d = kernel.run_batch(
                self.plant_rec,
                self.controller_rec,
                self.actuator_rec,
                shared,
                g_h,
                g_w,
                noise,
                noise_w,
                ff,
                np.ascontiguousarray(h0s),
                band_m,
                kernel.numba_threads(),
            )
            metrics[lo:hi] = m
            diverged_at[lo:hi] = d
        return BatchResult(metrics, diverged_at, seeds)


def prepare(
    plant: Plant | control.LTI | str,
    controller: ControllerConfig,
    actuator: ActuatorConfig | None = None,
    sensor: SensorConfig | None = None,
    step: StepConfig | None = None,
) -> Loop:
    """Check the settings against the step and pack the loop for the kernel.

    Parameters
    ----------
    plant : LinearPlant, NonlinearPlant, python-control LTI or str
        See :func:`as_plant`. A :class:`~hhc.sim.plant.NonlinearPlant` is always integrated
        by RK4 (``step.plant_kind`` applies to linear plants only).
    controller, actuator, sensor, step
        Settings (:mod:`hhc.sim.config`); defaults: the paper's loop (delay 0.3 s, no valve
        dynamics or limits, exact continuous sensor, continuous PI, 60 s at 1 ms).

    Timing (see :mod:`hhc.sim.kernel`): ``controller.period_s`` 0 (or None, the default,
    for P/PI/PID) is a continuous controller, > 0 a sampled one (kind "lti" always); the
    period need not divide ``dt_s``. ``sensor.period_s`` None is the exact continuous
    height unless the sensor has noise or a low-pass (or a two-input lti controller reads
    the velocity noise): then it is sampled every step, as before the timing was a choice.

    Raises
    ------
    InputError
        If a continuous controller has a delay 0 < T < dt_s, a continuous PID has no
        derivative filter, a continuous sensor has noise, or the plant has direct
        feedthrough to the height.
    """
    if isinstance(step, AutoStep):
        raise InputError(
            "prepare: step = AutoStep(...): expected a StepConfig (hhc.simulate chooses "
            "the step from an AutoStep)"
        )
    plant = as_plant(plant)
    actuator = actuator or ActuatorConfig()
    sensor = sensor or SensorConfig()
    step = step or StepConfig()
    dt = step.dt_s
    if isinstance(plant, LinearPlant) and float(plant.d[0, 0]) != 0.0:
        raise InputError(
            f"plant {plant.name}: D = {plant.d[0, 0]!r}; expected a strictly proper plant (D = 0)"
        )
    if step.plant_kind not in (PLANT_LINEAR_ZOH, PLANT_LINEAR_RK4):
        raise InputError(
            f"plant_kind = {step.plant_kind!r}: expected {PLANT_LINEAR_ZOH} or {PLANT_LINEAR_RK4}"
        )
    period = controller_period_s(controller)
    delay = float(actuator.delay_s)
    if period == 0.0 and 0.0 < delay < dt * (1.0 - 1e-9):
        raise InputError(
            f"delay_s = {delay!r} s with a continuous controller: expected 0 or at least the "
            f"integration step dt_s = {dt!r} s (or a sampled controller, period_s > 0)"
        )
    if period == 0.0 and controller.kind == "pid" and controller.derivative_filter_s <= 0.0:
        raise InputError(
            "derivative_filter_s = 0 with a continuous PID: expected a filter time constant > 0 s"
        )
    sensor_period = sensor_period_s(sensor, controller, dt)
    valve_omega = actuator.valve_omega_rad_s if actuator.valve else None
    if isinstance(plant, NonlinearPlant):
        _, pp, x0 = pack_nonlinear(plant, valve_omega, actuator.valve_damping)
        e0 = np.zeros((0, 0))
        z0 = np.zeros(0)
        prec = kernel.PlantRec(
            kernel.PLANT_NONLINEAR_RK4, e0, z0, e0, e0, z0, e0, z0, z0, 0.0, z0, 0.0, z0, pp
        )
    else:
        # a continuous controller with a delay: the kernel runs the valve through the delay
        # history (valve and delay commute), so the plant is built without its states
        fold = valve_omega is not None and period == 0.0 and delay > 0.0
        sys = actuated(plant, None if fold else valve_omega, actuator.valve_damping)
        if step.plant_kind == PLANT_LINEAR_ZOH and period > 0.0:
            ad, bd, ed = discretize(sys, dt)
        else:
            # the kernel takes exact ZOH steps only where a sampled controller holds its
            # command over a whole step; skip the matrix exponential otherwise (it cost
            # more than a whole 60 s run: OpenBLAS wakes its threads for a 6 x 6 product)
            ad, bd, ed = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((0, 0))
        c_h = np.ascontiguousarray(sys.c_out[0], dtype=np.float64)

        def c(a: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(a, dtype=np.float64)

        prec = kernel.PlantRec(
            int(step.plant_kind),
            c(sys.a),
            c(sys.b[:, 0]),
            c(sys.e),
            c(ad.T),
            c(bd[:, 0]),
            c(ed.T),
            c_h,
            c(sys.c_out[1]),
            float(sys.d_out[1, 0]),
            c(c_h @ sys.a),
            float(c_h @ sys.b[:, 0]),
            c(c_h @ sys.e),
            # the folded valve: [on, omega rad/s, damping], as the nonlinear plant's head
            np.array([1.0, float(valve_omega), float(actuator.valve_damping)])
            if fold and valve_omega is not None
            else np.zeros(0),
        )
        x0 = (0.0,) * sys.n_states
    packed = controller.packed()
    lti = controller.packed_lti()
    crec = kernel.ControllerRec(
        int(packed[0]),
        float(packed[1]),
        float(packed[2]),
        float(packed[3]),
        float(packed[4]),
        float(packed[5]),
        int(packed[6]),
        float(packed[7]),
        float(period),
        np.zeros(0) if lti is None else lti,
        np.ascontiguousarray(controller.anti_windup_gain(), dtype=np.float64),
    )
    act = actuator.packed()
    arec = kernel.ActuatorRec(
        float(act[0]),
        float(act[1]),
        float(act[2]),
        float(act[3]),
        delay,
        float(sensor_period),
        float(sensor.filter_coefficient(sensor_period)) if sensor_period > 0.0 else 0.0,
    )
    return Loop(
        plant=plant,
        controller=controller,
        actuator=actuator,
        sensor=sensor,
        step=step,
        plant_rec=kernel.writable(prec),
        controller_rec=kernel.writable(crec),
        actuator_rec=arec,
        initial_state=x0,
    )


def controller_period_s(controller: ControllerConfig) -> float:
    """The controller's sample period as the kernel runs it, s: 0 for a continuous
    controller (``period_s`` None or 0, kinds p, pi, pid), else ``period_s``."""
    return 0.0 if controller.period_s is None else float(controller.period_s)


def sensor_period_s(sensor: SensorConfig, controller: ControllerConfig, dt_s: float) -> float:
    """The height sensor's sample period as the kernel runs it, s (0: exact, continuous).

    ``period_s`` None is the exact height, unless the sensor has noise, a low-pass or a
    velocity noise that a two-input lti controller reads: such a sensor is sampled every
    step ``dt_s`` (white noise has no continuous-time reading)."""
    if sensor.period_s is not None:
        return float(sensor.period_s)
    reads_w = controller.n_inputs == 2 and sensor.velocity_noise_std_m_s > 0.0
    if sensor.noise_std_m > 0.0 or sensor.lowpass_cutoff_hz is not None or reads_w:
        return float(dt_s)
    return 0.0


def simulate(
    plant: Plant | control.LTI | str,
    controller: ControllerConfig,
    actuator: ActuatorConfig | None = None,
    sensor: SensorConfig | None = None,
    step: StepConfig | AutoStep | None = None,
    **run_kwargs: object,
) -> SimulationResult:
    """``prepare(plant, controller, actuator, sensor, step).run(**run_kwargs)``.

    With an :class:`~hhc.sim.config.AutoStep` the step is chosen from its tolerance
    (:func:`hhc.sim.step_size.simulate_auto`) and reported in ``result.step_choice``.

    Examples
    --------
    >>> import hhc
    >>> from hhc.sim import ControllerConfig, StepConfig
    >>> res = hhc.simulate("published", ControllerConfig(), step=StepConfig(duration_s=30.0),
    ...                    reference_m=0.1)
    >>> res.diverged, round(float(res.h_m[-1]), 3)
    (False, 0.1)
    """
    if isinstance(step, AutoStep):
        from hhc.sim.step_size import simulate_auto

        return simulate_auto(plant, controller, actuator, sensor, step, **run_kwargs)
    return prepare(plant, controller, actuator, sensor, step).run(**run_kwargs)  # type: ignore[arg-type]
