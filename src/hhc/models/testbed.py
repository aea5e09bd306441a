"""The hydraulic test bed of Section III-A (Fig. 5): the header on a rigid foundation.

The foundation pile is the reaction wall, so there is no pitch or heave: with a flow-control
valve the cylinder velocity sets the header height through the linkage kinematics alone,

    h(s) / l_c_dot(s) = G / s,

with G the kinematic gain dh/dl_c at the operating point. By default G is the low-frequency
gain of s P_com(s) of Eq. (20), 6.27 m/m: the same linkage, without the body dynamics.
This is the plant of the Fig. 7 step test and of case 1 of Fig. 15.
"""

from __future__ import annotations

import math

import control
import numpy as np

from hhc.models.published import published_plant

__all__ = ["testbed_plant", "eq20_kinematic_gain"]


def eq20_kinematic_gain() -> float:
    """lim_{s->0} s P_com(s) of Eq. (20): m of height per m of cylinder stroke (6.2687)."""
    p = published_plant()
    num = np.asarray(p.num[0][0], dtype=float)
    den = np.asarray(p.den[0][0], dtype=float)
    return float(num[-1] / den[-2])


def testbed_plant(gain_m_m: float | None = None) -> control.TransferFunction:
    """G / s from cylinder velocity (m/s) to header height (m); G defaults to Eq. (20)'s 6.27."""
    g = eq20_kinematic_gain() if gain_m_m is None else float(gain_m_m)
    if not math.isfinite(g) or g <= 0:
        raise ValueError(f"gain_m_m = {gain_m_m!r}: expected a finite number > 0 (m/m)")
    return control.tf([g], [1.0, 0.0], inputs="l_c_dot", outputs="h", name="test bed")
