"""Eqs. (1)-(9): the linkage geometry of the combine body, the header and the lift cylinder.

Conventions (x forward, z up, angles in rad):

- ``theta`` is the body pitch, counter-clockwise (nose up) positive; ``v`` the body CG's
  vertical displacement, zero when the tires are unloaded on flat ground (Eqs. 15-16).
  The body CG stays at x = 0 and at height ``H + v`` with H =
  :attr:`~hhc.params.machine.MachineParams.body_cg_height_m`.
- ``beta`` is the header angle from the x axis, clockwise (tip down) positive (Eqs. 7-10).
- The cylinder triangle has the sides l_ins (pivot A to the cylinder base Q, body-fixed),
  l_f (A to the header pin P, header-fixed) and l_c; gamma is the angle at A, opposite l_c
  (Eq. 1), rho the angle at P, opposite l_ins (Eq. 2). Eqs. (3) and (10) give
  ``gamma = gamma_0 - beta - theta`` (Table I's zeta_c and alpha_0 enter only through
  gamma_0 = pi - zeta_c - alpha_0).
- Eq. (5)-(6): A = (l_t1 cos(phi_t1 - theta), v - l_t1 sin(phi_t1 - theta)) relative to
  the body CG's unloaded position. Eqs. (7)-(8): the header CG is l_cgh from A at the
  clockwise angle beta + zeta_h - zeta_cgh.
- Eq. (9) is garbled in the text. The header tip is taken as the rigid header point l_h
  from A at the clockwise angle beta + zeta_h, moved by ``tip_offset_m`` perpendicular to
  that line (downward positive). Its height above the ground under it is h.

The scalar functions are numba ``njit`` kernels so that :mod:`hhc.models.multibody` can
call them in compiled loops; :func:`linkage` is the plain-Python entry point.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numba
import numpy as np

from hhc.errors import InputError
from hhc.params.machine import MachineParams

__all__ = [
    "Linkage",
    "gamma_of_l_c",
    "l_c_of_gamma",
    "linkage",
    "l_c_of_relative_angle",
    "triangle_limits_m",
]


@numba.njit(cache=True)
def gamma_of_l_c(l_c: float, l_ins: float, l_f: float) -> tuple[float, float, float]:
    """Eq. (1) solved for gamma, with its first and second derivatives in l_c.

    Returns ``(gamma, dgamma/dl_c, d2gamma/dl_c2)`` in rad, rad/m, rad/m^2. Valid for
    |l_ins - l_f| < l_c < l_ins + l_f (open triangle); the cosine is clipped outside.
    """
    k = l_ins * l_f
    c = (l_ins * l_ins + l_f * l_f - l_c * l_c) / (2.0 * k)
    c = min(1.0, max(-1.0, c))
    g = math.acos(c)
    s = math.sqrt((1.0 - c) * (1.0 + c))  # sin(gamma), without a second transcendental call
    g1 = l_c / (k * s)
    g2 = (1.0 - l_c * c * g1 / s) / (k * s)
    return g, g1, g2


@numba.njit(cache=True)
def l_c_of_gamma(gamma: float, l_ins: float, l_f: float) -> float:
    """Eq. (1): cylinder length l_c (m) for the triangle angle gamma (rad) at A."""
    return math.sqrt(l_ins * l_ins + l_f * l_f - 2.0 * l_ins * l_f * math.cos(gamma))


def triangle_limits_m(params: MachineParams) -> tuple[float, float]:
    """The cylinder lengths (m) between which the cylinder triangle closes."""
    return abs(params.l_ins_m - params.l_f_m), params.l_ins_m + params.l_f_m


def l_c_of_relative_angle(psi_rad: float, params: MachineParams) -> float:
    """Cylinder length (m) for the header angle relative to the body psi = beta + theta."""
    gamma = params.gamma_0_rad - psi_rad
    if not 0.0 < gamma < math.pi:
        raise InputError(
            f"beta + theta = {psi_rad:.6g} rad gives gamma = {gamma:.6g} rad; "
            f"the cylinder triangle needs 0 < gamma < pi"
        )
    return float(l_c_of_gamma(gamma, params.l_ins_m, params.l_f_m))


@dataclass(frozen=True)
class Linkage:
    """Positions and angles of the linkage for one (l_c, theta, v). Lengths in m, angles in rad.

    Positions are (x, z) relative to the body CG's unloaded position except ``*_abs_z_m``,
    which are heights above the flat ground (the ground profile z_h is not subtracted).
    ``closure_m`` is the largest mismatch of the three triangle sides computed from the
    point positions, a check that Eqs. (1)-(2) close.
    """

    l_c_m: float
    theta_rad: float
    v_m: float
    gamma_rad: float
    rho_rad: float
    beta_rad: float
    phi_rad: float
    x_A_m: float
    z_A_m: float
    x_cgh_m: float
    z_cgh_m: float
    x_tip_m: float
    z_tip_m: float
    x_P_m: float
    z_P_m: float
    x_Q_m: float
    z_Q_m: float
    tip_abs_z_m: float
    dgamma_dl_c_rad_m: float
    closure_m: float

    def to_dict(self) -> dict[str, float]:
        """The fields as a plain dict."""
        return asdict(self)


def linkage(l_c_m: float, theta_rad: float, v_m: float, params: MachineParams) -> Linkage:
    """Eqs. (1)-(9) for one configuration: all linkage points and angles.

    Parameters
    ----------
    l_c_m
        Cylinder length, m; must lie strictly inside :func:`triangle_limits_m`.
    theta_rad, v_m
        Body pitch (rad, nose up positive) and heave (m).
    params
        The machine.

    Returns
    -------
    Linkage
        Points, angles and the triangle closure error.
    """
    lo, hi = triangle_limits_m(params)
    if not lo < l_c_m < hi:
        raise InputError(
            f"cylinder length {l_c_m:.6g} m outside the closing triangle ({lo:.6g}, {hi:.6g}) m"
        )
    p = params
    gamma, g1, _ = gamma_of_l_c(l_c_m, p.l_ins_m, p.l_f_m)
    beta = p.gamma_0_rad - gamma - theta_rad
    x_a = p.l_t1_m * math.cos(p.phi_t1_rad - theta_rad)
    z_a = v_m - p.l_t1_m * math.sin(p.phi_t1_rad - theta_rad)
    ang_cg = beta + p.zeta_h_rad - p.zeta_cgh_rad
    x_cg = x_a + p.l_cgh_m * math.cos(ang_cg)
    z_cg = z_a - p.l_cgh_m * math.sin(ang_cg)
    ang_tip = beta + p.zeta_h_rad
    x_tip = x_a + p.l_h_m * math.cos(ang_tip) - p.tip_offset_m * math.sin(ang_tip)
    z_tip = z_a - p.l_h_m * math.sin(ang_tip) - p.tip_offset_m * math.cos(ang_tip)
    # body-side base Q (body-fixed direction) and header pin P, gamma counter-clockwise from AQ
    ang_q = p.cylinder_base_angle_rad + theta_rad
    x_q = x_a + p.l_ins_m * math.cos(ang_q)
    z_q = z_a + p.l_ins_m * math.sin(ang_q)
    ang_p = ang_q + gamma
    x_p = x_a + p.l_f_m * math.cos(ang_p)
    z_p = z_a + p.l_f_m * math.sin(ang_p)
    # Eq. (2): rho is the angle at P between PA and PQ
    pa = np.array([x_a - x_p, z_a - z_p])
    pq = np.array([x_q - x_p, z_q - z_p])
    rho = math.acos(float(pa @ pq) / (np.linalg.norm(pa) * np.linalg.norm(pq)))
    closure = max(
        abs(float(np.hypot(x_p - x_q, z_p - z_q)) - l_c_m),
        abs(float(np.hypot(x_q - x_a, z_q - z_a)) - p.l_ins_m),
        abs(float(np.hypot(x_p - x_a, z_p - z_a)) - p.l_f_m),
        abs(p.l_ins_m**2 - (l_c_m**2 + p.l_f_m**2 - 2 * l_c_m * p.l_f_m * math.cos(rho))),
    )
    # phi: clockwise angle of the cylinder axis Q -> P from x, so that the force on the
    # header is F_l (cos phi, -sin phi) as in Eqs. (13)-(14)
    phi = -math.atan2(z_p - z_q, x_p - x_q)
    return Linkage(
        l_c_m=float(l_c_m),
        theta_rad=float(theta_rad),
        v_m=float(v_m),
        gamma_rad=gamma,
        rho_rad=rho,
        beta_rad=beta,
        phi_rad=phi,
        x_A_m=x_a,
        z_A_m=z_a,
        x_cgh_m=x_cg,
        z_cgh_m=z_cg,
        x_tip_m=x_tip,
        z_tip_m=z_tip,
        x_P_m=x_p,
        z_P_m=z_p,
        x_Q_m=x_q,
        z_Q_m=z_q,
        tip_abs_z_m=p.body_cg_height_m + z_tip,
        dgamma_dl_c_rad_m=g1,
        closure_m=closure,
    )
