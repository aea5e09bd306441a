"""The limits of an identified machine (a plant fitted to test logs): where it came from
and how well it is known, as intervals on the loop's bandwidth and Ms drawn from the fit's
covariance."""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np

from hhc.analysis.frequency import (
    bandwidth_hz,
    peak_sensitivity,
)
from hhc.analysis.stability import stability
from hhc.controllers.pid import PID
from hhc.models.hydraulics import ActuatorKind, velocity_command_path
from hhc.params.machine import MachineParams

__all__ = ["identified_summary", "loop_spread"]


def identified_summary(params: MachineParams) -> dict[str, Any]:
    """Where an identified machine came from and how well it is known."""
    ident = params.identified
    assert ident is not None
    return {
        "pulse_log": ident.pulse_log,
        "closed_loop_log": ident.closed_loop_log,
        "fit_nrmse": ident.fit_nrmse,
        "pulse_nrmse": ident.pulse_nrmse,
        "delay_s_interval": ident.delay_s_interval,
        "k_hydr_interval": ident.k_hydr_interval,
        "hf_gain_interval": ident.hf_gain_interval,
        "poles": [m.model_dump() for m in ident.poles],
        "zeros": [m.model_dump() for m in ident.zeros],
        "warnings": list(ident.warnings),
    }


def loop_spread(
    params: MachineParams,
    controller: PID,
    delay_s: float,
    actuator_kind: ActuatorKind = "delay",
    n: int = 60,
    seed: int = 0,
) -> dict[str, Any]:
    """Bandwidth and Ms of ``controller`` on the identified plant as 95 % intervals: the
    plant parameters drawn from their covariance (``[identified].covariance``, seeded), the
    delay from its interval; a draw with an unstable loop counts as unstable."""
    from hhc.models.identified import plant_from_vector

    ident = params.identified
    assert ident is not None
    mean = np.array(ident.parameter_vector())
    rng = np.random.default_rng(seed)
    if ident.covariance:
        cov = np.array(ident.covariance)
        draws = rng.multivariate_normal(mean, cov, size=n, check_valid="ignore", method="eigh")
    else:
        draws = np.repeat(mean[None, :], n, axis=0)
    lo, hi = ident.delay_s_interval
    sd = max(hi - lo, 0.0) / (2 * 1.959964)
    delays = np.maximum(delay_s + sd * rng.standard_normal(n), 0.0)
    bws, mss, unstable = [], [], 0
    for theta, d in zip(draws, delays, strict=True):
        theta = np.asarray(theta).copy()
        theta[1::2] = np.maximum(theta[1::2], 1e-3)  # frequencies stay positive
        theta[[2, 4]] = np.maximum(theta[[2, 4]], 1e-3)  # pole damping: the fit's lower bound
        loop = (
            velocity_command_path(params, actuator_kind, delay_s=float(d))
            * controller.tf()
            * control.tf(plant_from_vector(theta))
        )
        if not stability(loop).stable:
            unstable += 1
            continue
        bws.append(bandwidth_hz(loop, "S=0dB"))
        mss.append(peak_sensitivity(loop)[0])

    def iv(x: list[float]) -> list[float] | None:
        x = [v for v in x if math.isfinite(v)]
        return [float(np.percentile(x, 2.5)), float(np.percentile(x, 97.5))] if x else None

    return {
        "draws": n,
        "seed": seed,
        "unstable_share": unstable / n,
        "bandwidth_hz_interval": iv(bws),
        "ms_interval": iv(mss),
        "method": "plant parameters drawn from the identification's covariance, delay from its interval",
    }
