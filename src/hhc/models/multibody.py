"""Eqs. (10)-(16): the nonlinear planar 3-DOF dynamics of the combine body and the header.

The body (mass m_com, pitch inertia I_com about its CG) heaves (v) and pitches (theta) on
vertical front and rear tire spring-dampers at a ahead of and b behind its CG (Eqs. 15-16);
its CG does not move horizontally. The header (mass m_h, inertia I_h about the pivot A)
rotates about A, driven by the lift cylinder; the geometry is :mod:`hhc.models.kinematics`.
The equations are the exact Lagrange equations in the generalized coordinates
q = (l_c, theta, v), with the kinetic energy of both bodies, gravity, the tire forces and
the cylinder force F_l acting on l_c. Eqs. (10)-(14) of the paper are the Newton-Euler form
of the same balance; they are used here to report the internal forces F_Ax, F_Az and F_l.

Two actuator cases (Section IV-A):

- **velocity input** (flow-control valve, the paper's case): the input is dl_c/dt; the
  states are ``l_c``, ``theta``, ``v`` and the generalized momenta ``p_theta``, ``p_v`` of
  the two passive coordinates. Momenta instead of rates are used because the rates'
  equations contain d^2 l_c/dt^2 (the input's derivative, as in Eqs. 17-19), while the
  momenta's do not. Order 5 from dl_c/dt to h.
- **force input** (pressure-control valve): the input is the cylinder force F_l; the
  states are ``l_c``, ``theta``, ``v`` and their rates. Order 6.

The ground enters through z_f, z_r under the tires (with their rates, for the tire
dampers of Eqs. 15-16) and z_h under the header tip (only in the output h).

The right-hand sides are numba ``njit`` kernels taking a flat float array of parameters
(:func:`pack_params`), so a compiled fixed-step loop can call them; :func:`velocity_rhs`
and friends are the python-control ``updfcn(t, x, u, params)`` style wrappers.
"""

from __future__ import annotations

import math

import control
import numba
import numpy as np

from hhc.models.kinematics import gamma_of_l_c
from hhc.params.machine import MachineParams

__all__ = [
    "FORCE_INPUTS",
    "FORCE_STATES",
    "OUTPUTS",
    "PARAM_NAMES",
    "VELOCITY_INPUTS",
    "VELOCITY_STATES",
    "force_output",
    "force_rhs",
    "force_system",
    "mechanical_energy",
    "pack_params",
    "velocity_output",
    "velocity_rhs",
    "velocity_system",
]

#: States of the velocity-input model: cylinder length (m), body pitch (rad), body heave
#: (m), generalized momenta of pitch (kg m^2/s) and heave (kg m/s).
VELOCITY_STATES = ("l_c", "theta", "v", "p_theta", "p_v")
#: Inputs of the velocity-input model: cylinder velocity (m/s), ground under the front
#: tire and its rate (m, m/s), under the rear tire (m, m/s), under the header tip (m), and
#: the cylinder acceleration (m/s^2), which only the force outputs use (0 if unknown).
VELOCITY_INPUTS = ("l_c_dot", "z_f", "z_f_dot", "z_r", "z_r_dot", "z_h", "l_c_ddot")
#: States of the force-input model: l_c (m), theta (rad), v (m) and their rates.
FORCE_STATES = ("l_c", "theta", "v", "l_c_dot", "theta_dot", "v_dot")
#: Inputs of the force-input model: cylinder force (N, pushing positive) and the ground.
FORCE_INPUTS = ("F_l", "z_f", "z_f_dot", "z_r", "z_r_dot", "z_h")
#: Outputs of both models: header tip height above the ground under it (m); forces at A
#: (N, as in Eqs. 13-14: the body pushes the header with (-F_Ax, F_Az)); cylinder force
#: (N, pushing positive); tire forces (N, upward on the body, Eqs. 15-16); header angle
#: beta (rad); pitch rate (rad/s); heave rate (m/s); cylinder velocity (m/s).
OUTPUTS = ("h", "F_Ax", "F_Az", "F_l", "F_f", "F_r", "beta", "theta_dot", "v_dot", "l_c_dot")

