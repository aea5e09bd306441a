"""The look-ahead feedforward command over a run (the ``lookahead-*`` designs).

The command has two parts, each through the plant inverse
(:func:`~hhc.controllers.lookahead.feedforward_command`): the header's own preview (the
ground ahead of the header, from the design's preview source) and, on a machine whose tires
ride the ground, minus the header motion the body's pitch and heave will cause, predicted
from the ground under the tires (self-measured or previewed). The command leads by the
delay the controller believes in, hedged over +- ``hedge_s``
(:func:`~hhc.controllers.lookahead.hedged_target`).
"""

from __future__ import annotations

from collections.abc import Callable

import control
import numpy as np

from hhc.controllers.design import Design
from hhc.controllers.lookahead import (
    body_motion_prediction,
    feedforward_command,
    feedforward_lead_s,
    hedged_target,
    preview_targets,
)
from hhc.terrain.profiles import Terrain
from hhc.terrain.travel import Travel

__all__ = ["lookahead_series"]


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

    body_filter = design.filter_s if design.body_filter_s is None else design.body_filter_s
    return ff - command(body_at, body_filter)
