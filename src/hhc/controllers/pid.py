"""PI/PID controllers for loop analysis (Eqs. 30-31).

The controller output is a cylinder velocity command in m/s per m of height error: the
gains of Eqs. (30)-(31) act on P_com(s) directly (``tests/reference/README.md``); the valve current is the
command divided by k_hydr.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control

from hhc import paper

__all__ = ["PID", "PI_EQ30", "PI_EQ31"]


@dataclass(frozen=True)
class PID:
    """C(s) = kp + ki/s + kd s/(tau_d s + 1).

    kp in (m/s)/m, ki in (m/s)/(m s), kd in (m/s)/(m/s); ``derivative_filter_s`` is the
    time constant tau_d of the derivative filter (needed when kd > 0).

    Examples
    --------
    >>> import hhc
    >>> hhc.PID(0.1482, 0.018).tf().num[0][0]
    array([0.1482, 0.018 ])
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    derivative_filter_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "derivative_filter_s"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value!r}: expected a finite number")
        if self.kd and self.derivative_filter_s <= 0:
            raise ValueError(
                f"derivative_filter_s = {self.derivative_filter_s!r}: expected > 0 s when kd != 0"
            )

    def tf(self) -> control.TransferFunction:
        """The controller as a python-control transfer function (error m -> command m/s)."""
        s = control.tf("s")
        c = control.tf([self.kp], [1.0])
        if self.ki:
            c = c + self.ki / s
        if self.kd:
            c = c + self.kd * s / (self.derivative_filter_s * s + 1)
        return control.tf(c, inputs="e", outputs="l_c_dot_cmd")


#: Eq. (30): kp = 0.1482, ki = 0.018, tuned for the 0.3 s delay.
PI_EQ30 = PID(paper.EQ30_KP, paper.EQ30_KI)
#: Eq. (31): kp = 0.1482, ki = 1, used without delay (cases 1-2 of Fig. 15).
PI_EQ31 = PID(paper.EQ31_KP, paper.EQ31_KI)
