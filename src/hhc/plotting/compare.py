"""Figures of the controller comparison: time traces, error distributions, speed vs error."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from hhc.plotting.files import new_figure, save_figures
from hhc.plotting.simulation import time_run

if TYPE_CHECKING:  # pragma: no cover
    from hhc.studies.compare import Comparison

__all__ = ["plot_traces", "plot_error_distribution", "plot_speed_error", "write_compare_figures"]


def _where(cmp: Comparison) -> str:
    """ "scenario vN, case", or the scenario alone when its one case carries its name (the
    version tells the idealised and the realistic field apart)."""
    name = f"{cmp.scenario.name} v{cmp.scenario.version}"
    return name if cmp.case == cmp.scenario.name else f"{name}, {cmp.case}"


def plot_traces(cmp: Comparison, fig: Figure | None = None) -> Figure:
    """Target and header height (top) and height error (bottom) of every controller."""
    fig = fig or new_figure(figsize=(10, 7))
    ax_h, ax_e = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1.4, 1]})
    first = time_run(cmp.rows[0].run)
    ax_h.plot(
        first.t_s, first.ground_m + first.h_ref_m, "k--", lw=1.0, label="target: ground + set point"
    )
    ax_h.plot(first.t_s, first.ground_m, color="0.5", lw=1.0, label="ground under the header tip")
    for i, row in enumerate(cmp.rows):
        r = time_run(row.run)
        ax_h.plot(r.t_s, r.ground_m + r.h_m, color=f"C{i}", lw=1.1, label=row.name)
        ax_e.plot(
            r.t_s,
            100 * r.error_m,
            color=f"C{i}",
            lw=0.9,
            label=f"{row.name}: RMS {100 * r.metrics.rms_error_m:.2f} cm",
        )
    band = 100 * cmp.budget.band_m
    ax_e.axhspan(-band, band, color="0.92", zorder=0)
    ax_h.set_ylabel("height above datum (m)")
    ax_e.set_ylabel("error h_ref - h (cm)")
    ax_e.set_xlabel("time (s)")
    ax_h.legend(fontsize=7, ncol=2, loc="upper right")
    ax_e.legend(fontsize=7, ncol=2, loc="upper right")
    for a in (ax_h, ax_e):
        a.grid(True, alpha=0.3)
    ax_h.set_title(f"{_where(cmp)}: controllers compared")
    fig.tight_layout()
    return fig


def plot_error_distribution(cmp: Comparison, fig: Figure | None = None) -> Figure:
    """Histogram (probability density) of the height error per controller, in cm."""
    fig = fig or new_figure(figsize=(8.5, 5))
    ax = fig.add_subplot()
    errors = [100 * time_run(row.run).error_m for row in cmp.rows]
    span = max(float(np.max(np.abs(e))) for e in errors) if errors else 1.0
    bins = np.linspace(-span, span, 121).tolist()
    for i, (row, e) in enumerate(zip(cmp.rows, errors, strict=False)):
        ax.hist(e, bins=bins, density=True, histtype="step", lw=1.4, color=f"C{i}", label=row.name)
    band = 100 * cmp.budget.band_m
    ax.axvline(-band, color="k", ls=":", lw=1)
    ax.axvline(band, color="k", ls=":", lw=1, label=f"+-{band:g} cm budget band")
    ax.set_yscale("log")
    ax.set_xlabel("height error h_ref - h (cm)")
    ax.set_ylabel("probability density (1/cm)")
    ax.set_title(f"{_where(cmp)}: error distribution")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_speed_error(cmp: Comparison, fig: Figure | None = None) -> Figure:
    """Share of distance outside the band and RMS error against ground speed."""
    fig = fig or new_figure(figsize=(10, 4.8))
    ax_s, ax_r = fig.subplots(1, 2)
    for i, row in enumerate(cmp.rows):
        if row.speed is None:
            continue
        pts = sorted(row.speed.points, key=lambda p: p.speed_m_s)
        v = [p.speed_m_s for p in pts]
        ax_s.plot(
            v, [100 * p.share_outside_band for p in pts], "o-", ms=3, color=f"C{i}", label=row.name
        )
        ax_r.plot(
            v,
            [100 * p.rms_error_m for p in pts],
            "o-",
            ms=3,
            color=f"C{i}",
            label=f"{row.name}: max {'>= ' if row.speed.capped else ''}{row.speed.max_speed_m_s:.2f} m/s",
        )
        ax_s.axvline(row.speed.max_speed_m_s, color=f"C{i}", ls=":", lw=1)
    ax_s.axhline(100 * (1 - cmp.budget.coverage), color="k", ls="--", lw=1, label="budget")
    ax_s.set_xlabel("ground speed (m/s)")
    ax_s.set_ylabel(f"distance outside +-{100 * cmp.budget.band_m:g} cm (%)")
    ax_r.set_xlabel("ground speed (m/s)")
    ax_r.set_ylabel("RMS height error (cm)")
    ax_s.set_title("budget against speed")
    ax_r.set_title("error against speed")
    for a in (ax_s, ax_r):
        a.grid(True, alpha=0.3)
    ax_s.legend(fontsize=7)
    ax_r.legend(fontsize=7)
    fig.tight_layout()
    return fig


def write_compare_figures(cmp: Comparison, out_dir: str | Path) -> list[Path]:
    """Write the comparison's figures (PNG and SVG, drawn in parallel) into ``out_dir``."""
    jobs = [
        ("compare_traces", lambda: plot_traces(cmp)),
        ("compare_error_distribution", lambda: plot_error_distribution(cmp)),
    ]
    if any(r.speed is not None for r in cmp.rows):
        jobs.append(("compare_speed_error", lambda: plot_speed_error(cmp)))
    return save_figures(jobs, out_dir)
