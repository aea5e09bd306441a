"""The Bode sensitivity integral: evidence of the waterbed trade-off (Section IV-B).

For a stable closed loop with open-loop right-half-plane poles p_k,

    integral_0^inf ln|S(j omega)| d omega = pi sum Re(p_k) - (pi/2) lim_{s->inf} s L(s).

The last term is non-zero only for a delay-free loop of relative degree 1. With a delay,
e^{-sT} vanishes on the right-half-plane arc and the term drops out; the integrand's tail
oscillates as k sin(omega T) / omega, which is integrated exactly with the sine integral.
Sensitivity pushed below 1 at low frequency must come back above 1 elsewhere: the
reduction area (ln|S| < 0) and the amplification area (ln|S| > 0) are reported apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import sici

from hhc.models.delayed import DelayedTF

__all__ = ["BodeIntegral", "bode_sensitivity_integral"]

_GAUSS_POINTS = 24


@dataclass(frozen=True)
class BodeIntegral:
    """Integral of ln|S| over omega in rad/s (units: rad/s, i.e. nepers rad/s)."""

    value: float
    theory: float
    reduction_area: float
    amplification_area: float
    omega_max_rad_s: float

    @property
    def error(self) -> float:
        return self.value - self.theory


def _theory(loop: DelayedTF) -> float:
    rhp = loop.poles()
    total = np.pi * float(np.sum(rhp.real[rhp.real > 1e-9]))
    if loop.relative_degree == 1 and loop.delay_s == 0.0:
        total -= 0.5 * np.pi * loop.high_frequency_gain()
    return total


def bode_sensitivity_integral(
    loop: DelayedTF, omega_max_rad_s: float | None = None
) -> BodeIntegral:
    """Integrate ln|S(j omega)| numerically and compare with the theorem (stable loops)."""
    roots = np.concatenate([loop.poles(), loop.zeros()])
    scale = max(np.abs(roots).max(initial=1.0), 1.0)
    w_max = omega_max_rad_s or 200.0 * scale
    period = 2 * np.pi / loop.delay_s if loop.delay_s > 0 else scale
    edges = np.unique(
        np.concatenate(
            [
                [0.0],
                np.geomspace(1e-6, 1.0, 30),
                np.abs(roots[np.abs(roots) > 1e-9]),
                np.arange(1.0, w_max, min(period, scale) / 4.0),
                [w_max],
            ]
        )
    )
    edges = edges[edges <= w_max]

    def log_s(w: np.ndarray) -> np.ndarray:
        return -np.log(np.abs(1.0 + loop.freqresp(w)))

    # split where |S| crosses 1 so each piece has one sign (the two areas are exact)
    probe = np.unique(np.concatenate([edges, 0.5 * (edges[:-1] + edges[1:])]))[1:]
    y = log_s(probe)
    flips = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    cross = [brentq(lambda x: log_s(np.array([x]))[0], probe[i], probe[i + 1]) for i in flips]
    edges = np.unique(np.concatenate([edges, cross]))
    nodes, weights = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
    lo, hi = edges[:-1, None], edges[1:, None]
    w = 0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)
    parts = (0.5 * (hi - lo) * weights * log_s(w)).sum(axis=1)
    pos = float(parts[parts > 0].sum())
    neg = float(parts[parts < 0].sum())
    value = pos + neg
    # tail beyond w_max: ln|S| ~ -Re L
    k = loop.high_frequency_gain()
    if loop.relative_degree == 1 and loop.delay_s > 0:
        # -Re L ~ k sin(omega T) / omega: the sine integral gives it exactly
        value += k * (np.pi / 2 - sici(w_max * loop.delay_s)[0])
    elif loop.delay_s == 0.0:
        # ln|S| ~ c omega^-p: fit p on (w_max, 2 w_max) and integrate the power law
        y1, y2 = log_s(np.array([w_max, 2.0 * w_max]))
        if y1 != 0.0 and y2 / y1 > 0:
            p = np.log2(y1 / y2)
            if p > 1.0:
                value += y1 * w_max / (p - 1.0)
    # with a delay and relative degree >= 2 the tail oscillates with amplitude
    # ~ |k| / omega^2 and adds less than |k| / (T w_max^2): negligible
    return BodeIntegral(value, _theory(loop), -neg, pos, w_max)
