"""The valve from the pulse test: Eqs. (21)-(23) with a dead band, fitted to the cylinder stroke.

Model (the command u in the logger's unit, the cylinder position l_c in m)::

    v_cmd(t) = k_hydr sign(u) max(|u| - dead_band, 0)            (Eq. 21 with a dead band)
    dl_c/dt  = omega_v^2 / (s^2 + 2 zeta_v omega_v s + omega_v^2) v_cmd(t - T)   (Eqs. 22-23)

The delay T is a continuous parameter: the model is integrated on a grid ten times finer
than the log and read at t - T, so T need not be a multiple of the log period. The fit is
:func:`scipy.optimize.least_squares` on the logged cylinder position (the header's height
plays no part: on the standing machine the stroke is the valve's own output). Start values:
T from a grid search of the linear model, k_hydr and the dead band from the static flow
curve (steady velocity of each pulse against its amplitude, Eq. 21).

Intervals are 95 % normal intervals from the covariance s^2 (J^T J)^-1 at the solution,
inflated by the residual's correlation time (the residuals of a log are not white). With
10 ms samples only the sum T + 2 zeta_v / omega_v (the valve's low-frequency lag) is
sharply determined; T and omega_v apart are less so, and their intervals say it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import optimize, signal

from hhc.errors import InputError
from hhc.identify.logs import TidyLog

__all__ = ["FlowPoint", "ValveFit", "fit_valve", "simulate_stroke", "Z95"]

Z95 = 1.959964
_NAMES = ("k_hydr", "deadband", "delay_s", "valve_hz", "valve_zeta", "pos0_m")
_UPSAMPLE = 10


@dataclass(frozen=True)
class FlowPoint:
    """One pulse of the flow curve: command amplitude and steady cylinder velocity."""

    command: float
    velocity_m_s: float
    start_s: float
    end_s: float


@dataclass(frozen=True)
class ValveFit:
    """The identified valve. ``cov`` is over :data:`_NAMES` (k_hydr, deadband, delay_s,
    valve_hz, valve_zeta, pos0_m); intervals are 95 %."""

    k_hydr: float
    deadband: float
    delay_s: float
    valve_hz: float
    valve_zeta: float
    pos0_m: float
    cov: np.ndarray
    flow: tuple[FlowPoint, ...]
    nrmse: float
    holdout_nrmse: float
    residual_m: float
    t_s: np.ndarray = field(repr=False)
    measured_m: np.ndarray = field(repr=False)
    fitted_m: np.ndarray = field(repr=False)
    holdout: np.ndarray = field(repr=False)
    command_unit: str = ""

    @property
    def theta(self) -> np.ndarray:
        return np.array(
            [self.k_hydr, self.deadband, self.delay_s, self.valve_hz, self.valve_zeta, self.pos0_m]
        )

    def std(self, name: str) -> float:
        i = _NAMES.index(name)
        return float(math.sqrt(max(self.cov[i, i], 0.0)))

    def interval(self, name: str) -> list[float]:
        x = float(self.theta[_NAMES.index(name)])
        h = Z95 * self.std(name)
        if name == "deadband":  # a dead band is >= 0
            return [max(x - h, 0.0), x + h]
        return [x - h, x + h]

    @property
    def effective_delay_s(self) -> float:
        """T + 2 zeta_v / omega_v: the delay plus the valve's low-frequency lag, s."""
        return self.delay_s + 2 * self.valve_zeta / (2 * math.pi * self.valve_hz)

    def effective_delay_interval(self) -> list[float]:
        w = 2 * math.pi * self.valve_hz
        g = np.zeros(len(_NAMES))
        g[2] = 1.0
        g[3] = -2 * self.valve_zeta / (w * self.valve_hz)  # d/d f of 2 zeta / (2 pi f)
        g[4] = 2 / w
        s = math.sqrt(max(float(g @ self.cov @ g), 0.0))
        return [self.effective_delay_s - Z95 * s, self.effective_delay_s + Z95 * s]

    def to_dict(self) -> dict[str, Any]:
        return {
            "k_hydr": self.k_hydr,
            "k_hydr_interval": self.interval("k_hydr"),
            "deadband": self.deadband,
            "deadband_interval": self.interval("deadband"),
            "delay_s": self.delay_s,
            "delay_s_interval": self.interval("delay_s"),
            "valve_hz": self.valve_hz,
            "valve_hz_interval": self.interval("valve_hz"),
            "valve_zeta": self.valve_zeta,
            "valve_zeta_interval": self.interval("valve_zeta"),
            "effective_delay_s": self.effective_delay_s,
            "effective_delay_s_interval": self.effective_delay_interval(),
            "pulse_nrmse": self.nrmse,
            "pulse_holdout_nrmse": self.holdout_nrmse,
            "pulse_residual_m": self.residual_m,
            "command_unit": self.command_unit,
        }


