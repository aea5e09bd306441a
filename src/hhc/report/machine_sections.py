"""The report's sections on the machine: its parameters (changed values marked), where an
identified machine came from, and the plant's poles and zeros against the paper's."""

from __future__ import annotations

import html
from collections.abc import Sequence
from typing import Any

from hhc import paper
from hhc.params import MachineParams
from hhc.report.markup import _Cell, _p, _table
from hhc.report.study import machine_overrides

__all__ = ["_identified_section", "_machine_section", "_modes_section"]


def _machine_section(params: MachineParams) -> str:
    changed_keys = machine_overrides(params)  # what reaches the scenarios as machine.<key>
    rows = []
    for i, r in enumerate(MachineParams.describe()):  # the rows of ``hhc machine --json``
        value = getattr(params, r["key"])
        changed = f"machine.{r['key']}" in changed_keys
        rows.append(
            [
                r["key"],
                _Cell(value, f"parameters.{i}.value", ".6g", css="num bad" if changed else None),
                r["unit"],
                r["source"] + (" (changed by the machine file)" if changed else ""),
                r["description"],
            ]
        )
    return (
        f"<h2 id='machine'>The machine: {html.escape(params.name)}</h2>"
        + _p(
            "Every parameter of the model, in SI units, with where its value comes from. Values a machine "
            "file changed are marked in red."
        )
        + _table("machine-table", ["key", "value", "unit", "source", "description"], rows)
    )


def _identified_section(params: MachineParams, limits: dict[str, Any]) -> str:
    """Where an identified machine came from and how well it is known (``hhc identify``)."""
    ident = params.identified
    if ident is None:
        return ""

    def iv(x: Sequence[float], spec: str) -> str:
        return f"{format(x[0], spec)} to {format(x[1], spec)}"

    rows: list[list[Any]] = []
    for label, modes in (("pole", ident.poles), ("zero", ident.zeros)):
        for i, m in enumerate(modes, start=1):
            rows.append([f"{label} {i}: wn (Hz)", f"{m.wn_hz:.3f}", iv(m.wn_hz_interval, ".3f")])
            rows.append([f"{label} {i}: zeta", f"{m.zeta:.3f}", iv(m.zeta_interval, ".3f")])
    unit = ident.command_unit or "command unit"
    rows += [
        ["high-frequency gain (m/m)", f"{ident.hf_gain:.3f}", iv(ident.hf_gain_interval, ".3f")],
        ["delay T (s)", f"{ident.delay_s:.3f}", iv(ident.delay_s_interval, ".3f")],
        [
            "T + 2 zeta_v / omega_v (s)",
            f"{ident.effective_delay_s:.3f}",
            iv(ident.effective_delay_s_interval, ".3f"),
        ],
        [f"k_hydr (m/s per {unit})", f"{ident.k_hydr:.4g}", iv(ident.k_hydr_interval, ".4g")],
        [f"dead band ({unit})", f"{ident.deadband:.4g}", iv(ident.deadband_interval, ".4g")],
        ["valve (Hz, zeta)", f"{ident.valve_hz:.2f}, {ident.valve_zeta:.2f}", "-"],
    ]
    unc = limits.get("uncertainty") or {}
    for name, u in unc.items():
        if u.get("bandwidth_hz_interval"):
            rows.append([f"{name}: bandwidth (Hz)", "-", iv(u["bandwidth_hz_interval"], ".3f")])
        if u.get("ms_interval"):
            rows.append([f"{name}: Ms", "-", iv(u["ms_interval"], ".3f")])
        if u.get("unstable_share"):
            rows.append([f"{name}: unstable draws", f"{100 * u['unstable_share']:.0f} %", "-"])
    warn = "".join(f"<li>{html.escape(w)}</li>" for w in ident.warnings)
    return (
        "<h3 id='identified'>Identified from test logs</h3>"
        + _p(
            f"This machine was identified by hhc identify from the pulse test "
            f"{ident.pulse_log} and the closed-loop multisine test "
            f"{ident.closed_loop_log} (period {ident.period_s:g} s). "
            "Its plant is the identified one wherever the paper's Eq. (20) would be used; its "
            "physical parameters below are the paper's defaults and are not used by that plant. "
            f"Fit on held-back data: NRMSE {ident.fit_nrmse:.3f} (height, closed-loop test), "
            f"{ident.pulse_nrmse:.4f} (stroke, pulse test). Intervals are 95 %; the loop "
            "intervals come from drawing the plant parameters from the fit's covariance."
        )
        + _table("identified-table", ["quantity", "identified", "95 % interval"], rows)
        + (f"<p>Warnings of the identification:</p><ul>{warn}</ul>" if warn else "")
    )


def _modes_section(limits: dict[str, Any]) -> str:
    rows = []
    for label, modes, ref in (
        ("pole", limits["poles"], paper.TEXT_POLES),
        ("zero", limits["zeros"], paper.TEXT_ZEROS),
    ):
        for i, m in enumerate(modes):
            r = ref[i] if i < len(ref) else (None, None)
            rows.append(
                [
                    f"{label} {i + 1}",
                    _Cell(m["wn_hz"], f"{label}s.{i}.wn_hz"),
                    _Cell(m["zeta"], f"{label}s.{i}.zeta", ".4f"),
                    _Cell(r[0], spec="g"),
                    _Cell(r[1], spec="g"),
                ]
            )
    rows.append(
        [
            "high-frequency gain",
            _Cell(limits["hf_gain"], "hf_gain", ".4f"),
            "",
            _Cell(paper.EQ20_GAIN, spec="g"),
            "",
        ]
    )
    unstable = (
        ", ".join(f"{a:.3g} to {b:.3g}" for a, b in limits["p_control_unstable_kp"]) or "none"
    )
    return (
        "<h2 id='modes'>Poles and zeros of the plant against the paper's</h2>"
        + _p(
            f"Plant: {limits['plant']} (cylinder velocity in m/s to header height in m), actuator model "
            f"{limits['actuator']}. Natural frequency |s|/2π in Hz, damping ratio -Re(s)/|s|; the paper's "
            "values are those of Sec. IV-B."
        )
        + _table(
            "modes-table", ["", "hhc wn (Hz)", "hhc zeta", "paper wn (Hz)", "paper zeta"], rows
        )
        + _p(
            f"P control without delay is unstable for kp between {unstable} (m/s per m): the lightly damped "
            "pole and zero pairs sit so close together that the root locus (Fig. 10) crosses into the right "
            "half plane between them."
        )
    )
