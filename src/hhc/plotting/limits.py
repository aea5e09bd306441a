"""Figures of the limits analysis: Fig. 10 (root locus), Figs. 11-12 (sensitivity), a Bode plot."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from hhc.plotting.files import new_figure, save_figure, save_figures

if TYPE_CHECKING:  # pragma: no cover
    from hhc.analysis.frequency import SensitivityResponse
    from hhc.analysis.limits import LimitsStudy
    from hhc.analysis.root_locus import RootLocus

__all__ = [
    "plot_root_locus",
    "plot_sensitivity",
    "plot_loop_bode",
    "root_locus_figure",
    "sensitivity_figure",
    "save_figure",
    "LIMITS_FIGURES",
    "write_limits_figures",
]

_MARK_STYLES = ("o", "s", "^", "D")


def _axes(ax):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure(figsize=(7, 5)).add_subplot()


def plot_root_locus(rl: RootLocus, ax=None, imag_max_rad_s: float = 16.0, real_min: float = -4.0):
    """Root locus in the s-plane near the lightly damped modes, marked gains shown.

    The x axis is Re(s) in 1/s, the y axis Im(s) in rad/s with a twin axis in Hz.
    """
    ax = _axes(ax)
    loci = rl.loci
    for j in range(loci.shape[1]):
        ax.plot(loci[:, j].real, loci[:, j].imag, "-", color="0.55", lw=1.0, zorder=1)
    ax.plot(
        rl.open_loop_poles.real,
        rl.open_loop_poles.imag,
        "x",
        ms=9,
        mew=2,
        color="C3",
        label="open-loop poles",
    )
    ax.plot(
        rl.open_loop_zeros.real,
        rl.open_loop_zeros.imag,
        "o",
        ms=9,
        mfc="none",
        mew=2,
        color="C0",
        label="open-loop zeros",
    )
    for k, poles, marker in zip(rl.marked_gains, rl.marked_poles, _MARK_STYLES, strict=False):
        ax.plot(
            poles.real,
            poles.imag,
            marker,
            ms=6,
            color="k" if marker == "o" else "C2",
            label=f"closed loop, kp = {k:g} (Fig. 10)",
        )
    window = np.abs(loci.imag) <= imag_max_rad_s
    right = max(0.5, float(np.max(loci.real[window], initial=0.0)) + 0.3)
    ax.set_xlim(real_min, right)
    ax.set_ylim(-imag_max_rad_s, imag_max_rad_s)
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set_xlabel("Re(s) (1/s)")
    ax.set_ylabel("Im(s) (rad/s)")
    twin = ax.secondary_yaxis(
        "right", functions=(lambda w: w / (2 * np.pi), lambda f: f * 2 * np.pi)
    )
    twin.set_ylabel("Im(s) / 2pi (Hz)")
    ax.set_title("Root locus, P control, no delay (Fig. 10)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return ax


def plot_sensitivity(
    resp: SensitivityResponse,
    ax=None,
    show_t: bool = True,
    paper_bandwidth_hz: float | None = None,
    bandwidth_hz: float | None = None,
    bandwidth_3db_hz: float | None = None,
    title: str | None = None,
):
    """|S| (and |T|) in dB against frequency in Hz, with bandwidths marked."""
    ax = _axes(ax)
    f = resp.frequency_hz
    ax.semilogx(f, resp.sensitivity_db, color="C0", lw=1.8, label="|S|")
    if show_t:
        ax.semilogx(f, resp.complementary_db, color="C1", lw=1.2, ls="--", label="|T|")
    ax.axhline(0.0, color="k", lw=0.7)
    ax.axhline(-3.0, color="0.5", lw=0.7, ls=":")
    if bandwidth_hz is not None and np.isfinite(bandwidth_hz):
        ax.axvline(
            bandwidth_hz,
            color="C2",
            lw=1.2,
            label=f"hhc bandwidth |S| = 0 dB: {bandwidth_hz:.3f} Hz",
        )
    if bandwidth_3db_hz is not None and np.isfinite(bandwidth_3db_hz):
        ax.axvline(
            bandwidth_3db_hz,
            color="C2",
            lw=1.0,
            ls=":",
            label=f"hhc |S| = -3 dB: {bandwidth_3db_hz:.3f} Hz",
        )
    if paper_bandwidth_hz is not None:
        ax.axvline(
            paper_bandwidth_hz,
            color="C3",
            lw=1.2,
            ls="--",
            label=f"paper: {paper_bandwidth_hz:g} Hz",
        )
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("magnitude (dB)")
    ax.set_ylim(-40, 15)
    ax.set_xlim(f[0], f[-1])
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title or f"Sensitivity: {resp.label}")
    ax.legend(loc="best", fontsize=8)
    return ax


def plot_loop_bode(study: LimitsStudy, fig: Figure | None = None) -> Figure:
    """Bode plot of the plant P(jw) and of the loop L(jw) of the PI of Eq. (30) with the
    exact delay (from its sensitivity, L = 1/S - 1); frequency in Hz, poles and zeros marked."""
    fig = fig or new_figure(figsize=(7.5, 6))
    ax_mag, ax_ph = fig.subplots(2, 1, sharex=True)
    case = study.case("PI-eq30")
    f_hz = case.sensitivity.frequency_hz
    p = np.asarray(study.plant(2j * np.pi * f_hz)).reshape(-1)
    loop = 1.0 / case.sensitivity.sensitivity - 1.0
    for resp, label, style in (
        (p, f"plant P(s) ({study.plant_kind})", "-"),
        (loop, f"loop L(s), PI of Eq. (30), delay {case.delay_s:g} s", "--"),
    ):
        ax_mag.semilogx(f_hz, 20 * np.log10(np.abs(resp)), style, label=label)
        ax_ph.semilogx(f_hz, np.degrees(np.unwrap(np.angle(resp))), style, label=label)
    for label, modes, color in (("pole", study.poles, "C3"), ("zero", study.zeros, "C0")):
        for i, m in enumerate(modes):
            ax_mag.axvline(
                m.wn_hz, color=color, lw=0.7, ls=":", label=f"{label}s" if i == 0 else None
            )
    ax_mag.axhline(0.0, color="k", lw=0.6)
    ax_ph.axhline(-180.0, color="k", lw=0.6)
    ax_mag.set_ylabel("magnitude (dB)")
    ax_ph.set_ylabel("phase (deg)")
    ax_ph.set_xlabel("frequency (Hz)")
    ax_mag.set_title("Bode plot: plant and loop with the exact delay")
    ax_mag.legend(fontsize=8)
    for a in (ax_mag, ax_ph):
        a.grid(True, which="both", alpha=0.3)
    ax_ph.set_ylim(-720, 90)
    fig.tight_layout()
    return fig


def root_locus_figure(study: LimitsStudy) -> Figure:
    """Fig. 10 of the study, laid out."""
    fig = new_figure(figsize=(7.5, 5.5))
    plot_root_locus(study.root_locus, ax=fig.add_subplot())
    fig.tight_layout()
    return fig


def sensitivity_figure(study: LimitsStudy, which: str) -> Figure:
    """Fig. 11 (``which = "P"``: P control, no delay) or Fig. 12 (``"PI"``: PI of Eq. (30)
    with the delay) of the study, with hhc's and the paper's bandwidths marked, laid out."""
    from hhc import paper

    if which == "P":
        case = study.case("P-")
        paper_bw = paper.TEXT_P_BANDWIDTH_HZ
        title = f"Sensitivity, P control kp = {case.kp:g}, no delay (Fig. 11)"
    else:
        case = study.case("PI-eq30")
        paper_bw = paper.TEXT_PI_DELAY_BANDWIDTH_HZ
        title = f"Sensitivity, PI of Eq. (30), delay {case.delay_s:g} s (Fig. 12)"
    fig = new_figure(figsize=(7.5, 5))
    plot_sensitivity(
        case.sensitivity,
        ax=fig.add_subplot(),
        paper_bandwidth_hz=paper_bw,
        bandwidth_hz=case.bandwidth_hz,
        bandwidth_3db_hz=case.bandwidth_3db_hz,
        title=title,
    )
    fig.tight_layout()
    return fig


#: The figures of ``hhc limits``, in the order they are listed.
LIMITS_FIGURES = (
    "fig10_root_locus",
    "fig11_sensitivity_p",
    "fig12_sensitivity_pi_delay",
    "bode_plant_loop",
)


def write_limits_figures(study: LimitsStudy, out_dir: str | Path) -> list[Path]:
    """Write Figs. 10, 11 and 12 of the study and the loop's Bode plot as PNG and SVG into
    ``out_dir`` (in parallel, see :func:`hhc.plotting.files.save_figures`); the paths in the
    order of :data:`LIMITS_FIGURES`."""
    builders = {
        "fig10_root_locus": lambda: root_locus_figure(study),
        "fig11_sensitivity_p": lambda: sensitivity_figure(study, "P"),
        "fig12_sensitivity_pi_delay": lambda: sensitivity_figure(study, "PI"),
        "bode_plant_loop": lambda: plot_loop_bode(study),
    }
    # the dearest first (two axes, then the sensitivity plots' log ticks), so that two
    # processes finish together
    dearest = ("bode_plant_loop", "fig11_sensitivity_p", "fig12_sensitivity_pi_delay")
    order = [*dearest, *(s for s in LIMITS_FIGURES if s not in dearest)]
    paths = save_figures([(stem, builders[stem]) for stem in order], out_dir)
    rank = {stem: i for i, stem in enumerate(LIMITS_FIGURES)}
    return sorted(paths, key=lambda p: rank[p.stem])
