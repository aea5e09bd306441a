"""How the linearized plant of Eqs. (17)-(20) changes with the header height set point.

The paper linearizes about one equilibrium (Table II) and notes (Section III-A) that the
behaviour varies with the header position. This study linearizes the nonlinear model of
:mod:`hhc.models.multibody` at a list of header heights and tabulates the poles, zeros and
gains of the plant from dl_c/dt to h.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhc.analysis.linearize import linearize
from hhc.params.machine import MachineParams

__all__ = ["OperatingPointStudy", "operating_point_study"]


def _upper(roots) -> tuple[complex, ...]:
    return tuple(sorted((complex(r) for r in roots if complex(r).imag > 1e-9), key=abs))


@dataclass(frozen=True)
class OperatingPointStudy:
    """Poles, zeros and gains of the velocity-input plant at several header heights.

    Attributes
    ----------
    heights_m
        Header height set points, m.
    l_c_m
        Equilibrium cylinder lengths, m.
    poles, zeros
        Per height, the upper-half-plane poles and zeros (1/s), sorted by frequency.
    hf_gain
        High-frequency gain (Eq. 20's 3.5832 at the paper's point), m/m.
    lf_gain
        Low-frequency gain of s P(s), m of height per m of cylinder travel (Eq. 20: 6.27).
    """

    heights_m: tuple[float, ...]
    l_c_m: tuple[float, ...]
    poles: tuple[tuple[complex, ...], ...]
    zeros: tuple[tuple[complex, ...], ...]
    hf_gain: tuple[float, ...]
    lf_gain: tuple[float, ...]

    def to_rows(self) -> list[dict[str, float]]:
        """One dict per height: frequencies (Hz) and damping ratios of each pole and zero pair."""
        rows = []
        for k, height in enumerate(self.heights_m):
            row = {"height_m": height, "l_c_m": self.l_c_m[k],
                   "hf_gain": self.hf_gain[k], "lf_gain": self.lf_gain[k]}
            for label, roots in (("pole", self.poles[k]), ("zero", self.zeros[k])):
                for i, r in enumerate(roots, start=1):
                    row[f"{label}{i}_hz"] = abs(r) / (2 * np.pi)
                    row[f"{label}{i}_damping"] = -r.real / abs(r)
            rows.append(row)
        return rows


def operating_point_study(heights_m=None, params: MachineParams | None = None) -> OperatingPointStudy:
    """Linearize at each header height (default 0.1 m to 1.0 m in 0.1 m steps).

    Raises
    ------
    hhc.errors.InputError
        If a height is outside the reachable range.
    """
    params = params or MachineParams()
    heights = np.linspace(0.1, 1.0, 10) if heights_m is None else np.atleast_1d(heights_m)
    out = {"l_c": [], "poles": [], "zeros": [], "hf": [], "lf": []}
    for h in heights:
        lin = linearize(float(h), params, actuator="velocity")
        out["l_c"].append(lin.operating_point.l_c_m)
        out["poles"].append(_upper(lin.poles))
        out["zeros"].append(_upper(lin.zeros))
        out["hf"].append(lin.hf_gain)
        out["lf"].append(lin.lf_gain)
    return OperatingPointStudy(
        heights_m=tuple(float(h) for h in heights),
        l_c_m=tuple(out["l_c"]),
        poles=tuple(out["poles"]),
        zeros=tuple(out["zeros"]),
        hf_gain=tuple(out["hf"]),
        lf_gain=tuple(out["lf"]),
    )