#: Order of the flat parameter array of the kernels (SI units).
PARAM_NAMES = (
    "m_com", "m_h", "I_com", "J_hc", "g", "k_f", "k_r", "b_f", "b_r", "a", "b",
    "l_t1", "phi_t1", "l_cgh", "zeta_h", "zeta_cgh", "l_h", "tip_offset",
    "l_ins", "l_f", "gamma_0", "H", "base_angle",
)  # fmt: skip
_P = {name: i for i, name in enumerate(PARAM_NAMES)}
(
    _M_COM, _M_H, _I_COM, _J_HC, _G, _K_F, _K_R, _B_F, _B_R, _A, _B,
    _L_T1, _PHI_T1, _L_CGH, _ZETA_H, _ZETA_CGH, _L_H, _TIP, _L_INS, _L_F, _GAMMA0, _H, _BASE,
) = range(len(PARAM_NAMES))  # fmt: skip


def pack_params(params: MachineParams, *, dampers: bool = True) -> np.ndarray:
    """The flat float64 parameter array of the kernels, in the order of :data:`PARAM_NAMES`.

    Parameters
    ----------
    params
        The machine.
    dampers
        If False, the tire damping is set to zero (for energy checks).
    """
    p = params
    j_hc = p.I_h_kg_m2 - p.m_h_kg * p.l_cgh_m**2
    values = {
        "m_com": p.m_com_kg, "m_h": p.m_h_kg, "I_com": p.I_com_kg_m2, "J_hc": j_hc,
        "g": p.g_m_s2, "k_f": p.k_f_N_m, "k_r": p.k_r_N_m,
        "b_f": p.b_f_N_s_m if dampers else 0.0, "b_r": p.b_r_N_s_m if dampers else 0.0,
        "a": p.a_m, "b": p.b_m, "l_t1": p.l_t1_m, "phi_t1": p.phi_t1_rad,
        "l_cgh": p.l_cgh_m, "zeta_h": p.zeta_h_rad, "zeta_cgh": p.zeta_cgh_rad,
        "l_h": p.l_h_m, "tip_offset": p.tip_offset_m, "l_ins": p.l_ins_m, "l_f": p.l_f_m,
        "gamma_0": p.gamma_0_rad, "H": p.body_cg_height_m,
        "base_angle": p.cylinder_base_angle_rad,
    }  # fmt: skip
    return np.array([values[name] for name in PARAM_NAMES], dtype=np.float64)


@numba.njit(cache=True)
def _geometry(l_c, th, p):
    """Jacobians of the header CG (2x3) and header angle (3) in q = (l_c, theta, v)."""
    g, g1, g2 = gamma_of_l_c(l_c, p[_L_INS], p[_L_F])
    beta = p[_GAMMA0] - g - th
    ang_a = th - p[_PHI_T1]  # counter-clockwise world angle of the arm CG -> A
    ang_c = -(beta + p[_ZETA_H] - p[_ZETA_CGH])  # arm A -> header CG
    ca, sa = math.cos(ang_a), math.sin(ang_a)
    cc, sc = math.cos(ang_c), math.sin(ang_c)
    jr = np.zeros((2, 3))
    jr[0, 0] = -p[_L_CGH] * g1 * sc
    jr[1, 0] = p[_L_CGH] * g1 * cc
    jr[0, 1] = -p[_L_T1] * sa - p[_L_CGH] * sc
    jr[1, 1] = p[_L_T1] * ca + p[_L_CGH] * cc
    jr[1, 2] = 1.0
    jw = np.array([g1, 1.0, 0.0])
    m = p[_M_H] * (jr.T @ jr) + p[_J_HC] * np.outer(jw, jw)
    m[1, 1] += p[_I_COM]
    m[2, 2] += p[_M_COM]
    return g, g1, g2, beta, ca, sa, cc, sc, jr, jw, m


