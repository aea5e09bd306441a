"""Figure of a what-if sweep: bandwidth and RMS error against the swept parameters.

Top: the feedback loop's bandwidth in Hz, both definitions (|S| = 0 dB solid, |S| = -3 dB
dashed); bottom: the RMS height error of the simulated run in cm. The first swept
parameter is the abscissa. A grid sweep with a second parameter draws one curve per value
of it (further parameters, if any, are held at their first value); a random sweep draws
its points, coloured by the second parameter when there is one.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from matplotlib.figure import Figure

from hhc.plotting.files import new_figure, save_figure

if TYPE_CHECKING:  # pragma: no cover
    from hhc.sweeps.runner import SweepRun

__all__ = ["plot_sweep", "write_sweep_figure", "axis_label"]

#: Unit of a key from the suffix of its name (hhc names carry their SI unit), longest first.
_UNITS = (
    ("_kg_m2", "kg m²"),
    ("_N_s_m", "N s/m"),
    ("_N_m", "N/m"),
    ("_m_s_per_m_s", "(m/s)/(m s)"),
    ("_m_s_per_m_per_s", "(m/s)/(m/s)"),
    ("_m_s_per_m", "(m/s)/m"),
    ("_m_s", "m/s"),
    ("_hz", "Hz"),
    ("_kg", "kg"),
    ("_rad", "rad"),
    ("_a", "A"),
    ("_s", "s"),
    ("_m", "m"),
)


def _unit(path: str) -> str | None:
    name = path.rsplit(".", 1)[-1]
    return next((unit for suffix, unit in _UNITS if name.endswith(suffix)), None)


def axis_label(path: str) -> str:
    """``"actuator.delay_s"`` -> ``"actuator.delay_s (s)"``: the key and its unit."""
    unit = _unit(path)
    return path if unit is None else f"{path} ({unit})"


def _value_tag(path: str, value: object) -> str:
    """``", controller.ki_m_s_per_m_s = 0.2 (m/s)/(m s)"``: one curve's legend suffix."""
    shown = format(value, "g") if isinstance(value, float) else str(value)
    unit = _unit(path) if isinstance(value, (int, float)) and not isinstance(value, bool) else None
    return f", {path} = {shown}" + ("" if unit is None else f" {unit}")


def _km_h_axis(ax, key: str) -> None:
    """A ground speed on the x axis gets km/h on a top axis (the tables show both)."""
    from hhc.scenarios.describe import GROUND_SPEED_KEY, KM_H_PER_M_S

    if key == GROUND_SPEED_KEY:
        top = ax.secondary_xaxis(
            "top", functions=(lambda v: v * KM_H_PER_M_S, lambda k: k / KM_H_PER_M_S)
        )
        top.set_xlabel("ground speed (km/h)")


def _grid_curves(
    ax_bw, ax_rms, table, x_key: str, group_key: str | None, group_values: list
) -> None:
    """Bandwidths and RMS error against ``x_key``, one curve per value of ``group_key``."""
    groups = (
        [(None, table)]
        if group_key is None
        else [(v, table[table[group_key] == v]) for v in group_values]
    )
    for i, (value, g) in enumerate(groups):
        g = g.sort_values(x_key, kind="stable")
        tag = "" if group_key is None else _value_tag(group_key, value).lstrip(", ")
        ax_bw.plot(g[x_key], g["bandwidth_hz"], "o-", color=f"C{i}", label=tag or None)
        ax_bw.plot(g[x_key], g["bandwidth_3db_hz"], "^--", color=f"C{i}")
        ax_rms.plot(g[x_key], 100 * g["rms_error_m"], "o-", color=f"C{i}", label=tag or "RMS error")
        unstable = g[~g["stable"].astype(bool)]
        if len(unstable):
            ax_bw.plot(
                unstable[x_key],
                np.zeros(len(unstable)),
                "x",
                color=f"C{i}",
                ms=9,
                label=f"unstable loop {tag}".rstrip(),
            )
    # line styles name the two bandwidth definitions, colours the curves
    ax_bw.plot([], [], "o-", color="0.3", label="|S| = 0 dB (solid)")
    ax_bw.plot([], [], "^--", color="0.3", label="|S| = -3 dB (dashed)")
    if len(groups) > 1:
        ax_rms.legend(fontsize=7)
    ax_bw.legend(fontsize=7)
    ax_rms.set_xlabel(axis_label(x_key))


def plot_sweep(run: SweepRun, fig: Figure | None = None) -> Figure:
    """Bandwidths (Hz) and RMS error (cm) against the first swept parameter; a grid over two
    or more parameters also gets a second column against the second parameter (one curve
    per value of the first), e.g. bandwidth against delay and against zero damping."""
    table = run.table
    paths = run.plan.spec.paths
    spec = run.plan.spec
    two_way = spec.mode == "grid" and len(paths) > 1
    # a random sweep's colour bar spans both axes: the constrained layout places it
    layout: Literal["constrained"] | None = "constrained" if spec.mode == "random" else None
    fig = fig or new_figure(figsize=(14, 7) if two_way else (8, 7), layout=layout)
    axes = fig.subplots(2, 2 if two_way else 1, squeeze=False)
    ax_bw, ax_rms = axes[0][0], axes[1][0]
    x_key = paths[0]
    if spec.mode == "random":
        color = table[paths[1]] if len(paths) > 1 else None
        kw = dict(c=color, cmap="viridis") if color is not None else dict(color="C0")
        ax_bw.scatter(table[x_key], table["bandwidth_hz"], marker="o", label="|S| = 0 dB", **kw)
        ax_bw.scatter(
            table[x_key], table["bandwidth_3db_hz"], marker="^", label="|S| = -3 dB", **kw
        )
        sc = ax_rms.scatter(table[x_key], 100 * table["rms_error_m"], marker="o", **kw)
        if color is not None:
            fig.colorbar(sc, ax=[ax_bw, ax_rms], label=axis_label(paths[1]))
        ax_bw.legend(fontsize=7)
        ax_rms.set_xlabel(axis_label(x_key))
    elif not two_way:
        _grid_curves(ax_bw, ax_rms, table, x_key, None, [])
    else:
        held = table
        for i, p in enumerate(paths):  # parameters past the second are held at their first value
            if i > 1:
                held = held[held[p] == spec.axis_values(i)[0]]
        _grid_curves(ax_bw, ax_rms, held, x_key, paths[1], spec.axis_values(1))
        _grid_curves(axes[0][1], axes[1][1], held, paths[1], x_key, spec.axis_values(0))
    for row in axes:
        for a in row:
            a.grid(True, alpha=0.3)
    for a, key in zip(axes[0], paths[:2] if two_way else paths[:1], strict=True):
        a.set_ylabel("bandwidth (Hz)")
        _km_h_axis(a, key)
    for a in axes[1]:
        a.set_ylabel("RMS height error (cm)")
    plan = run.plan
    fig.suptitle(
        f"{plan.spec.name}: {plan.scenario.name}, {plan.case}"
        + (f", {plan.spec.controller}" if plan.spec.controller else "")
    )
    if plan.spec.mode == "grid":
        fig.tight_layout()
    return fig


def write_sweep_figure(run: SweepRun, out_dir: str | Path) -> list[Path]:
    """Write ``<name>.png`` and ``<name>.svg`` into ``out_dir``; return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return save_figure(plot_sweep(run), out, run.plan.spec.name)
