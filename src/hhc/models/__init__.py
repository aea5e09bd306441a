"""Plant and actuator models as python-control objects (no I/O, no plotting)."""

from hhc.models.delayed import DelayedTF, as_delayed
from hhc.models.hydraulics import actuator, valve_dynamics, velocity_command_path
from hhc.models.linearized import linearized_plant
from hhc.models.published import published_plant

__all__ = [
    "DelayedTF",
    "as_delayed",
    "actuator",
    "valve_dynamics",
    "velocity_command_path",
    "linearized_plant",
    "published_plant",
]
