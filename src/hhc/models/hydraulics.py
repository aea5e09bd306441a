"""Eqs. (21)-(23): the electro-hydraulic sub-system (valve current -> cylinder velocity).

- Eq. (21): steady valve flow Q = K sqrt(dp) I_in.
- Eq. (22): the valve's second-order dynamics between current and flow; normalised here to
  unit static gain, omega_v^2 / (s^2 + 2 zeta_v omega_v s + omega_v^2).
- Eq. (23): the simplified actuator dl_c/dt(t) = k_hydr I_in(t - T), a pure delay.

Both actuator models map valve current (A) to cylinder velocity (m/s) and carry the delay
exactly as a :class:`~hhc.models.delayed.DelayedTF`.
"""

from __future__ import annotations

import math
from typing import Literal

import control

from hhc.models.delayed import DelayedTF
from hhc.params.machine import MachineParams

__all__ = [
    "ActuatorKind",
    "valve_static_flow_m3_s",
    "valve_dynamics",
    "actuator",
    "velocity_command_path",
]

ActuatorKind = Literal["delay", "valve"]


def valve_static_flow_m3_s(
    current_a: float, pressure_drop_pa: float, flow_coefficient: float
) -> float:
    """Eq. (21): Q = K sqrt(dp) I_in, in m^3/s for K in m^3/(s A sqrt(Pa))."""
    if pressure_drop_pa < 0 or not math.isfinite(pressure_drop_pa):
        raise ValueError(
            f"pressure_drop_pa = {pressure_drop_pa!r}: expected a finite number >= 0 Pa"
        )
    return flow_coefficient * math.sqrt(pressure_drop_pa) * current_a


def valve_dynamics(params: MachineParams) -> control.TransferFunction:
    """Eq. (22) with unit static gain: omega_v^2 / (s^2 + 2 zeta_v omega_v s + omega_v^2)."""
    w = params.valve_omega_rad_s
    return control.tf([w * w], [1.0, 2.0 * params.valve_damping * w, w * w])


def actuator(
    params: MachineParams, kind: ActuatorKind = "delay", delay_s: float | None = None
) -> DelayedTF:
    """Valve current I_in (A) -> cylinder velocity dl_c/dt (m/s).

    ``kind="delay"`` is Eq. (23), k_hydr e^{-sT}; ``kind="valve"`` puts the valve of
    Eq. (22) in series with the same delay. ``delay_s`` overrides the machine's T.
    """
    delay = params.delay_s if delay_s is None else delay_s
    gain = control.tf([params.k_hydr_m_s_A], [1.0])
    if kind == "delay":
        return DelayedTF(gain, delay)
    if kind == "valve":
        return DelayedTF(gain * valve_dynamics(params), delay)
    raise ValueError(f"actuator kind = {kind!r}: expected 'delay' or 'valve'")


def velocity_command_path(
    params: MachineParams, kind: ActuatorKind = "delay", delay_s: float | None = None
) -> DelayedTF:
    """Cylinder velocity command (m/s) -> actual velocity (m/s).

    The gains of Eqs. (30)-(31) command a cylinder velocity; the controller's current is
    that command divided by k_hydr (``tests/reference/README.md``), so k_hydr cancels and only the delay and
    the valve dynamics remain.

    Examples
    --------
    >>> import hhc
    >>> path = hhc.velocity_command_path(hhc.MachineParams(), "delay")
    >>> path.delay_s
    0.3
    """
    return actuator(params, kind, delay_s) * (1.0 / params.k_hydr_m_s_A)
