"""Root locus of the delay-free loop under proportional control (Section IV-B, Fig. 10).

It shows that closed-loop poles cannot move far from the open-loop poles: with the
lightly damped zeros next to them, even kp = 150 leaves pole pairs beside the zeros.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

__all__ = ["RootLocus", "root_locus"]


@dataclass(frozen=True)
class RootLocus:
    """Closed-loop poles (rows: gains) of 1/(1 + k P) and the marked gains' poles."""

    gains: np.ndarray
    loci: np.ndarray
    open_loop_poles: np.ndarray
    open_loop_zeros: np.ndarray
    marked_gains: tuple[float, ...]
    marked_poles: tuple[np.ndarray, ...]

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
    return RootLocus(
        gains=np.asarray(data.gains),
        loci=np.asarray(data.loci),
        open_loop_poles=np.asarray(plant.poles()),
        open_loop_zeros=np.asarray(plant.zeros()),
        marked_gains=tuple(float(k) for k in marked_gains),
        marked_poles=tuple(np.sort_complex(row) for row in np.asarray(marked.loci)),
    )
