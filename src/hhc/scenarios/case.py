"""A case, built once: the plant, the controller designed once, actuator, sensor, terrain, travel.

:func:`build_case` turns one validated case of a scenario into a frozen :class:`Case`; every
check runs there, before anything is simulated. Studies then vary the case without going
back through the scenario file: :meth:`Case.with_speed` (a ground-speed search),
:meth:`Case.perturbed` (a robustness sample: another machine, the same controller) and
:meth:`Case.with_band`. The controller is designed once, for :attr:`Case.basis` (the plant
model and delay the design was made for), and kept by every variant.

The experiments that run a case are :mod:`hhc.scenarios.time_run` (the time run over the
terrain) and :mod:`hhc.scenarios.sine_sweep` (the closed-loop Bode plot of Fig. 9).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import control

from hhc import terrain as tr
from hhc.controllers.design import Design, LoopFigures
from hhc.controllers.pid import PID
from hhc.errors import InputError
from hhc.models.delayed import DelayedTF
from hhc.models.hydraulics import velocity_command_path
from hhc.models.plants import PlantModel, make_plant
from hhc.params.io import machine_from_mapping
from hhc.params.machine import MachineParams
from hhc.scenarios.parts import (
    _design,
    _design_config,
    _gains_config,
    _terrain,
)
from hhc.scenarios.schema import Scenario
from hhc.sim import ActuatorConfig, ControllerConfig, SensorConfig, StepConfig, prepare
from hhc.sim.plant import LinearPlant, NonlinearPlant, for_simulation
from hhc.sim.step_size import StepChoice

__all__ = [
    "Case",
    "DesignBasis",
    "build_case",
    "build_cases",
    "scenario_case",
]

SimPlant = LinearPlant | NonlinearPlant


@dataclass(frozen=True, eq=False)
class DesignBasis:
    """What the controller was designed for: the plant model and the transport delay.

    A perturbed case (:meth:`Case.perturbed`) keeps its nominal basis: the perturbations are
    what the controller does not know.
    """

    plant: PlantModel
    delay_s: float

    @property
    def tf(self) -> control.TransferFunction:
        return self.plant.tf

    @property
    def machine(self) -> MachineParams:
        return self.plant.machine

    @cached_property
    def tire_paths(self) -> control.StateSpace:
        """Linear paths from the ground under the tires (z_f, z_f_dot, z_r, z_r_dot) to the
        header height, at the design's operating point (for the body-motion feedforward)."""
        from hhc.analysis.linearize import linearize

        ss = linearize(self.plant.height_m, self.machine).ss
        return ss["h", ["z_f", "z_f_dot", "z_r", "z_r_dot"]]


