"""Running scenarios: from a validated :class:`~hhc.scenarios.schema.Scenario` to results.

``time`` experiments drive the loop over the terrain and return one
:class:`~hhc.sim.result.SimulationResult` per case. ``sine-sweep`` experiments (Fig. 9)
run one closed loop per frequency with a sinusoidal reference on level ground, fit gain
and phase of the height against the reference over whole cycles after settling, and set
them beside the linear closed-loop frequency response T(j omega) with the delay exact.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from hhc import terrain as tr
from hhc.analysis.limits import plant_tf
from hhc.controllers.commissioning import DelayIdentification, identify_delay
from hhc.controllers.design import Design, design_controller
from hhc.controllers.forward_sensor import Dropouts, ForwardSensor
from hhc.controllers.lookahead import (
    SelfMeasuredGround,
    TerrainMap,
    TerrainSensor,
    body_motion_prediction,
    feedforward_command,
    feedforward_lead_s,
    hedged_target,
    preview_fallback,
    preview_targets,
)
from hhc.controllers.mpc import MpcSettings, PreviewMpc
from hhc.controllers.pid import PID
from hhc.controllers.vibration import HeaderVibration
from hhc.errors import InputError
from hhc.models.delayed import DelayedTF
from hhc.models.hydraulics import velocity_command_path
from hhc.models.published import published_plant
from hhc.models.testbed import testbed_plant
from hhc.params.io import machine_from_mapping
from hhc.params.machine import MachineParams
from hhc.scenarios.schema import PlantSpec, Scenario
from hhc.sim import ActuatorConfig, ControllerConfig, LinearPlant, SensorConfig, StepConfig, prepare
from hhc.sim.plant import NonlinearPlant, linearized, published
from hhc.sim.result import SimulationResult
from hhc.terrain.crop import CropLayer

__all__ = ["CaseResult", "SweepResult", "ScenarioResult", "run_scenario", "build_case"]

Plant = LinearPlant | NonlinearPlant

Progress = Callable[[str, int, int], None]


@dataclass(frozen=True, eq=False)
class CaseBuild:
    """The objects one case is made of, ready to run."""

    name: str
    spec: Scenario
    machine: MachineParams
    plant: Plant
    plant_tf: control.TransferFunction
    controller: ControllerConfig
    actuator: ActuatorConfig
    sensor: SensorConfig
    step: StepConfig
    terrain: tr.Terrain | None
    travel: tr.Travel
    design: Design | None = None
    #: The plant model and delay the design was made for (the nominal machine in a
    #: robustness study, where the simulated plant is perturbed but the controller is not).
    design_tf: control.TransferFunction | None = None
    design_delay_s: float = 0.0
    design_machine: MachineParams | None = None


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Closed-loop gain and phase per frequency: simulated, and linear with exact delay."""

    frequency_hz: np.ndarray
    sim_gain_db: np.ndarray
    sim_phase_deg: np.ndarray
    linear_gain_db: np.ndarray
    linear_phase_deg: np.ndarray
    diverged_at_s: tuple[float | None, ...]
    curve_frequency_hz: np.ndarray
    curve_gain_db: np.ndarray
    curve_phase_deg: np.ndarray

    @property
    def gain_error_db(self) -> np.ndarray:
        return self.sim_gain_db - self.linear_gain_db

    @property
    def phase_error_deg(self) -> np.ndarray:
        return (self.sim_phase_deg - self.linear_phase_deg + 180.0) % 360.0 - 180.0

    def to_dataframe(self):
        import pandas as pd

        return pd.DataFrame(
            {
                "frequency_hz": self.frequency_hz,
                "sim_gain_db": self.sim_gain_db,
                "sim_phase_deg": self.sim_phase_deg,
                "linear_gain_db": self.linear_gain_db,
                "linear_phase_deg": self.linear_phase_deg,
                "gain_error_db": self.gain_error_db,
                "phase_error_deg": self.phase_error_deg,
            }
        )


