"""The fundamental-limits study of Section IV: plant modes, root locus, sensitivity,
bandwidth, margins and stability for the paper's four controller cases.

Every loop is C(s) A(s) P(s), with P the plant (cylinder velocity -> header height), A
the actuator path from velocity command to cylinder velocity (the exact 0.3 s delay of
Eq. 23, optionally with the valve of Eq. 22), and C the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import control
import numpy as np

from hhc import paper
from hhc.analysis.bode_integral import BodeIntegral, bode_sensitivity_integral
from hhc.analysis.frequency import (
    SensitivityResponse,
    bandwidth_hz,
    peak_sensitivity,
    sensitivity_response,
)
from hhc.analysis.identified_limits import identified_summary, loop_spread
from hhc.analysis.margins import margins
from hhc.analysis.modes import Mode, transmission_modes
from hhc.analysis.root_locus import RootLocus, root_locus
from hhc.analysis.stability import stability
from hhc.controllers.pid import PI_EQ30, PI_EQ31, PID
from hhc.models.delayed import DelayedTF
from hhc.models.hydraulics import ActuatorKind, velocity_command_path
from hhc.models.plants import PlantModel, make_plant
from hhc.params.machine import MachineParams

__all__ = [
    "PlantKind",
    "PLANT_KINDS",
    "plant_tf",
    "LimitsCase",
    "LoopReport",
    "analyze_loop",
    "paper_cases",
    "LimitsStudy",
    "limits_study",
]

PlantKind = Literal["auto", "published", "linearized", "nonlinear", "identified"]
#: The plant kinds of the limits study (the factory has more, e.g. the test bed).
PLANT_KINDS: tuple[str, ...] = ("auto", "published", "linearized", "nonlinear", "identified")


def plant_tf(
    kind: str = "published", params: MachineParams | None = None
) -> control.TransferFunction:
    """The factory's plant (:func:`hhc.models.plants.make_plant`) as a transfer function:
    cylinder velocity (m/s) -> header height (m), at the machine's set point ``h_set_m``.

    Examples
    --------
    >>> plant_tf("published").poles().size
    5
    """
    return make_plant(kind, params, warn=False).tf


@dataclass(frozen=True)
class LimitsCase:
    """A controller case of Section IV: a PID and the actuator delay it runs with."""

    name: str
    controller: PID
    delay_s: float
    paper: dict[str, Any] = field(default_factory=dict)


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class LoopReport:
    """Everything Section IV reads off one loop, the delay exact.

    Bandwidth is the first frequency at which |S| reaches 1 (``bandwidth_hz``) or
    1/sqrt(2) (``bandwidth_3db_hz``). Margins of an unstable loop are shown but are not
    stability margins; its delay margin is ``nan``.

    Examples
    --------
    >>> import hhc
    >>> r = hhc.analyze_loop(hhc.published_plant(), hhc.PI_EQ30,
    ...                      hhc.velocity_command_path(hhc.MachineParams()), "Eq. 30")
    >>> r.to_dict()["stable"], r.rhp_poles, r.pade_rhp_poles
    (True, 0, 0)
    """

    name: str
    kp: float
    ki: float
    delay_s: float
    stable: bool
    rhp_poles: int
    pade_rhp_poles: int
    rightmost_pole: complex
    bandwidth_hz: float
    bandwidth_3db_hz: float
    ms: float
    ms_frequency_hz: float
    gain_margin: float
    phase_margin_deg: float
    gain_crossover_hz: float
    delay_margin_s: float
    bode_integral: BodeIntegral | None
    sensitivity: SensitivityResponse
    paper: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary; infinite or undefined values become ``None``."""
        out = {
            "name": self.name,
            "kp": self.kp,
            "ki": self.ki,
            "delay_s": self.delay_s,
            "stable": self.stable,
            "rhp_closed_loop_poles": self.rhp_poles,
            "pade_rhp_closed_loop_poles": self.pade_rhp_poles,
            "rightmost_pole": {"re": self.rightmost_pole.real, "im": self.rightmost_pole.imag},
            "bandwidth_hz": _finite_or_none(self.bandwidth_hz),
            "bandwidth_3db_hz": _finite_or_none(self.bandwidth_3db_hz),
            "ms": _finite_or_none(self.ms),
            "ms_frequency_hz": _finite_or_none(self.ms_frequency_hz),
            "gain_margin": _finite_or_none(self.gain_margin),
            "phase_margin_deg": _finite_or_none(self.phase_margin_deg),
            "gain_crossover_hz": _finite_or_none(self.gain_crossover_hz),
            "delay_margin_s": _finite_or_none(self.delay_margin_s),
        }
        if self.bode_integral is not None:
            out["bode_integral"] = {
                "value": self.bode_integral.value,
                "theory": self.bode_integral.theory,
                "reduction_area": self.bode_integral.reduction_area,
                "amplification_area": self.bode_integral.amplification_area,
            }
        return out


