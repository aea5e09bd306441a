"""Figures of the simulated experiments: Fig. 7 (step), Fig. 9 (closed-loop Bode), Fig. 15 (blocks)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from matplotlib.figure import Figure

from hhc.plotting.files import new_figure

if TYPE_CHECKING:  # pragma: no cover
    from hhc.scenarios.runner import CaseResult, ScenarioResult
    from hhc.scenarios.sine_sweep import SineSweepResult
    from hhc.sim.result import SimulationResult

__all__ = ["plot_runs", "plot_time_cases", "plot_step", "plot_sweep", "scenario_figure"]


def time_run(case: CaseResult) -> SimulationResult:
    """The time run of ``case``; a ValueError naming the case if it has none (a sine sweep)."""
    if case.result is None:
        raise ValueError(f"case {case.name!r} has no time run to plot (it is a sine sweep)")
    return case.result


def sine_sweep(case: CaseResult) -> SineSweepResult:
    """The sine sweep of ``case``; a ValueError naming the case if it has none (a time run)."""
    if case.sweep is None:
        raise ValueError(f"case {case.name!r} has no sine sweep to plot (it is a time run)")
    return case.sweep


def plot_runs(
    runs: list[tuple[str, SimulationResult]], fig: Figure | None = None, title: str = ""
) -> Figure:
    """Fig. 15 style: the target (ground + set point) and each run's header tip height
    against time, the height error below, and the cylinder velocity at the bottom."""
    fig = fig or new_figure(figsize=(10, 8))
    ax_h, ax_e, ax_v = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1.3, 1]})
    first = runs[0][1]
    ax_h.plot(first.t_s, first.ground_m, color="0.45", lw=1.2, label="ground under the header tip")
    ax_h.plot(
        first.t_s,
        first.ground_m + first.h_ref_m,
        color="k",
        lw=1.0,
        ls="--",
        label="target: ground + set point",
    )
    for i, (name, r) in enumerate(runs):
        label = name + (f" (diverged at {r.diverged_at_s:.2f} s)" if r.diverged else "")
        ax_h.plot(r.t_s, r.ground_m + r.h_m, color=f"C{i}", lw=1.4, label=label)
        ax_e.plot(
            r.t_s,
            r.error_m * 100.0,
            color=f"C{i}",
            lw=1.1,
            label=f"{name}: RMS {100 * r.metrics.rms_error_m:.1f} cm",
        )
        ax_v.plot(r.t_s, r.l_c_dot_m_s * 1000.0, color=f"C{i}", lw=1.0)
    band = first.band_m * 100.0
    ax_e.axhspan(-band, band, color="0.9", zorder=0, label=f"+-{band:g} cm band")
    ax_h.set_ylabel("height above datum (m)")
    ax_e.set_ylabel("error h_ref - h (cm)")
    ax_v.set_ylabel("cylinder velocity (mm/s)")
    ax_v.set_xlabel("time (s)")
    ax_h.legend(fontsize=8, loc="upper right")
    ax_e.legend(fontsize=8, loc="upper right")
    for a in (ax_h, ax_e, ax_v):
        a.grid(True, alpha=0.3)
    ax_h.set_title(title or "Header tracking (Fig. 15)")
    fig.tight_layout()
    return fig


def plot_time_cases(cases: list[CaseResult], fig: Figure | None = None, title: str = "") -> Figure:
    """:func:`plot_runs` for the cases of a scenario."""
    return plot_runs([(c.name, time_run(c)) for c in cases], fig, title)


def plot_step(case: CaseResult, fig: Figure | None = None, title: str = "") -> Figure:
    """Fig. 7 style: reference, header height and the dead-zone band; valve current below."""
    fig = fig or new_figure(figsize=(9, 6.5))
    ax_h, ax_i = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    r = time_run(case)
    dz = case.case.controller.dead_zone_m
    ax_h.plot(r.t_s, r.h_ref_m, "k--", lw=1.0, label="reference")
    if dz > 0:
        ax_h.fill_between(
            r.t_s,
            r.h_ref_m - dz,
            r.h_ref_m + dz,
            color="C2",
            alpha=0.15,
            label=f"dead zone +-{100 * dz:g} cm",
        )
    ax_h.plot(r.t_s, r.h_m, color="C0", lw=1.6, label="header height (simulated)")
    ax_i.plot(r.t_s, r.current_a, color="C1", lw=1.2, label="valve current command")
    ax_h.set_ylabel("header height above ground (m)")
    ax_i.set_ylabel("valve current (A)")
    ax_i.set_xlabel("time (s)")
    ax_h.legend(fontsize=8, loc="lower right")
    for a in (ax_h, ax_i):
        a.grid(True, alpha=0.3)
    delay = case.case.actuator.delay_s
    ax_h.set_title(
        title or f"Closed-loop step response of the test bed, delay {delay:g} s (Fig. 7)"
    )
    fig.tight_layout()
    return fig


def plot_sweep(case: CaseResult, fig: Figure | None = None, title: str = "") -> Figure:
    """Fig. 9 style: closed-loop magnitude and phase against frequency in Hz."""
    fig = fig or new_figure(figsize=(8.5, 7))
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    s = sine_sweep(case)
    ax_m.semilogx(
        s.curve_frequency_hz,
        s.curve_gain_db,
        color="C0",
        lw=1.5,
        label="linear closed loop, exact delay",
    )
    ax_m.semilogx(
        s.frequency_hz, s.sim_gain_db, "o", color="C3", ms=5, label="simulated sine sweeps"
    )
    ax_p.semilogx(s.curve_frequency_hz, s.curve_phase_deg, color="C0", lw=1.5)
    ax_p.semilogx(s.frequency_hz, s.sim_phase_deg, "o", color="C3", ms=5)
    ax_m.set_ylabel("magnitude |h / h_ref| (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    ax_m.legend(fontsize=8, loc="lower left")
    for a in (ax_m, ax_p):
        a.grid(True, which="both", alpha=0.3)
    ax_m.set_title(title or f"Closed-loop Bode plot, {case.case.spec.plant.kind} plant (Fig. 9)")
    fig.tight_layout()
    return fig


def scenario_figure(result: ScenarioResult) -> Figure:
    """The figure that fits the scenario: sweep -> Fig. 9, one stepped case -> Fig. 7,
    otherwise the tracking figure of Fig. 15."""
    sc = result.scenario
    if sc.experiment == "sine-sweep":
        return plot_sweep(result.cases[0], title=f"{sc.name}: {sc.description}")
    if len(result.cases) == 1 and result.cases[0].case.spec.reference.step_to_m is not None:
        return plot_step(result.cases[0], title=f"{sc.name}: {sc.description}")
    return plot_time_cases(result.cases, title=f"{sc.name}: {sc.description}")
