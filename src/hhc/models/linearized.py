"""Eqs. (17)-(19): the paper's linearized combine + header dynamics as a state space.

The equations are read as recorded in ``tests/reference/README.md``: the last term of
each is the heave rate dv/dt. The input is the cylinder velocity u = dl_c/dt; since the
equations contain l_c'' = du/dt, the rates are replaced by the shifted states
p_q = q' - c_q u (c_q the l_c'' coefficient of q's equation), which removes the input
derivative exactly.

The output is the linearized header height. Eq. (9) is garbled; the reading used is
z_A = v - l_t1 sin(phi_t1 - theta) (Eq. 6) and h = z_A - l_h sin(beta + zeta_h), which
about the Table II operating point gives

    dh = dv + l_t1 cos(phi_t1 - theta_ss) dtheta - l_h cos(beta_ss + zeta_h) dbeta.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from hhc import paper
from hhc.params.machine import MachineParams

__all__ = ["linearized_plant", "output_map", "OutputMap"]

STATES = ("l_c", "beta", "theta", "v", "p_beta", "p_theta", "p_v")


@dataclass(frozen=True)
class OutputMap:
    """Coefficients of dh = dv_gain dv + dtheta_gain dtheta + dbeta_gain dbeta (m per m or rad)."""

    dv_gain: float
    dtheta_gain_m_rad: float
    dbeta_gain_m_rad: float


def output_map(params: MachineParams, table_ii=paper.TABLE_II) -> OutputMap:
    """Linearized Eqs. (6) and (9) at the Table II angles with the machine's lengths."""
    theta_ss = table_ii["theta_rad"]
    beta_ss = table_ii["beta_rad"]
    return OutputMap(
        dv_gain=1.0,
        dtheta_gain_m_rad=params.l_t1_m * np.cos(params.phi_t1_rad - theta_ss),
        dbeta_gain_m_rad=-params.l_h_m * np.cos(beta_ss + params.zeta_h_rad),
    )


def linearized_plant(params: MachineParams | None = None) -> control.StateSpace:
    """State space of Eqs. (17)-(19) from u = dl_c/dt (m/s) to the header height h (m).

    States: ``l_c`` (m), ``beta`` (rad), ``theta`` (rad), ``v`` (m), and the shifted
    rates ``p_beta`` = beta' + 1.0995 u, ``p_theta`` = theta' + 0.44167 u and
    ``p_v`` = v' + 0.1624 u (rad/s, rad/s, m/s). All are deviations from Table II.
    """
    params = params or MachineParams()
    rows = np.array([paper.EQ17_BETA_DDOT, paper.EQ18_THETA_DDOT, paper.EQ19_V_DDOT])
    c_l, c_u, c_beta, c_theta, c_v, c_theta_dot, c_v_dot = rows.T
    # q' = p_q + c_u[q] u for q in (beta, theta, v)
    a = np.zeros((7, 7))
    b = np.zeros((7, 1))
    b[0, 0] = 1.0
    for i in range(3):
        a[1 + i, 4 + i] = 1.0
        b[1 + i, 0] = c_u[i]
    # p_q' = c_l l + c_beta beta + c_theta theta + c_v v + c_theta_dot theta' + c_v_dot v'
    a[4:, 0] = c_l
    a[4:, 1] = c_beta
    a[4:, 2] = c_theta
    a[4:, 3] = c_v
    a[4:, 5] = c_theta_dot
    a[4:, 6] = c_v_dot
    b[4:, 0] = c_theta_dot * c_u[1] + c_v_dot * c_u[2]
    out = output_map(params)
    c = np.zeros((1, 7))
    c[0, 1] = out.dbeta_gain_m_rad
    c[0, 2] = out.dtheta_gain_m_rad
    c[0, 3] = out.dv_gain
    return control.ss(
        a,
        b,
        c,
        np.zeros((1, 1)),
        states=list(STATES),
        inputs="l_c_dot",
        outputs="h",
        name="linearized",
    )