@dataclass(frozen=True, eq=False)
class CaseResult:
    """One case of a scenario: its time series (time experiments) or sweep (Fig. 9)."""

    name: str
    build: CaseBuild
    result: SimulationResult | None = None
    sweep: SweepResult | None = None
    #: what the preview command reports (fallback share, MPC solve times), or None
    preview: dict[str, Any] | None = None

    def summary(self) -> dict[str, Any]:
        """Metrics for JSON and tables (SI units in the keys)."""
        out: dict[str, Any] = {
            "name": self.name,
            "plant": self.build.spec.plant.kind,
            "delay_s": self.build.actuator.delay_s,
        }
        if self.result is not None:
            r = self.result
            m = r.metrics
            strikes = r.strikes
            abs_err = np.abs(r.error_m)
            out.update(
                rms_error_m=m.rms_error_m,
                max_error_m=m.max_abs_error_m,
                p95_error_m=None if r.diverged else float(np.percentile(abs_err, 95)),
                share_outside_band=m.share_outside_band,
                share_in_band=1.0 - m.share_outside_band,
                max_command_step_m_s=float(np.max(np.abs(np.diff(r.l_c_dot_cmd_m_s))))
                if r.l_c_dot_cmd_m_s.size > 1
                else 0.0,
                band_m=r.band_m,
                strikes=strikes.count,
                strike_positions_m=[float(x) for x in strikes.x_m[:20]],
                peak_cylinder_velocity_m_s=m.peak_l_c_dot_m_s,
                valve_effort_a_s=m.valve_effort_a_s,
                rms_current_a=m.rms_current_a,
                valve_reversals=m.valve_reversals,
                diverged=r.diverged,
                diverged_at_s=r.diverged_at_s,
            )
            if self.preview is not None:
                out.update(self.preview)
        if self.sweep is not None:
            s = self.sweep
            out.update(
                frequency_hz=s.frequency_hz.tolist(),
                sim_gain_db=s.sim_gain_db.tolist(),
                sim_phase_deg=s.sim_phase_deg.tolist(),
                linear_gain_db=s.linear_gain_db.tolist(),
                linear_phase_deg=s.linear_phase_deg.tolist(),
                max_gain_error_db=float(np.max(np.abs(s.gain_error_db))),
                max_phase_error_deg=float(np.max(np.abs(s.phase_error_deg))),
                diverged=any(d is not None for d in s.diverged_at_s),
                diverged_at_s=next((d for d in s.diverged_at_s if d is not None), None),
            )
        return out


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    scenario: Scenario
    cases: list[CaseResult] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario.name,
            "version": self.scenario.version,
            "experiment": self.scenario.experiment,
            "cases": [c.summary() for c in self.cases],
        }


def _plant(
    spec: PlantSpec, params: MachineParams, height_m: float
) -> tuple[Plant, control.TransferFunction]:
    """The simulation plant and the transfer function the analysis uses for it (for the
    nonlinear model: its linearization at the reference height)."""
    kind = spec.kind
    if kind == "nonlinear":
        from hhc.analysis.linearize import nonlinear_plant

        plant = NonlinearPlant(params, height_m=height_m)
        tf = control.tf(
            control.minreal(control.tf(nonlinear_plant(params, height_m)), tol=1e-6, verbose=False)
        )
        return plant, tf
    if kind == "published":
        return published(spec.zero_damping), published_plant(spec.zero_damping)
    if kind == "linearized":
        return linearized(params), plant_tf("linearized", params)
    if kind == "testbed":
        tf = testbed_plant()
        return LinearPlant.from_control(tf, name="test bed (Fig. 5)"), tf
    raise InputError(
        f"plant.kind = {kind!r}: expected 'published', 'linearized', 'nonlinear' or 'testbed'"
    )


def _terrain(spec: Any) -> tr.Terrain | None:
    kind = spec.kind
    fields = spec.model_dump(exclude={"kind"})
    if kind == "flat":
        return None
    if kind == "blocks":
        return tr.TrapezoidBlocks(**fields)
    if kind == "step":
        return tr.Step(**fields)
    if kind == "ramp":
        return tr.Ramp(**fields)
    if kind == "sine":
        return tr.Sine(**fields)
    if kind == "swept-sine":
        return tr.SweptSine(**fields)
    if kind == "iso8608":
        return tr.iso8608_profile(
            fields["road_class"], fields["length_m"], fields["seed"], dx_m=fields["dx_m"]
        )
    if kind == "csv":
        return tr.read_terrain_csv(
            fields["path"],
            distance_unit=fields["distance_unit"],
            elevation_unit=fields["elevation_unit"],
        )
    raise InputError(f"terrain.kind = {kind!r}: unknown")  # pragma: no cover - schema forbids it


