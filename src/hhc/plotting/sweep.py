"""Figure of a what-if sweep (issue 6): bandwidth and RMS error against the swept parameter.

Top: the feedback loop's bandwidth in Hz, both definitions (|S| = 0 dB solid, |S| = -3 dB
dashed); bottom: the RMS height error of the simulated run in cm. The first swept
parameter is the abscissa. A grid sweep with a second parameter draws one curve per value
of it (further parameters, if any, are held at their first value); a random sweep draws
its points, coloured by the second parameter when there is one.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from hhc.plotting.limits import save_figure

if TYPE_CHECKING:  # pragma: no cover
    from hhc.sweeps.runner import SweepRun

__all__ = ["plot_sweep", "write_sweep_figure", "axis_label"]

#: Unit of a key from the suffix of its name (hhc names carry their SI unit), longest first.
_UNITS = (("_kg_m2", "kg m²"), ("_N_s_m", "N s/m"), ("_N_m", "N/m"), ("_m_s_per_m_s", "(m/s)/(m s)"),
          ("_m_s_per_m_per_s", "(m/s)/(m/s)"), ("_m_s_per_m", "(m/s)/m"), ("_m_s", "m/s"), ("_hz", "Hz"),
          ("_kg", "kg"), ("_rad", "rad"), ("_a", "A"), ("_s", "s"), ("_m", "m"))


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


def plot_sweep(run: SweepRun, fig: Figure | None = None) -> Figure:
    """Bandwidths (Hz) and RMS error (cm) against the first swept parameter."""
    fig = fig or Figure(figsize=(8, 7))
    ax_bw, ax_rms = fig.subplots(2, 1, sharex=True)
    table = run.table
    paths = run.plan.spec.paths
    x_key = paths[0]
    if run.plan.spec.mode == "random":
        color = table[paths[1]] if len(paths) > 1 else None
        kw = dict(c=color, cmap="viridis") if color is not None else dict(color="C0")
        ax_bw.scatter(table[x_key], table["bandwidth_hz"], marker="o", label="|S| = 0 dB", **kw)
        ax_bw.scatter(table[x_key], table["bandwidth_3db_hz"], marker="^", label="|S| = -3 dB", **kw)
        sc = ax_rms.scatter(table[x_key], 100 * table["rms_error_m"], marker="o", **kw)
        if color is not None:
            fig.colorbar(sc, ax=[ax_bw, ax_rms], label=axis_label(paths[1]))
    else:
        groups = [(None, table)]
        if len(paths) > 1:
            rest = {p: run.plan.spec.axis_values(i)[0] for i, p in enumerate(paths) if i > 1}
            held = table
            for p, v in rest.items():
                held = held[held[p] == v]
            groups = [(v, held[held[paths[1]] == v]) for v in run.plan.spec.axis_values(1)]
        for i, (value, g) in enumerate(groups):
            g = g.sort_values(x_key, kind="stable")
            tag = "" if value is None else _value_tag(paths[1], value)
            ax_bw.plot(g[x_key], g["bandwidth_hz"], "o-", color=f"C{i}", label=f"|S| = 0 dB{tag}")
            ax_bw.plot(g[x_key], g["bandwidth_3db_hz"], "^--", color=f"C{i}", label=f"|S| = -3 dB{tag}")
            ax_rms.plot(g[x_key], 100 * g["rms_error_m"], "o-", color=f"C{i}", label=tag.lstrip(", ") or "RMS error")
            unstable = g[~g["stable"].astype(bool)]
            if len(unstable):
                ax_bw.plot(unstable[x_key], np.zeros(len(unstable)), "x", color=f"C{i}", ms=9,
                           label=f"unstable loop{tag}")
        if len(groups) > 1:
            ax_rms.legend(fontsize=7)
    ax_bw.set_ylabel("bandwidth (Hz)")
    ax_rms.set_ylabel("RMS height error (cm)")
    ax_rms.set_xlabel(axis_label(x_key))
    ax_bw.legend(fontsize=7)
    for a in (ax_bw, ax_rms):
        a.grid(True, alpha=0.3)
    plan = run.plan
    ax_bw.set_title(f"{plan.spec.name}: {plan.scenario.name}, {plan.case}"
                    + (f", {plan.spec.controller}" if plan.spec.controller else ""))
    if plan.spec.mode == "grid":
        fig.tight_layout()
    return fig


def write_sweep_figure(run: SweepRun, out_dir: str | Path) -> list[Path]:
    """Write ``<name>.png`` and ``<name>.svg`` into ``out_dir``; return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return save_figure(plot_sweep(run), out, run.plan.spec.name)