@numba.njit(cache=True)
def _forces(q, qd, zf, zfd, zr, zrd, p, g2, ca, sa, cc, sc, jr, jw):
    """Generalized forces without the cylinder, velocity-product terms and dT/dtheta."""
    ld, thd, vd = qd[0], qd[1], qd[2]
    omega = jw @ qd  # header angular rate, counter-clockwise
    f_f = -p[_K_F] * (p[_A] * q[1] - zf + q[2]) - p[_B_F] * (p[_A] * thd - zfd + vd)
    f_r = -p[_K_R] * (-p[_B] * q[1] - zr + q[2]) - p[_B_R] * (-p[_B] * thd - zrd + vd)
    gen = -p[_M_H] * p[_G] * jr[1, :]
    gen[2] += -p[_M_COM] * p[_G] + f_f + f_r
    gen[1] += p[_A] * f_f - p[_B] * f_r
    # header CG acceleration at zero generalized acceleration (centripetal and gamma'' parts)
    a_c = np.empty(2)
    a_c[0] = -p[_L_T1] * thd * thd * ca - p[_L_CGH] * omega * omega * cc
    a_c[1] = -p[_L_T1] * thd * thd * sa - p[_L_CGH] * omega * omega * sc
    a_c[0] += -p[_L_CGH] * g2 * ld * ld * sc
    a_c[1] += p[_L_CGH] * g2 * ld * ld * cc
    hvec = p[_M_H] * (jr.T @ a_c) + p[_J_HC] * jw * (g2 * ld * ld)
    rdot = jr @ qd
    dtdth = p[_M_H] * (
        rdot[0] * (-p[_L_T1] * thd * ca - p[_L_CGH] * omega * cc)
        + rdot[1] * (-p[_L_T1] * thd * sa - p[_L_CGH] * omega * sc)
    )
    return gen, hvec, dtdth, f_f, f_r, a_c


@numba.njit(cache=True)
def _solve2(a, b):
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    out = np.empty(2)
    out[0] = (b[0] * a[1, 1] - a[0, 1] * b[1]) / det
    out[1] = (a[0, 0] * b[1] - a[1, 0] * b[0]) / det
    return out


@numba.njit(cache=True)
def _velocity_rates(x, u, p):
    """(q, qd) of the velocity-input model from its state and input."""
    q = x[:3].copy()
    g, g1, g2, beta, ca, sa, cc, sc, jr, jw, m = _geometry(q[0], q[1], p)
    rhs = np.empty(2)
    rhs[0] = x[3] - m[1, 0] * u[0]
    rhs[1] = x[4] - m[2, 0] * u[0]
    w = _solve2(m[1:, 1:], rhs)
    qd = np.array([u[0], w[0], w[1]])
    return q, qd, g, g1, g2, beta, ca, sa, cc, sc, jr, jw, m


@numba.njit(cache=True)
def velocity_rhs_kernel(x, u, p):
    """dx/dt of the velocity-input model (states :data:`VELOCITY_STATES`)."""
    q, qd, g, g1, g2, beta, ca, sa, cc, sc, jr, jw, m = _velocity_rates(x, u, p)
    gen, hvec, dtdth, f_f, f_r, a_c = _forces(
        q, qd, u[1], u[2], u[3], u[4], p, g2, ca, sa, cc, sc, jr, jw
    )
    dx = np.empty(5)
    dx[0] = qd[0]
    dx[1] = qd[1]
    dx[2] = qd[2]
    dx[3] = gen[1] + dtdth  # d p_theta / dt = Q_theta + dT/dtheta
    dx[4] = gen[2]  # T does not depend on v
    return dx


@numba.njit(cache=True)
def _outputs(q, qd, qdd, f_l, z_h, p, g, g1, beta, ca, sa, cc, sc, jr, f_f, f_r, a_c):
    rdd = jr @ qdd + a_c
    ang_tip = beta + p[_ZETA_H]
    z_tip = (
        p[_H] + q[2] + p[_L_T1] * sa - p[_L_H] * math.sin(ang_tip)
        - p[_TIP] * math.cos(ang_tip)
    )  # fmt: skip
    # unit vector from the cylinder base Q to the header pin P
    ang_q = p[_BASE] + q[1]
    ang_pin = ang_q + g
    ex = p[_L_F] * math.cos(ang_pin) - p[_L_INS] * math.cos(ang_q)
    ez = p[_L_F] * math.sin(ang_pin) - p[_L_INS] * math.sin(ang_q)
    norm = math.sqrt(ex * ex + ez * ez)
    ex /= norm
    ez /= norm
    y = np.empty(10)
    y[0] = z_tip - z_h
    y[1] = -p[_M_H] * rdd[0] + f_l * ex  # Eq. (13)
    y[2] = p[_M_H] * rdd[1] - f_l * ez + p[_M_H] * p[_G]  # Eq. (14)
    y[3] = f_l
    y[4] = f_f
    y[5] = f_r
    y[6] = beta
    y[7] = qd[1]
    y[8] = qd[2]
    y[9] = qd[0]
    return y


