"""The study report as one self-contained HTML file.

:func:`render_html` turns a computed :class:`~hhc.report.study.Report` (its ``to_dict()``) and
the PNG figures written for it into one page: figures are embedded as ``data:`` URIs, the style
sheet is inline, nothing is fetched from a network. Every number shown is read from the
``to_dict()`` of a result object (what ``hhc limits``, ``hhc simulate`` and ``hhc compare``
print with ``--json``); each numeric cell carries the exact value in ``data-value`` and
its JSON key in ``data-key``, so a test can hold the page against the commands' JSON.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hhc import paper
from hhc.report.provenance import provenance_html
from hhc.report.study import ReportPlan

__all__ = ["render_html", "fmt"]

from hhc.report.machine_sections import _identified_section, _machine_section, _modes_section
from hhc.report.markup import _CSS, _Cell, _figure, _p, _table, fmt
from hhc.scenarios.describe import GROUND_SPEED_KEY, KM_H_PER_M_S


def _limits_section(limits: dict[str, Any], figures: dict[str, Path]) -> str:
    rows = []
    for i, c in enumerate(limits["cases"]):
        k = f"cases.{i}."
        stable = "yes" if c["stable"] else f"NO ({c['rhp_closed_loop_poles']} RHP poles)"
        rows.append(
            [
                c["name"],
                _Cell(c["kp"], k + "kp", ".4g"),
                _Cell(c["ki"], k + "ki", ".4g"),
                _Cell(c["delay_s"], k + "delay_s", "g"),
                _Cell(
                    c["stable"],
                    k + "stable",
                    text=stable,
                    css="text" if c["stable"] else "text bad",
                ),
                _Cell(c["bandwidth_hz"], k + "bandwidth_hz"),
                _Cell(c["bandwidth_3db_hz"], k + "bandwidth_3db_hz"),
                _Cell(c["ms"], k + "ms", ".2f"),
                _Cell(c["gain_margin"], k + "gain_margin", ".2f"),
                _Cell(c["phase_margin_deg"], k + "phase_margin_deg", ".1f"),
                _Cell(c["delay_margin_s"], k + "delay_margin_s", ".2f"),
            ]
        )
    d = limits["definitions"]
    out = (
        "<h2 id='limits'>The limits table</h2>"
        + _p(
            "The loops of Section IV with the transport delay exact (no Padé approximation). "
            f"Bandwidth: {d['bandwidth_hz']} (the paper's definition; Eq. 30 with 0.3 s: "
            f"{paper.TEXT_PI_DELAY_BANDWIDTH_HZ} Hz in the paper); -3 dB: {d['bandwidth_3db_hz']}; "
            f"Ms: {d['ms']}; GM: {d['gain_margin']}; PM: {d['phase_margin_deg']}; DM: {d['delay_margin_s']}; "
            f"stable: {d['stable']}. Gains in m/s per m and m/s per m s."
        )
        + _table(
            "limits-table",
            [
                "case",
                "kp",
                "ki",
                "delay (s)",
                "stable",
                "BW 0 dB (Hz)",
                "BW -3 dB (Hz)",
                "Ms",
                "GM",
                "PM (deg)",
                "DM (s)",
            ],
            rows,
        )
    )
    out += "<h2 id='plots'>Root locus, sensitivity and Bode plots</h2>"
    for stem, caption in (
        (
            "fig10_root_locus",
            "Fig. 10: root locus of P control without delay; the closed-loop poles for kp = 0.284 "
            "and 150 stay next to the open-loop poles and zeros.",
        ),
        (
            "fig11_sensitivity_p",
            "Fig. 11: sensitivity and complementary sensitivity of P control, kp = 0.284, no delay.",
        ),
        (
            "fig12_sensitivity_pi_delay",
            "Fig. 12: sensitivity of the PI of Eq. (30) with the exact delay.",
        ),
        (
            "bode_plant_loop",
            "Bode plot of the plant and of the loop of Eq. (30) with the exact delay: the delay's "
            "phase lag grows without bound, the lightly damped pole-zero pairs show at "
            f"{_mode_range_hz(limits)}.",
        ),
    ):
        out += _figure(figures[stem], caption)
    return out


def designs_list(names: Sequence[str]) -> str:
    """The designs shown, each with its description from the controller registry."""
    from hhc.controllers.registry import design_entry

    if not names:
        return ""
    items = "".join(
        f"<li><b>{html.escape(n)}</b>: {html.escape(design_entry(n).describe())}</li>"
        for n in names
    )
    return f"<ul class='designs'>{items}</ul>"


def _mode_range_hz(limits: dict[str, Any]) -> str:
    """The span of the plant's pole and zero natural frequencies, e.g. ``1.4-2.1 Hz``."""
    wn = [m["wn_hz"] for key in ("poles", "zeros") for m in limits.get(key, []) if m["wn_hz"] > 0]
    if not wn:
        return "no frequency (the plant has no lightly damped modes)"
    return f"{min(wn):.1f}-{max(wn):.1f} Hz"