def _design_basis(
    basis: Scenario, source: str
) -> tuple[control.TransferFunction, float, MachineParams]:
    params = machine_from_mapping(basis.machine, source=f"{source}: [machine]")
    delay = params.delay_s if basis.actuator.delay_s is None else basis.actuator.delay_s
    return _plant(basis.plant, params, basis.reference.height_m)[1], delay, params


def build_case(
    name: str, spec: Scenario, source: str = "scenario", design_basis: Scenario | None = None
) -> CaseBuild:
    """Turn a validated case into engine objects; every check runs before any simulation.

    A named controller design is made for ``design_basis`` (default: the case itself): its
    plant model and delay. A robustness study passes the nominal case, so the controller
    stays the nominal one while the simulated machine is perturbed.
    """
    params = machine_from_mapping(spec.machine, source=f"{source}: [machine]")
    a = spec.actuator
    actuator = ActuatorConfig.from_machine(
        params,
        delay_s=params.delay_s if a.delay_s is None else a.delay_s,
        valve=a.valve,
        current_limit_a=math.inf if a.current_limit_a is None else a.current_limit_a,
        velocity_limit_m_s=math.inf if a.velocity_limit_m_s is None else a.velocity_limit_m_s,
        dead_band_a=a.dead_band_a,
    )
    c = spec.controller
    plant, tf = _plant(spec.plant, params, spec.reference.height_m)
    design = None
    design_tf, design_delay, design_machine = tf, actuator.delay_s, params
    if c.design is not None:
        if design_basis is not None:
            design_tf, design_delay, design_machine = _design_basis(design_basis, source)
        try:
            design = design_controller(
                c.design,
                design_tf,
                design_delay,
                c.period_s or DEFAULT_DESIGN_PERIOD_S,
                preview=_preview(c.design, c.preview, spec),
                mpc=MpcSettings(**c.mpc.model_dump()) if c.design == "mpc-preview" else None,
            )
        except (ValueError, RuntimeError) as err:
            raise InputError(f"{source}: controller.design = {c.design!r}: {err}") from None
        if design.preview is not None:
            p = c.preview
            tire_ground = None
            if p.tire_ground == "self-measured":
                s = spec.sensor
                vib = spec.vibration
                tire_ground = SelfMeasuredGround(
                    s.noise_std_m,
                    s.period_s or spec.dt_s,
                    p.accel_noise_m_s2_rt_hz,
                    p.ground_crossover_hz,
                    s.seed + SELF_MEASURED_SEED_OFFSET,
                    vibration=None
                    if vib is None
                    else HeaderVibration(
                        vib.knife_frequency_hz,
                        vib.knife_accel_m_s2,
                        vib.second_harmonic,
                        vib.wander_share,
                        vib.broadband_rms_m_s2,
                        seed=vib.seed,
                    ),
                    notch_hz=p.accel_notch_hz,
                )
            design = dataclasses.replace(
                design,
                inverse=p.inverse,
                filter_s=p.filter_s,
                identify_delay=p.identify_delay,
                identified_hedge_s=p.identified_hedge_s,
                tire_ground=tire_ground,
                body_filter_s=_body_filter_s(p),
            )
        controller = _design_config(design, c)
    else:
        controller = ControllerConfig(
            kind=c.kind,
            kp_m_s_per_m=c.kp_m_s_per_m,
            ki_m_s_per_m_s=c.ki_m_s_per_m_s,
            kd_m_s_per_m_per_s=c.kd_m_s_per_m_per_s,
            derivative_filter_s=c.derivative_filter_s,
            dead_zone_m=c.dead_zone_m,
            anti_windup=c.anti_windup,
            tracking_time_s=c.tracking_time_s,
            period_s=c.period_s,
        )
    s = spec.sensor
    sensor = SensorConfig(
        period_s=s.period_s, noise_std_m=s.noise_std_m, lowpass_cutoff_hz=s.lowpass_cutoff_hz
    )
    step = StepConfig(duration_s=spec.duration_s, dt_s=spec.dt_s)
    t = spec.travel
    travel = tr.Travel.from_machine(
        params,
        t.speed_m_s,
        header_lead_m=t.header_lead_m,
        header_only=t.header_only,
        start_m=t.start_m,
    )
    build = CaseBuild(
        name,
        spec,
        params,
        plant,
        tf,
        controller,
        actuator,
        sensor,
        step,
        _terrain(spec.terrain),
        travel,
        design,
        design_tf,
        design_delay,
        design_machine,
    )
    prepare(build.plant, controller, actuator, sensor, step)  # refuses bad periods and delays now
    if spec.experiment == "sine-sweep" and spec.sweep is None:
        raise InputError(
            f"{source}: experiment = 'sine-sweep' needs a [sweep] table (frequencies_hz, amplitude_m)"
        )
    return build


