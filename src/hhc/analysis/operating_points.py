"""How the linearized plant of Eqs. (17)-(20) changes with the header height set point.

The paper linearizes about one equilibrium (Table II) and notes (Section III-A) that the
behaviour varies with the header position. This study linearizes the nonlinear model of
:mod:`hhc.models.multibody` at a list of header heights and tabulates the poles, zeros and
gains of the plant from dl_c/dt to h, and the limits they imply: the bandwidth, peak
sensitivity and delay margin of the PI of Eq. (30) with the machine's delay at each height.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hhc.analysis.limits import analyze_loop
from hhc.analysis.linearize import linearize
from hhc.controllers.pid import PI_EQ30
from hhc.models.hydraulics import velocity_command_path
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
    bandwidth_hz, bandwidth_3db_hz, ms, delay_margin_s
        Limits of the PI of Eq. (30) with the machine's delay on each linearization
        (definitions of :mod:`hhc.analysis.limits`).
    """

    heights_m: tuple[float, ...]
    l_c_m: tuple[float, ...]
    poles: tuple[tuple[complex, ...], ...]
    zeros: tuple[tuple[complex, ...], ...]
    hf_gain: tuple[float, ...]
    lf_gain: tuple[float, ...]
    bandwidth_hz: tuple[float, ...]
    bandwidth_3db_hz: tuple[float, ...]
    ms: tuple[float, ...]
    delay_margin_s: tuple[float, ...]

    def to_rows(self) -> list[dict[str, float]]:
        """One dict per height: frequencies (Hz) and damping ratios of each pole and zero pair."""
        rows = []
        for k, height in enumerate(self.heights_m):
            row = {
                "height_m": height,
                "l_c_m": self.l_c_m[k],
                "hf_gain": self.hf_gain[k],
                "lf_gain": self.lf_gain[k],
                "pi_eq30_bandwidth_hz": self.bandwidth_hz[k],
                "pi_eq30_bandwidth_3db_hz": self.bandwidth_3db_hz[k],
                "pi_eq30_ms": self.ms[k],
                "pi_eq30_delay_margin_s": self.delay_margin_s[k],
            }
            for label, roots in (("pole", self.poles[k]), ("zero", self.zeros[k])):
                for i, r in enumerate(roots, start=1):
                    row[f"{label}{i}_hz"] = abs(r) / (2 * np.pi)
                    row[f"{label}{i}_damping"] = -r.real / abs(r)
            rows.append(row)
        return rows

    def plot(self, **kwargs):
        """Poles, zeros, gains and limits against height (see :mod:`hhc.plotting.operating_points`)."""
        from hhc.plotting.operating_points import plot_operating_points

        return plot_operating_points(self, **kwargs)


def operating_point_study(
    heights_m=None, params: MachineParams | None = None
) -> OperatingPointStudy:
    """Linearize at each header height (default 0.1 m to 1.0 m in 0.1 m steps).

    Raises
    ------
    hhc.errors.InputError
        If a height is outside the reachable range.
    """
    params = params or MachineParams()
    heights = np.linspace(0.1, 1.0, 10) if heights_m is None else np.atleast_1d(heights_m)
    out: dict[str, list[Any]] = {
        k: [] for k in ("l_c", "poles", "zeros", "hf", "lf", "bw", "bw3", "ms", "dm")
    }
    act = velocity_command_path(params)
    for h in heights:
        lin = linearize(float(h), params, actuator="velocity")
        out["l_c"].append(lin.operating_point.l_c_m)
        out["poles"].append(_upper(lin.poles))
        out["zeros"].append(_upper(lin.zeros))
        out["hf"].append(lin.hf_gain)
        out["lf"].append(lin.lf_gain)
        rep = analyze_loop(lin.plant, PI_EQ30, act, f"PI-eq30 at {h:g} m")
        out["bw"].append(rep.bandwidth_hz)
        out["bw3"].append(rep.bandwidth_3db_hz)
        out["ms"].append(rep.ms)
        out["dm"].append(rep.delay_margin_s)
    return OperatingPointStudy(
        heights_m=tuple(float(h) for h in heights),
        l_c_m=tuple(out["l_c"]),
        poles=tuple(out["poles"]),
        zeros=tuple(out["zeros"]),
        hf_gain=tuple(out["hf"]),
        lf_gain=tuple(out["lf"]),
        bandwidth_hz=tuple(out["bw"]),
        bandwidth_3db_hz=tuple(out["bw3"]),
        ms=tuple(out["ms"]),
        delay_margin_s=tuple(out["dm"]),
    )