def _step_words(experiments: list[dict[str, Any]]) -> str:
    """The experiments' integration step as the runs used it: ``fixed 1 ms step``, or the
    tolerance the steps were chosen for (``hhc report --tol``) and the fixed ones."""
    cases = [c for e in experiments for c in e["cases"]]
    fixed = sorted({c["dt_s"] for c in cases if c.get("step") is None})
    tols = sorted({c["step"]["tol_m"] for c in cases if c.get("step") is not None})
    fixed_words = " and ".join(f"{1000 * dt:g} ms" for dt in fixed)
    if not tols:
        return f"fixed {fixed_words} step"
    chosen = f"step chosen for a max error in h of {' and '.join(f'{t:g}' for t in tols)} m"
    return chosen + (f"; fixed {fixed_words} step in the sine sweeps" if fixed else "")


def _experiments_section(experiments: list[dict[str, Any]], figures: dict[str, Path]) -> str:
    out = "<h2 id='experiments'>The paper's experiments and the three-case block test</h2>" + _p(
        f"Closed-loop simulations with the exact delay ({_step_words(experiments)}): the test bed's step response with "
        "P control and a dead zone (Fig. 7), the closed-loop Bode plot from sine sweeps (Fig. 9) and the "
        "block-tracking study of Section V (Figs. 13-15)."
    )
    for exp in experiments:
        name = exp["scenario"]
        out += f"<h3>{html.escape(name)} v{exp['version']}</h3>"
        if exp["experiment"] == "sine-sweep":
            c = exp["cases"][0]
            rows = [
                [
                    _Cell(f, f"cases.0.frequency_hz.{j}", ".3f"),
                    _Cell(g, f"cases.0.sim_gain_db.{j}", ".2f"),
                    _Cell(lg, f"cases.0.linear_gain_db.{j}", ".2f"),
                    _Cell(p, f"cases.0.sim_phase_deg.{j}", ".1f"),
                    _Cell(lp, f"cases.0.linear_phase_deg.{j}", ".1f"),
                ]
                for j, (f, g, lg, p, lp) in enumerate(
                    zip(
                        c["frequency_hz"],
                        c["sim_gain_db"],
                        c["linear_gain_db"],
                        c["sim_phase_deg"],
                        c["linear_phase_deg"],
                        strict=False,
                    )
                )
            ]
            out += _p(
                f"Largest differences between the simulated sweep and the linear closed loop: "
                f"{fmt(c['max_gain_error_db'])} dB in gain and {fmt(c['max_phase_error_deg'], '.2f')} deg in phase."
            )
            out += _table(
                f"sim-{name}",
                [
                    "f (Hz)",
                    "simulated gain (dB)",
                    "linear gain (dB)",
                    "simulated phase (deg)",
                    "linear phase (deg)",
                ],
                rows,
            )
        else:
            out += _run_table(f"sim-{name}", exp["cases"], "cases")
        out += _figure(
            figures[f"sim-{name}"],
            f"{name}: height against time (m, s)"
            if exp["experiment"] == "time"
            else f"{name}: closed-loop gain (dB) and phase (deg) against frequency (Hz)",
        )
    return out


