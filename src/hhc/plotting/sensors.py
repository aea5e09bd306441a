"""Figures of the sensor study (:mod:`hhc.studies.sensors`): ground extraction and vibration."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from matplotlib.figure import Figure

from hhc.plotting.files import new_figure, save_figures

if TYPE_CHECKING:  # pragma: no cover
    from hhc.studies.sensors import SensorStudy

__all__ = ["plot_ground_extraction", "plot_vibration_rejection", "write_sensor_figures"]


def plot_ground_extraction(study: SensorStudy, fig: Figure | None = None) -> Figure:
    """The lidar's returns on the crop, the true ground and the extracted grounds (30 m)."""
    fig = fig or new_figure(figsize=(10, 5.5))
    ax_all, ax_zoom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1, 1.3]})
    e = study.extraction
    for ax in (ax_all, ax_zoom):
        ax.plot(e["returns_x_m"], e["returns_z_m"], ".", ms=1.5, color="0.6", label="lidar returns")
        ax.plot(e["x_m"], e["ground_m"], "k-", lw=1.4, label="true ground")
        ax.plot(e["x_m"], e["lidar_m"], "C0-", lw=1.1, label="lidar: extracted ground")
        ax.plot(e["x_m"], e["ultrasonic_m"], "C3-", lw=1.0, label="ultrasonic: extracted ground")
        ax.set_ylabel("elevation (m)")
        ax.grid(alpha=0.3)
    lo = float(e["ground_m"].min()) - 0.08
    hi = float(e["ground_m"].max()) + 0.08
    ax_zoom.set_ylim(lo, hi)
    ax_all.set_title(f"{study.scenario}: what the forward sensor sees (crop canopy and ground)")
    ax_zoom.set_title("zoom on the ground", fontsize=10)
    ax_zoom.set_xlabel("distance along the path (m)")
    ax_all.legend(loc="center right", fontsize=8, markerscale=4)
    rms = {r["kind"]: r["ground_rms_m"] for r in study.sensors}
    ax_zoom.text(
        0.01,
        0.04,
        "ground RMS error over the run: "
        + ", ".join(f"{k} {100 * v:.2f} cm" for k, v in rms.items()),
        transform=ax_zoom.transAxes,
        fontsize=8,
    )
    fig.tight_layout()
    return fig


def plot_vibration_rejection(study: SensorStudy, fig: Figure | None = None) -> Figure:
    """PSD of the self-measured ground's error without vibration, with it and notched."""
    fig = fig or new_figure(figsize=(8, 4.5))
    ax = fig.subplots()
    s, v = study.spectra, study.vibration
    f = s["frequency_hz"]
    keep = (f > 0) & (f <= 50.0)
    for label, color, name in (
        ("quiet", "k", "no vibration"),
        ("vibration", "C3", "vibration, no rejection"),
        ("notched", "C0", f"vibration, notch at {v['knife_frequency_hz']:g} Hz"),
    ):
        ax.loglog(
            f[keep],
            s[label][keep],
            color=color,
            lw=1.0,
            label=f"{name}: RMS {1000 * v[label + '_rms_m']:.2f} mm",
        )
    ax.axvline(v["knife_frequency_hz"], color="0.5", ls=":", lw=1)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD of the ground error (m²/Hz)")
    ax.set_title(
        f"self-measured tire ground: knife {v['knife_accel_m_s2']:g} m/s² at "
        f"{v['knife_frequency_hz']:g} Hz + {v['broadband_rms_m_s2']:g} m/s² broadband"
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_sensor_figures(study: SensorStudy, out_dir: str | Path) -> list[Path]:
    """Write both figures (PNG and SVG) into ``out_dir``; return the paths."""
    return save_figures(
        [
            ("sensors_ground_extraction", lambda: plot_ground_extraction(study)),
            ("sensors_vibration", lambda: plot_vibration_rejection(study)),
        ],
        out_dir,
    )
