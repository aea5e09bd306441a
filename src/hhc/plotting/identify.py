"""Figures of ``hhc identify``: measured frequency response with error bars against the fit
(Bode, Hz), the time-domain fit and its residuals on held-back data, the valve flow curve."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hhc.plotting.files import new_figure, save_figures

__all__ = ["bode_figure", "time_fit_figure", "flow_curve_figure", "write_identify_figures"]


def bode_figure(result: Any) -> Figure:
    frf = result.plant.frf
    f = frf.frequency_hz
    g = frf.response
    fig = new_figure(figsize=(7.5, 6.5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ff = np.geomspace(f.min() * 0.8, f.max() * 1.2, 800)
    model = result.plant.response(ff)
    mag = np.abs(g)
    err_db = 20 * np.log10(1 + 1.96 * frf.std / mag)
    ax1.errorbar(
        f, 20 * np.log10(mag), yerr=err_db, fmt="o", ms=3, capsize=2, label="measured (95 %)"
    )
    ax1.semilogx(ff, 20 * np.log10(np.abs(model)), "-", label="fitted Eq. (20) structure")
    ax1.set_ylabel("|h / l_c| (dB, m/m)")
    ax1.set_title("s P(s): cylinder stroke to header height (excitation as instrument)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ph_err = np.degrees(np.minimum(1.96 * frf.std / mag, np.pi))
    ax2.errorbar(f, np.degrees(np.unwrap(np.angle(g))), yerr=ph_err, fmt="o", ms=3, capsize=2)
    ax2.semilogx(ff, np.degrees(np.unwrap(np.angle(model))), "-")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax2.grid(True, which="both", alpha=0.3)
    for m in result.section().poles:
        for ax in (ax1, ax2):
            ax.axvline(m.wn_hz, color="C3", ls=":", lw=0.8)
    for m in result.section().zeros:
        for ax in (ax1, ax2):
            ax.axvline(m.wn_hz, color="C2", ls="--", lw=0.8)
    fig.tight_layout()
    return fig


def time_fit_figure(result: Any) -> Figure:
    pf, vf = result.plant, result.valve
    fig = new_figure(figsize=(11, 6.5))
    axes = fig.subplots(2, 2, gridspec_kw={"height_ratios": [3, 1]})
    t = pf.t_s
    sel = t <= t[0] + 30.0 if t.size else slice(None)
    ax = axes[0, 0]
    ax.plot(t[sel], 100 * pf.measured_m[sel], ".", ms=2, label="measured height (fresh readings)")
    ax.plot(t[sel], 100 * pf.predicted_m[sel], "-", lw=1, label="predicted from cylinder stroke")
    ax.set_ylabel("height (cm)")
    ax.set_title(f"closed-loop test, held-back periods: NRMSE {pf.holdout_nrmse:.3f}")
    ax.legend(fontsize=8)
    axes[1, 0].plot(t[sel], 1000 * (pf.measured_m - pf.predicted_m)[sel], ".", ms=2)
    axes[1, 0].set_ylabel("residual (mm)")
    axes[1, 0].set_xlabel("time (s)")
    ax = axes[0, 1]
    ax.plot(vf.t_s, 1000 * (vf.measured_m - vf.pos0_m), "-", lw=1, label="measured stroke")
    ax.plot(vf.t_s, 1000 * (vf.fitted_m - vf.pos0_m), "--", lw=1, label="fitted valve model")
    ax.fill_between(vf.t_s, *ax.get_ylim(), where=vf.holdout, color="0.85", label="held back")
    ax.set_ylabel("cylinder stroke (mm)")
    ax.set_title(f"pulse test: NRMSE held back {vf.holdout_nrmse:.4f}")
    ax.legend(fontsize=8)
    axes[1, 1].plot(vf.t_s, 1000 * (vf.measured_m - vf.fitted_m), "-", lw=0.8)
    axes[1, 1].set_ylabel("residual (mm)")
    axes[1, 1].set_xlabel("time (s)")
    for a in axes.ravel():
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def flow_curve_figure(result: Any) -> Figure:
    vf = result.valve
    unit = vf.command_unit or "command unit"
    fig = new_figure(figsize=(6.5, 4.5))
    ax = fig.subplots()
    u = np.array([p.command for p in vf.flow])
    v = np.array([p.velocity_m_s for p in vf.flow])
    ax.plot(u, 1000 * v, "o", label="steady velocity of each pulse")
    top = max(float(np.max(np.abs(u))), vf.deadband) * 1.05 if u.size else 1.0
    uu = np.linspace(-top, top, 400)
    model = vf.k_hydr * np.sign(uu) * np.maximum(np.abs(uu) - vf.deadband, 0.0)
    ax.plot(uu, 1000 * model, "-", label=f"k_hydr = {vf.k_hydr:.4g} m/s per {unit}")
    ax.axvspan(
        -vf.deadband,
        vf.deadband,
        color="C3",
        alpha=0.15,
        label=f"dead band +-{vf.deadband:.3g} {unit}",
    )
    ax.set_xlabel(f"valve command ({unit})")
    ax.set_ylabel("cylinder velocity (mm/s)")
    ax.set_title("valve flow curve (Eq. 21 with a dead band)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_identify_figures(result: Any, out: Path) -> list[Path]:
    """Write the three figures (PNG and SVG, drawn in parallel) into ``out``."""
    return save_figures(
        [
            ("identify-bode", lambda: bode_figure(result)),
            ("identify-time-fit", lambda: time_fit_figure(result)),
            ("identify-flow-curve", lambda: flow_curve_figure(result)),
        ],
        out,
    )
