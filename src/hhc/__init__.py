"""hhc: combine harvester header height control.

The main entry points are importable from the top level (loaded on first use, so that
``import hhc`` stays fast)::

    import hhc
    P = hhc.published_plant()                       # Eq. (20), a control.TransferFunction
    r = hhc.analyze_loop(P, hhc.PI_EQ30, hhc.velocity_command_path(hhc.MachineParams()), "Eq. 30")
    res = hhc.simulate("published", hhc.ControllerConfig(), reference_m=0.1)
    scenario, source = hhc.load_scenario("paper-blocks")
    case = hhc.scenario_case(scenario, source)      # built once: plant, controller, terrain
    hhc.run_case(case).summary()

Examples
--------
>>> import hhc
>>> round(hhc.analyze_loop(hhc.published_plant(), hhc.PI_EQ30,
...       hhc.velocity_command_path(hhc.MachineParams()), "Eq. 30").bandwidth_hz, 2)
0.18
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: name -> module that defines it
_EXPORTS = {
    # plants
    "published_plant": "hhc.models.published",
    "make_plant": "hhc.models.plants",
    "PlantModel": "hhc.models.plants",
    "velocity_command_path": "hhc.models.hydraulics",
    # machine
    "MachineParams": "hhc.params.machine",
    "load_machine": "hhc.params.io",
    # controllers and the limits analysis
    "PID": "hhc.controllers.pid",
    "PI_EQ30": "hhc.controllers.pid",
    "PI_EQ31": "hhc.controllers.pid",
    "design_controller": "hhc.controllers.design",
    "analyze_loop": "hhc.analysis.limits",
    "LoopReport": "hhc.analysis.limits",
    "limits_study": "hhc.analysis.limits",
    # simulation
    "simulate": "hhc.sim.engine",
    "ControllerConfig": "hhc.sim.config",
    "StepConfig": "hhc.sim.config",
    "SimulationResult": "hhc.sim.result",
    # scenarios: build a case once, run it
    "load_scenario": "hhc.scenarios",
    "scenario_case": "hhc.scenarios.case",
    "build_case": "hhc.scenarios.case",
    "Case": "hhc.scenarios.case",
    "run_case": "hhc.scenarios.runner",
    "run_scenario": "hhc.scenarios.runner",
    "CaseResult": "hhc.scenarios.runner",
    "ScenarioResult": "hhc.scenarios.runner",
}

__all__ = [
    "__version__",
    "published_plant",
    "make_plant",
    "PlantModel",
    "velocity_command_path",
    "MachineParams",
    "load_machine",
    "PID",
    "PI_EQ30",
    "PI_EQ31",
    "design_controller",
    "analyze_loop",
    "LoopReport",
    "limits_study",
    "simulate",
    "ControllerConfig",
    "StepConfig",
    "SimulationResult",
    "load_scenario",
    "scenario_case",
    "build_case",
    "Case",
    "run_case",
    "run_scenario",
    "CaseResult",
    "ScenarioResult",
]

if TYPE_CHECKING:
    from hhc.analysis.limits import LoopReport, analyze_loop, limits_study
    from hhc.controllers.design import design_controller
    from hhc.controllers.pid import PI_EQ30, PI_EQ31, PID
    from hhc.models.hydraulics import velocity_command_path
    from hhc.models.plants import PlantModel, make_plant
    from hhc.models.published import published_plant
    from hhc.params.io import load_machine
    from hhc.params.machine import MachineParams
    from hhc.scenarios import load_scenario
    from hhc.scenarios.case import Case, build_case, scenario_case
    from hhc.scenarios.runner import CaseResult, ScenarioResult, run_case, run_scenario
    from hhc.sim.config import ControllerConfig, StepConfig
    from hhc.sim.engine import simulate
    from hhc.sim.result import SimulationResult


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'hhc' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
