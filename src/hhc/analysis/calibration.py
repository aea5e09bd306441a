"""Calibration of the geometry the text leaves open so that the nonlinear model's
linearization reproduces Eq. (20), and the comparison with Table II.

Eq. (20) gives the plant P_com(s) from dl_c/dt to h: poles, zeros and the high-frequency
gain 3.5832. Tables I-II are not self-consistent (see ``tests/reference/README.md``), so
the nonlinear model cannot use them as printed:

- the front axle distance a is 2.9 m instead of Table I's 2.0 m (the one table change that
  lets the pitch-bounce poles match with the tables' masses, inertias and tires);
- the header tip is the Table I l_h point (``tip_offset_m`` = 0), 0.2 m above the ground
  at the operating point (``h_set_m``); that fixes the header angle beta there;
- the cylinder triangle offset ``gamma_0_rad`` (Eqs. 3 and 10: it sets gamma and so
  dgamma/dl_c, the mechanical advantage) is fitted by least squares on the Eq. (20)
  targets, each residual divided by its tolerance (5 % on natural frequencies, 0.02 on
  damping ratios, 10 % on the high-frequency gain). The gain is not monotonic in gamma_0
  (dgamma/dl_c has a minimum near gamma = 1.2 rad); the fixed start selects the branch
  with gamma above that minimum.

The tip offset could be fitted as well (``free={"tip_offset_m": ..., "gamma_0_rad": ...}``)
but the cost is nearly flat in it (between 0.44 and 0.55 for offsets 0-1.8 m), so such a
fit is ill-conditioned and its optimum (a tip 1.5 m below the l_h line) implausible.

:func:`calibrate` re-runs that fit from a fixed start, so the defaults in
:mod:`hhc.params.machine` are reproducible; :func:`calibration_report` lists the residuals
of any machine; :func:`table_ii_comparison` sets the model's equilibrium next to Table II.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from hhc import paper
from hhc.analysis.equilibrium import equilibrium
from hhc.analysis.linearize import linearize
from hhc.errors import InputError
from hhc.models.kinematics import triangle_limits_m
from hhc.params.io import replace
from hhc.params.machine import MachineParams

__all__ = [
    "CalibrationResult",
    "Residual",
    "FREE_PARAMETERS",
    "TOLERANCES",
    "calibrate",
    "calibration_report",
    "table_ii_comparison",
]

#: Tolerances of the Eq. (20) match: relative on frequencies and gain, absolute on damping.
TOLERANCES = {"freq_rel": 0.05, "damping_abs": 0.02, "hf_gain_rel": 0.10}
#: The parameters :func:`calibrate` fits, with their starting values.
FREE_PARAMETERS = {"gamma_0_rad": 1.4}
#: The table departures the calibration assumes (not fitted).
FIXED_CHANGES = {"a_m": 2.9, "tip_offset_m": 0.0}


@dataclass(frozen=True)
class Residual:
    """One Eq. (20) target: published value, model value, error and its tolerance."""

    name: str
    eq20: float
    model: float
    error: float
    tolerance: float
    kind: str

    @property
    def ok(self) -> bool:
        """Whether the error is within the tolerance."""
        return abs(self.error) <= self.tolerance

    def to_dict(self) -> dict[str, Any]:
        """Fields plus ``ok``."""
        return {**asdict(self), "ok": self.ok}


def _pairs(roots) -> list[complex]:
    """Upper-half-plane roots of the non-trivial modes, sorted by frequency."""
    r = [complex(x) for x in roots if complex(x).imag > 1e-9]
    return sorted(r, key=abs)


def _mode_residuals(label: str, model_roots, target_roots) -> list[Residual]:
    out = []
    mod, tgt = _pairs(model_roots), _pairs(target_roots)
    if len(mod) != len(tgt):
        raise RuntimeError(f"model has {len(mod)} complex {label} pairs, Eq. (20) {len(tgt)}")
    for k, (m, t) in enumerate(zip(mod, tgt, strict=False), start=1):
        fm, ft = abs(m) / (2 * np.pi), abs(t) / (2 * np.pi)
        zm, zt = -m.real / abs(m), -t.real / abs(t)
        out.append(
            Residual(
                f"{label} {k} frequency (Hz)",
                ft,
                fm,
                fm / ft - 1,
                TOLERANCES["freq_rel"],
                "relative",
            )
        )
        out.append(
            Residual(f"{label} {k} damping", zt, zm, zm - zt, TOLERANCES["damping_abs"], "absolute")
        )
    return out


def calibration_report(
    params: MachineParams | None = None, height_m: float | None = None
) -> list[Residual]:
    """Residuals of the linearization at ``height_m`` (default ``h_set_m``) against Eq. (20).

    Rows: two pole pairs and two zero pairs (frequency, relative error; damping, absolute
    error), the high-frequency gain (relative error) and, not fitted, the low-frequency
    gain of s P(s) (relative error against Eq. 20's value, tolerance reported as inf).
    """
    params = params or MachineParams()
    lin = linearize(height_m, params, actuator="velocity")
    rows = _mode_residuals("pole", lin.poles, paper.EQ20_POLES)
    rows += _mode_residuals("zero", lin.zeros, paper.EQ20_ZEROS)
    rows.append(
        Residual(
            "high-frequency gain",
            paper.EQ20_GAIN,
            lin.hf_gain,
            lin.hf_gain / paper.EQ20_GAIN - 1,
            TOLERANCES["hf_gain_rel"],
            "relative",
        )
    )
    lf_model = lin.lf_gain
    lf_eq20 = _low_frequency_gain(paper.EQ20_ZEROS, paper.EQ20_POLES, paper.EQ20_GAIN)
    rows.append(
        Residual(
            "low-frequency gain of s P(s) (not fitted)",
            lf_eq20,
            lf_model,
            lf_model / lf_eq20 - 1,
            float("inf"),
            "relative",
        )
    )
    return rows


def _low_frequency_gain(zeros, poles, gain) -> float:
    """s P(s) at s = 0 of a factored plant with one integrator (Eq. 20: 6.27)."""
    nz = np.prod([-complex(z) for z in zeros])
    poles = sorted((complex(p) for p in poles), key=abs)[1:]  # drop the integrator
    npl = np.prod([-p for p in poles])
    return float((gain * nz / npl).real)


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`calibrate`.

    Attributes
    ----------
    params
        The calibrated machine.
    values
        The fitted parameter values.
    residuals
        :func:`calibration_report` of ``params``.
    cost
        Half the sum of squared tolerance-normalized residuals at the optimum.
    success
        Whether the optimizer converged and every fitted target is within tolerance.
    """

    params: MachineParams
    values: dict[str, float]
    residuals: list[Residual]
    cost: float
    success: bool

    def to_rows(self) -> list[dict[str, Any]]:
        """The residual rows as dicts."""
        return [r.to_dict() for r in self.residuals]


def _normalized(params: MachineParams, height_m: float | None) -> np.ndarray:
    rows = calibration_report(params, height_m)
    return np.array([r.error / r.tolerance for r in rows if np.isfinite(r.tolerance)])


def calibrate(
    base: MachineParams | None = None,
    *,
    free: dict[str, float] | None = None,
    fixed: dict[str, float] | None = None,
    height_m: float | None = None,
) -> CalibrationResult:
    """Fit the free geometry so that the linearization matches Eq. (20).

    Parameters
    ----------
    base
        Machine to start from; default the paper combine.
    free
        Parameter names with starting values; default :data:`FREE_PARAMETERS`.
    fixed
        Parameter changes applied before the fit; default :data:`FIXED_CHANGES`
        (a = 2.9 m, tip offset 0).
    height_m
        Operating-point header height, m; default ``base.h_set_m``.

    Returns
    -------
    CalibrationResult
        Deterministic: the same inputs give the same numbers.
    """
    base = base or MachineParams()
    free = dict(FREE_PARAMETERS if free is None else free)
    fixed = dict(FIXED_CHANGES if fixed is None else fixed)
    start = replace(base, **fixed) if fixed else base
    # fit on the whole closing triangle so that the stroke limits cannot block a trial
    lo, hi = triangle_limits_m(start)
    margin = 1e-3 * (hi - lo)
    wide = replace(start, l_c_min_m=lo + margin, l_c_max_m=hi - margin)
    names = list(free)

    def fun(z: np.ndarray) -> np.ndarray:
        try:
            trial = replace(wide, **dict(zip(names, map(float, z), strict=False)))
            return _normalized(trial, height_m)
        except Exception:  # unreachable set point or invalid geometry: steer away
            return np.full(9, 1e3)

    sol = least_squares(
        fun, np.array([free[n] for n in names]), x_scale=0.1, xtol=1e-12, ftol=1e-12, gtol=1e-12
    )
    values = {n: float(v) for n, v in zip(names, sol.x, strict=False)}
    params = replace(start, **values)
    try:
        residuals = calibration_report(params, height_m)
    except InputError:  # the base stroke misses the set point: keep the whole triangle
        params = replace(wide, **values)
        residuals = calibration_report(params, height_m)
    ok = bool(sol.success) and all(r.ok for r in residuals)
    return CalibrationResult(
        params=params, values=values, residuals=residuals, cost=float(sol.cost), success=ok
    )


def table_ii_comparison(
    params: MachineParams | None = None, height_m: float | None = None
) -> list[dict[str, Any]]:
    """Table II next to the model's equilibrium at ``height_m`` (default ``h_set_m``).

    Table II is not self-consistent (``tests/reference/README.md``), so this reports rather than fits: one row
    per Table II symbol with the printed value, the model's, and their difference. alpha
    has no model counterpart (zeta_c and alpha_0 enter only through gamma_0) and is
    reported with ``model`` None.
    """
    params = params or MachineParams()
    eq = equilibrium(height_m, params).to_dict()
    rows = []
    for key, printed in paper.TABLE_II.items():
        model = eq.get(key)
        rows.append(
            {
                "symbol": key,
                "table_ii": printed,
                "model": model,
                "difference": None if model is None else model - printed,
            }
        )
    return rows
