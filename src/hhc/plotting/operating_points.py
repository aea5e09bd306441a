"""Figure of the operating-point study: how the plant and its limits move with header height."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from hhc.plotting.files import new_figure

if TYPE_CHECKING:  # pragma: no cover
    from hhc.analysis.operating_points import OperatingPointStudy

__all__ = ["plot_operating_points"]


def plot_operating_points(study: OperatingPointStudy, fig: Figure | None = None) -> Figure:
    """Four panels against header height (m): mode frequencies (Hz), damping ratios,
    plant gains, and the bandwidth of the PI of Eq. (30) with the delay (Hz)."""
    if fig is None:
        fig = new_figure(figsize=(10, 7.5))
    axes = fig.subplots(2, 2, sharex=True)
    h = np.asarray(study.heights_m)
    n_p = min(len(p) for p in study.poles)
    n_z = min(len(z) for z in study.zeros)
    ax = axes[0, 0]
    for i in range(n_p):
        ax.plot(
            h,
            [abs(p[i]) / (2 * np.pi) for p in study.poles],
            "x-",
            color=f"C{3 + i}",
            label=f"pole pair {i + 1}",
        )
    for i in range(n_z):
        ax.plot(
            h,
            [abs(z[i]) / (2 * np.pi) for z in study.zeros],
            "o--",
            mfc="none",
            color=f"C{i}",
            label=f"zero pair {i + 1}",
        )
    ax.set_ylabel("natural frequency (Hz)")
    ax.set_title("poles and zeros of P(s)")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    for i in range(n_p):
        ax.plot(
            h,
            [-p[i].real / abs(p[i]) for p in study.poles],
            "x-",
            color=f"C{3 + i}",
            label=f"pole pair {i + 1}",
        )
    for i in range(n_z):
        ax.plot(
            h,
            [-z[i].real / abs(z[i]) for z in study.zeros],
            "o--",
            mfc="none",
            color=f"C{i}",
            label=f"zero pair {i + 1}",
        )
    ax.set_ylabel("damping ratio (1)")
    ax.set_title("damping")
    ax = axes[1, 0]
    ax.plot(h, study.hf_gain, "s-", label="high-frequency gain lim sP(s) (Eq. 20: 3.58)")
    ax.plot(h, study.lf_gain, "^-", label="low-frequency gain of sP(s) (Eq. 20: 6.27)")
    ax.set_ylabel("gain (m height / m cylinder)")
    ax.set_xlabel("header height set point (m)")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(h, study.bandwidth_hz, "o-", label="|S| = 0 dB")
    ax.plot(h, study.bandwidth_3db_hz, "o:", label="|S| = -3 dB")
    ax.axhline(0.17, color="C3", ls="--", lw=1, label="paper: 0.17 Hz")
    ax.set_ylabel("bandwidth (Hz)")
    ax.set_xlabel("header height set point (m)")
    ax.set_title("PI of Eq. (30) with the delay")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    fig.suptitle("Operating-point study: the nonlinear model linearized at each height")
    fig.tight_layout()
    return fig
