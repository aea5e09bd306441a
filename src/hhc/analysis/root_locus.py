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

__all__ = [
    "RootLocus",
    "root_locus",
    "closed_loop_roots",
    "rightmost_real_parts",
    "unstable_gain_intervals",
]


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
    """Root locus of ``plant`` under P control: the loci of python-control's
    ``root_locus_map`` for the same gains (:func:`closed_loop_roots`, equal to the last bit)."""
    if gains is None:
        gains = np.concatenate([[0.0], np.geomspace(1e-3, 1e4, 1500), list(marked_gains)])
        gains = np.unique(gains)
    gains = np.atleast_1d(np.asarray(gains, dtype=float))
    marked = closed_loop_roots(plant, np.asarray(marked_gains, dtype=float))
    return RootLocus(
        gains=gains,
        loci=_sort_loci(closed_loop_roots(plant, gains)),
        open_loop_poles=np.asarray(plant.poles()),
        open_loop_zeros=np.asarray(plant.zeros()),
        marked_gains=tuple(float(k) for k in marked_gains),
        marked_poles=tuple(np.sort_complex(row) for row in _sort_loci(marked)),
        unstable_gain_intervals=unstable_gain_intervals(plant),
    )


def _rightmost(plant, k: float) -> float:
    return float(np.asarray(control.root_locus_map(plant, [k]).loci).real.max())


def closed_loop_roots(plant, gains: np.ndarray) -> np.ndarray:
    """The roots of den(s) + k num(s) (the poles of 1/(1 + k P)) for every gain k, a row a
    gain, each row sorted as python-control's ``root_locus_map`` sorts it before it follows
    the branches.

    The roots are the eigenvalues of the polynomials' companion matrices, all gains of equal
    degree in one batched LAPACK call: the same matrices and routine as :func:`numpy.roots`,
    which ``root_locus_map`` calls one gain at a time (4000 gains took 0.46 s that way, 10 ms
    this way), and so the same roots to the last bit. A gain at which the degree drops (a
    biproper plant whose leading coefficients cancel) goes to python-control, which puts a
    root at infinity there.
    """
    gains = np.atleast_1d(np.asarray(gains, dtype=float))
    num = np.trim_zeros(np.asarray(plant.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(plant.den[0][0], dtype=float), "f")
    if num.size > den.size:
        raise ValueError(f"plant: numerator degree {num.size - 1} above the denominator's")
    order = den.size - 1
    poly = np.tile(den, (gains.size, 1))
    poly[:, den.size - num.size :] += gains[:, None] * num  # as numpy's polyadd pads num
    roots = np.zeros((gains.size, order), dtype=complex)
    dropped = poly[:, 0] == 0.0
    nonzero = poly != 0.0
    # roots at s = 0: trailing zero coefficients, which numpy.roots strips and adds back as 0
    trailing = np.argmax(nonzero[:, ::-1], axis=1)
    for t in np.unique(trailing[~dropped]):
        rows = np.flatnonzero(~dropped & (trailing == t))
        n = order - int(t)
        if n > 0:
            p = poly[rows, : n + 1]
            comp = np.zeros((rows.size, n, n))
            comp[:, 0, :] = -p[:, 1:] / p[:, :1]
            comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
            roots[rows, :n] = np.linalg.eigvals(comp)
    if dropped.any():
        roots[dropped] = np.asarray(control.root_locus_map(plant, gains[dropped]).loci)
    return np.sort(roots, axis=1)


def _sort_loci(roots: np.ndarray) -> np.ndarray:
    """Follow the branches from gain to gain: each root goes to the nearest free place of
    the previous row's (python-control's ``_RLSortRoots``, restated: the loci equal its)."""
    out = np.zeros_like(roots)
    if roots.shape[0] == 0:
        return out
    out[0] = roots[0]
    for n in range(1, roots.shape[0]):
        prev = out[n - 1]
        free = list(range(roots.shape[1]))
        for elem in roots[n]:
            place = free.pop(int(np.abs(elem - prev[free]).argmin()))
            out[n, place] = elem
    return out


def rightmost_real_parts(plant, gains: np.ndarray) -> np.ndarray:
    """max Re of the closed-loop poles of 1/(1 + k P) for every gain k
    (:func:`closed_loop_roots`)."""
    return closed_loop_roots(plant, gains).real.max(axis=1)


def unstable_gain_intervals(
    plant, k_min: float = 1e-4, k_max: float = 1e5, n: int = 4000
) -> tuple[tuple[float, float], ...]:
    """Intervals of kp in [k_min, k_max] for which 1/(1 + kp P) has a right-half-plane pole.

    Scanned on a log grid of ``n`` gains (:func:`rightmost_real_parts`), edges refined by
    Brent's method on python-control's closed-loop poles; an interval open at ``k_max`` ends
    there.
    """
    gains = np.geomspace(k_min, k_max, n)
    unstable = rightmost_real_parts(plant, gains) > 0
    edges = np.flatnonzero(np.diff(unstable.astype(int)))
    cuts = [
        brentq(lambda k: _rightmost(plant, k), gains[i], gains[i + 1], xtol=1e-10, rtol=1e-10)
        for i in edges
    ]
    bounds = ([k_min] if unstable[0] else []) + cuts + ([k_max] if unstable[-1] else [])
    return tuple((bounds[i], bounds[i + 1]) for i in range(0, len(bounds), 2))
