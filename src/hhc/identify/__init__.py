"""Identify your own combine from two test logs (Sec. III-A and Fig. 9 of the paper).

- :mod:`hhc.identify.signals`: the pulse test and the closed-loop multisine test programs;
- :mod:`hhc.identify.logs`: CSV, Parquet, MDF4 and CAN (+DBC) readers, checks and tidying;
- :mod:`hhc.identify.valve`: k_hydr, dead band, delay and valve dynamics (Eqs. 21-23);
- :mod:`hhc.identify.plant`: the mechanical plant of Eq. (20) with the excitation as the
  instrument of its frequency response;
- :mod:`hhc.identify.validate`: the known-machine validation with the nonlinear simulator.

:func:`identify` runs both fits and returns an :class:`Identification`, which writes a
machine file with an ``[identified]`` section that every command takes (``--machine``).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control

from hhc.identify.logs import read_log, tidy
from hhc.identify.plant import (
    FrequencyResponse,
    PlantFit,
    fit_plant,
    frequency_response,
    holdout_check,
)
from hhc.identify.signals import MultisineDesign, PulseDesign, multisine_program, pulse_program
from hhc.identify.valve import ValveFit, fit_valve
from hhc.params.identified import PLANT_PARAMETER_NAMES, IdentifiedMode, IdentifiedPlant
from hhc.params.machine import MachineParams

__all__ = [
    "Identification",
    "identify",
    "PulseDesign",
    "MultisineDesign",
    "pulse_program",
    "multisine_program",
    "MACHINE_FILE_NAME",
]

MACHINE_FILE_NAME = "machine.toml"


@dataclass(frozen=True)
class Identification:
    """Both fits of :func:`identify` and where they came from."""

    valve: ValveFit
    plant: PlantFit
    pulse_log: str
    closed_loop_log: str
    warnings: tuple[str, ...]

    @property
    def effective_delay_s(self) -> float:
        return self.valve.effective_delay_s

    def plant_tf(self) -> control.TransferFunction:
        from hhc.models.identified import identified_plant

        return identified_plant(self.section())

    def section(self) -> IdentifiedPlant:
        """The ``[identified]`` section of the machine file."""
        pf, vf = self.plant, self.valve
        idx = [list(PLANT_PARAMETER_NAMES).index(n) for n in PLANT_PARAMETER_NAMES]
        cov = pf.cov[: len(idx), : len(idx)]
        return IdentifiedPlant(
            poles=[IdentifiedMode.model_validate(m) for m in pf.modes("pole")],
            zeros=[IdentifiedMode.model_validate(m) for m in pf.modes("zero")],
            hf_gain=pf.value("hf_gain"),
            hf_gain_interval=pf.interval("hf_gain"),
            delay_s=vf.delay_s,
            delay_s_interval=vf.interval("delay_s"),
            effective_delay_s=vf.effective_delay_s,
            effective_delay_s_interval=vf.effective_delay_interval(),
            valve_hz=vf.valve_hz,
            valve_zeta=vf.valve_zeta,
            k_hydr=vf.k_hydr,
            k_hydr_interval=vf.interval("k_hydr"),
            deadband=vf.deadband,
            deadband_interval=vf.interval("deadband"),
            command_unit=vf.command_unit,
            latency_s=pf.value("latency_s"),
            covariance=[[float(x) for x in row] for row in cov]
            if all(math.isfinite(x) for x in cov.ravel())
            else [],
            fit_nrmse=pf.holdout_nrmse,
            pulse_nrmse=vf.holdout_nrmse if math.isfinite(vf.holdout_nrmse) else vf.nrmse,
            pulse_log=self.pulse_log,
            closed_loop_log=self.closed_loop_log,
            period_s=pf.frf.period_s,
            warnings=list(self.warnings),
        )

    def machine(self, name: str = "identified machine") -> MachineParams:
        """A machine carrying the identified plant, valve and delay."""
        vf = self.valve
        return MachineParams(
            name=name,
            k_hydr_m_s_A=vf.k_hydr,
            # to the simulator's 1 ms step (well inside the delay's interval); [identified]
            # keeps the fitted value
            delay_s=round(vf.delay_s, 3),
            valve_bandwidth_hz=vf.valve_hz,
            valve_damping=min(vf.valve_zeta, 10.0),
            identified=self.section(),
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``hhc identify --json`` (without ``machine_file``)."""
        s = self.section()
        v = self.valve.to_dict()
        return {
            "poles": [m.model_dump() for m in s.poles],
            "zeros": [m.model_dump() for m in s.zeros],
            "hf_gain": s.hf_gain,
            "hf_gain_interval": s.hf_gain_interval,
            "delay_s": s.delay_s,
            "delay_s_interval": s.delay_s_interval,
            "effective_delay_s": s.effective_delay_s,
            "effective_delay_s_interval": s.effective_delay_s_interval,
            "valve_hz": s.valve_hz,
            "valve_hz_interval": v["valve_hz_interval"],
            "valve_zeta": s.valve_zeta,
            "valve_zeta_interval": v["valve_zeta_interval"],
            "k_hydr": s.k_hydr,
            "k_hydr_interval": s.k_hydr_interval,
            "deadband": s.deadband,
            "deadband_interval": s.deadband_interval,
            "command_unit": s.command_unit,
            "latency_s": s.latency_s,
            "fit": s.fit_nrmse,
            "fit_pulse": s.pulse_nrmse,
            "fit_definition": "NRMSE = rms(measured - predicted) / rms(measured - mean) on data "
            "not used for fitting (the last quarter of the multisine periods; every third "
            "pulse pair)",
            "chi2_dof": self.plant.chi2_dof,
            "tones": int(self.plant.frf.frequency_hz.size),
            "periods": self.plant.frf.periods,
            "pulse_log": self.pulse_log,
            "closed_loop_log": self.closed_loop_log,
            "warnings": list(self.warnings),
        }

    def write_machine_file(self, out_dir: Path, name: str = "identified machine") -> Path:
        """Write ``out_dir/machine.toml`` (to a temporary name, then renamed into place)."""
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / MACHINE_FILE_NAME
        text = machine_toml(self.machine(name))
        fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=".machine-", suffix=".toml")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
        return path


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, int):
        return repr(float(value))
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise TypeError(f"no TOML for {type(value).__name__}")


