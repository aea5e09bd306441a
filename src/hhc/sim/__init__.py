"""Closed-loop fixed-step simulation with an exact transport delay (Sections III-A, IV, V).

Plants: Eq. (20), Eqs. (17)-(19) or any linear SISO system, and the nonlinear model of
Eqs. (1)-(16) (:class:`NonlinearPlant`). Controllers: P with dead zone, PI/PID, and
discrete LTI controllers (:meth:`ControllerConfig.from_statespace`), plus a feedforward
command (``Loop.run(feedforward_m_s=...)``).
"""

from hhc.sim.config import ActuatorConfig, AutoStep, ControllerConfig, SensorConfig, StepConfig
from hhc.sim.engine import Loop, as_plant, prepare, simulate
from hhc.sim.kernel import numba_threads
from hhc.sim.plant import (
    PLANT_LINEAR_RK4,
    PLANT_LINEAR_ZOH,
    PLANT_NONLINEAR_RK4,
    LinearPlant,
    NonlinearPlant,
    linearized,
    published,
)
from hhc.sim.result import BatchResult, RunMetrics, SimulationResult, Strikes

__all__ = [
    "ActuatorConfig",
    "ControllerConfig",
    "SensorConfig",
    "StepConfig",
    "AutoStep",
    "Loop",
    "prepare",
    "simulate",
    "as_plant",
    "numba_threads",
    "LinearPlant",
    "NonlinearPlant",
    "PLANT_NONLINEAR_RK4",
    "published",
    "linearized",
    "PLANT_LINEAR_ZOH",
    "PLANT_LINEAR_RK4",
    "SimulationResult",
    "RunMetrics",
    "Strikes",
    "BatchResult",
]