#: Controller period of the sampled designs (Smith, LQG, skyhook) when the scenario sets none, s.
DEFAULT_DESIGN_PERIOD_S = 0.01


def _crop(spec: Scenario) -> CropLayer | None:
    c = spec.crop
    if c is None:
        return None
    fields = c.model_dump()
    # the layer covers the whole run ahead of the sensor, with room to spare
    length = spec.travel.start_m + spec.travel.speed_m_s * spec.duration_s + 50.0
    return CropLayer(**fields, length_m=max(length, 10.0))


#: Seed offsets (from the scenario's sensor seed) of the forward sensor's returns and of
#: its dropouts.
FORWARD_SEED_OFFSET = 1000
DROPOUT_SEED_OFFSET = 5000


def _preview(
    name: str, p: Any, spec: Scenario
) -> TerrainSensor | TerrainMap | ForwardSensor | None:
    seed = spec.sensor.seed
    if name in ("lookahead-sensor", "mpc-preview") and p.forward_sensor != "simple":
        return ForwardSensor(
            p.forward_sensor,
            p.lead_m,
            crop=_crop(spec),
            sample_rate_hz=p.forward_rate_hz,
            returns_per_sweep=1 if p.forward_sensor == "ultrasonic" else p.returns_per_sweep,
            noise_std_m=p.range_noise_std_m,
            window_m=p.ground_window_m,
            dropouts=Dropouts(p.dropout_share, p.dropout_max_gap_s, seed + DROPOUT_SEED_OFFSET),
            seed=seed + FORWARD_SEED_OFFSET,
        )
    if name in ("lookahead-sensor", "mpc-preview"):
        return TerrainSensor(
            p.lead_m,
            p.sample_rate_hz,
            p.noise_std_m,
            p.outlier_rate,
            p.outlier_height_m,
            p.median_window if p.median_window % 2 else p.median_window + 1,
            seed + FORWARD_SEED_OFFSET,
        )
    if name == "lookahead-map":
        return TerrainMap(
            p.map_resolution_m,
            p.map_noise_std_m,
            p.map_bias_m,
            p.gnss_error_std_m,
            p.gnss_correlation_s,
            p.latency_s,
            seed + 2000,
        )
    return None


#: Filter time constant of the body-motion part of the feedforward with the self-measured
#: tire ground, s: less than the preview's 0.1 s, which takes 43 % off the cancellation at
#: the body's 1.37 Hz pitch mode; the quiet self-measured ground allows it (with the forward
#: sensor's noisy reading of the tire ground it does not: there the preview's filter stays).
SELF_MEASURED_BODY_FILTER_S = 0.07


def _body_filter_s(p: Any) -> float:
    if p.body_filter_s is not None:
        return p.body_filter_s
    return SELF_MEASURED_BODY_FILTER_S if p.tire_ground == "self-measured" else p.filter_s


def _design_config(design: Design, c: Any) -> ControllerConfig:
    """The engine's controller for a design: a PI/PID, or a discrete state space."""
    if design.pid is not None:
        pid = design.pid
        return ControllerConfig(
            kind="pid" if pid.kd else "pi",
            kp_m_s_per_m=pid.kp,
            ki_m_s_per_m_s=pid.ki,
            kd_m_s_per_m_per_s=pid.kd,
            derivative_filter_s=pid.derivative_filter_s or c.derivative_filter_s,
            anti_windup=c.anti_windup,
            tracking_time_s=c.tracking_time_s,
            period_s=c.period_s,
        )
    return ControllerConfig.from_statespace(design.statespace)


#: Seed offsets (from the scenario's sensor seed) of the commissioning test's sensor noise
#: and of the self-measured ground's height-sensor and accelerometer noise.
COMMISSIONING_SEED_OFFSET = 4000
SELF_MEASURED_SEED_OFFSET = 3000