def _dead_band(u: np.ndarray, db: float) -> np.ndarray:
    return np.sign(u) * np.maximum(np.abs(u) - db, 0.0)


def simulate_stroke(
    t_s: np.ndarray, command: np.ndarray, theta: np.ndarray, period_s: float
) -> np.ndarray:
    """Cylinder position (m) on the uniform grid ``t_s`` for the command held between samples."""
    k, db, delay, f_v, z_v, p0 = (float(x) for x in theta)
    dt = period_s / _UPSAMPLE
    u = np.repeat(_dead_band(command, db), _UPSAMPLE) * k
    w = 2 * math.pi * f_v
    bd, ad, _ = signal.cont2discrete(([w * w], [1.0, 2 * z_v * w, w * w]), dt, method="zoh")
    vel = signal.lfilter(np.ravel(bd), np.ravel(ad), u)
    pos = np.concatenate([[0.0], np.cumsum(0.5 * (vel[1:] + vel[:-1]) * dt)])
    t_fine = t_s[0] + np.arange(pos.size) * dt
    return p0 + np.interp(t_s - delay, t_fine, pos, left=0.0)


def _pulses(u: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [i0, i1) where the command holds one non-zero value."""
    out = []
    n = u.size
    i = 0
    scale = max(float(np.max(np.abs(u))), 1e-12)
    while i < n:
        if abs(u[i]) > 1e-6 * scale:
            j = i
            while j + 1 < n and abs(u[j + 1] - u[i]) <= 1e-6 * scale:
                j += 1
            if j - i >= 3:
                out.append((i, j + 1))
            i = j + 1
        else:
            i += 1
    return out


def _flow_points(log: TidyLog, delay: float, settle_s: float) -> list[FlowPoint]:
    t, u, x = log.t_s, log.valve_cmd, log.cylinder_pos_m
    pts = []
    for i0, i1 in _pulses(u):
        lo, hi = t[i0] + delay + settle_s, t[i1 - 1] + delay
        sel = (t >= lo) & (t <= hi) & log.valid
        if np.count_nonzero(sel) < 4:
            continue
        slope = np.polyfit(t[sel], x[sel], 1)[0]
        pts.append(FlowPoint(float(u[i0]), float(slope), float(t[i0]), float(t[i1 - 1])))
    return pts


def _nrmse(meas: np.ndarray, fit: np.ndarray) -> float:
    dev = meas - np.mean(meas)
    return float(np.sqrt(np.mean((meas - fit) ** 2) / max(np.mean(dev**2), 1e-300)))


def _inflation(r: np.ndarray) -> float:
    """1 + 2 sum of the residual autocorrelation up to its first drop below 0.05."""
    r = r - r.mean()
    n = r.size
    f = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[: min(n, 2000)]
    ac = ac / ac[0] if ac[0] > 0 else ac
    total = 1.0
    for k in range(1, ac.size):
        if ac[k] < 0.05:
            break
        total += 2 * ac[k]
    return total


def _fit(log: TidyLog, mask: np.ndarray, theta0: np.ndarray) -> optimize.OptimizeResult:
    t, u, x = log.t_s, log.valve_cmd, log.cylinder_pos_m
    umax = float(np.max(np.abs(u)))
    lo = [1e-12, 0.0, 0.0, 0.5, 0.1, -np.inf]
    hi = [np.inf, umax, 2.0, 50.0, 2.0, np.inf]
    theta0 = np.clip(theta0, np.array(lo) + 1e-12, np.array(hi) - 1e-9)
    scale = np.array([abs(theta0[0]) or 1.0, umax * 0.01 + 1e-12, 0.01, 1.0, 0.1, 1e-3])

    def res(th: np.ndarray) -> np.ndarray:
        return (simulate_stroke(t, u, th, log.period_s) - x)[mask]

    return optimize.least_squares(
        res, theta0, bounds=(lo, hi), x_scale=scale, method="trf", diff_step=1e-6
    )


def _jacobian(log: TidyLog, mask: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Forward differences with steps sized per parameter (a dead band at its bound 0 has
    a step of its own, not one relative to 0), taken towards the feasible side."""
    t, u = log.t_s, log.valve_cmd
    umax = float(np.max(np.abs(u)))
    steps = np.array([1e-4 * abs(theta[0]), 1e-3 * umax, 1e-4, 1e-3 * theta[3], 1e-3, 1e-6])
    base = simulate_stroke(t, u, theta, log.period_s)[mask]
    cols = []
    for i, h in enumerate(steps):
        th = theta.copy()
        th[i] += h
        cols.append((simulate_stroke(t, u, th, log.period_s)[mask] - base) / h)
    return np.column_stack(cols)


def fit_valve(log: TidyLog, max_delay_s: float = 1.5) -> ValveFit:
    """Fit Eqs. (21)-(23) with a dead band to a pulse-test log (see the module)."""
    t, u, x = log.t_s, log.valve_cmd, log.cylinder_pos_m
    pulses = _pulses(u)
    ups = [p for p in pulses if u[p[0]] > 0]
    downs = [p for p in pulses if u[p[0]] < 0]
    if len(ups) < 2 or len(downs) < 2:
        raise InputError(
            f"{log.source}: {len(ups)} up and {len(downs)} down valve pulses found; expected at "
            "least 2 of each (a pulse test, `hhc test-signal pulse`)"
        )
    if float(np.ptp(x[log.valid])) <= 0:
        raise InputError(
            f"{log.source}: cylinder_pos_m never changes; expected the cylinder to move"
        )
    mask = log.valid.copy()
    # start values: delay by grid search of the linear model (no dead band), 10 Hz valve
    best = (math.inf, 0.0)
    for d in np.arange(0.0, max_delay_s + 1e-9, 0.01):
        y1 = simulate_stroke(t, u, np.array([1.0, 0.0, d, 10.0, 0.7, 0.0]), log.period_s)
        a = np.column_stack([y1, np.ones_like(y1)])[mask]
        coef, *_ = np.linalg.lstsq(a, x[mask], rcond=None)
        sse = float(np.sum((a @ coef - x[mask]) ** 2))
        if sse < best[0]:
            best = (sse, d)
    d0 = best[1]
    flow = _flow_points(log, d0, 0.15)
    moving = [
        p for p in flow if abs(p.velocity_m_s) > 0.05 * max(abs(q.velocity_m_s) for q in flow)
    ]
    if len(moving) >= 2:
        a = np.column_stack([np.abs([p.command for p in moving]), -np.ones(len(moving))])
        k0, kdb = np.linalg.lstsq(a, np.abs([p.velocity_m_s for p in moving]), rcond=None)[0]
        db0 = float(np.clip(kdb / k0, 0.0, 0.9 * np.max(np.abs(u)))) if k0 > 0 else 0.0
    else:
        k0, db0 = 1.0, 0.0
    y1 = simulate_stroke(t, u, np.array([1.0, db0, d0, 10.0, 0.7, 0.0]), log.period_s)
    a = np.column_stack([y1, np.ones_like(y1)])[mask]
    k0, p0 = np.linalg.lstsq(a, x[mask], rcond=None)[0]
    theta0 = np.array([max(k0, 1e-9), db0, d0, 10.0, 0.7, p0])
    sol = _fit(log, mask, theta0)
    r = sol.fun
    n, p = r.size, sol.x.size
    s2 = float(r @ r) / max(n - p, 1)
    jac = _jacobian(log, mask, sol.x)
    cov = np.linalg.pinv(jac.T @ jac) * s2 * _inflation(r)
    fitted = simulate_stroke(t, u, sol.x, log.period_s)
    # held-back check: refit without every third pulse pair, score on those pairs
    hold = np.zeros_like(mask)
    pairs = list(zip(ups, downs, strict=False))
    for j, (up, down) in enumerate(pairs):
        if j % 3 == 1:
            lo_t, hi_t = t[up[0]], t[down[1] - 1] + 1.0
            hold |= (t >= lo_t) & (t <= hi_t)
    hold &= log.valid
    sol_h = _fit(log, mask & ~hold, sol.x)
    pred = simulate_stroke(t, u, sol_h.x, log.period_s)
    k, db, d, fv, zv, p0 = (float(v) for v in sol.x)
    flow = _flow_points(log, d + 2 * zv / (2 * math.pi * fv), 0.1)
    return ValveFit(
        k_hydr=k,
        deadband=db,
        delay_s=d,
        valve_hz=fv,
        valve_zeta=zv,
        pos0_m=p0,
        cov=cov,
        flow=tuple(flow),
        nrmse=_nrmse(x[mask], fitted[mask]),
        holdout_nrmse=_nrmse(x[hold], pred[hold]) if hold.any() else float("nan"),
        residual_m=float(np.sqrt(np.mean(r**2))),
        t_s=t,
        measured_m=x,
        fitted_m=fitted,
        holdout=hold,
        command_unit=log.command_unit,
    )