def _run_table(table_id: str, cases: list[dict[str, Any]], prefix: str) -> str:
    rows = []
    for i, c in enumerate(cases):
        k = f"{prefix}.{i}."
        status = f"DIVERGED at {c['diverged_at_s']:.2f} s" if c["diverged"] else "ok"
        rows.append(
            [
                c["name"],
                _Cell(c["rms_error_m"], k + "rms_error_m", ".2f", 100),
                _Cell(c["max_error_m"], k + "max_error_m", ".2f", 100),
                _Cell(c["share_outside_band"], k + "share_outside_band", ".1f", 100),
                _Cell(c["strikes"], k + "strikes", "d"),
                _Cell(
                    c["peak_cylinder_velocity_m_s"], k + "peak_cylinder_velocity_m_s", ".1f", 1000
                ),
                _Cell(c["valve_reversals"], k + "valve_reversals", "d"),
                _Cell(status, css="text bad" if c["diverged"] else "text"),
            ]
        )
    band = 100 * cases[0]["band_m"] if cases else 0.0
    return _table(
        table_id,
        [
            "case",
            "RMS error (cm)",
            "max error (cm)",
            f"outside ±{band:g} cm (%)",
            "ground strikes",
            "peak cylinder speed (mm/s)",
            "valve reversals",
            "status",
        ],
        rows,
    )


def _comparison_section(comparisons: list[dict[str, Any]], figures: dict[str, Path]) -> str:
    from hhc.studies.robustness import describe_perturbations

    shown = list(dict.fromkeys(c["name"] for cmp in comparisons for c in cmp["controllers"]))
    out = "<h2 id='compare'>Controllers compared, and the ground speed each allows</h2>" + _p(
        "One row per controller (hhc compare): the feedback loop's bandwidth (|S| = 0 dB), Ms and delay margin "
        "on the linear model with the exact delay; the nominal run's errors and ground strikes; the worst RMS "
        f"error over seeded perturbations of the machine ({describe_perturbations()}; the controller stays "
        "the nominal design); and the highest ground speed that keeps the error within the budget."
    )
    out += designs_list(shown)
    for j, cmp in enumerate(comparisons):
        name = cmp["scenario"]
        rows = []
        for i, c in enumerate(cmp["controllers"]):
            k = f"{i}."
            worst = c["worst_rms_error_m"]
            worst_cell = (
                _Cell(worst, k + "worst_rms_error_m", ".2f", 100)
                if worst is not None or not c["unstable_share"]
                else _Cell(
                    worst,
                    k + "worst_rms_error_m",
                    text=f"{100 * c['unstable_share']:.0f} % unstable",
                    css="text bad",
                )
            )
            rms = (
                _Cell(c["rms_error_m"], k + "rms_error_m", ".2f", 100)
                if not c["diverged"]
                else _Cell(c["rms_error_m"], k + "rms_error_m", text="DIVERGED", css="text bad")
            )
            rows.append(
                [
                    c["name"],
                    _Cell(c["bandwidth_hz"], k + "bandwidth_hz"),
                    _Cell(c["ms"], k + "ms", ".2f"),
                    _Cell(c["delay_margin_s"], k + "delay_margin_s", ".2f"),
                    rms,
                    _Cell(c.get("p95_error_m"), k + "p95_error_m", ".2f", 100),
                    _Cell(c.get("share_in_band"), k + "share_in_band", ".1f", 100),
                    _Cell(c["max_error_m"], k + "max_error_m", ".2f", 100),
                    _Cell(c["strikes"], k + "strikes", "d"),
                    worst_cell,
                    _speed_cell(c, k),
                    _speed_km_h_cell(c, k),
                ]
            )
        out += f"<h3>{html.escape(name)} v{cmp['version']}, {html.escape(cmp['case'])}: budget {html.escape(cmp['budget'])}</h3>"
        out += _table(
            # two versions of one scenario (the idealised and the realistic field) side by
            # side: the version tells their tables apart
            f"compare-{name}"
            + (
                f"-v{cmp['version']}" if sum(c["scenario"] == name for c in comparisons) > 1 else ""
            ),
            [
                "controller",
                "BW (Hz)",
                "Ms",
                "DM (s)",
                "RMS (cm)",
                "p95 (cm)",
                "in band (%)",
                "max (cm)",
                "strikes",
                "worst RMS (cm)",
                "max speed (m/s)",
                "(km/h)",
            ],
            rows,
        )
        out += (
            "<ul>"
            + "".join(
                f"<li><b>{html.escape(c['name'])}</b>: {html.escape(c['description'])}</li>"
                for c in cmp["controllers"]
            )
            + "</ul>"
        )
        for stem, caption in (
            ("compare_traces", "height error against time (cm, s), one trace per controller"),
            ("compare_error_distribution", "distribution of the height error (cm)"),
            ("compare_speed_error", "share of distance within the band against ground speed (m/s)"),
        ):
            if (
                f"compare-{j}-{stem}" in figures
            ):  # no speed figure when the speed search was skipped
                out += _figure(figures[f"compare-{j}-{stem}"], f"{name}: {caption}")
    return out