def analyze_loop(
    plant: control.TransferFunction | control.StateSpace,
    controller: PID,
    actuator: DelayedTF,
    name: str = "loop",
    paper_values: dict[str, Any] | None = None,
) -> LoopReport:
    """Analyse the loop C(s) A(s) P(s) with the exact delay of the actuator path ``A``.

    Examples
    --------
    >>> import hhc
    >>> report = hhc.analyze_loop(hhc.published_plant(), hhc.PI_EQ30,
    ...                           hhc.velocity_command_path(hhc.MachineParams()), "Eq. 30")
    >>> report.stable, round(report.bandwidth_hz, 3), round(report.delay_margin_s, 2)
    (True, 0.176, 1.23)
    """
    loop = actuator * controller.tf() * control.tf(plant)
    stab = stability(loop)
    mar = margins(loop)
    ms, ms_f = peak_sensitivity(loop)
    return LoopReport(
        name=name,
        kp=controller.kp,
        ki=controller.ki,
        delay_s=loop.delay_s,
        stable=stab.stable,
        rhp_poles=stab.rhp_poles,
        pade_rhp_poles=stab.pade_rhp_poles,
        rightmost_pole=stab.rightmost_pole,
        bandwidth_hz=bandwidth_hz(loop, "S=0dB"),
        bandwidth_3db_hz=bandwidth_hz(loop, "S=-3dB"),
        ms=ms,
        ms_frequency_hz=ms_f,
        gain_margin=mar.gain_margin,
        phase_margin_deg=mar.phase_margin_deg,
        gain_crossover_hz=mar.gain_crossover_hz,
        delay_margin_s=mar.delay_margin_s if stab.stable else float("nan"),
        bode_integral=bode_sensitivity_integral(loop) if stab.stable else None,
        sensitivity=sensitivity_response(loop, label=name),
        paper=dict(paper_values or {}),
    )


def paper_cases(params: MachineParams) -> list[LimitsCase]:
    """The four cases of Section IV; the delayed ones use the machine's delay T."""
    t = params.delay_s
    return [
        LimitsCase(
            "P-0.284-nodelay",
            PID(paper.FIG10_KP[0]),
            0.0,
            {
                "bandwidth_hz": f"~{paper.TEXT_P_BANDWIDTH_HZ} (read off Fig. 11)",
                "stable": "yes (Fig. 10)",
            },
        ),
        LimitsCase(
            f"PI-eq30-delay{t:g}",
            PI_EQ30,
            t,
            {
                "bandwidth_hz": f"{paper.TEXT_PI_DELAY_BANDWIDTH_HZ} (Sec. IV-C, Fig. 12)",
                "stable": "yes (case 3 of Fig. 15)",
            },
        ),
        LimitsCase(
            f"PI-eq31-delay{t:g}",
            PI_EQ31,
            t,
            {"stable": "no (implied: Sec. V falls back to Eq. 30 'to ensure stability')"},
        ),
        LimitsCase("PI-eq31-nodelay", PI_EQ31, 0.0, {"stable": "yes (cases 1-2 of Fig. 15)"}),
    ]


