"""Static equilibrium of the nonlinear combine + header model (Eqs. 1-16 with all rates zero).

The paper linearizes about the equilibrium of its Table II. This module computes the
equilibrium of :mod:`hhc.models.multibody` on flat ground for a given cylinder length or a
given header height set point: the states, the linkage angles and all internal forces.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from hhc.errors import InputError
from hhc.models import multibody as mb
from hhc.models.kinematics import linkage, triangle_limits_m
from hhc.params.machine import MachineParams

__all__ = ["Equilibrium", "equilibrium", "equilibrium_at_length", "height_range_m"]


@dataclass(frozen=True)
class Equilibrium:
    """A static equilibrium on flat ground. Lengths in m, angles in rad, forces in N.

    ``x`` is the velocity-input model's state (:data:`~hhc.models.multibody.VELOCITY_STATES`,
    momenta zero), ``u`` its input (all zero). ``residual_N`` is the largest generalized-force
    residual (N or N m) left by the solver; ``weight_N`` is the machine's total weight.
    """

    l_c_m: float
    theta_rad: float
    v_m: float
    beta_rad: float
    gamma_rad: float
    rho_rad: float
    phi_rad: float
    x_A_m: float
    z_A_m: float
    h_m: float
    F_Ax_N: float
    F_Az_N: float
    F_l_N: float
    F_f_N: float
    F_r_N: float
    residual_N: float
    weight_N: float
    x: tuple[float, ...]
    u: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict."""
        return asdict(self)

    @property
    def state(self) -> np.ndarray:
        """The state vector as an array."""
        return np.array(self.x)

    @property
    def input(self) -> np.ndarray:
        """The input vector as an array."""
        return np.array(self.u)


def _static_residual(th_v: np.ndarray, l_c: float, packed: np.ndarray) -> np.ndarray:
    x = np.array([l_c, th_v[0], th_v[1], 0.0, 0.0])
    return mb.velocity_rhs_kernel(x, np.zeros(7), packed)[3:]


def _solve_body(l_c: float, packed: np.ndarray, scale: float) -> tuple[np.ndarray, float]:
    """Newton iteration for (theta, v) at a fixed cylinder length; nearly linear (tires)."""
    z = np.zeros(2)
    steps = np.array([1e-6, 1e-6])
    for _ in range(50):
        r = _static_residual(z, l_c, packed)
        if np.max(np.abs(r)) < 1e-10 * scale:
            break
        jac = np.empty((2, 2))
        for j in range(2):
            dz = np.zeros(2)
            dz[j] = steps[j]
            jac[:, j] = (
                _static_residual(z + dz, l_c, packed) - _static_residual(z - dz, l_c, packed)
            ) / (2 * steps[j])
        z = z - np.linalg.solve(jac, r)
    r = _static_residual(z, l_c, packed)
    return z, float(np.max(np.abs(r)))


def _stroke(params: MachineParams) -> tuple[float, float]:
    lo, hi = triangle_limits_m(params)
    return max(lo, params.l_c_min_m), min(hi, params.l_c_max_m)


def equilibrium_at_length(l_c_m: float, params: MachineParams | None = None) -> Equilibrium:
    """The static equilibrium with the cylinder held at ``l_c_m`` (m) on flat ground.

    Raises
    ------
    InputError
        If ``l_c_m`` is outside the cylinder stroke.
    """
    params = params or MachineParams()
    lo, hi = _stroke(params)
    if not lo <= l_c_m <= hi:
        raise InputError(f"cylinder length {l_c_m:.6g} m outside the stroke [{lo:.6g}, {hi:.6g}] m")
    packed = mb.pack_params(params)
    weight = params.total_mass_kg * params.g_m_s2
    z, res = _solve_body(float(l_c_m), packed, weight)
    x = np.array([l_c_m, z[0], z[1], 0.0, 0.0])
    u = np.zeros(7)
    y = dict(zip(mb.OUTPUTS, mb.velocity_output_kernel(x, u, packed), strict=False))
    link = linkage(float(l_c_m), float(z[0]), float(z[1]), params)
    return Equilibrium(
        l_c_m=float(l_c_m),
        theta_rad=float(z[0]),
        v_m=float(z[1]),
        beta_rad=link.beta_rad,
        gamma_rad=link.gamma_rad,
        rho_rad=link.rho_rad,
        phi_rad=link.phi_rad,
        x_A_m=link.x_A_m,
        z_A_m=link.z_A_m,
        h_m=float(y["h"]),
        F_Ax_N=float(y["F_Ax"]),
        F_Az_N=float(y["F_Az"]),
        F_l_N=float(y["F_l"]),
        F_f_N=float(y["F_f"]),
        F_r_N=float(y["F_r"]),
        residual_N=res,
        weight_N=weight,
        x=tuple(float(v) for v in x),
        u=tuple(float(v) for v in u),
    )


def height_range_m(params: MachineParams | None = None) -> tuple[float, float]:
    """Lowest and highest static header height (m) over the cylinder stroke, flat ground."""
    params = params or MachineParams()
    lo, hi = _stroke(params)
    return equilibrium_at_length(lo, params).h_m, equilibrium_at_length(hi, params).h_m


def equilibrium(height_m: float | None = None, params: MachineParams | None = None) -> Equilibrium:
    """The static equilibrium with the header tip at ``height_m`` (m) above flat ground.

    Parameters
    ----------
    height_m
        Header height set point, m; default ``params.h_set_m`` (the default operating point).
    params
        The machine; default the paper combine.

    Raises
    ------
    InputError
        If the set point is outside the heights the cylinder stroke reaches.
    """
    params = params or MachineParams()
    height = params.h_set_m if height_m is None else float(height_m)
    if not math.isfinite(height):
        raise InputError(f"header height set point {height} is not a finite number of m")
    lo_l, hi_l = _stroke(params)
    h_lo, h_hi = height_range_m(params)
    if not min(h_lo, h_hi) <= height <= max(h_lo, h_hi):
        raise InputError(
            f"header height {height:.6g} m is unreachable: the cylinder stroke reaches "
            f"{min(h_lo, h_hi):.4g} m to {max(h_lo, h_hi):.4g} m"
        )
    l_c = brentq(
        lambda l: equilibrium_at_length(l, params).h_m - height, lo_l, hi_l, xtol=1e-13, rtol=1e-14
    )
    return equilibrium_at_length(l_c, params)