def commissioning(build: CaseBuild) -> DelayIdentification:
    """The commissioning test of :mod:`hhc.controllers.commissioning` on the case's machine
    (its plant, actuator and height sensor, as simulated), fitted with the design model."""
    return identify_delay(
        build.plant,
        build.actuator,
        build.sensor,
        build.controller.period_s,
        build.travel,
        build.spec.reference.height_m,
        build.design_tf,
        build.step.dt_s,
        build.spec.sensor.seed + COMMISSIONING_SEED_OFFSET,
    )


def feedforward_series(build: CaseBuild) -> np.ndarray | None:
    """The preview command of a ``lookahead-*`` or ``mpc-preview`` design over the run
    (m/s), or None (:func:`preview_command`)."""
    cmd = preview_command(build)
    return None if cmd is None else cmd[0]


def preview_command(build: CaseBuild) -> tuple[np.ndarray, dict[str, Any]] | None:
    """The preview command over the run (m/s, one value per step) and what it reports, or None.

    The look-ahead command has two parts, each through the plant inverse: the header's own
    preview (the ground ahead of the header, from the preview source) and, on the nonlinear
    machine, minus the header motion the body's pitch and heave will cause, predicted from
    the ground under the tires (self-measured or previewed). The lead is the design delay
    (plus the nominal valve's group delay), or the commissioning test's identified delay.
    ``mpc-preview`` tracks the same target (header ground minus body motion) with the
    preview MPC of :mod:`hhc.controllers.mpc` instead of the inverse.

    The report: ``fallback_share`` (forward sensors with a confidence: the share of the
    time the preview at the horizon is held, so that the feedforward rests and the feedback
    alone acts: :func:`~hhc.controllers.lookahead.preview_fallback`) and, for the MPC, ``mpc_solve_*`` (thread CPU time per QP, s) and
    ``mpc_wall_*`` (wall-clock time, s; on a shared machine it includes preemption).
    """
    design = build.design
    if design is None or design.preview is None or build.terrain is None:
        return None
    t = np.arange(build.step.n_steps + 1) * build.step.dt_s
    x_h = build.travel.positions_m(t)[0]
    dt = build.step.dt_s
    if design.identify_delay:
        # the delay as measured on this machine (transport delay and valve lag together)
        delay, hedge = commissioning(build).delay_s, design.identified_hedge_s
    else:
        # the controller knows its design model and delay, not the true (possibly perturbed) ones
        delay, hedge = build.design_delay_s, design.timing_hedge_s
        if build.actuator.valve:
            # the valve of Eq. (22) lags by its group delay 2 zeta / omega_v at low frequency
            m = build.design_machine
            delay += 2.0 * m.valve_damping / m.valve_omega_rad_s
    v = build.travel.speed_m_s
    info: dict[str, Any] = {}

    def header_at(h: float) -> np.ndarray:
        return preview_targets(design.preview, build.terrain, t, x_h, v, h)

    def command(target_at: Callable[[float], np.ndarray], filter_s: float) -> np.ndarray:
        horizon = delay + feedforward_lead_s(design.inverse, filter_s)
        # the delay is known only within +- hedge: hedge the target over that range
        target = hedged_target(target_at, horizon, min(hedge, horizon))
        return feedforward_command(target, dt, build.design_tf, design.inverse, filter_s)

    body_at: Callable[[float], np.ndarray] | None = None
    if build.spec.plant.kind == "nonlinear" and not build.travel.header_only:
        from hhc.analysis.linearize import linearize

        tires = linearize(build.spec.reference.height_m, build.design_machine).ss[
            "h", ["z_f", "z_f_dot", "z_r", "z_r_dot"]
        ]
        lead, base = build.travel.header_lead_m, build.travel.wheelbase_m

        def body_at(h: float) -> np.ndarray:
            # the same ground reaches the tires later: the header motion the body's pitch and
            # heave will cause, predicted from the ground under the tires
            z = []
            for offset in (-lead, -lead - base):
                previewed = preview_targets(
                    design.preview, build.terrain, t, x_h, v, h, offset_m=offset
                )
                if design.tire_ground is not None:
                    previewed = design.tire_ground.estimate(
                        build.terrain, t, x_h, x_h + v * h + offset, previewed
                    )
                z.append(previewed)
            return body_motion_prediction(tires, z[0], z[1], dt)

    if design.mpc is not None:
        ff = _mpc_command(build, design.mpc, delay, header_at, body_at, info)
    else:
        ff = command(header_at, design.filter_s)
        if body_at is not None:
            body_filter = design.filter_s if design.body_filter_s is None else design.body_filter_s
            ff = ff - command(body_at, body_filter)
    if isinstance(design.preview, ForwardSensor):
        horizon = delay + (
            0.0 if design.mpc else feedforward_lead_s(design.inverse, design.filter_s)
        )
        fallback = preview_fallback(design.preview, build.terrain, t, x_h, v, horizon)
        info["fallback_share"] = float(np.mean(fallback))
        est = design.preview.estimate(build.terrain, t, x_h)
        x0 = float(x_h[0]) + design.preview.lead_m + design.preview.window_m  # type: ignore[operator]
        info["ground_estimate_rms_m"] = est.error_rms_m(build.terrain, x0, float(x_h[-1]))
    return ff, info