def _speed_cell(c: dict[str, Any], k: str) -> _Cell:
    """The maximum ground speed; 0 is shown with the slowest speed tried, which failed."""
    v = c["max_speed_m_s"]
    if v == 0.0 and c["speed_points"]:
        slowest = min(p["speed_m_s"] for p in c["speed_points"])
        return _Cell(v, k + "max_speed_m_s", text=f"0 (fails at {slowest:g})", css="num bad")
    if c["max_speed_capped"]:  # passed at the top of the scan: at least this fast
        return _Cell(v, k + "max_speed_m_s", text=f"≥ {v:.2f}")
    return _Cell(v, k + "max_speed_m_s", ".2f")


def _speed_km_h_cell(c: dict[str, Any], k: str) -> _Cell:
    """The maximum ground speed in km/h, beside :func:`_speed_cell` (as ``hhc compare``)."""
    v = c["max_speed_m_s"]
    cell = _Cell(v, k + "max_speed_m_s", ".1f", KM_H_PER_M_S)
    if v is not None and c["max_speed_capped"]:
        cell.text = f"≥ {KM_H_PER_M_S * v:.1f}"
    return cell


def _param_heads(path: str) -> list[str]:
    """A swept key's column heads: the ground speed in m/s and, beside it, km/h."""
    return [f"{path} (m/s)", "(km/h)"] if path == GROUND_SPEED_KEY else [path]


def _param_cells(row: dict[str, Any], k: str, path: str) -> list[_Cell]:
    cells = [_Cell(row[path], k + path, "g")]
    if path == GROUND_SPEED_KEY:
        cells.append(_Cell(row[path], k + path, ".1f", KM_H_PER_M_S))
    return cells


def _sweep_section(sweeps: list[dict[str, Any]], figures: dict[str, Path]) -> str:
    out = "<h2 id='whatif'>What-if curves</h2>" + _p(
        "Sweeps of hhc sweep: every point is the scenario case with the swept keys set, its loop analysed with "
        "the exact delay and its run simulated. two-limits-v1 shows the paper's two limits as curves: the "
        "bandwidth a re-tuned PI reaches on Eq. (20) against the delay and against the damping of its zeros."
    )
    for s in sweeps:
        out += (
            f"<h3>{html.escape(s['name'])}: {html.escape(s['scenario'])}, {html.escape(s['case'])}"
        )
        out += f", {html.escape(s['controller'])}</h3>" if s["controller"] else "</h3>"
        dt_swept = "dt_s" in s["parameters"]  # then the parameter's column is the step
        rows = []
        for i, r in enumerate(s["rows"]):
            k = f"rows.{i}."
            rows.append(
                [
                    _Cell(r["point"], k + "point", "d"),
                    *(c for p in s["parameters"] for c in _param_cells(r, k, p)),
                    _Cell(r["stable"], k + "stable"),
                    _Cell(r["bandwidth_hz"], k + "bandwidth_hz"),
                    _Cell(r["bandwidth_3db_hz"], k + "bandwidth_3db_hz"),
                    _Cell(r["ms"], k + "ms", ".2f"),
                    _Cell(r["delay_margin_s"], k + "delay_margin_s", ".2f"),
                    _Cell(r["rms_error_m"], k + "rms_error_m", ".2f", 100),
                    _Cell(r["max_error_m"], k + "max_error_m", ".2f", 100),
                    *([] if dt_swept else [_Cell(r["dt_s"], k + "dt_s", ".4g", 1000)]),
                ]
            )
        out += _figure(
            figures[f"sweep-{s['name']}"],
            f"{s['name']}: bandwidth (Hz) and RMS error (cm) against "
            + " and ".join(s["parameters"]),
        )
        out += _table(
            f"sweep-{s['name']}",
            [
                "point",
                *(h for p in s["parameters"] for h in _param_heads(p)),
                "stable",
                "BW 0 dB (Hz)",
                "BW -3 dB (Hz)",
                "Ms",
                "DM (s)",
                "RMS (cm)",
                "max (cm)",
                *([] if dt_swept else ["dt (ms)"]),
            ],
            rows,
        )
    return out


