"""From a validated scenario case to the engine's parts: the terrain (and crop), the preview
sources with their seeds, and the named controller designed for its basis
(:func:`hhc.scenarios.case.build_case` puts them together)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from hhc import terrain as tr
from hhc.controllers.design import Design, design_controller
from hhc.controllers.forward_sensor import Dropouts, ForwardSensor
from hhc.controllers.lookahead import SelfMeasuredGround, TerrainMap, TerrainSensor
from hhc.controllers.registry import design_entry
from hhc.controllers.vibration import HeaderVibration
from hhc.errors import InputError
from hhc.scenarios.schema import ControllerSpec, CropSpec, PreviewSpec, Scenario
from hhc.sim import ControllerConfig
from hhc.terrain.crop import CropLayer

if TYPE_CHECKING:
    from hhc.scenarios.case import DesignBasis

__all__ = [
    "COMMISSIONING_SEED_OFFSET",
    "DROPOUT_SEED_OFFSET",
    "MAP_PREVIEW_SEED_OFFSET",
    "SELF_MEASURED_BODY_FILTER_S",
    "SELF_MEASURED_SEED_OFFSET",
    "SENSOR_PREVIEW_SEED_OFFSET",
    "bare_ground_sensor",
    "header_vibration",
    "self_measured_ground",
]

#: Seed offsets (from the scenario's sensor seed) of the look-ahead sensor's and the terrain
#: map's noise, of the self-measured ground's height-sensor and accelerometer noise and of
#: the commissioning test's sensor noise.
SENSOR_PREVIEW_SEED_OFFSET = 1000
MAP_PREVIEW_SEED_OFFSET = 2000
SELF_MEASURED_SEED_OFFSET = 3000
COMMISSIONING_SEED_OFFSET = 4000
#: Seed offset of the forward sensor's dropouts (lidar / ultrasonic).
DROPOUT_SEED_OFFSET = 5000

#: Filter time constant of the body-motion part of the feedforward with the self-measured
#: tire ground, s: less than the preview's 0.1 s, which takes 43 % off the cancellation at
#: the body's 1.37 Hz pitch mode; the quiet self-measured ground allows it (with the forward
#: sensor's noisy reading of the tire ground it does not: there the preview's filter stays).
SELF_MEASURED_BODY_FILTER_S = 0.07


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


def _crop(spec: Scenario) -> CropLayer | None:
    """The scenario's crop layer, long enough for the run ahead of the sensor (None: bare).

    A terrain CSV with crop columns carries its crop (:func:`hhc.terrain.read_terrain_csv`):
    then there is a crop layer whether or not the scenario has a ``[crop]`` table, and the
    table (else its defaults) sets what the file does not give."""
    profile = None
    if spec.terrain.kind == "csv":
        terrain = _terrain(spec.terrain)
        profile = terrain.crop if isinstance(terrain, tr.SampledTerrain) else None
    c = spec.crop
    if c is None and profile is None:
        return None
    length = spec.travel.start_m + spec.travel.speed_m_s * spec.duration_s + 50.0
    fields = (c if c is not None else CropSpec()).model_dump()
    return CropLayer(**fields, length_m=max(length, 10.0), profile=profile)


def bare_ground_sensor(p: PreviewSpec, seed: int) -> TerrainSensor:
    """The forward sensor that sees bare ground, from the scenario's preview settings (the
    median window made odd) and the scenario's sensor seed."""
    return TerrainSensor(
        p.lead_m,
        p.sample_rate_hz,
        p.noise_std_m,
        p.outlier_rate,
        p.outlier_height_m,
        p.median_window if p.median_window % 2 else p.median_window + 1,
        seed + SENSOR_PREVIEW_SEED_OFFSET,
    )