@numba.njit(cache=True)
def velocity_output_kernel(x, u, p):
    """Outputs :data:`OUTPUTS` of the velocity-input model.

    The cylinder force, and through it F_Ax and F_Az, depend on the cylinder acceleration
    ``u[6]`` (``l_c_ddot``); everything else does not.
    """
    q, qd, g, g1, g2, beta, ca, sa, cc, sc, jr, jw, m = _velocity_rates(x, u, p)
    gen, hvec, dtdth, f_f, f_r, a_c = _forces(
        q, qd, u[1], u[2], u[3], u[4], p, g2, ca, sa, cc, sc, jr, jw
    )
    qdd = np.empty(3)
    qdd[0] = u[6]
    rhs = gen[1:] - hvec[1:] - m[1:, 0] * u[6]
    w = _solve2(m[1:, 1:], rhs)
    qdd[1] = w[0]
    qdd[2] = w[1]
    # the l_c row of M qdd + h = Q + F_l e_1 gives the cylinder force
    f_l = m[0, :] @ qdd + hvec[0] - gen[0]
    return _outputs(q, qd, qdd, f_l, u[5], p, g, g1, beta, ca, sa, cc, sc, jr, f_f, f_r, a_c)


@numba.njit(cache=True)
def _force_accel(x, u, p):
    q = x[:3].copy()
    qd = x[3:6].copy()
    g, g1, g2, beta, ca, sa, cc, sc, jr, jw, m = _geometry(q[0], q[1], p)
    gen, hvec, dtdth, f_f, f_r, a_c = _forces(
        q, qd, u[1], u[2], u[3], u[4], p, g2, ca, sa, cc, sc, jr, jw
    )
    rhs = gen - hvec
    rhs[0] += u[0]
    qdd = np.linalg.solve(m, rhs)
    return q, qd, qdd, g, g1, beta, ca, sa, cc, sc, jr, f_f, f_r, a_c


@numba.njit(cache=True)
def force_rhs_kernel(x, u, p):
    """dx/dt of the force-input model (states :data:`FORCE_STATES`)."""
    q, qd, qdd, g, g1, beta, ca, sa, cc, sc, jr, f_f, f_r, a_c = _force_accel(x, u, p)
    dx = np.empty(6)
    dx[:3] = qd
    dx[3:] = qdd
    return dx


@numba.njit(cache=True)
def force_output_kernel(x, u, p):
    """Outputs :data:`OUTPUTS` of the force-input model."""
    q, qd, qdd, g, g1, beta, ca, sa, cc, sc, jr, f_f, f_r, a_c = _force_accel(x, u, p)
    return _outputs(q, qd, qdd, u[0], u[5], p, g, g1, beta, ca, sa, cc, sc, jr, f_f, f_r, a_c)


@numba.njit(cache=True)
def velocity_from_momenta_kernel(x, l_c_dot, p):
    """Generalized velocities (l_c', theta', v') of the velocity-input model's state."""
    u = np.zeros(7)
    u[0] = l_c_dot
    return _velocity_rates(x, u, p)[1]


@numba.njit(cache=True)
def momenta_kernel(q, qd, p):
    """Generalized momenta M(q) qd for q = (l_c, theta, v)."""
    m = _geometry(q[0], q[1], p)[-1]
    return m @ qd


@numba.njit(cache=True)
def energy_kernel(q, qd, p):
    """Kinetic plus potential energy (J) on flat ground; zero height at the ground."""
    g, g1, g2, beta, ca, sa, cc, sc, jr, jw, m = _geometry(q[0], q[1], p)
    kin = 0.5 * qd @ (m @ qd)
    z_cg = p[_H] + q[2]
    z_h = z_cg + p[_L_T1] * sa + p[_L_CGH] * sc
    d_f = p[_A] * q[1] + q[2]
    d_r = -p[_B] * q[1] + q[2]
    pot = p[_G] * (p[_M_COM] * z_cg + p[_M_H] * z_h)
    pot += 0.5 * p[_K_F] * d_f * d_f + 0.5 * p[_K_R] * d_r * d_r
    return kin + pot


# --- python-control style wrappers -------------------------------------------------------


def _packed(params) -> np.ndarray:
    if isinstance(params, MachineParams):
        return pack_params(params)
    if isinstance(params, dict):
        if "packed" in params:
            return np.asarray(params["packed"], dtype=np.float64)
        if "machine" in params:
            return pack_params(params["machine"])
    if params is None:
        return pack_params(MachineParams())
    return np.asarray(params, dtype=np.float64)


