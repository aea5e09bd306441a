"""Root locus of the delay-free loop under proportional control (Section IV-B, Fig. 10).

It shows that closed-loop poles cannot move far from the open-loop poles: with the
lightly damped zeros next to them, even kp = 150 leaves pole pairs beside the zeros.
The locus also shows what the paper leaves unsaid: the 1.4 Hz pole pair swings through
the right half plane on its way to the 1.87 Hz zero, so P control without delay is
unstable for kp between about 0.52 and 6.5 (m/s)/m; the paper's two gains lie either side.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import brentq

__all__ = ["RootLocus", "root_locus", "unstable_gain_intervals"]


@dataclass(frozen=True)
class RootLocus:
    """Closed-loop poles (rows: gains) of 1/(1 + k P) and the marked gains' poles."""

    gains: np.ndarray
    loci: np.ndarray
    open_loop_poles: np.ndarray
    open_loop_zeros: np.ndarray
    marked_gains: tuple[float, ...]
    marked_poles: tuple[np.ndarray, ...]
    unstable_gain_intervals: tuple[tuple[float, float], ...]

    def plot(self, ax=None, **kwargs):
        """The locus in the s-plane (see :mod:`hhc.plotting.limits`)."""
        from hhc.plotting.limits import plot_root_locus

        return plot_root_locus(self, ax=ax, **kwargs)


def root_locus(plant, marked_gains=(0.284, 150.0), gains: np.ndarray | None = None) -> RootLocus:
    """Root locus of ``plant`` under P control, computed by python-control's ``root_locus_map``."""
    if gains is None:
        gains = np.concatenate([[0.0], np.geomspace(1e-3, 1e4, 1500), list(marked_gains)])
        gains = np.unique(gains)
    data = control.root_locus_map(plant, gains)
    marked = control.root_locus_map(plant, list(marked_gains))
    intervals = unstable_gain_intervals(plant)
    return RootLocus(
        gains=np.asarray(data.gains),
        loci=np.asarray(data.loci),
        open_loop_poles=np.asarray(plant.poles()),
        open_loop_zeros=np.asarray(plant.zeros()),
        marked_gains=tuple(float(k) for k in marked_gains),
        marked_poles=tuple(np.sort_complex(row) for row in np.asarray(marked.loci)),
        unstable_gain_intervals=intervals,
    )


def _rightmost(plant, k: float) -> float:
    return float(np.asarray(control.root_locus_map(plant, [k]).loci).real.max())


def unstable_gain_intervals(
    plant, k_min: float = 1e-4, k_max: float = 1e5, n: int = 4000
) -> tuple[tuple[float, float], ...]:
    """Intervals of kp in [k_min, k_max] for which 1/(1 + kp P) has a right-half-plane pole.

    Scanned on a log grid of ``n`` gains, edges refined by Brent's method; an interval
    open at ``k_max`` ends there.
    """
    gains = np.geomspace(k_min, k_max, n)
    unstable = np.asarray(control.root_locus_map(plant, gains).loci).real.max(axis=1) > 0
    edges = np.flatnonzero(np.diff(unstable.astype(int)))
    cuts = [
        brentq(lambda k: _rightmost(plant, k), gains[i], gains[i + 1], xtol=1e-10, rtol=1e-10)
        for i in edges
    ]
    bounds = ([k_min] if unstable[0] else []) + cuts + ([k_max] if unstable[-1] else [])
    return tuple((bounds[i], bounds[i + 1]) for i in range(0, len(bounds), 2))