def _preview(
    name: str, p: PreviewSpec, spec: Scenario
) -> TerrainSensor | TerrainMap | ForwardSensor | None:
    seed = spec.sensor.seed
    forward = design_entry(name).preview == "sensor"
    if forward and p.forward_sensor != "simple":
        return ForwardSensor(
            p.forward_sensor,
            p.lead_m,
            crop=_crop(spec),
            sample_rate_hz=p.forward_rate_hz,
            returns_per_sweep=1 if p.forward_sensor == "ultrasonic" else p.returns_per_sweep,
            noise_std_m=p.range_noise_std_m,
            window_m=p.ground_window_m,
            dropouts=Dropouts(p.dropout_share, p.dropout_max_gap_s, seed + DROPOUT_SEED_OFFSET),
            seed=seed + SENSOR_PREVIEW_SEED_OFFSET,
        )
    if forward:
        return bare_ground_sensor(p, seed)
    if name == "lookahead-map":
        return TerrainMap(
            p.map_resolution_m,
            p.map_noise_std_m,
            p.map_bias_m,
            p.gnss_error_std_m,
            p.gnss_correlation_s,
            p.latency_s,
            seed + MAP_PREVIEW_SEED_OFFSET,
        )
    return None


def _body_filter_s(p: PreviewSpec) -> float:
    if p.body_filter_s is not None:
        return p.body_filter_s
    return SELF_MEASURED_BODY_FILTER_S if p.tire_ground == "self-measured" else p.filter_s


def _design_config(design: Design, c: ControllerSpec) -> ControllerConfig:
    """The engine's controller for a design: a PI/PID, or a discrete state space (with the
    design's anti-windup unless ``controller.anti_windup = "none"``)."""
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
    config = ControllerConfig.from_statespace(design.statespace)
    if c.anti_windup == "none":
        return config  # the design's state evolves linearly whatever the actuator does
    # the applied (limited) command drives the design's model and back-calculates its
    # integrator (tracking time: its integral time)
    return dataclasses.replace(config, lti_anti_windup=design.anti_windup_gain())


def _design(spec: Scenario, basis: DesignBasis, source: str) -> Design:
    c = spec.controller
    assert c.design is not None
    settings = c.design_settings()
    if "inverse" in settings:  # the look-ahead feedforward: the preview table's settings
        settings.update(inverse=c.preview.inverse, filter_s=c.preview.filter_s)
    if c.ms_max is not None and "ms_max" not in settings:
        raise InputError(
            f"{source}: controller.ms_max = {c.ms_max!r}: design {c.design!r} is not tuned "
            "for a peak sensitivity; expected no ms_max"
        )
    try:
        design = design_controller(
            c.design,
            basis.tf,
            basis.delay_s,
            preview=_preview(c.design, c.preview, spec),
            **settings,
        )
    except InputError:
        raise  # bad input of its own (a terrain CSV's crop columns): it names itself
    except (ValueError, RuntimeError) as err:
        raise InputError(f"{source}: controller.design = {c.design!r}: {err}") from None
    if design.preview is None:
        return design
    p = c.preview
    tire_ground = None
    if p.tire_ground == "self-measured":
        tire_ground = self_measured_ground(
            spec,
            p,
            spec.sensor.seed,
            vibration=header_vibration(spec),
            notch_hz=p.accel_notch_hz,
        )
    return dataclasses.replace(
        design,
        identify_delay=p.identify_delay,
        identified_hedge_s=p.identified_hedge_s,
        tire_ground=tire_ground,
        body_filter_s=_body_filter_s(p),
    )


def header_vibration(spec: Scenario) -> HeaderVibration | None:
    """The scenario's header vibration at the accelerometer (its ``[vibration]``), or None."""
    v = spec.vibration
    if v is None:
        return None
    return HeaderVibration(
        v.knife_frequency_hz,
        v.knife_accel_m_s2,
        v.second_harmonic,
        v.wander_share,
        v.broadband_rms_m_s2,
        seed=v.seed,
    )


def self_measured_ground(
    spec: Scenario, p: PreviewSpec, seed: int, **options: Any
) -> SelfMeasuredGround:
    """The self-measured tire ground from the scenario's height sensor and the preview's
    accelerometer settings; its noise seeded ``seed`` + :data:`SELF_MEASURED_SEED_OFFSET`;
    ``options`` (``vibration``, ``notch_hz``) as :class:`SelfMeasuredGround` takes them."""
    s = spec.sensor
    return SelfMeasuredGround(
        s.noise_std_m,
        s.period_s or spec.dt_s,
        p.accel_noise_m_s2_rt_hz,
        p.ground_crossover_hz,
        seed + SELF_MEASURED_SEED_OFFSET,
        **options,
    )


def _gains_config(c: ControllerSpec) -> ControllerConfig:
    return ControllerConfig(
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
