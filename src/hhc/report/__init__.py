"""The study report: one command from a machine file to a readable report.

:func:`~hhc.report.study.run_report` computes every part with the same code as the
commands (``hhc limits``, ``hhc simulate``, ``hhc compare``, ``hhc sweep``);
:func:`write_report` writes the figures (PNG and SVG, by :mod:`hhc.plotting`), the numbers
as ``report.json`` and one self-contained ``report.html`` (:mod:`hhc.report.html`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from hhc.report.html import render_html
from hhc.report.study import (
    DEFAULT_SWEEPS,
    PAPER_EXPERIMENTS,
    Report,
    ReportPlan,
    machine_overrides,
    run_report,
)

__all__ = [
    "DEFAULT_SWEEPS",
    "PAPER_EXPERIMENTS",
    "Report",
    "ReportPlan",
    "ReportFiles",
    "machine_overrides",
    "run_report",
    "write_report",
]


@dataclass(frozen=True)
class ReportFiles:
    """Where :func:`write_report` put things."""

    html: Path
    json: Path
    figures: dict[str, Path]


def write_report(report: Report, out_dir: str | Path) -> ReportFiles:
    """Write ``out_dir/figures/*.png|svg``, ``out_dir/report.json`` and ``out_dir/report.html``.

    The HTML is written last, to a temporary name and then renamed, so an interrupted
    report never leaves a partial page behind.
    """
    from hhc.plotting.compare import write_compare_figures
    from hhc.plotting.limits import save_figure, write_limits_figures
    from hhc.plotting.simulation import scenario_figure
    from hhc.plotting.sweep import write_sweep_figure

    out = Path(out_dir)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    figures: dict[str, Path] = {}

    def png(paths: list[Path]) -> list[Path]:
        return [p for p in paths if p.suffix == ".png"]

    for p in png(write_limits_figures(report.limits, fig_dir)):
        figures[p.stem] = p
    for result in report.experiments:
        figures[f"sim-{result.scenario.name}"] = png(
            save_figure(scenario_figure(result), fig_dir, f"sim_{result.scenario.name}")
        )[0]
    for j, cmp in enumerate(report.comparisons):
        sub = fig_dir / f"compare_{j}_{cmp.scenario.name}"
        for p in png(write_compare_figures(cmp, sub)):
            figures[f"compare-{j}-{p.stem}"] = p
    for run in report.sweeps:
        figures[f"sweep-{run.plan.spec.name}"] = png(write_sweep_figure(run, fig_dir))[0]
    data = report.to_dict()
    json_path = out / "report.json"
    json_path.write_text(json.dumps(data, indent=2, allow_nan=False), encoding="utf-8")
    html_path = out / "report.html"
    partial = out / ".report.html.partial"
    partial.write_text(render_html(report.plan, data, figures), encoding="utf-8")
    partial.replace(html_path)
    return ReportFiles(html_path, json_path, figures)
