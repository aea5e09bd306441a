"""The preview command over a run: the look-ahead feedforward (``lookahead-*``) or the
preview MPC (``mpc-preview``).

The command has two parts, each through the plant inverse
(:func:`~hhc.controllers.lookahead.feedforward_command`): the header's own preview (the
ground ahead of the header, from the design's preview source) and, on a machine whose tires
ride the ground, minus the header motion the body's pitch and heave will cause, predicted
from the ground under the tires (self-measured or previewed). The command leads by the
delay the controller believes in, hedged over +- ``hedge_s``
(:func:`~hhc.controllers.lookahead.hedged_target`).

``mpc-preview`` tracks the same target (the header's ground minus the body motion) with the
preview MPC of :mod:`hhc.controllers.mpc` instead of the inverse
(:func:`preview_series`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from hhc.controllers.design import Design
from hhc.controllers.forward_sensor import ForwardSensor
from hhc.controllers.lookahead import (
    body_motion_prediction,
    feedforward_command,
    feedforward_lead_s,
    hedged_target,
    preview_fallback,
    preview_targets,
)
from hhc.controllers.mpc import MpcSettings, PreviewMpc
from hhc.terrain.profiles import Terrain
from hhc.terrain.travel import Travel

__all__ = ["lookahead_series", "preview_series", "MpcLimits"]


@dataclass(frozen=True)
class MpcLimits:
    """What the preview MPC needs besides its settings: the controller period (s), the
    actuator's velocity limit (m/s, inf: none) and the stroke range from the starting
    cylinder length (m)."""

    period_s: float
    velocity_limit_m_s: float = math.inf
    stroke_m: tuple[float, float] = (-math.inf, math.inf)


def preview_series(
    design: Design,
    terrain: Terrain,
    travel: Travel,
    t_s: np.ndarray,
    design_tf: control.TransferFunction,
    delay_s: float,
    hedge_s: float,
    tire_paths: control.StateSpace | None = None,
    mpc_limits: MpcLimits | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """The preview command (m/s) at the times ``t_s`` and what it reports.

    The look-ahead (:func:`lookahead_series`) or, for a design with MPC settings, the
    preview MPC (``mpc_limits`` required). The report: ``fallback_share`` and
    ``ground_estimate_rms_m`` for a :class:`~hhc.controllers.forward_sensor.ForwardSensor`
    (the share of the time the preview at the horizon is held, so that the feedforward rests
    and the feedback alone acts, :func:`~hhc.controllers.lookahead.preview_fallback`; the
    RMS of its extracted ground against the true ground), and for the MPC
    ``mpc_solve_{median,p99,max}_s`` (thread CPU time per QP), ``mpc_wall_*`` (wall-clock;
    on a shared machine it includes preemption), ``mpc_bound_share`` and ``mpc_unsolved_n``
    (the QPs OSQP did not report solved, where the last solved plan went on).
    """
    info: dict[str, Any] = {}
    t = np.asarray(t_s, dtype=float)
    if design.mpc is not None:
        if mpc_limits is None:
            raise ValueError("mpc-preview needs the controller period and the actuator limits")
        ff = _mpc_series(
            design, design.mpc, terrain, travel, t, design_tf, delay_s, tire_paths, mpc_limits, info
        )
        horizon = delay_s
    else:
        ff = lookahead_series(design, terrain, travel, t, design_tf, delay_s, hedge_s, tire_paths)
        horizon = delay_s + feedforward_lead_s(design.inverse, design.filter_s)
    preview = design.preview
    if isinstance(preview, ForwardSensor):
        x_h = travel.positions_m(t)[0]
        fallback = preview_fallback(preview, terrain, t, x_h, travel.speed_m_s, horizon)
        info["fallback_share"] = float(np.mean(fallback))
        est = preview.estimate(terrain, t, x_h)
        x0 = float(x_h[0]) + preview.lead_m + float(preview.window_m)  # type: ignore[arg-type]
        info["ground_estimate_rms_m"] = est.error_rms_m(terrain, x0, float(x_h[-1]))
    return ff, info


def lookahead_series(
    design: Design,
    terrain: Terrain,
    travel: Travel,
    t_s: np.ndarray,
    design_tf: control.TransferFunction,
    delay_s: float,
    hedge_s: float,
    tire_paths: control.StateSpace | None = None,
) -> np.ndarray:
    """The feedforward cylinder-velocity command (m/s) at the times ``t_s`` (uniform step).

    Parameters
    ----------
    design : Design
        A design with a preview source (``design.preview``).
    terrain, travel : Terrain, Travel
        The ground and how the machine drives over it.
    t_s : numpy.ndarray
        The run's time grid, s.
    design_tf : control.TransferFunction
        The plant model the inverse is built from (cylinder velocity -> height).
    delay_s, hedge_s : float
        The delay the command leads by, and its uncertainty, s.
    tire_paths : control.StateSpace, optional
        Header height from the ground under the tires (z_f, z_f_dot, z_r, z_r_dot); with
        it the body-motion part is added (tires on the ground), without it not.
    """
    assert design.preview is not None
    t = np.asarray(t_s, dtype=float)
    dt = float(t[1] - t[0])
    x_h = travel.positions_m(t)[0]
    v = travel.speed_m_s
    preview = design.preview

    def header_at(h: float) -> np.ndarray:
        return preview_targets(preview, terrain, t, x_h, v, h)

    def command(target_at: Callable[[float], np.ndarray], filter_s: float) -> np.ndarray:
        horizon = delay_s + feedforward_lead_s(design.inverse, filter_s)
        # the delay is known only within +- hedge: hedge the target over that range
        target = hedged_target(target_at, horizon, min(hedge_s, horizon))
        return feedforward_command(target, dt, design_tf, design.inverse, filter_s)

    ff = command(header_at, design.filter_s)
    if tire_paths is None:
        return ff
    body_at = _body_motion(design, terrain, travel, t, tire_paths)
    body_filter = design.filter_s if design.body_filter_s is None else design.body_filter_s
    return ff - command(body_at, body_filter)


def _body_motion(
    design: Design,
    terrain: Terrain,
    travel: Travel,
    t: np.ndarray,
    tire_paths: control.StateSpace,
) -> Callable[[float], np.ndarray]:
    """``body_at(h)``: the header motion (m) the body's pitch and heave will cause ``h``
    seconds ahead of each time, predicted from the ground under the tires."""
    assert design.preview is not None
    preview = design.preview
    dt = float(t[1] - t[0])
    x_h = travel.positions_m(t)[0]
    v = travel.speed_m_s
    lead, base = travel.header_lead_m, travel.wheelbase_m

    def body_at(h: float) -> np.ndarray:
        # the same ground reaches the tires later: the header motion the body's pitch and
        # heave will cause, predicted from the ground under the tires
        z = []
        for offset in (-lead, -lead - base):
            previewed = preview_targets(preview, terrain, t, x_h, v, h, offset_m=offset)
            if design.tire_ground is not None:
                previewed = design.tire_ground.estimate(
                    terrain, t, x_h, x_h + v * h + offset, previewed
                )
            z.append(previewed)
        return body_motion_prediction(tire_paths, z[0], z[1], dt)

    return body_at


def _sensor_reach_s(preview: Any, speed_m_s: float) -> float:
    """How far ahead (s) a forward sensor's estimate is known: its lead less the half
    window it must have read past (a map: unlimited)."""
    lead = getattr(preview, "lead_m", None)
    if lead is None or speed_m_s <= 0:
        return math.inf
    half = 0.5 * float(getattr(preview, "window_m", 0.0) or 0.0)
    return max(lead - half, 0.0) / speed_m_s


def _mpc_series(
    design: Design,
    settings: MpcSettings,
    terrain: Terrain,
    travel: Travel,
    t: np.ndarray,
    design_tf: control.TransferFunction,
    delay_s: float,
    tire_paths: control.StateSpace | None,
    limits: MpcLimits,
    info: dict[str, Any],
) -> np.ndarray:
    """The preview MPC's command over the run, held between controller samples (m/s)."""
    assert design.preview is not None
    dt = float(t[1] - t[0])
    every = max(1, round(limits.period_s / dt))
    period = every * dt
    # the horizon beyond the delay reaches no further than the sensor has seen: beyond it
    # the targets are only the newest reading held, which would pull the plan
    reach_s = _sensor_reach_s(design.preview, travel.speed_m_s) - delay_s
    if reach_s < settings.preview_s:
        settings = dataclasses.replace(settings, preview_s=max(settings.step_s, reach_s))
    info["mpc_preview_s"] = settings.preview_s
    mpc = PreviewMpc(
        design_tf,
        delay_s,
        period,
        settings,
        velocity_limit_m_s=limits.velocity_limit_m_s,
        stroke_m=limits.stroke_m,
    )
    x_h = travel.positions_m(t)[0]
    v = travel.speed_m_s
    samples = np.arange(0, t.size, every)
    horizons = mpc.n_delay * period + (np.arange(mpc.n) + 1) * mpc.step_s
    targets = np.column_stack(
        [preview_targets(design.preview, terrain, t, x_h, v, float(h))[samples] for h in horizons]
    )
    if tire_paths is not None:
        # one body prediction, at the middle of the horizon, shifted to each horizon (the
        # tires' ground was measured long before: what is known differs little between them)
        mid = float(horizons[mpc.n // 2])
        body = _body_motion(design, terrain, travel, t, tire_paths)(mid)
        for i, h in enumerate(horizons):
            targets[:, i] -= np.interp(t[samples] + h - mid, t, body)
    targets -= targets[0, 0]
    run = mpc.run(targets)
    for key, value in run.solve_stats().items():
        info[f"mpc_solve_{key}"] = value
    for key, value in run.wall_stats().items():
        info[f"mpc_wall_{key}"] = value
    info["mpc_bound_share"] = run.n_bound / max(1, samples.size)
    info["mpc_unsolved_n"] = run.n_unsolved
    return np.repeat(run.command_m_s, every)[: t.size]