def _vec(a, n: int) -> np.ndarray:
    out = np.zeros(n)
    a = np.atleast_1d(np.asarray(a, dtype=np.float64))
    out[: a.size] = a
    return out


def velocity_rhs(t, x, u, params=None) -> np.ndarray:
    """``updfcn(t, x, u, params)`` of the velocity-input model.

    Parameters
    ----------
    t
        Time, s (unused: the model is time invariant).
    x
        States :data:`VELOCITY_STATES`.
    u
        Inputs :data:`VELOCITY_INPUTS`; a shorter vector is padded with zeros.
    params
        A :class:`MachineParams`, a packed array (:func:`pack_params`), or a dict with key
        ``"machine"`` or ``"packed"`` (python-control's ``params``).
    """
    return velocity_rhs_kernel(np.asarray(x, dtype=np.float64), _vec(u, 7), _packed(params))


def velocity_output(t, x, u, params=None) -> np.ndarray:
    """``outfcn(t, x, u, params)`` of the velocity-input model (outputs :data:`OUTPUTS`)."""
    return velocity_output_kernel(np.asarray(x, dtype=np.float64), _vec(u, 7), _packed(params))


def force_rhs(t, x, u, params=None) -> np.ndarray:
    """``updfcn(t, x, u, params)`` of the force-input model (states :data:`FORCE_STATES`)."""
    return force_rhs_kernel(np.asarray(x, dtype=np.float64), _vec(u, 6), _packed(params))


def force_output(t, x, u, params=None) -> np.ndarray:
    """``outfcn(t, x, u, params)`` of the force-input model (outputs :data:`OUTPUTS`)."""
    return force_output_kernel(np.asarray(x, dtype=np.float64), _vec(u, 6), _packed(params))


def mechanical_energy(q, qd, params, *, dampers: bool = True) -> float:
    """Total mechanical energy (J) for q = (l_c, theta, v) and its rate qd, flat ground."""
    packed = pack_params(params, dampers=dampers)
    return float(
        energy_kernel(np.asarray(q, dtype=np.float64), np.asarray(qd, dtype=np.float64), packed)
    )


def _iosystem(
    rhs, output, states, inputs, params: MachineParams | None, name: str
) -> control.NonlinearIOSystem:
    packed = pack_params(params or MachineParams())
    return control.nlsys(
        lambda t, x, u, prm: rhs(t, x, u, prm.get("packed", packed)),
        lambda t, x, u, prm: output(t, x, u, prm.get("packed", packed)),
        states=list(states),
        inputs=list(inputs),
        outputs=list(OUTPUTS),
        name=name,
        params={"packed": packed},
    )


def velocity_system(
    params: MachineParams | None = None, name: str = "combine"
) -> control.NonlinearIOSystem:
    """The velocity-input model as a python-control ``NonlinearIOSystem``."""
    return _iosystem(velocity_rhs, velocity_output, VELOCITY_STATES, VELOCITY_INPUTS, params, name)


def force_system(
    params: MachineParams | None = None, name: str = "combine_force"
) -> control.NonlinearIOSystem:
    """The force-input model as a python-control ``NonlinearIOSystem``."""
    return _iosystem(force_rhs, force_output, FORCE_STATES, FORCE_INPUTS, params, name)


# --- allocation-free scalar kernels for fixed-step loops ----------------------------------
# The same equations as velocity_rhs_kernel and the "h" row of _outputs, written out in
# scalars: a compiled closed loop calls them four times per RK4 step, where the array
# versions' small allocations and matrix products would cost more than the arithmetic.


@numba.njit(cache=True)
def _outside_triangle(l_c, p):
    return not (abs(p[_L_INS] - p[_L_F]) < l_c < p[_L_INS] + p[_L_F])