def machine_toml(params: MachineParams) -> str:
    """A machine file: the changed top-level keys, then the ``[identified]`` table."""
    base = MachineParams().model_dump()
    data = params.model_dump()
    lines = ["# written by `hhc identify`: a machine identified from its test logs", ""]
    for key, value in data.items():
        if key != "identified" and value != base[key]:
            lines.append(f"{key} = {_toml(value)}")
    if data.get("identified") is not None:
        lines += ["", "[identified]"]
        for key, value in data["identified"].items():
            if key in ("poles", "zeros"):
                lines.append(f"{key} = [")
                lines += [f"  {_toml(m)}," for m in value]
                lines.append("]")
            elif key == "covariance":
                lines.append("covariance = [")
                lines += [f"  {_toml(row)}," for row in value]
                lines.append("]")
            else:
                lines.append(f"{key} = {_toml(value)}")
    return "\n".join(lines) + "\n"


def near_cancellations(plant: PlantFit, within: float = 0.05) -> list[str]:
    """Warnings for pole and zero pairs closer than ``within`` (relative) in frequency: a
    nearly cancelling pair barely shows in the response, so its damping and exact frequency
    are poorly determined, and the normal interval from the local Jacobian understates that
    (on the validation machine A the test's Cramer-Rao bound for such a pair is 7.5 % in
    frequency and 0.07 in damping, 1 sigma, while the local interval can miss the truth; see
    the README). Such a pair matters little for the loop."""
    out = []
    for p in plant.modes("pole"):
        for z in plant.modes("zero"):
            if abs(p["wn_hz"] / z["wn_hz"] - 1) < within:
                out.append(
                    f"pole {p['wn_hz']:.3f} Hz and zero {z['wn_hz']:.3f} Hz nearly cancel: their "
                    f"frequency and damping ({p['zeta']:.3f}, {z['zeta']:.3f}) are poorly "
                    "determined, possibly worse than their intervals say (a test's information limit: "
                    "more stroke near them or a longer test resolves them)"
                )
    return out


def identify(
    pulse: str | Path,
    closed_loop: str | Path,
    *,
    columns: Mapping[str, str] | None = None,
    dbc: str | Path | None = None,
    period_s: float | None = None,
) -> Identification:
    """Identify the valve, delay and plant from a pulse-test log and a closed-loop multisine
    log (see the package docstring); ``period_s`` defaults to :class:`MultisineDesign`'s."""
    period = MultisineDesign().period_s if period_s is None else float(period_s)
    p_log = tidy(read_log(pulse, columns, dbc, min_duration_s=5.0, what="pulse log"))
    c_log = tidy(
        read_log(closed_loop, columns, dbc, min_duration_s=4 * period, what="closed-loop log")
    )
    valve = fit_valve(p_log)
    frf: FrequencyResponse = frequency_response(c_log, period)
    plant = holdout_check(fit_plant(frf), c_log)
    warnings = list(frf.warnings) + near_cancellations(plant)
    for lg in (p_log, c_log):
        if lg.gaps:
            warnings.append(
                f"{lg.source}: {len(lg.gaps)} gap(s) in the log "
                + ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in lg.gaps)
                + " (left out of the fits)"
            )
    return Identification(valve, plant, str(pulse), str(closed_loop), tuple(warnings))
