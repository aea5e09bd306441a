"""Closed-loop stability of L(s) = G(s) e^{-sT} with the delay exact (Section IV-C).

The count of closed-loop poles in the right half plane comes from the argument principle
(the Nyquist criterion) applied to 1 + L(s) on the imaginary axis, shifted right by a
tiny ``shift`` so that integrators count as stable (the usual indentation):

    Z = P - winding(1 + L(shift + j omega), omega from -inf to +inf) / (2 pi)

with P the open-loop poles right of the contour. e^{-sT} has no poles or zeros and is
bounded by 1 in the right half plane, so for a strictly proper G the large arc adds
nothing. The count is cross-checked against a high-order Pade loop, and the rightmost
closed-loop poles of the exact quasi-polynomial den(s) + num(s) e^{-sT} are found by
Newton refinement from the Pade roots.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from hhc.models.delayed import DelayedTF

__all__ = [
    "StabilityReport",
    "nyquist_rhp_count",
    "pade_closed_loop_poles",
    "exact_closed_loop_poles",
    "stability",
]


def _high_frequency_limit_rad_s(loop: DelayedTF) -> float:
    """A frequency beyond which |L(j omega)| < 0.05 for good (strictly proper loops)."""
    roots = np.concatenate([loop.poles(), loop.zeros()])
    scale = max(np.abs(roots).max(initial=0.0), 1.0)
    r = loop.relative_degree
    w = 10.0 * scale
    if r > 0:
        w = max(w, (20.0 * abs(loop.high_frequency_gain())) ** (1.0 / r) * 2.0)
    for _ in range(60):
        probe = np.geomspace(w, 1e3 * w, 400)
        if np.abs(loop.rational(1j * probe)).max() < 0.05:
            return w
        w *= 2.0
    raise ValueError(
        "loop gain does not fall below 0.05 at high frequency: L must be strictly proper"
    )


def nyquist_rhp_count(loop: DelayedTF, shift: float = 1e-7, max_step_rad: float = np.pi / 8) -> int:
    """Number of closed-loop poles of 1/(1+L) with real part > ``shift`` (argument principle)."""
    if loop.relative_degree < 1 and loop.delay_s > 0:
        raise ValueError(
            "with a delay the loop's rational part must be strictly proper (relative degree >= 1)"
        )
    p_open = int(np.sum(loop.poles().real > shift))
    w_max = _high_frequency_limit_rad_s(loop) if loop.relative_degree >= 1 else 1e6
    w = np.concatenate([[0.0], np.geomspace(1e-9, w_max, 20000)])
    for _ in range(40):
        f = 1.0 + loop(shift + 1j * w)
        step = np.angle(f[1:] / f[:-1])
        bad = np.flatnonzero(np.abs(step) > max_step_rad)
        if bad.size == 0:
            break
        w = np.sort(np.concatenate([w, 0.5 * (w[bad] + w[bad + 1])]))
    else:
        raise RuntimeError("Nyquist contour could not be resolved (closed-loop pole on the axis?)")
    winding = 2.0 * step.sum() / (2.0 * np.pi)
    n = round(winding)
    if abs(winding - n) > 0.1:
        raise RuntimeError(f"Nyquist winding {winding:.3f} is not an integer")
    return p_open - n


def _closed_loop_polys(loop_tf: control.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    num = np.atleast_1d(np.asarray(loop_tf.num[0][0], dtype=float))
    den = np.atleast_1d(np.asarray(loop_tf.den[0][0], dtype=float))
    return num, den


def pade_closed_loop_poles(loop: DelayedTF, order: int = 10) -> np.ndarray:
    """Closed-loop poles of 1/(1+L) with the delay replaced by Pade(``order``)."""
    num, den = _closed_loop_polys(loop.pade(order))
    char = np.polyadd(den, num)
    return np.roots(np.trim_zeros(char, "f"))


def exact_closed_loop_poles(loop: DelayedTF, order: int = 10, tol: float = 1e-10) -> np.ndarray:
    """Roots of den(s) + num(s) e^{-sT} near the origin, rightmost first.

    Newton iterations start from the Pade(``order``) closed-loop poles; only roots that
    converge to a relative residual below ``tol`` are kept. With T = 0 they are the
    ordinary closed-loop poles.
    """
    num, den = _closed_loop_polys(loop.rational)
    if loop.delay_s == 0.0:
        roots = np.roots(np.trim_zeros(np.polyadd(den, num), "f"))
        return roots[np.argsort(-roots.real)]
    t = loop.delay_s
    dnum, dden = np.polyder(num), np.polyder(den)

    def f_and_df(s: complex) -> tuple[complex, complex, float]:
        e = np.exp(-s * t)
        n, d = np.polyval(num, s), np.polyval(den, s)
        f = d + n * e
        df = np.polyval(dden, s) + (np.polyval(dnum, s) - t * n) * e
        scale = abs(d) + abs(n * e)
        return f, df, scale

    found: list[complex] = []
    for s0 in pade_closed_loop_poles(loop, order):
        s = complex(s0)
        for _ in range(60):
            f, df, scale = f_and_df(s)
            if df == 0:
                break
            ds = f / df
            s -= ds
            if abs(ds) < 1e-13 * max(abs(s), 1.0):
                break
        f, _, scale = f_and_df(s)
        if (
            scale > 0
            and abs(f) / scale < tol
            and all(abs(s - r) > 1e-6 * max(abs(s), 1.0) for r in found)
        ):
            found.append(s)
    roots = np.array(found, dtype=complex)
    return roots[np.argsort(-roots.real)]


@dataclass(frozen=True)
class StabilityReport:
    """Closed-loop stability with the exact delay, and its Pade cross-check."""

    stable: bool
    rhp_poles: int
    pade_order: int
    pade_rhp_poles: int
    rightmost_pole: complex

    @property
    def agrees_with_pade(self) -> bool:
        return self.rhp_poles == self.pade_rhp_poles


def stability(loop: DelayedTF, pade_order: int = 10) -> StabilityReport:
    """Nyquist count on the exact loop, cross-checked with a Pade(``pade_order``) loop."""
    z = nyquist_rhp_count(loop)
    pade_poles = pade_closed_loop_poles(loop, pade_order)
    exact = exact_closed_loop_poles(loop, pade_order)
    r = complex(exact[0]) if exact.size else complex(pade_poles[np.argmax(pade_poles.real)])
    rightmost = complex(r.real, abs(r.imag))  # a pair is shown by its upper member
    return StabilityReport(
        stable=z == 0,
        rhp_poles=z,
        pade_order=pade_order,
        pade_rhp_poles=int(np.sum(pade_poles.real > 1e-9)),
        rightmost_pole=rightmost,
    )