def _binding_section(data: dict[str, Any]) -> str:
    text = data["binding_limit"]["statement"]
    if data["comparisons"]:
        cmp = data["comparisons"][0]
        by_name = {c["name"]: c for c in cmp["controllers"]}
        base = by_name.get("pi-eq30")
        previews = [
            c for c in cmp["controllers"] if c["name"].startswith("lookahead") and not c["diverged"]
        ]
        if base is not None and previews and not base["diverged"]:
            best = min(previews, key=lambda c: c["rms_error_m"])
            text += (
                f" Feedback alone cannot get past these limits; preview can: on {cmp['scenario']} "
                f"({cmp['case']}) {best['name']} has {100 * best['rms_error_m']:.2f} cm RMS error against "
                f"{100 * base['rms_error_m']:.2f} cm for the PI of Eq. (30) "
                f"({base['rms_error_m'] / best['rms_error_m']:.1f}x lower)."
            )
    return (
        "<h2 id='binding'>What limits this machine</h2>"
        f"<div class='binding' id='binding-statement'>{_p(text)}</div>"
    )


def render_html(plan: ReportPlan, data: dict[str, Any], figures: dict[str, Path]) -> str:
    """The whole page from a report's ``to_dict()`` (``data``) and its plan; ``figures``
    maps each figure's key to its PNG file."""
    params = plan.params
    sections = [
        _binding_section(data),
        _machine_section(params) + _identified_section(params, data["limits"]),
        _modes_section(data["limits"]),
        _limits_section(data["limits"], figures),
        _experiments_section(data["experiments"], figures),
        _comparison_section(data["comparisons"], figures),
        _sweep_section(data["sweeps"], figures),
    ]
    toc = (
        "<nav><ol>"
        + "".join(
            f"<li><a href='#{a}'>{html.escape(t)}</a></li>"
            for a, t in (
                ("binding", "What limits this machine"),
                ("machine", "The machine"),
                ("modes", "Poles and zeros against the paper"),
                ("limits", "The limits table"),
                ("plots", "Root locus, sensitivity and Bode plots"),
                ("experiments", "The paper's experiments"),
                ("compare", "Controllers and ground speed"),
                ("whatif", "What-if curves"),
            )
        )
        + "</ol></nav>"
    )
    title = f"hhc study report: {params.name}"
    return (
        f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body><main>"
        f"<h1>{html.escape(title)}</h1>"
        + provenance_html(plan.provenance)
        + f"<p class='lead'>Header height control after Xie, Alleyne, Greer and Deneault, \"Fundamental Limits in "
        f"Combine Harvester Header Height Control\": the machine, its limits, the paper's experiments, controllers "
        f"that get past the limits, and what-if studies. Plant for the limits: {html.escape(str(data['limits'].get('plant_label', plan.plant)))}. "
        f"SI units; frequencies in Hz.</p>" + toc + "".join(sections) + "</main></body></html>"
    )
