"""The time run of a case: the closed loop over the terrain (Figs. 7, 13-15; field runs)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from hhc.controllers.commissioning import DelayIdentification, identify_delay
from hhc.controllers.feedforward import MpcLimits, preview_series
from hhc.scenarios.case import Case
from hhc.scenarios.parts import COMMISSIONING_SEED_OFFSET
from hhc.scenarios.schema import ReferenceSpec
from hhc.sim import prepare
from hhc.sim.result import SimulationResult

__all__ = [
    "commissioning",
    "feedforward_series",
    "preview_command",
    "reference_signal",
    "run_time",
    "run_time_reported",
]


def reference_signal(r: ReferenceSpec) -> float | Callable[[np.ndarray], np.ndarray]:
    """The height set point (m): constant, or a step from ``height_m`` to ``step_to_m``."""
    if r.step_to_m is None:
        return r.height_m
    step_to, step_at, height = r.step_to_m, r.step_at_s, r.height_m
    return lambda t: np.where(t >= step_at, step_to, height)


def commissioning(case: Case) -> DelayIdentification:
    """The commissioning test of :mod:`hhc.controllers.commissioning` on the case's machine
    (its plant, actuator and height sensor, as simulated), fitted with the design model."""
    return identify_delay(
        case.sim_plant,
        case.actuator,
        case.sensor,
        case.controller.period_s,
        case.travel,
        case.height_m,
        case.basis.tf,
        case.step.dt_s,
        case.seed + COMMISSIONING_SEED_OFFSET,
    )


def feedforward_series(case: Case) -> np.ndarray | None:
    """The preview command of a ``lookahead-*`` or ``mpc-preview`` design over the run
    (m/s), or None (:func:`preview_command`)."""
    cmd = preview_command(case)
    return None if cmd is None else cmd[0]


def preview_command(case: Case) -> tuple[np.ndarray, dict[str, Any]] | None:
    """The preview command over the run (m/s) and what it reports, or None.

    The lead is the design delay (plus the nominal valve's group delay), or the delay the
    commissioning test identified on this machine (``preview.identify_delay``). On the
    nonlinear machine with the tires on the ground the body's motion is cancelled too.
    See :func:`hhc.controllers.feedforward.preview_series` for the report.
    """
    design = case.design
    if design is None or design.preview is None or case.terrain is None:
        return None
    t = np.arange(case.step.n_steps + 1) * case.step.dt_s
    if design.identify_delay:
        # the delay as measured on this machine (transport delay and valve lag together)
        delay, hedge = case.commissioned.delay_s, design.identified_hedge_s
    else:
        # the controller knows its design model and delay, not the true (possibly perturbed) ones
        delay, hedge = case.basis.delay_s, design.timing_hedge_s
        if case.actuator.valve:
            # the valve of Eq. (22) lags by its group delay 2 zeta / omega_v at low frequency
            m = case.basis.machine
            delay += 2.0 * m.valve_damping / m.valve_omega_rad_s
    tires = None
    if case.plant.kind == "nonlinear" and not case.travel.header_only:
        tires = case.basis.tire_paths
    limits = None
    if design.mpc is not None:
        from hhc.analysis.equilibrium import equilibrium

        m = case.basis.machine
        l_c0 = equilibrium(case.basis.plant.height_m, m).l_c_m
        limits = MpcLimits(
            design.mpc.period_s,
            case.actuator.velocity_limit_m_s,
            (m.l_c_min_m - l_c0, m.l_c_max_m - l_c0),
        )
    return preview_series(
        design, case.terrain, case.travel, t, case.basis.tf, delay, hedge, tires, limits
    )


def run_time_reported(case: Case) -> tuple[SimulationResult, dict[str, Any] | None]:
    """:func:`run_time` and the preview command's report (None without a preview)."""
    loop = prepare(case.sim_plant, case.controller, case.actuator, case.sensor, case.step)
    cmd = preview_command(case)
    result = loop.run(
        reference_signal(case.spec.reference),
        case.terrain,
        case.travel,
        seed=case.seed,
        band_m=case.band_m,
        feedforward_m_s=None if cmd is None else cmd[0],
    )
    if case.step_choice is not None:  # dt_s = "auto": the step and how it was chosen
        result = dataclasses.replace(result, step_choice=case.step_choice)
    return result, None if cmd is None else cmd[1]


def run_time(case: Case) -> SimulationResult:
    """Run the case's closed loop over its terrain (the look-ahead command included).

    Examples
    --------
    >>> from hhc.scenarios import load_scenario
    >>> from hhc.scenarios.case import scenario_case
    >>> scenario, source = load_scenario("paper-step")
    >>> result = run_time(scenario_case(scenario, source))
    >>> result.diverged, round(float(result.h_m[-1]), 2)
    (False, 0.74)
    """
    return run_time_reported(case)[0]