@dataclass(frozen=True, eq=False)
class Case:
    """One case of a scenario, ready to run (see the module docstring).

    ``plant`` is the factory's model (``plant.tf`` the python-control transfer function the
    analysis uses; for the nonlinear model its linearization); ``sim_plant`` what the
    kernel integrates. ``spec`` is the validated scenario the case was built from; the
    variants change the objects, not ``spec``.

    Examples
    --------
    >>> import hhc
    >>> scenario, source = hhc.load_scenario("paper-blocks")
    >>> case = hhc.scenario_case(scenario, source, {"controller.design": "pi-eq30"})
    >>> faster = case.with_speed(3.0)  # same controller, no redesign
    >>> faster.design is case.design, faster.travel.speed_m_s
    (True, 3.0)
    >>> stiff = case.perturbed({"k_f_N_m": 1.5e6}, delay_s=0.4)  # the machine, not the design
    >>> stiff.machine.k_f_N_m, stiff.actuator.delay_s, stiff.basis.delay_s
    (1500000.0, 0.4, 0.3)
    """

    name: str
    spec: Scenario
    machine: MachineParams
    plant: PlantModel
    sim_plant: SimPlant
    controller: ControllerConfig
    actuator: ActuatorConfig
    sensor: SensorConfig
    step: StepConfig
    terrain: tr.Terrain | None
    travel: tr.Travel
    design: Design | None
    basis: DesignBasis
    band_m: float
    #: how ``step.dt_s`` was chosen (``dt_s = "auto"``), or None for a fixed step. The
    #: variants (:meth:`with_speed`, :meth:`perturbed`) keep the step and this record: the
    #: estimate is of the case as built.
    step_choice: StepChoice | None = None

    @property
    def plant_tf(self) -> control.TransferFunction:
        """The plant's transfer function (cylinder velocity -> height)."""
        return self.plant.tf

    @property
    def seed(self) -> int:
        """Seed of the sensor noise (the other noise streams are offsets from it)."""
        return self.spec.sensor.seed

    @property
    def height_m(self) -> float:
        """Header height set point, m."""
        return self.spec.reference.height_m

    @property
    def pid(self) -> PID:
        """The case's P/PI/PID gains as a :class:`~hhc.controllers.pid.PID` (for a
        sampled design: the gains of its engine config, unused by the analysis)."""
        c = self.controller
        return PID(
            c.kp_m_s_per_m,
            c.ki_m_s_per_m_s if c.kind != "p" else 0.0,
            c.kd_m_s_per_m_per_s if c.kind == "pid" else 0.0,
            c.derivative_filter_s if c.kind == "pid" and c.kd_m_s_per_m_per_s else 0.0,
        )

    @property
    def actuator_path(self) -> DelayedTF:
        """Velocity command -> cylinder velocity: the delay and, if the case has it, the
        valve of Eq. (22) (k_hydr cancels)."""
        return velocity_command_path(
            self.machine, "valve" if self.actuator.valve else "delay", delay_s=self.actuator.delay_s
        )

    def loop_figures(self) -> LoopFigures:
        """Stability, bandwidths, Ms and delay margin of the case's feedback loop on its
        plant model, the delay exact: the same analysis whether the controller is a named
        design or the scenario's gains."""
        design = self.design or Design("gains", "the scenario's gains", pid=self.pid)
        return design.figures(self.plant.tf, self.actuator.delay_s, actuator=self.actuator_path)

    def with_speed(self, speed_m_s: float, duration_s: float | None = None) -> Case:
        """The same case at another ground speed (and run length), controller kept."""
        t = self.spec.travel
        travel = tr.Travel.from_machine(
            self.machine,
            speed_m_s,
            header_lead_m=t.header_lead_m,
            header_only=t.header_only,
            start_m=t.start_m,
        )
        step = self.step
        if duration_s is not None:
            step = dataclasses.replace(step, duration_s=duration_s)
        new = dataclasses.replace(self, travel=travel, step=step)
        if "commissioned" in self.__dict__:  # the standing machine's test does not move
            new.__dict__["commissioned"] = self.__dict__["commissioned"]
        return new

    def with_band(self, band_m: float) -> Case:
        """The same case with another error band (m) for its metrics."""
        return dataclasses.replace(self, band_m=band_m)

    def perturbed(
        self,
        machine: Mapping[str, Any] | None = None,
        *,
        delay_s: float | None = None,
        valve: bool | None = None,
    ) -> Case:
        """Another machine under the same controller: ``machine`` changes machine keys,
        ``delay_s`` and ``valve`` the actuator. The design and its basis are kept."""
        params = machine_from_mapping(machine or {}, source="perturbation", base=self.machine)
        plant = make_plant(
            self.plant.kind, params, self.plant.height_m, warn=False, **self.plant.options
        )
        a = self.spec.actuator
        actuator = ActuatorConfig.from_machine(
            params,
            delay_s=self.actuator.delay_s if delay_s is None else delay_s,
            valve=self.actuator.valve if valve is None else valve,
            current_limit_a=self.actuator.current_limit_a,
            velocity_limit_m_s=self.actuator.velocity_limit_m_s,
            dead_band_a=a.dead_band_a,
        )
        t = self.spec.travel
        travel = tr.Travel.from_machine(
            params,
            self.travel.speed_m_s,
            header_lead_m=t.header_lead_m,
            header_only=t.header_only,
            start_m=t.start_m,
        )
        return dataclasses.replace(
            self,
            machine=params,
            plant=plant,
            sim_plant=for_simulation(plant),
            actuator=actuator,
            travel=travel,
        )

    @cached_property
    def commissioned(self) -> Any:
        """The commissioning test on this case's machine (see :mod:`hhc.scenarios.time_run`)."""
        from hhc.scenarios.time_run import commissioning

        return commissioning(self)