@numba.njit(cache=True, error_model="numpy")
def velocity_rhs_tip_scalar(l_c, th, v, p_th, p_v, l_c_dot, z_f, z_f_dot, z_r, z_r_dot, p):
    """:func:`velocity_rhs_scalar` and :func:`tip_height_scalar` from one evaluation of the
    linkage (the tip shares gamma and the arm angle with the dynamics): a 7-tuple, the five
    rates, the tip height (equal to :func:`tip_height_scalar` bit for bit) and the tip's
    vertical velocity (its chain rule through theta', v' and l_c'; independent of the
    ground); all NaN where the cylinder triangle of Eq. (1) does not close."""
    if _outside_triangle(l_c, p):
        return math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan
    g, g1, g2 = gamma_of_l_c(l_c, p[_L_INS], p[_L_F])
    beta = p[_GAMMA0] - g - th
    ang_a = th - p[_PHI_T1]
    ang_c = -(beta + p[_ZETA_H] - p[_ZETA_CGH])
    ca, sa = math.cos(ang_a), math.sin(ang_a)
    cc, sc = math.cos(ang_c), math.sin(ang_c)
    m_h, j_hc, l_t1, l_cgh = p[_M_H], p[_J_HC], p[_L_T1], p[_L_CGH]
    jr00 = -l_cgh * g1 * sc
    jr10 = l_cgh * g1 * cc
    jr01 = -l_t1 * sa - l_cgh * sc
    jr11 = l_t1 * ca + l_cgh * cc
    # mass matrix rows 1, 2 (jr02 = 0, jr12 = 1, jw = (g1, 1, 0))
    m10 = m_h * (jr01 * jr00 + jr11 * jr10) + j_hc * g1
    m20 = m_h * jr10
    m11 = m_h * (jr01 * jr01 + jr11 * jr11) + j_hc + p[_I_COM]
    m12 = m_h * jr11
    m22 = m_h + p[_M_COM]
    r0 = p_th - m10 * l_c_dot
    r1 = p_v - m20 * l_c_dot
    det = m11 * m22 - m12 * m12
    thd = (r0 * m22 - m12 * r1) / det
    vd = (m11 * r1 - m12 * r0) / det
    a, b = p[_A], p[_B]
    f_f = -p[_K_F] * (a * th - z_f + v) - p[_B_F] * (a * thd - z_f_dot + vd)
    f_r = -p[_K_R] * (-b * th - z_r + v) - p[_B_R] * (-b * thd - z_r_dot + vd)
    grav = p[_G]
    q_th = -m_h * grav * jr11 + a * f_f - b * f_r
    q_v = -m_h * grav - p[_M_COM] * grav + f_f + f_r
    omega = g1 * l_c_dot + thd
    rd0 = jr00 * l_c_dot + jr01 * thd
    rd1 = jr10 * l_c_dot + jr11 * thd + vd
    dtdth = m_h * (
        rd0 * (-l_t1 * thd * ca - l_cgh * omega * cc)
        + rd1 * (-l_t1 * thd * sa - l_cgh * omega * sc)
    )
    ang_tip = beta + p[_ZETA_H]
    s_tip, c_tip = math.sin(ang_tip), math.cos(ang_tip)
    tip = p[_H] + v + l_t1 * sa - p[_L_H] * s_tip - p[_TIP] * c_tip
    tip_dot = vd + l_t1 * ca * thd + (-p[_L_H] * c_tip + p[_TIP] * s_tip) * (-omega)
    return l_c_dot, thd, vd, q_th + dtdth, q_v, tip, tip_dot


@numba.njit(cache=True, error_model="numpy")
def velocity_rhs_scalar(l_c, th, v, p_th, p_v, l_c_dot, z_f, z_f_dot, z_r, z_r_dot, p):
    """dx/dt of the velocity-input model as a 5-tuple; equal to :func:`velocity_rhs_kernel`.

    Arguments are the states :data:`VELOCITY_STATES`, the cylinder velocity (m/s) and the
    tire ground inputs (m, m/s); ``p`` is :func:`pack_params`. Where the cylinder triangle
    of Eq. (1) does not close, the result is NaN (no exception), so that a compiled loop
    can report divergence.
    """
    d0, d1, d2, d3, d4, _, _ = velocity_rhs_tip_scalar(
        l_c, th, v, p_th, p_v, l_c_dot, z_f, z_f_dot, z_r, z_r_dot, p
    )
    return d0, d1, d2, d3, d4


@numba.njit(cache=True, error_model="numpy")
def tip_height_scalar(l_c, th, v, p):
    """Header tip height above the level datum, m (the ``h`` output plus z_h); NaN where
    the cylinder triangle of Eq. (1) does not close."""
    if _outside_triangle(l_c, p):
        return math.nan
    g = gamma_of_l_c(l_c, p[_L_INS], p[_L_F])[0]
    ang_tip = p[_GAMMA0] - g - th + p[_ZETA_H]
    return (
        p[_H]
        + v
        + p[_L_T1] * math.sin(th - p[_PHI_T1])
        - p[_L_H] * math.sin(ang_tip)
        - p[_TIP] * math.cos(ang_tip)
    )