@dataclass(frozen=True)
class LimitsStudy:
    """The result of :func:`limits_study`: modes, root locus and the four loop reports."""

    machine: MachineParams
    plant_kind: str
    actuator_kind: str
    plant: control.TransferFunction
    poles: list[Mode]
    zeros: list[Mode]
    hf_gain: float
    root_locus: RootLocus
    cases: list[LoopReport]
    uncertainty: dict[str, Any] | None = None
    plant_model: PlantModel | None = None

    @property
    def plant_label(self) -> str:
        """Which plant the study used, for people."""
        return self.plant_kind if self.plant_model is None else self.plant_model.label

    def case(self, prefix: str) -> LoopReport:
        """The first case whose name starts with ``prefix``."""
        return next(c for c in self.cases if c.name.startswith(prefix))

    def to_dict(self) -> dict[str, Any]:
        return {
            "machine": self.machine.name,
            "plant": self.plant_kind,
            **(
                {}
                if self.plant_model is None
                else {
                    "plant_label": self.plant_model.label,
                    "ignored_machine_keys": list(self.plant_model.ignored_keys),
                }
            ),
            "actuator": self.actuator_kind,
            "hf_gain": self.hf_gain,
            "poles": [m.to_dict() for m in self.poles],
            "p_control_unstable_kp": [list(i) for i in self.root_locus.unstable_gain_intervals],
            "zeros": [m.to_dict() for m in self.zeros],
            "cases": [c.to_dict() for c in self.cases],
            "definitions": DEFINITIONS,
            "identified": None
            if self.machine.identified is None
            else identified_summary(self.machine),
            "uncertainty": self.uncertainty,
        }

    def table_rows(self) -> list[tuple[str, str, str, str]]:
        """(quantity, hhc, paper, definition) rows for the ``hhc limits`` table."""
        rows: list[tuple[str, str, str, str]] = []
        for label, found, published in (
            ("pole", self.poles, paper.TEXT_POLES),
            ("zero", self.zeros, paper.TEXT_ZEROS),
        ):
            for i, m in enumerate(found):
                ref = published[i] if i < len(published) else None
                rows.append(
                    (
                        f"{label} {i + 1}",
                        f"{m.wn_hz:.3f} Hz, zeta {m.zeta:.4f}",
                        f"{ref[0]} Hz, zeta {ref[1]} (Sec. IV-B)" if ref else "-",
                        "|s|/2pi, -Re(s)/|s|",
                    )
                )
        rows.append(
            (
                "high-frequency gain",
                f"{self.hf_gain:.4f}",
                f"{paper.EQ20_GAIN} (Eq. 20)",
                "lim s P(s), s -> inf",
            )
        )
        intervals = (
            ", ".join(f"{a:.3g} to {b:.3g}" for a, b in self.root_locus.unstable_gain_intervals)
            or "none"
        )
        rows.append(
            (
                "P control, no delay: unstable kp",
                intervals,
                "not stated (Fig. 10)",
                "kp with an RHP root of 1 + kp P",
            )
        )
        for c in self.cases:
            p = c.paper
            stab = "stable" if c.stable else f"UNSTABLE ({c.rhp_poles} RHP poles)"
            rows += [
                (
                    f"{c.name}: stability",
                    stab + ("" if c.rhp_poles == c.pade_rhp_poles else " (Pade disagrees)"),
                    p.get("stable", "-"),
                    DEFINITIONS["stable"],
                ),
                (
                    f"{c.name}: bandwidth",
                    _fmt(c.bandwidth_hz, "Hz"),
                    p.get("bandwidth_hz", "-"),
                    DEFINITIONS["bandwidth_hz"],
                ),
                (
                    f"{c.name}: -3 dB bandwidth",
                    _fmt(c.bandwidth_3db_hz, "Hz"),
                    "-",
                    DEFINITIONS["bandwidth_3db_hz"],
                ),
                (
                    f"{c.name}: Ms",
                    f"{c.ms:.3f} at {c.ms_frequency_hz:.3f} Hz",
                    "-",
                    DEFINITIONS["ms"],
                ),
                (
                    f"{c.name}: gain margin",
                    _fmt(c.gain_margin, ""),
                    "-",
                    DEFINITIONS["gain_margin"],
                ),
                (
                    f"{c.name}: phase margin",
                    _fmt(c.phase_margin_deg, "deg"),
                    "-",
                    DEFINITIONS["phase_margin_deg"],
                ),
                (
                    f"{c.name}: delay margin",
                    _fmt(c.delay_margin_s, "s"),
                    "-",
                    DEFINITIONS["delay_margin_s"],
                ),
            ]
        return rows


def _fmt(x: float, unit: str) -> str:
    if math.isnan(x):
        return "undefined"
    if math.isinf(x):
        return "inf"
    return f"{x:.3f} {unit}".strip()


DEFINITIONS = {
    "stable": "Nyquist count on the exact delay; Pade(10) agrees",
    "bandwidth_hz": "first f where |S| reaches 0 dB",
    "bandwidth_3db_hz": "first f where |S| reaches -3 dB",
    "ms": "max |S(jw)|",
    "gain_margin": "1/|L| at -180 deg (smallest > 1)",
    "phase_margin_deg": "180 + angle L at |L| = 1",
    "delay_margin_s": "min PM / w_c (stable loops)",
}


def limits_study(
    params: MachineParams | None = None,
    plant_kind: str = "auto",
    actuator_kind: ActuatorKind = "delay",
) -> LimitsStudy:
    """Run the Section IV analysis on a machine, a plant kind and an actuator model.

    ``plant_kind`` goes to :func:`hhc.models.plants.make_plant` (``auto``: Eq. (20) for the
    paper combine's mechanics, the linearized nonlinear model for other mechanics); the
    study's ``plant_kind`` is the kind used.

    Examples
    --------
    >>> study = limits_study()
    >>> study.plant_kind, round(study.case("PI-eq30").bandwidth_hz, 3)
    ('published', 0.176)
    """
    params = params or MachineParams()
    model = make_plant(plant_kind, params)
    plant_kind = model.kind
    plant = model.tf
    poles, zeros = transmission_modes(plant)
    num = np.trim_zeros(np.asarray(plant.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(plant.den[0][0], dtype=float), "f")
    cases = [
        analyze_loop(
            plant,
            case.controller,
            velocity_command_path(params, actuator_kind, delay_s=case.delay_s),
            case.name,
            case.paper,
        )
        for case in paper_cases(params)
    ]
    uncertainty = None
    if plant_kind == "identified":
        uncertainty = {
            case.name: loop_spread(params, case.controller, case.delay_s, actuator_kind)
            for case in paper_cases(params)
            if case.delay_s > 0 and case.controller is PI_EQ30
        }
    return LimitsStudy(
        machine=params,
        plant_kind=plant_kind,
        actuator_kind=actuator_kind,
        plant=plant,
        poles=poles,
        zeros=zeros,
        hf_gain=float(num[0] / den[0]),
        root_locus=root_locus(plant, paper.FIG10_KP),
        cases=cases,
        uncertainty=uncertainty,
        plant_model=model,
    )