def _mpc_command(
    build: CaseBuild,
    settings: MpcSettings,
    delay_s: float,
    header_at: Callable[[float], np.ndarray],
    body_at: Callable[[float], np.ndarray] | None,
    info: dict[str, Any],
) -> np.ndarray:
    """The preview MPC's command over the run, held between controller samples (m/s)."""
    from hhc.analysis.equilibrium import equilibrium

    dt = build.step.dt_s
    n_steps = build.step.n_steps
    period = build.controller.period_s or DEFAULT_DESIGN_PERIOD_S
    every = max(1, round(period / dt))
    period = every * dt
    m = build.design_machine
    l_c0 = equilibrium(build.spec.reference.height_m, m).l_c_m
    mpc = PreviewMpc(
        build.design_tf,
        delay_s,
        period,
        settings,
        velocity_limit_m_s=build.actuator.velocity_limit_m_s,
        stroke_m=(m.l_c_min_m - l_c0, m.l_c_max_m - l_c0),
    )
    samples = np.arange(0, n_steps + 1, every)
    horizons = mpc.n_delay * period + (np.arange(mpc.n) + 1) * mpc.step_s
    targets = np.column_stack([header_at(float(h))[samples] for h in horizons])
    if body_at is not None:
        # one body prediction, at the middle of the horizon, shifted to each horizon (the
        # tires' ground is measured long before: what is known differs little between them)
        mid = float(horizons[mpc.n // 2])
        body = body_at(mid)
        t = np.arange(n_steps + 1) * dt
        for i, h in enumerate(horizons):
            targets[:, i] -= np.interp(t[samples] + h - mid, t, body)
    targets -= targets[0, 0]
    run = mpc.run(targets)
    for key, value in run.solve_stats().items():
        info[f"mpc_solve_{key}"] = value
    for key, value in run.wall_stats().items():
        info[f"mpc_wall_{key}"] = value
    info["mpc_bound_share"] = run.n_bound / max(1, samples.size)
    return np.repeat(run.command_m_s, every)[: n_steps + 1]


def _reference(spec: Scenario):
    r = spec.reference
    if r.step_to_m is None:
        return r.height_m
    return lambda t: np.where(t >= r.step_at_s, r.step_to_m, r.height_m)


def loop_parts(build: CaseBuild) -> tuple[PID, DelayedTF]:
    """The case's P/PI/PID controller as a :class:`PID` and its actuator path A (delay and
    optional valve, velocity command -> cylinder velocity) for the linear analysis."""
    c = build.controller
    pid = PID(
        c.kp_m_s_per_m,
        c.ki_m_s_per_m_s if c.kind != "p" else 0.0,
        c.kd_m_s_per_m_per_s if c.kind == "pid" else 0.0,
        c.derivative_filter_s if c.kind == "pid" and c.kd_m_s_per_m_per_s else 0.0,
    )
    act = velocity_command_path(
        build.machine, "valve" if build.actuator.valve else "delay", delay_s=build.actuator.delay_s
    )
    return pid, act


def linear_loop(build: CaseBuild) -> DelayedTF:
    """The loop C(s) A(s) P(s) the sweep is compared with (A: delay and optional valve)."""
    pid, act = loop_parts(build)
    return act * pid.tf() * build.plant_tf


def _fit_sine(t: np.ndarray, y: np.ndarray, f_hz: float) -> complex:
    w = 2 * np.pi * f_hz
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), t - t.mean()])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(coef[0], coef[1])  # y ~ Im(X e^{jwt}) with X = a + j b


