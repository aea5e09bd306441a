"""The scenario file: what a simulated field run or test-bed experiment is made of.

A scenario is a TOML file validated here (pydantic, unknown keys and NaN/inf refused). It
names a plant, an actuator, a sensor, a controller, a reference, a terrain and the travel
over it, and optionally several ``[[cases]]`` that each change some keys (dotted paths,
the same mechanism as ``hhc simulate --set key=value``). Shipped scenarios carry a
version in their file name (``paper-blocks-v1.toml``): a change of behaviour makes a new
version, never a silent edit.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from hhc.controllers.design import Design
from hhc.controllers.lookahead import SelfMeasuredGround, TerrainMap, TerrainSensor
from hhc.controllers.registry import design_entry
from hhc.controllers.vibration import HeaderVibration
from hhc.errors import InputError
from hhc.models.plants import PLANT_KINDS
from hhc.scenarios.keys import apply_overrides, parse_override, validation_message
from hhc.sim.config import DEFAULT_TOL_M, TOL_RANGE_M, ControllerConfig, check_tol
from hhc.terrain.crop import CropLayer

__all__ = [
    "Scenario",
    "ScenarioCase",
    "TerrainSpec",
    "parse_scenario",
    "apply_overrides",
    "parse_override",
    "validation_message",
]


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, strict=True)


PositiveFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]


def _known_plant(kind: str) -> str:
    if kind != "auto" and kind not in PLANT_KINDS:
        raise ValueError("one of " + ", ".join(repr(k) for k in ("auto", *PLANT_KINDS)))
    return kind


class PlantSpec(_Spec):
    """``published`` (Eq. 20), ``linearized`` (Eqs. 17-19), ``nonlinear`` (Eqs. 1-16, started
    at the static equilibrium of the reference height; the tires feel the terrain unless
    ``travel.header_only``), ``testbed`` (Fig. 5: G/s), ``auto`` (``published`` for the paper
    combine's mechanics, else ``nonlinear``) or a kind registered with
    :func:`hhc.models.plants.register_plant_kind`."""

    kind: Annotated[str, AfterValidator(_known_plant)] = "published"
    zero_damping: float | None = Field(
        default=None,
        gt=0,
        lt=1,
        description="what-if for kind = 'published': both zero pairs of Eq. (20) at this damping ratio "
        "(Eq. 20: 0.114 and 0.089), at their own natural frequencies",
    )

    @field_validator("zero_damping")
    @classmethod
    def _published_only(cls, value: float | None, info: ValidationInfo) -> float | None:
        kind = info.data.get("kind")
        if value is not None and kind != "published":
            raise ValueError(
                f"plant.kind = 'published' with it (not {kind!r}): the what-if moves Eq. (20)'s zeros"
            )
        return value


class ActuatorSpec(_Spec):
    """Valve and cylinder (Eqs. 21-23). Unset limits mean none."""

    delay_s: NonNegFloat | None = Field(
        default=None, description="transport delay T, s; default the machine's delay_s"
    )
    valve: bool = Field(default=False, description="include the second-order valve of Eq. (22)")
    current_limit_a: PositiveFloat | None = None
    velocity_limit_m_s: PositiveFloat | None = None
    dead_band_a: NonNegFloat = 0.0


class SensorSpec(_Spec):
    period_s: PositiveFloat | None = None
    noise_std_m: NonNegFloat = 0.0
    lowpass_cutoff_hz: PositiveFloat | None = None
    seed: int = Field(default=0, ge=0, description="seed of the sensor noise")


def _default(cls: type, name: str) -> Any:
    """The default of field ``name`` of the dataclass ``cls``: the one home of that default."""
    return cls.__dataclass_fields__[name].default  # type: ignore[attr-defined]


class PreviewSpec(_Spec):
    """Look-ahead preview sources (used by the ``lookahead-*`` designs). The defaults are
    those of :class:`~hhc.controllers.lookahead.TerrainSensor`, ``TerrainMap``,
    ``SelfMeasuredGround`` and :class:`~hhc.controllers.design.Design`, except that a
    scenario runs the commissioning test (``identify_delay``) unless told not to."""

    lead_m: NonNegFloat = _default(TerrainSensor, "lead_m")
    sample_rate_hz: PositiveFloat = _default(TerrainSensor, "sample_rate_hz")
    noise_std_m: NonNegFloat = _default(TerrainSensor, "noise_std_m")
    outlier_rate: float = Field(default=_default(TerrainSensor, "outlier_rate"), ge=0, le=1)
    outlier_height_m: NonNegFloat = _default(TerrainSensor, "outlier_height_m")
    median_window: int = Field(default=_default(TerrainSensor, "median_window"), ge=1)
    map_resolution_m: PositiveFloat = _default(TerrainMap, "resolution_m")
    map_noise_std_m: NonNegFloat = _default(TerrainMap, "noise_std_m")
    map_bias_m: float = Field(default=_default(TerrainMap, "bias_m"), gt=-1, lt=1)
    gnss_error_std_m: NonNegFloat = _default(TerrainMap, "gnss_error_std_m")
    gnss_correlation_s: PositiveFloat = _default(TerrainMap, "gnss_correlation_s")
    latency_s: NonNegFloat = _default(TerrainMap, "latency_s")
    inverse: Literal["kinematic", "full"] = _default(Design, "inverse")
    filter_s: PositiveFloat = _default(Design, "filter_s")
    #: commissioning test: the controller measures its machine's effective delay
    identify_delay: bool = True
    identified_hedge_s: NonNegFloat = _default(Design, "identified_hedge_s")
    #: ground under the tires: "self-measured" (height sensor + header accelerometer) or "preview"
    tire_ground: Literal["self-measured", "preview"] = "self-measured"
    accel_noise_m_s2_rt_hz: NonNegFloat = _default(SelfMeasuredGround, "accel_noise_m_s2_rt_hz")
    ground_crossover_hz: PositiveFloat = _default(SelfMeasuredGround, "crossover_hz")
    #: filter of the body-motion part, s; None: 0.07 with the self-measured ground, else filter_s
    body_filter_s: PositiveFloat | None = None
    #: the forward sensor (hhc.controllers.forward_sensor): "simple" (bare ground, stubble
    #: outliers, running median: the keys above), "lidar" or "ultrasonic" (returns on the
    #: crop of [crop], ground extracted in distance with a confidence)
    forward_sensor: Literal["simple", "lidar", "ultrasonic"] = "simple"
    #: lidar sweeps / ultrasonic readings per second, Hz; None: the kind's default (25 / 20)
    forward_rate_hz: PositiveFloat | None = None
    #: lidar returns per sweep; None: 60 (ultrasonic: always 1)
    returns_per_sweep: int | None = Field(default=None, ge=1)
    #: range noise of the lidar / ultrasonic, m; None: the kind's default (0.02 / 0.01)
    range_noise_std_m: NonNegFloat | None = None
    #: travel window of the ground extraction, m; None: the kind's default (1.0 / 2.0)
    ground_window_m: PositiveFloat | None = None
    #: share of the time the forward sensor gives no readings, in gaps of up to dropout_max_gap_s
    dropout_share: float = Field(default=0.0, ge=0, lt=1)
    dropout_max_gap_s: PositiveFloat = 1.0
    #: notch the header accelerometer at this knife frequency before integrating it, Hz
    accel_notch_hz: PositiveFloat | None = None


def _known_design(name: str) -> str:
    design_entry(name)  # a ValueError names the registered designs
    return name


#: A design name of :data:`hhc.controllers.registry.DESIGNS`.
DesignName = Annotated[str, AfterValidator(_known_design)]


class MpcSpec(_Spec):
    """The preview MPC of ``mpc-preview`` (:class:`hhc.controllers.mpc.MpcSettings`); unset
    keys take the registry's defaults (:mod:`hhc.controllers.registry`)."""

    step_s: PositiveFloat | None = None
    preview_s: PositiveFloat | None = None
    rate_weight_s2: PositiveFloat | None = None
    velocity_share: float | None = Field(default=None, gt=0, le=1)
    #: false: the unconstrained LQ-preview variant of the same cost
    constrained: bool | None = None


class ControllerSpec(_Spec):
    """P (with dead zone), PI or PID by gains, or a named ``design`` (see
    :mod:`hhc.controllers.design`); the output is a cylinder velocity command (m/s)."""

    design: DesignName | None = None
    preview: PreviewSpec = PreviewSpec()
    mpc: MpcSpec = MpcSpec()
    kind: Literal["p", "pi", "pid"] = _default(ControllerConfig, "kind")
    kp_m_s_per_m: NonNegFloat = _default(ControllerConfig, "kp_m_s_per_m")
    ki_m_s_per_m_s: NonNegFloat = _default(ControllerConfig, "ki_m_s_per_m_s")
    kd_m_s_per_m_per_s: NonNegFloat = _default(ControllerConfig, "kd_m_s_per_m_per_s")
    derivative_filter_s: NonNegFloat = _default(ControllerConfig, "derivative_filter_s")
    dead_zone_m: NonNegFloat = _default(ControllerConfig, "dead_zone_m")
    anti_windup: Literal["clamping", "back-calculation", "none"] = _default(
        ControllerConfig, "anti_windup"
    )
    tracking_time_s: PositiveFloat = _default(ControllerConfig, "tracking_time_s")
    period_s: PositiveFloat | None = Field(
        default=None,
        description="controller period, s (None: continuous gains; a sampled design takes "
        "its registry default)",
    )
    ms_max: PositiveFloat | None = Field(
        default=None,
        description="peak sensitivity bound of the tuned designs (None: registry default)",
    )

    def design_settings(self) -> dict[str, Any]:
        """The named design's settings: its registry defaults, updated by this table.

        Examples
        --------
        >>> ControllerSpec(design="smith", ms_max=1.8).design_settings()
        {'ms_max': 1.8, 'period_s': 0.01}
        """
        if self.design is None:
            return {}
        entry = design_entry(self.design)
        given = {"period_s": self.period_s, "ms_max": self.ms_max, **self.mpc.model_dump()}
        return {k: given[k] if given.get(k) is not None else v for k, v in entry.defaults.items()}


class ReferenceSpec(_Spec):
    """Header height set point above the ground, m; a step from ``height_m`` to ``step_to_m``."""

    height_m: float = Field(default=0.2, ge=-1, le=5)
    step_to_m: float | None = Field(default=None, ge=-1, le=5)
    step_at_s: NonNegFloat = 1.0


class FlatTerrain(_Spec):
    kind: Literal["flat"] = "flat"


class BlocksTerrain(_Spec):
    """Trapezoidal test blocks (Figs. 13-15); geometry chosen, the paper gives none."""

    kind: Literal["blocks"]
    height_m: float = Field(default=0.2, gt=-2, lt=2)
    ramp_length_m: PositiveFloat = 1.0
    top_length_m: NonNegFloat = 2.0
    spacing_m: PositiveFloat = 10.0
    count: int = Field(default=3, ge=1)
    start_m: float = 5.0


class StepTerrain(_Spec):
    kind: Literal["step"]
    height_m: float = Field(gt=-2, lt=2)
    at_m: float = 0.0


class RampTerrain(_Spec):
    kind: Literal["ramp"]
    height_m: float = Field(gt=-5, lt=5)
    length_m: PositiveFloat
    start_m: float = 0.0


class SineTerrain(_Spec):
    kind: Literal["sine"]
    amplitude_m: float = Field(gt=-2, lt=2)
    wavelength_m: PositiveFloat
    start_m: float = 0.0


class SweptSineTerrain(_Spec):
    kind: Literal["swept-sine"]
    amplitude_m: float = Field(gt=-2, lt=2)
    start_cycles_m: PositiveFloat
    end_cycles_m: PositiveFloat
    length_m: PositiveFloat
    start_m: float = 0.0


class IsoTerrain(_Spec):
    """ISO 8608 random roughness of ``road_class`` (A-H), seeded."""

    kind: Literal["iso8608"]
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = "C"
    length_m: PositiveFloat = 500.0
    seed: int = Field(default=0, ge=0)
    dx_m: PositiveFloat = 0.05


class CsvTerrain(_Spec):
    """A measured profile: CSV with distance and elevation columns (units in the header)."""

    kind: Literal["csv"]
    path: str = Field(description="the CSV file; a relative path is relative to the scenario file")
    distance_unit: str | None = None
    elevation_unit: str | None = None
    beyond_end: Literal["error", "hold"] = Field(
        default="error",
        description="a run whose header would pass the profile's last distance is an error, "
        "or 'hold': the last elevation is held beyond it",
    )


TerrainSpec = Annotated[
    FlatTerrain
    | BlocksTerrain
    | StepTerrain
    | RampTerrain
    | SineTerrain
    | SweptSineTerrain
    | IsoTerrain
    | CsvTerrain,
    Field(discriminator="kind"),
]


class TravelSpec(_Spec):
    """Constant ground speed over the terrain."""

    speed_m_s: NonNegFloat = 1.0
    header_only: bool = Field(
        default=True,
        description="tires on level ground, only the header follows the terrain (the block test)",
    )
    header_lead_m: NonNegFloat = 3.0
    start_m: float = 0.0


class SineSweepSpec(_Spec):
    """Closed-loop sine sweeps of the reference on level ground (Fig. 9)."""

    frequencies_hz: list[PositiveFloat] = Field(min_length=1)
    amplitude_m: PositiveFloat = 0.01
    settle_cycles: int = Field(default=4, ge=1)
    measure_cycles: int = Field(default=6, ge=1)
    settle_min_s: NonNegFloat = 20.0


class CropSpec(_Spec):
    """Standing crop over the ground (:class:`hhc.terrain.crop.CropLayer`, its defaults), seeded."""

    mean_height_m: float = Field(default=_default(CropLayer, "mean_height_m"), ge=0, le=5)
    height_std_m: NonNegFloat = _default(CropLayer, "height_std_m")
    correlation_m: PositiveFloat = _default(CropLayer, "correlation_m")
    ground_return_share: float = Field(
        default=_default(CropLayer, "ground_return_share"), ge=0, le=1
    )
    density_gain: NonNegFloat = _default(CropLayer, "density_gain")
    min_ground_return_share: float = Field(
        default=_default(CropLayer, "min_ground_return_share"), ge=0, le=1
    )
    stubble_height_m: NonNegFloat = _default(CropLayer, "stubble_height_m")
    stubble_share: float = Field(default=_default(CropLayer, "stubble_share"), ge=0, le=1)
    seed: int = Field(default=0, ge=0)


class VibrationSpec(_Spec):
    """Vibration at the header accelerometer (:class:`hhc.controllers.vibration.HeaderVibration`,
    its defaults)."""

    knife_frequency_hz: PositiveFloat = _default(HeaderVibration, "knife_frequency_hz")
    knife_accel_m_s2: NonNegFloat = _default(HeaderVibration, "knife_accel_m_s2")
    second_harmonic: NonNegFloat = _default(HeaderVibration, "second_harmonic")
    wander_share: NonNegFloat = _default(HeaderVibration, "wander_share")
    broadband_rms_m_s2: NonNegFloat = _default(HeaderVibration, "broadband_rms_m_s2")
    seed: int = Field(default=0, ge=0)


class ScenarioCase(_Spec):
    """A named variant: ``set`` maps dotted keys to new values."""

    name: str = Field(min_length=1)
    description: str = ""
    set: dict[str, Any] = Field(default_factory=dict)


#: The value of ``duration_s`` that drives a CSV terrain to its end.
PROFILE = "profile"
#: The value of ``dt_s`` that chooses the step from ``tol_m`` (:mod:`hhc.sim.step_size`).
AUTO = "auto"
#: ``dt_s`` of a scenario with ``dt_s = "auto"`` until a case is built: the sample period of
#: what needs one before the step is known (a CSV profile's whole-step duration, the
#: self-measured ground of a sensor without period_s) and of the size checks, s.
AUTO_GRID_S = 0.001


class Scenario(_Spec):
    """One validated scenario (see the module docstring)."""

    #: whether ``duration_s`` came from ``duration_s = "profile"`` (kept for the cases)
    _duration_from_profile: bool = PrivateAttr(default=False)
    #: whether ``dt_s`` came from ``dt_s = "auto"`` (kept for the cases; see :attr:`dt_auto`)
    _dt_auto: bool = PrivateAttr(default=False)

    name: str = Field(min_length=1)
    version: int = Field(ge=1)
    description: str = ""
    experiment: Literal["time", "sine-sweep"] = "time"
    duration_s: PositiveFloat = Field(
        default=60.0,
        description='run length, s; "profile" in the file: drive a CSV terrain to its end '
        "(last distance - travel.start_m) / travel.speed_m_s",
    )
    dt_s: PositiveFloat = Field(
        default=0.001,
        description='integration step, s; "auto": the largest step whose estimated max error '
        "in h against the continuous loop is <= tol_m (step doubling over the whole run, "
        "about 9 runs at the chosen step)",
    )
    tol_m: float | None = Field(
        default=None,
        ge=TOL_RANGE_M[0],
        le=TOL_RANGE_M[1],
        description=f"max error in h for dt_s = 'auto', m (unset: {DEFAULT_TOL_M:g}); only "
        "with dt_s = 'auto'",
    )
    band_m: PositiveFloat = 0.05
    machine: dict[str, Any] = Field(default_factory=dict)
    plant: PlantSpec = PlantSpec()
    actuator: ActuatorSpec = ActuatorSpec()
    sensor: SensorSpec = SensorSpec()
    controller: ControllerSpec = ControllerSpec()
    reference: ReferenceSpec = ReferenceSpec()
    terrain: TerrainSpec = FlatTerrain()
    travel: TravelSpec = TravelSpec()
    sweep: SineSweepSpec | None = None
    crop: CropSpec | None = None
    vibration: VibrationSpec | None = None
    cases: list[ScenarioCase] = Field(default_factory=list)

    @property
    def dt_auto(self) -> bool:
        """True for ``dt_s = "auto"``: the case builder chooses the step from
        :attr:`tol` (``dt_s`` holds :data:`AUTO_GRID_S` until then)."""
        return self._dt_auto

    @property
    def tol(self) -> float:
        """The tolerance of ``dt_s = "auto"``: ``tol_m``, or the default, m."""
        return DEFAULT_TOL_M if self.tol_m is None else self.tol_m

    def case_spec(
        self,
        source: str = "scenario",
        overrides: dict[str, Any] | None = None,
        case: str | None = None,
    ) -> tuple[str, Scenario]:
        """(name, scenario) of one case, by name (default: the last case)."""
        specs = dict(self.case_specs(source, overrides))
        name = case or list(specs)[-1]
        if name not in specs:
            raise InputError(f"{source}: case {name!r} not found; expected one of {list(specs)}")
        return name, specs[name]

    def case_specs(
        self, source: str = "scenario", overrides: dict[str, Any] | None = None
    ) -> list[tuple[str, Scenario]]:
        """(name, scenario with the case's keys applied) for every case; the scenario
        itself, under its own name, when it has none. ``overrides`` (``--set``) are applied
        after each case's own keys, so the command line wins."""
        base = self.model_dump(exclude={"cases"})
        if self._duration_from_profile:  # each case drives its own profile at its own speed
            base["duration_s"] = PROFILE
        if self._dt_auto:  # each case chooses its own step
            base["dt_s"] = AUTO
        if not self.cases:
            if not overrides:
                return [(self.name, self)]
            return [(self.name, parse_scenario(apply_overrides(base, overrides, source), source))]
        out = []
        for case in self.cases:
            label = f"{source}, case '{case.name}'"
            data = apply_overrides(apply_overrides(base, case.set, label), overrides or {}, label)
            out.append((case.name, parse_scenario(data, label)))
        return out


def parse_scenario(data: dict[str, Any], source: str = "scenario") -> Scenario:
    """Validate a scenario mapping; bad input raises :class:`InputError` (one line)."""
    dt = data.get("dt_s")
    dt_auto = dt == AUTO
    if isinstance(dt, str) and not dt_auto:
        raise InputError(
            f"{source}: key 'dt_s' = {dt!r}: expected a step in s (a number > 0) or 'auto' "
            "(chosen from tol_m)"
        )
    if data.get("tol_m") is not None:  # the full range in the message, NaN and inf too
        try:
            check_tol(data["tol_m"], "key 'tol_m'")
        except InputError as err:
            raise InputError(f"{source}: {err}") from None
    if dt_auto:
        data = {**data, "dt_s": AUTO_GRID_S}
    from_profile = data.get("duration_s") == PROFILE
    if from_profile:
        data = {**data, "duration_s": _profile_duration(data, source)}
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    scenario._duration_from_profile = from_profile
    scenario._dt_auto = dt_auto
    if scenario.tol_m is not None and not dt_auto:
        raise InputError(
            f"{source}: key 'tol_m' = {scenario.tol_m:g} with dt_s = {scenario.dt_s:g} s: "
            "expected dt_s = 'auto' (tol_m chooses the step) or no tol_m"
        )
    if dt_auto and scenario.experiment != "time":
        raise InputError(
            f"{source}: key 'dt_s' = 'auto' with experiment = {scenario.experiment!r}: "
            "expected a time experiment (a sine sweep's runs take a fixed dt_s in s)"
        )
    from hhc.resources import check_scenario_size

    check_scenario_size(scenario, source)  # steps and samples, before anything is allocated
    return scenario


def _profile_duration(data: dict[str, Any], source: str) -> float:
    """The run length that drives the header over a CSV terrain to its last distance, s."""
    try:  # the rest of the scenario first: terrain, travel and step as validated
        trial = Scenario.model_validate({**data, "duration_s": 1.0})
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    terrain, travel = trial.terrain, trial.travel
    if not isinstance(terrain, CsvTerrain):
        raise InputError(
            f"{source}: key 'duration_s' = 'profile' with terrain.kind = {terrain.kind!r}: "
            "expected a CSV terrain (terrain.kind = 'csv') to take the length from, or a "
            "duration in s"
        )
    if travel.speed_m_s <= 0:
        raise InputError(
            f"{source}: key 'duration_s' = 'profile' at travel.speed_m_s = "
            f"{travel.speed_m_s:g}: expected a speed > 0 m/s to drive the profile"
        )
    from hhc.terrain.measured import read_terrain_csv

    profile = read_terrain_csv(
        terrain.path, distance_unit=terrain.distance_unit, elevation_unit=terrain.elevation_unit
    )
    end_m = float(profile.distance_m[-1])
    length_m = end_m - travel.start_m
    if length_m <= 0:
        raise InputError(
            f"{source}: key 'duration_s' = 'profile': the profile ends at {end_m:g} m, before "
            f"travel.start_m = {travel.start_m:g} m; expected a start inside the profile"
        )
    # whole steps that keep the header on the profile (1e-9: 300 m at 3 m/s is 100 s)
    steps = math.floor(length_m / travel.speed_m_s / trial.dt_s + 1e-9)
    return steps * trial.dt_s
