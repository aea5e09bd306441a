"""Travel over a profile: the ground under the header tip, front tire and rear tire in time.

Section V's block test and field runs need, from one ground profile z(x), the ground seen
at three points of the machine moving at ground speed v:

- the header tip, ``header_lead_m`` ahead of the front axle (the paper does not give it;
  3.0 m is chosen as a typical cutting-platform overhang and is a parameter);
- the front tire (axle);
- the rear tire, a wheelbase a + b (Table I) behind the front one.

So a ground feature reaches the header tip first, the front tire ``header_lead_m / v``
later and the rear tire a further ``wheelbase_m / v`` later. At t = 0 the header tip is at
``start_m``. In ``header_only`` mode (the paper's block test, Fig. 13: the combine drives on
level concrete beside the blocks) only the header's ground follows the profile; the tires
see level ground at 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hhc.errors import InputError
from hhc.params.machine import MachineParams
from hhc.terrain.profiles import Terrain

__all__ = ["Travel", "GroundSeries", "DEFAULT_HEADER_LEAD_M"]

#: Chosen: header tip ahead of the front axle, m (not in the paper; typical platform overhang).
DEFAULT_HEADER_LEAD_M = 3.0


@dataclass(frozen=True, eq=False)
class GroundSeries:
    """Ground under the three contact points at times ``t_s`` (all arrays of one length, m)."""

    t_s: np.ndarray
    x_header_m: np.ndarray
    z_header_m: np.ndarray
    z_front_m: np.ndarray
    z_rear_m: np.ndarray


@dataclass(frozen=True)
class Travel:
    """Constant-speed travel of the machine over a profile.

    Attributes
    ----------
    speed_m_s : float
        Ground speed v, m/s (>= 0).
    header_lead_m : float
        Header tip ahead of the front axle, m (chosen: 3.0).
    wheelbase_m : float
        Front to rear axle, m (a + b of Table I: 3.3).
    header_only : bool
        Tires on level ground (the block test of Section V).
    start_m : float
        Header tip position at t = 0, m.
    """

    speed_m_s: float
    header_lead_m: float = DEFAULT_HEADER_LEAD_M
    wheelbase_m: float = 3.3
    header_only: bool = False
    start_m: float = 0.0

    def __post_init__(self) -> None:
        for name, value, low in (
            ("speed_m_s", self.speed_m_s, 0.0),
            ("header_lead_m", self.header_lead_m, 0.0),
            ("wheelbase_m", self.wheelbase_m, 0.0),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= low):
                raise InputError(f"{name} = {value!r}: expected a finite number >= {low:g}")
        if not math.isfinite(self.start_m):
            raise InputError(f"start_m = {self.start_m!r}: expected a finite number")

    @classmethod
    def from_machine(
        cls,
        params: MachineParams,
        speed_m_s: float,
        *,
        header_lead_m: float = DEFAULT_HEADER_LEAD_M,
        header_only: bool = False,
        start_m: float = 0.0,
    ) -> Travel:
        """Travel with the wheelbase a + b of ``params``."""
        return cls(speed_m_s, header_lead_m, params.wheelbase_m, header_only, start_m)

    def positions_m(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_header, x_front, x_rear) at ``t_s``, m."""
        x_h = self.start_m + self.speed_m_s * np.asarray(t_s, dtype=float)
        x_f = x_h - self.header_lead_m
        return x_h, x_f, x_f - self.wheelbase_m

    def ground(self, terrain: Terrain, t_s: np.ndarray) -> GroundSeries:
        """The ground under header tip, front and rear tire at ``t_s``."""
        t = np.asarray(t_s, dtype=float)
        x_h, x_f, x_r = self.positions_m(t)
        z_h = np.asarray(terrain.elevation_m(x_h), dtype=float)
        if self.header_only:
            z_f = np.zeros_like(t)
            z_r = np.zeros_like(t)
        else:
            z_f = np.asarray(terrain.elevation_m(x_f), dtype=float)
            z_r = np.asarray(terrain.elevation_m(x_r), dtype=float)
        return GroundSeries(t, x_h, z_h, z_f, z_r)