def build_case(name: str, spec: Scenario, source: str = "scenario", *, warn: bool = True) -> Case:
    """Turn one validated case into a :class:`Case`; every check runs before any simulation.

    A named ``controller.design`` is designed here, once, for the case's plant model and
    delay. ``warn``: a :class:`~hhc.models.plants.PlantWarning` names machine keys the
    plant ignores. With ``dt_s = "auto"`` the step is chosen here, once, after the checks
    (:func:`choose_case_step`); the case carries it in ``step`` and ``step_choice``.

    Examples
    --------
    >>> from hhc.scenarios import load_scenario
    >>> from hhc.scenarios.case import build_case
    >>> scenario, source = load_scenario("paper-blocks")
    >>> name, spec = scenario.case_spec(source, case="case3-combine-delay")
    >>> case = build_case(name, spec, source)
    >>> case.plant.kind, case.actuator.delay_s, case.travel.speed_m_s
    ('nonlinear', 0.3, 1.5)
    >>> case.with_speed(3.0).travel.speed_m_s
    3.0
    """
    return choose_case_step(_checked_case(name, spec, source, warn=warn), source)


def _checked_case(name: str, spec: Scenario, source: str, *, warn: bool = True) -> Case:
    """The case with every check done and its step not yet chosen (``dt_s = "auto"``:
    the largest candidate step, see :func:`choose_case_step`)."""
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
    plant = make_plant(
        spec.plant.kind,
        params,
        spec.reference.height_m,
        warn=warn,
        **({"zero_damping": spec.plant.zero_damping} if spec.plant.kind == "published" else {}),
    )
    sim_plant = for_simulation(plant)
    basis = DesignBasis(plant, actuator.delay_s)
    c = spec.controller
    design = None if c.design is None else _design(spec, basis, source)
    controller = _gains_config(c) if design is None else _design_config(design, c)
    s = spec.sensor
    sensor = SensorConfig(
        period_s=s.period_s, noise_std_m=s.noise_std_m, lowpass_cutoff_hz=s.lowpass_cutoff_hz
    )
    step = StepConfig(duration_s=spec.duration_s, dt_s=spec.dt_s)
    if spec.dt_auto:  # checked against the largest candidate (the delay, the periods)
        step = StepConfig(
            duration_s=spec.duration_s,
            dt_s=_step_bounds(spec, controller, actuator, sensor, design, source)[0],
        )
    t = spec.travel
    travel = tr.Travel.from_machine(
        params,
        t.speed_m_s,
        header_lead_m=t.header_lead_m,
        header_only=t.header_only,
        start_m=t.start_m,
    )
    terrain = _terrain(spec.terrain)
    if spec.terrain.kind == "csv" and isinstance(terrain, tr.SampledTerrain):
        from hhc.terrain.measured import check_within_profile

        check_within_profile(
            terrain, t.start_m, t.speed_m_s, spec.duration_s, spec.terrain.beyond_end, source
        )
    case = Case(
        name,
        spec,
        params,
        plant,
        sim_plant,
        controller,
        actuator,
        sensor,
        step,
        terrain,
        travel,
        design,
        basis,
        spec.band_m,
    )
    prepare(sim_plant, controller, actuator, sensor, step)  # refuses bad periods and delays now
    if spec.experiment == "sine-sweep" and spec.sweep is None:
        raise InputError(
            f"{source}: experiment = 'sine-sweep' needs a [sweep] table (frequencies_hz, amplitude_m)"
        )
    return case