def _run_sweep(build: CaseBuild, progress: Progress | None) -> SweepResult:
    sw = build.spec.sweep
    h0 = build.spec.reference.height_m
    freqs = np.asarray(sw.frequencies_hz, dtype=float)
    loop_tf = linear_loop(build)
    gains, phases, div = [], [], []
    for i, f in enumerate(freqs):
        settle = max(sw.settle_cycles / f, sw.settle_min_s)
        duration = settle + sw.measure_cycles / f
        step = StepConfig(
            duration_s=round(duration / build.step.dt_s) * build.step.dt_s, dt_s=build.step.dt_s
        )
        loop = prepare(build.plant, build.controller, build.actuator, build.sensor, step)
        amp = sw.amplitude_m
        res = loop.run(
            lambda t, f=f, amp=amp: h0 + amp * np.sin(2 * np.pi * f * t),
            seed=build.spec.sensor.seed,
            band_m=build.spec.band_m,
        )
        if res.diverged:
            div.append(res.diverged_at_s)
            gains.append(np.nan)
            phases.append(np.nan)
        else:
            div.append(None)
            keep = res.t_s >= step.duration_s - sw.measure_cycles / f
            x_out = _fit_sine(res.t_s[keep], res.h_m[keep], f)
            x_in = _fit_sine(res.t_s[keep], res.h_ref_m[keep], f)
            ratio = x_out / x_in
            gains.append(20 * np.log10(abs(ratio)))
            phases.append(np.degrees(np.angle(ratio)))
        if progress:
            progress(build.name, i + 1, len(freqs))
    # the linear closed loop on a dense grid that contains the sweep frequencies
    dense = np.unique(np.concatenate([freqs, np.geomspace(freqs.min(), freqs.max(), 600)]))
    t_dense = loop_tf.freqresp(2 * np.pi * dense)
    t_dense = t_dense / (1 + t_dense)
    phase_dense = np.degrees(np.unwrap(np.angle(t_dense)))
    at = np.searchsorted(dense, freqs)
    lin_phase = phase_dense[at]
    # put the simulated phase on the same branch as the linear one
    sim_phase = lin_phase + ((np.asarray(phases) - lin_phase + 180.0) % 360.0 - 180.0)
    return SweepResult(
        freqs,
        np.asarray(gains),
        sim_phase,
        20 * np.log10(np.abs(t_dense[at])),
        lin_phase,
        tuple(div),
        dense,
        20 * np.log10(np.abs(t_dense)),
        phase_dense,
    )


def run_scenario(
    scenario: Scenario,
    source: str = "scenario",
    progress: Progress | None = None,
    overrides: dict[str, Any] | None = None,
    only: str | None = None,
    design_basis: Scenario | None = None,
) -> ScenarioResult:
    """Build every case first (so bad input fails before any run), then run them in order.

    ``overrides`` are dotted keys applied on top of every case (``hhc simulate --set``);
    ``only`` names the one case to run; ``design_basis`` see :func:`build_case`.
    """
    specs = scenario.case_specs(source, overrides)
    if only is not None:
        names = [name for name, _ in specs]
        if only not in names:
            raise InputError(f"{source}: case {only!r} not found; expected one of {names}")
        specs = [(name, spec) for name, spec in specs if name == only]
    builds = [build_case(name, spec, source, design_basis) for name, spec in specs]
    results = []
    for b in builds:
        if b.spec.experiment == "sine-sweep":
            results.append(CaseResult(b.name, b, sweep=_run_sweep(b, progress)))
        else:
            loop = prepare(b.plant, b.controller, b.actuator, b.sensor, b.step)
            cmd = preview_command(b)
            extra = {} if cmd is None else {"feedforward_m_s": cmd[0]}
            res = loop.run(
                _reference(b.spec),
                b.terrain,
                b.travel,
                seed=b.spec.sensor.seed,
                band_m=b.spec.band_m,
                **extra,
            )
            results.append(
                CaseResult(b.name, b, result=res, preview=None if cmd is None else cmd[1])
            )
            if progress:
                progress(b.name, 1, 1)
    return ScenarioResult(scenario, results)
