"""Robustness: every controller on seeded perturbations of the machine.

The perturbation set: header mass and inertia, tire stiffness and damping each within
+-20 % of nominal (the header inertia is perturbed about its own centre of gravity and
moved to the pivot with the perturbed mass, I_h = I_cg + m_h l_cgh^2, so every sample is
a physically possible header); the delay within 0.2-0.4 s; the valve bandwidth within 5-15 Hz (the
valve of Eq. 22 is switched on). Samples are drawn uniformly from a seeded generator, so
a study is repeatable. The report gives the nominal run, the median and the worst case of
each metric, and the share of runs that went unstable (diverged).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hhc.params.machine import MachineParams
from hhc.scenarios.case import Case, scenario_case
from hhc.scenarios.runner import run_case
from hhc.scenarios.schema import Scenario

__all__ = [
    "PERTURBATIONS",
    "perturbation_samples",
    "describe_perturbations",
    "perturbed_cases",
    "RobustnessResult",
    "robustness_study",
]

#: name -> (kind, low, high): "scale" multiplies the machine's value, "value" sets it.
PERTURBATIONS: dict[str, tuple[str, float, float]] = {
    "machine.m_h_kg": ("scale", 0.8, 1.2),
    "header_cg_inertia": ("scale", 0.8, 1.2),
    "machine.k_f_N_m": ("scale", 0.8, 1.2),
    "machine.k_r_N_m": ("scale", 0.8, 1.2),
    "machine.b_f_N_s_m": ("scale", 0.8, 1.2),
    "machine.b_r_N_s_m": ("scale", 0.8, 1.2),
    "actuator.delay_s": ("value", 0.2, 0.4),
    "machine.valve_bandwidth_hz": ("value", 5.0, 15.0),
}


#: How :func:`describe_perturbations` names the perturbed keys.
_NAMES = {
    "machine.m_h_kg": "header mass",
    "header_cg_inertia": "header inertia",
    "machine.k_f_N_m": "front tire stiffness",
    "machine.k_r_N_m": "rear tire stiffness",
    "machine.b_f_N_s_m": "front tire damping",
    "machine.b_r_N_s_m": "rear tire damping",
    "actuator.delay_s": "delay",
    "machine.valve_bandwidth_hz": "valve",
}
_UNITS = {"actuator.delay_s": "s", "machine.valve_bandwidth_hz": "Hz"}


def describe_perturbations() -> str:
    """The perturbation set of :data:`PERTURBATIONS` in words (for reports).

    Examples
    --------
    >>> describe_perturbations()
    'header mass, header inertia, front tire stiffness, rear tire stiffness, front tire damping and rear tire damping ±20 %, delay 0.2-0.4 s, valve 5-15 Hz'
    """
    scaled: dict[tuple[float, float], list[str]] = {}
    parts = []
    for key, (kind, lo, hi) in PERTURBATIONS.items():
        if kind == "scale":
            scaled.setdefault((lo, hi), []).append(_NAMES.get(key, key))
        else:
            parts.append(f"{_NAMES.get(key, key)} {lo:g}-{hi:g} {_UNITS.get(key, '')}".strip())
    groups = []
    for (lo, hi), names in scaled.items():
        what = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
        if abs((1 - lo) - (hi - 1)) < 1e-12:
            groups.append(f"{what} ±{100 * (hi - 1):g} %")
        else:
            groups.append(f"{what} x{lo:g}-{hi:g}")
    return ", ".join(groups + parts)


def perturbation_samples(
    n: int, seed: int, machine: MachineParams, dt_s: float
) -> list[dict[str, Any]]:
    """``n`` override sets; delays are rounded to the integration step (the engine needs
    a whole number of steps)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        o: dict[str, Any] = {"actuator.valve": True}
        for key, (kind, lo, hi) in PERTURBATIONS.items():
            u = float(rng.uniform(lo, hi))
            if key == "header_cg_inertia":
                i_cg = machine.I_h_kg_m2 - machine.m_h_kg * machine.l_cgh_m**2
                o["machine.I_h_kg_m2"] = i_cg * u + o["machine.m_h_kg"] * machine.l_cgh_m**2
            elif kind == "scale":
                o[key] = getattr(machine, key.split(".", 1)[1]) * u
            elif key == "actuator.delay_s":
                o[key] = round(u / dt_s) * dt_s
            else:
                o[key] = u
        out.append(o)
    return out


@dataclass(frozen=True)
class RobustnessResult:
    nominal: dict[str, Any]
    runs: list[dict[str, Any]] = field(default_factory=list)
    samples: list[dict[str, Any]] = field(default_factory=list)

    @property
    def unstable_share(self) -> float:
        return float(np.mean([r["diverged"] for r in self.runs])) if self.runs else 0.0

    def _stat(self, key: str, how: str) -> float | None:
        vals = [r[key] for r in self.runs if not r["diverged"]]
        if not vals:
            return None
        return float(np.median(vals) if how == "median" else np.max(vals))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"n_runs": len(self.runs), "unstable_share": self.unstable_share}
        for key in ("rms_error_m", "p95_error_m", "max_error_m", "share_outside_band"):
            out[key] = {
                "nominal": self.nominal[key],
                "median": self._stat(key, "median"),
                "worst": self._stat(key, "worst"),
            }
        return out

    @property
    def worst_rms_error_m(self) -> float:
        """Worst RMS error over the stable runs (inf if any run diverged)."""
        if any(r["diverged"] for r in self.runs):
            return float("inf")
        return float(max(r["rms_error_m"] for r in self.runs))


def split_sample(sample: dict[str, Any]) -> tuple[dict[str, Any], float | None, bool | None]:
    """A sample of :func:`perturbation_samples` as (machine changes, delay_s, valve)."""
    machine = {k.split(".", 1)[1]: v for k, v in sample.items() if k.startswith("machine.")}
    return machine, sample.get("actuator.delay_s"), sample.get("actuator.valve")


def perturbed_cases(case: Case, n: int, seed: int) -> tuple[list[dict[str, Any]], list[Case]]:
    """``n`` seeded samples and the case on each perturbed machine, controller kept."""
    samples = perturbation_samples(n, seed, case.machine, case.step.dt_s)
    cases = []
    for s in samples:
        machine, delay_s, valve = split_sample(s)
        cases.append(case.perturbed(machine, delay_s=delay_s, valve=valve))
    return samples, cases


def robustness_study(
    case: Case | Scenario,
    source: str = "scenario",
    overrides: dict[str, Any] | None = None,
    n: int = 20,
    seed: int = 0,
    case_name: str | None = None,
    *,
    nominal: dict[str, Any] | None = None,
) -> RobustnessResult:
    """Run a case nominally and on ``n`` seeded perturbations of its machine.

    ``case`` is a built :class:`~hhc.scenarios.case.Case`, or a scenario whose case
    ``case_name`` (default the last, with ``overrides``) is built. The controller is the
    case's, designed once for the nominal machine and kept for every perturbed run: the
    perturbations are what the controller does not know. ``nominal``: the summary of the
    nominal run if it was run already.
    """
    if isinstance(case, Scenario):
        case = scenario_case(case, source, overrides, case_name)
    if nominal is None:
        nominal = run_case(case).summary()
    samples, cases = perturbed_cases(case, n, seed)
    runs = [run_case(c).summary() for c in cases]
    return RobustnessResult(nominal, runs, samples)