def _step_bounds(
    spec: Scenario,
    controller: ControllerConfig,
    actuator: ActuatorConfig,
    sensor: SensorConfig,
    design: Design | None,
    source: str,
) -> tuple[float, float]:
    """(largest candidate, smallest step allowed) of a case with ``dt_s = "auto"``, s:
    candidates divide the duration, the controller's, sensor's and MPC's periods and the
    reference step's time."""
    from hhc.sim.step_size import step_bounds

    extra = {}
    r = spec.reference
    if r.step_to_m is not None and r.step_at_s > 0.0:
        extra["reference.step_at_s"] = r.step_at_s
    if design is not None and design.mpc is not None:
        extra["controller.mpc period"] = design.mpc.period_s
    try:
        return step_bounds(spec.duration_s, controller, actuator, sensor, extra_multiples=extra)
    except InputError as err:
        raise InputError(f"{source}: {err}") from None


def choose_case_step(case: Case, source: str = "scenario") -> Case:
    """The case at the step chosen from ``tol_m`` (``dt_s = "auto"``; else ``case``).

    The whole time run of the case (reference, terrain, feedforward, sensor noise: what
    :func:`hhc.scenarios.time_run.run_time` runs) is made at the candidate steps by
    :func:`hhc.sim.step_size.choose_step`; the step found is kept in ``step`` and the record
    in ``step_choice``.
    """
    spec = case.spec
    if not spec.dt_auto or case.step_choice is not None:
        return case
    from hhc.scenarios.time_run import run_time
    from hhc.sim.step_size import SWITCH_MARGIN, assumed_order, choose_step, switches

    top, low = _step_bounds(spec, case.controller, case.actuator, case.sensor, case.design, source)
    smooth = (
        spec.terrain.kind == "flat"
        and spec.reference.step_to_m is None
        and (case.design is None or case.design.preview is None)
    )
    order = assumed_order(
        case.controller,
        case.actuator,
        smooth_inputs=smooth,
        nonlinear=isinstance(case.sim_plant, NonlinearPlant),
    )

    def at(dt_s: float) -> Case:
        return dataclasses.replace(case, step=dataclasses.replace(case.step, dt_s=dt_s))

    try:
        choice = choose_step(
            lambda dt: run_time(at(dt)),
            top,
            spec.tol,
            max_order=order,
            dt_min_s=low,
            margin=SWITCH_MARGIN if switches(case.controller, case.actuator) else 1.0,
        )
    except InputError as err:
        raise InputError(f"{source}, case {case.name!r}: {err}") from None
    return dataclasses.replace(at(choice.dt_s), step_choice=choice)


def build_cases(
    scenario: Scenario,
    source: str = "scenario",
    overrides: dict[str, Any] | None = None,
    only: str | None = None,
) -> list[Case]:
    """Every case of ``scenario`` (or the one named ``only``), built before any runs.

    ``overrides`` are dotted keys applied on top of every case (``hhc simulate --set``).
    """
    specs = scenario.case_specs(source, overrides)
    if only is not None:
        names = [name for name, _ in specs]
        if only not in names:
            raise InputError(f"{source}: case {only!r} not found; expected one of {names}")
        specs = [(name, spec) for name, spec in specs if name == only]
    checked = [_checked_case(name, spec, source) for name, spec in specs]  # all checks first
    return [choose_case_step(case, source) for case in checked]


def scenario_case(
    scenario: Scenario,
    source: str = "scenario",
    overrides: dict[str, Any] | None = None,
    case: str | None = None,
) -> Case:
    """One case of ``scenario`` by name (default: its last case), built.

    Examples
    --------
    >>> import hhc
    >>> scenario, source = hhc.load_scenario("paper-blocks")
    >>> hhc.scenario_case(scenario, source).name
    'case3-combine-delay'
    """
    name, spec = scenario.case_spec(source, overrides, case)
    return build_case(name, spec, source)
