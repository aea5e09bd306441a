"""The compiled fixed-step closed loop: sensor -> controller -> actuator -> exact delay -> plant.

This is the time-domain loop of Fig. 2 with the hydraulics of Eqs. (21)-(23) (the delay of
Eq. (23) exact, as a ring buffer, not a Pade approximation) and the controllers of
Section III-A (P with a position dead zone) and Section IV (PI of Eqs. 30-31, PID), or a
discrete LTI controller (kind "lti": LQG, Smith predictor, skyhook on the header's
absolute vertical velocity), plus an optional precomputed feedforward (look-ahead).

Everything here works on flat float64 arrays so that it compiles with numba
(``@njit(cache=True)``) and runs in batches (``prange``). The model (the packed plant and
settings) is read-only; the state, the delay buffer and the controller memory are local
arrays of each run, so runs are independent and deterministic.

Layouts
-------
plant ``dims = [kind, n, n_w]``, ``pp`` see :func:`hhc.sim.plant.pack`.
controller ``ctrl = [kind, kp, ki, kd, t_filter, dead_zone, anti_windup, t_track]``; a
discrete LTI controller (kind "lti") comes as ``lti = [n, m, A (n*n), B (n*m), C (n),
D (m)]`` row-major, m = 1 (input e) or 2 (e, w_abs), else ``lti`` is None. Its state lives
in an array of the run, allocated once before the loop.
feedforward ``ff``: the velocity command added to the controller output (m/s), one value
per step, read at controller samples, or None.
actuator ``act = [k_hydr, current_limit, dead_band, velocity_limit]``.
Recorded channels are the rows ``CH_*`` of ``out`` (shape (N_CHANNELS, n_steps + 1)).

The optional inputs (``lti``, ``noise_w``, ``ff``) are None when absent: numba compiles
one specialization per None-ness and prunes the branches of the absent ones, so the
loops of the kinds p, pi, pid without feedforward are the code they were before these
inputs existed (unused but compiled branches in the step loop cost 10 % there, measured).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from hhc.models.kinematics import gamma_of_l_c
from hhc.models.multibody import PARAM_NAMES, tip_height_scalar, velocity_rhs_scalar

__all__ = [
    "run_loop",
    "run_loop_nonlinear",
    "run_any",
    "run_batch",
    "loop_metrics",
    "strike_indices",
    "tip_rate_scalar",
    "N_CHANNELS",
    "METRIC_NAMES",
]

CH_H = 0  # height above ground, m
CH_H_REF = 1  # reference height above ground, m
CH_GROUND = 2  # ground under the header tip, m
CH_ERROR = 3  # h_ref - h, m
CH_H_MEAS = 4  # measured (sampled, noisy, filtered) height, m
CH_V_CMD = 5  # velocity command after limits and dead band, before the delay, m/s
CH_V = 6  # actual cylinder velocity, m/s
CH_CURRENT = 7  # valve current command after the current limit, A
CH_THETA = 8  # body pitch theta, rad (nonlinear plant only)
CH_HEAVE = 9  # body heave v, m (nonlinear plant only)
CH_W_MEAS = 10  # measured absolute vertical velocity of the header tip, m/s (two-input lti only)
N_CHANNELS = 11


# parameter indices of the tip height (hhc.models.multibody.tip_height_scalar)
_P_L_T1 = PARAM_NAMES.index("l_t1")
_P_PHI_T1 = PARAM_NAMES.index("phi_t1")
_P_L_H = PARAM_NAMES.index("l_h")
_P_TIP = PARAM_NAMES.index("tip_offset")
_P_GAMMA0 = PARAM_NAMES.index("gamma_0")
_P_ZETA_H = PARAM_NAMES.index("zeta_h")
_P_L_INS = PARAM_NAMES.index("l_ins")
_P_L_F = PARAM_NAMES.index("l_f")

#: Plant kind of :func:`run_loop_nonlinear` (the linear kinds are in :mod:`hhc.sim.plant`).
PLANT_NONLINEAR_RK4 = 2

#: States below this magnitude are set to zero (far below any physical resolution).
_TINY = 1e-200

METRIC_NAMES = (
    "rms_error_m",
    "max_abs_error_m",
    "share_outside_band",
    "ground_strikes",
    "min_height_m",
    "peak_l_c_dot_m_s",
    "valve_effort_a_s",
    "rms_current_a",
    "valve_reversals",
)


@njit(cache=True)
def _derivative(kind, a, b, e, x, u, w, dx):
    """dx/dt of the continuous plant (kind PLANT_LINEAR_RK4); nonlinear plants branch here."""
    n = x.shape[0]
    for i in range(n):
        s = b[i] * u
        for j in range(n):
            s += a[i, j] * x[j]
        for j in range(w.shape[0]):
            s += e[i, j] * w[j]
        dx[i] = s


@njit(cache=True)
def _rk4_step(kind, a, b, e, x, u, w, dt, k1, k2, k3, k4, tmp):
    """Classic RK4 with u and w held over the step (kind PLANT_LINEAR_RK4 and nonlinear plants)."""
    n = x.shape[0]
    _derivative(kind, a, b, e, x, u, w, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    _derivative(kind, a, b, e, tmp, u, w, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    _derivative(kind, a, b, e, tmp, u, w, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    _derivative(kind, a, b, e, tmp, u, w, k4)
    for i in range(n):
        xi = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        x[i] = xi if abs(xi) > _TINY else 0.0


@njit(cache=True)
def _clip(v, lim):
    if v > lim:
        return lim
    if v < -lim:
        return -lim
    return v


@njit(cache=True)
def _valve_chain(u, k_hydr, i_lim, dead_band, v_lim):
    """Command u (m/s) -> (v_cmd, current, i_raw): current limit, dead band, velocity limit."""
    i_raw = u / k_hydr
    current = _clip(i_raw, i_lim)
    if abs(current) <= dead_band:
        i_flow = 0.0
    elif current > 0.0:
        i_flow = current - dead_band
    else:
        i_flow = current + dead_band
    return _clip(k_hydr * i_flow, v_lim), current, i_raw


@njit(cache=True)
def _command(
    err,
    meas,
    first,
    integral,
    d_term,
    meas_prev,
    c_kind,
    kp,
    ki,
    kd,
    t_filt,
    dead_zone,
    aw,
    t_track,
    k_hydr,
    i_lim,
    dead_band,
    v_lim,
    t_ctrl,
    ff,
):
    """One controller sample: error -> valve current -> velocity command (Eqs. 21-23).

    Scalars in, scalars out (no array arguments, so the call costs nothing per step).
    ``ff`` (m/s, or None) is added to the controller output; anti-windup sees the sum.
    Returns ``(v_cmd, current, integral, d_term, meas_prev)``.
    """
    in_zone = abs(err) <= dead_zone
    e_c = 0.0 if in_zone else err
    if c_kind == 2:
        if first:
            meas_prev = meas
        d_term = (t_filt * d_term - kd * (meas - meas_prev)) / (t_filt + t_ctrl)
        meas_prev = meas
    u = _plus(kp * e_c + integral + d_term, ff)
    v_cmd, current, i_raw = _valve_chain(u, k_hydr, i_lim, dead_band, v_lim)
    if c_kind >= 1 and not in_zone:
        # saturation flags, not u_sat != u: k_hydr (u / k_hydr) need not round to u
        saturated = abs(i_raw) > i_lim or abs(k_hydr * current) > v_lim
        u_sat = _clip(k_hydr * current, v_lim) if saturated else u
        if aw == 1:
            if not (saturated and err * u > 0.0):
                integral += ki * err * t_ctrl
        elif aw == 2:
            integral += (ki * err + (u_sat - u) / t_track) * t_ctrl
        else:
            integral += ki * err * t_ctrl
    return v_cmd, current, integral, d_term, meas_prev


@njit(cache=True)
def _lti_sample(lti, xc, xcn, err, w_meas):
    """One sample of the discrete LTI controller: u = C x_c + D y, x_c <- A x_c + B y, y = (e[, w_abs]).

    ``lti`` is the packed controller (module docstring); ``xcn`` is scratch. Returns u, m/s.
    """
    n = int(lti[0])
    m = int(lti[1])
    oa = 2
    ob = oa + n * n
    oc = ob + n * m
    od = oc + n
    u = lti[od] * err
    if m == 2:
        u += lti[od + 1] * w_meas
    for j in range(n):
        u += lti[oc + j] * xc[j]
    for i in range(n):
        s = lti[ob + i * m] * err
        if m == 2:
            s += lti[ob + i * m + 1] * w_meas
        row = oa + i * n
        for j in range(n):
            s += lti[row + j] * xc[j]
        xcn[i] = s
    for i in range(n):
        xc[i] = xcn[i] if abs(xcn[i]) > _TINY else 0.0
    return u


@njit(cache=True)
def _controller_params(ctrl, act, ctrl_every, dt):
    """The packed controller and actuator as scalars (module docstring): (c_kind, kp, ki, kd,
    t_filt, dead_zone, aw, t_track, k_hydr, i_lim, dead_band, v_lim, t_ctrl)."""
    return (
        int(ctrl[0]),
        ctrl[1],
        ctrl[2],
        ctrl[3],
        ctrl[4],
        ctrl[5],
        int(ctrl[6]),
        ctrl[7],
        act[0],
        act[1],
        act[2],
        act[3],
        ctrl_every * dt,
    )


@njit(cache=True, inline="always")
def _sense(h, noise_k, first, meas, sensor_a):
    """One height-sensor sample: the reading h + noise through the sensor's first-order
    low-pass (the first reading taken as it is)."""
    m = h + noise_k
    return m if first else sensor_a * meas + (1.0 - sensor_a) * m


@njit(cache=True, inline="always")
def _controller_sample(
    lti,
    xc,
    xcn,
    err,
    meas,
    w_meas,
    ff_k,
    first,
    integral,
    d_term,
    meas_prev,
    c_kind,
    kp,
    ki,
    kd,
    t_filt,
    dead_zone,
    aw,
    t_track,
    k_hydr,
    i_lim,
    dead_band,
    v_lim,
    t_ctrl,
):
    """One controller sample, the lti controller or the P/PI/PID of :func:`_command`:
    returns ``(v_cmd, current, integral, d_term, meas_prev)``."""
    if lti is not None:
        u_c = _plus(_lti_sample(lti, xc, xcn, err, w_meas), ff_k)
        v_cmd, current, _ = _valve_chain(u_c, k_hydr, i_lim, dead_band, v_lim)
        return v_cmd, current, integral, d_term, meas_prev
    return _command(
        err,
        meas,
        first,
        integral,
        d_term,
        meas_prev,
        c_kind,
        kp,
        ki,
        kd,
        t_filt,
        dead_zone,
        aw,
        t_track,
        k_hydr,
        i_lim,
        dead_band,
        v_lim,
        t_ctrl,
        ff_k,
    )


@njit(cache=True, inline="always")
def _delay_line(ring, slot, v_cmd):
    """Put step k's command into its ring slot and take the command of step k - delay_steps
    from the next slot (zero before t = T); returns (next slot, that command)."""
    ring[slot] = v_cmd
    slot += 1
    if slot == ring.size:
        slot = 0
    return slot, ring[slot]


@njit(cache=True, inline="always")
def _record(out, k, h, h_ref_k, ground_k, meas, v_cmd, v, current):
    """The channels both loops record at step k (the nonlinear one adds pitch and heave)."""
    out[CH_H, k] = h
    out[CH_H_REF, k] = h_ref_k
    out[CH_GROUND, k] = ground_k
    out[CH_ERROR, k] = h_ref_k - h
    out[CH_H_MEAS, k] = meas
    out[CH_V_CMD, k] = v_cmd
    out[CH_V, k] = v
    out[CH_CURRENT, k] = current


def _row(a, r):
    """``a[r]``, or None for ``a`` None (compiled: see the overload below)."""
    return None if a is None else a[r]


@overload(_row)
def _row_overload(a, r):
    if isinstance(a, types.NoneType):
        return lambda a, r: None
    return lambda a, r: a[r]


def _plus(u, v):
    """``u + v``, or ``u`` for ``v`` None (compiled: see the overload below)."""
    return u if v is None else u + v


@overload(_plus)
def _plus_overload(u, v):
    if isinstance(v, types.NoneType):
        return lambda u, v: u
    return lambda u, v: u + v


@njit(cache=True, error_model="numpy")
def tip_rate_scalar(l_c, th, v, p_th, p_v, l_c_dot, p):
    """d/dt of :func:`hhc.models.multibody.tip_height_scalar`, m/s, by the chain rule.

    tip = H + v + l_t1 sin(theta - phi_t1) - l_h sin(a) - tip_offset cos(a) with
    a = gamma_0 - gamma(l_c) - theta + zeta_h; theta' and v' from the momenta by
    :func:`~hhc.models.multibody.velocity_rhs_scalar` (they do not depend on the ground).
    """
    _, thd, vd, _, _ = velocity_rhs_scalar(l_c, th, v, p_th, p_v, l_c_dot, 0.0, 0.0, 0.0, 0.0, p)
    g, g1, _ = gamma_of_l_c(l_c, p[_P_L_INS], p[_P_L_F])
    ang = p[_P_GAMMA0] - g - th + p[_P_ZETA_H]
    ang_dot = -g1 * l_c_dot - thd
    return (
        vd
        + p[_P_L_T1] * math.cos(th - p[_P_PHI_T1]) * thd
        + (-p[_P_L_H] * math.cos(ang) + p[_P_TIP] * math.sin(ang)) * ang_dot
    )


@njit(cache=True)
def run_loop(
    dims,
    pp,
    ctrl,
    lti,
    act,
    ctrl_every,
    sensor_every,
    sensor_a,
    delay_steps,
    n_steps,
    dt,
    h_ref,
    ground_h,
    ground_w,
    noise,
    noise_w,
    ff,
    initial_height_m,
    x0,
    bound_m,
    out,
):
    """Run one closed loop for ``n_steps`` steps, recording ``out[CH_*, k]`` at t = k dt.

    ``x0`` is the initial state as a tuple: its length (the plant order) is then part of
    the argument type, so numba compiles one specialization per order with the state
    loops of known length (unrolled: about 1.5x faster), and caches it.
    ``noise`` (height, m) and ``noise_w`` (absolute tip velocity, m/s; given only for a
    two-input lti controller, else None: then w_abs is not measured) hold one value per
    sensor sample; ``ff`` (m/s, or None) one per step, added to the controller output at
    controller samples and held. ``lti`` is the packed lti controller or None.

    The absolute tip velocity of a two-input lti controller is d/dt (C x) = C (A x + B u
    + E w) of the continuous plant (through the valve, if any) at t = k dt, with the
    input held over the step before (the left limit: u and the ground rate can jump at a
    step; at k = 0 the plant is at rest, u = 0).
    Returns ``(n_recorded, diverged)``: with divergence, samples ``0 .. n_recorded - 1``
    are valid and the height deviation left +-``bound_m`` at ``t = n_recorded * dt``.
    """
    kind = dims[0]
    n = len(x0)
    nw = dims[2]
    o = 0
    a = pp[o : o + n * n].reshape((n, n))
    o += n * n
    b = pp[o : o + n]
    o += n
    e = pp[o : o + n * nw].reshape((n, nw))
    o += n * nw
    # ZOH steps read the transposes (contiguous columns of Ad, Ed)
    a_t = np.ascontiguousarray(a.T)
    e_t = np.ascontiguousarray(e.T)
    c_h = pp[o : o + n]
    o += n
    c_v = pp[o : o + n]
    o += n
    d_v = pp[o + 1]
    o += 2
    # d/dt (C x) = C A x + C B u + C E w of the continuous plant (two-input lti only)
    c_hd = pp[o : o + n]
    o += n
    d_hd = pp[o]
    o += 1
    e_hd = pp[o : o + nw]

    (
        c_kind,
        kp,
        ki,
        kd,
        t_filt,
        dead_zone,
        aw,
        t_track,
        k_hydr,
        i_lim,
        dead_band,
        v_lim,
        t_ctrl,
    ) = _controller_params(ctrl, act, ctrl_every, dt)

    x = np.empty(n)
    for i in range(n):
        x[i] = x0[i]
    xn = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    w = np.zeros(nw)
    ring = np.zeros(delay_steps + 1)
    slot = 0  # ring slot of step k (k mod ring.size), kept by counting: no division per step
    sensor_count = 0  # steps until the next sensor sample
    ctrl_count = 0  # steps until the next controller sample

    meas = 0.0
    i_noise = 0
    integral = 0.0  # integral term, m/s
    d_term = 0.0
    meas_prev = 0.0
    v_cmd = 0.0
    current = 0.0
    first = True
    n_c = 0 if lti is None else int(lti[0])
    xc = np.zeros(n_c)  # lti controller state (none for P/PI/PID)
    xcn = np.empty(n_c)
    w_meas = 0.0
    u_act = 0.0  # input held over the step before k (0 before the start)

    for k in range(n_steps + 1):
        h_abs = 0.0
        for j in range(n):
            h_abs += c_h[j] * x[j]
        if not (abs(h_abs) <= bound_m):
            return k, True
        h = initial_height_m + h_abs - ground_h[k]

        if sensor_count == 0:
            sensor_count = sensor_every
            meas = _sense(h, noise[i_noise], first, meas, sensor_a)
            i_noise += 1
            if noise_w is not None:
                kw = k - 1 if k > 0 else 0
                w_abs = d_hd * u_act
                for j in range(n):
                    w_abs += c_hd[j] * x[j]
                for j in range(nw):
                    w_abs += e_hd[j] * ground_w[kw, j]
                w_meas = w_abs + noise_w[i_noise - 1]

        if ctrl_count == 0:
            ctrl_count = ctrl_every
            v_cmd, current, integral, d_term, meas_prev = _controller_sample(
                lti,
                xc,
                xcn,
                h_ref[k] - meas,
                meas,
                w_meas,
                _row(ff, k),
                first,
                integral,
                d_term,
                meas_prev,
                c_kind,
                kp,
                ki,
                kd,
                t_filt,
                dead_zone,
                aw,
                t_track,
                k_hydr,
                i_lim,
                dead_band,
                v_lim,
                t_ctrl,
            )
            first = False

        sensor_count -= 1
        ctrl_count -= 1
        slot, u_act = _delay_line(ring, slot, v_cmd)

        v_act = d_v * u_act
        for j in range(n):
            v_act += c_v[j] * x[j]
        _record(out, k, h, h_ref[k], ground_h[k], meas, v_cmd, v_act, current)
        if noise_w is not None:
            out[CH_W_MEAS, k] = w_meas

        if k < n_steps:
            for j in range(nw):
                w[j] = ground_w[k, j]
            if kind == 0:
                # exact ZOH x+ = Ad x + Bd u + Ed w, written out here: a call per step would
                # cost reference counting of its array arguments, more than the step itself;
                # column-wise (axpy) sums over Ad^T let the CPU overlap the additions
                for i in range(n):
                    xn[i] = b[i] * u_act
                for j in range(n):
                    xj = x[j]
                    for i in range(n):
                        xn[i] += a_t[j, i] * xj
                for j in range(nw):
                    wj = ground_w[k, j]
                    for i in range(n):
                        xn[i] += e_t[j, i] * wj
                for i in range(n):
                    x[i] = xn[i] if abs(xn[i]) > _TINY else 0.0
            else:
                _rk4_step(kind, a, b, e, x, u_act, w, dt, k1, k2, k3, k4, tmp)
    return n_steps + 1, False


@njit(cache=True, error_model="numpy")
def _nl_derivative(x, u, zf, zfd, zr, zrd, valve, w, zeta, p):
    """d/dt of (q, q', l_c, theta, v, p_theta, p_v): Eq. (22) valve and Eqs. (1)-(16).

    Without the valve, q and q' stay put and the cylinder moves at the command ``u``.
    """
    q, qd, l_c, th, v, pth, pv = x
    if valve:
        l_c_dot = q
        dq = qd
        dqd = w * w * (u - q) - 2.0 * zeta * w * qd
    else:
        l_c_dot = u
        dq = 0.0
        dqd = 0.0
    d0, d1, d2, d3, d4 = velocity_rhs_scalar(l_c, th, v, pth, pv, l_c_dot, zf, zfd, zr, zrd, p)
    return dq, dqd, d0, d1, d2, d3, d4


@njit(cache=True)
def _axpy7(x, h, k):
    return (
        x[0] + h * k[0],
        x[1] + h * k[1],
        x[2] + h * k[2],
        x[3] + h * k[3],
        x[4] + h * k[4],
        x[5] + h * k[5],
        x[6] + h * k[6],
    )


@njit(cache=True, error_model="numpy")
def run_loop_nonlinear(
    dims,
    pp,
    ctrl,
    lti,
    act,
    ctrl_every,
    sensor_every,
    sensor_a,
    delay_steps,
    n_steps,
    dt,
    h_ref,
    ground_h,
    ground_w,
    noise,
    noise_w,
    ff,
    initial_height_m,
    x0,
    bound_m,
    out,
):
    """:func:`run_loop` for the nonlinear plant (kind ``PLANT_NONLINEAR_RK4``).

    Same arguments and return value. ``x0`` = (q, q', l_c, theta, v, p_theta, p_v), the
    valve states and the flat-ground static equilibrium; the body is shifted rigidly onto
    the tire ground at t = 0 (``ground_w[0]`` = (z_f, z_r)) so that the tires start at
    their static deflection. ``pp`` = [valve, omega, zeta, a, b, l_c_lo, l_c_hi,
    *multibody parameters] (:func:`hhc.sim.plant.pack_nonlinear`). The state is
    integrated by classic RK4 with the delayed command held over the step and the tire
    ground linear in time between samples (its rate the finite difference of the
    samples). The height above ground is tip height - z_h (``initial_height_m`` unused);
    the run diverges when the tip leaves +-``bound_m`` around its start, or the cylinder
    leaves the open triangle of Eq. (1), where the geometry has no solution. Compiled with
    numpy's error model: a division by zero in a diverging run gives inf/NaN, which the
    divergence check reports, instead of raising. The absolute tip velocity of a
    two-input lti controller is :func:`tip_rate_scalar` at t = k dt: the chain rule on
    the tip height with the state's rates, the cylinder velocity the valve state q (with
    the valve) or the command held over the step before (without; 0 at k = 0).
    """
    valve = pp[0] != 0.0
    w = pp[1]
    zeta = pp[2]
    a_m = pp[3]
    b_m = pp[4]
    l_lo = pp[5]
    l_hi = pp[6]
    p = pp[7:]

    (
        c_kind,
        kp,
        ki,
        kd,
        t_filt,
        dead_zone,
        aw,
        t_track,
        k_hydr,
        i_lim,
        dead_band,
        v_lim,
        t_ctrl,
    ) = _controller_params(ctrl, act, ctrl_every, dt)

    # read x0 by a run-time index: run_any compiles this function for linear plants' x0
    # of other lengths too (never called with them)
    xi = np.empty(7)
    for i in range(7):
        xi[i] = x0[i]
    zf0 = ground_w[0, 0]
    zr0 = ground_w[0, 1]
    xi[3] += (zf0 - zr0) / (a_m + b_m)
    xi[4] += (b_m * zf0 + a_m * zr0) / (a_m + b_m)
    x = (xi[0], xi[1], xi[2], xi[3], xi[4], xi[5], xi[6])
    tip0 = tip_height_scalar(x[2], x[3], x[4], p)

    ring = np.zeros(delay_steps + 1)
    slot = 0
    sensor_count = 0
    ctrl_count = 0
    meas = 0.0
    i_noise = 0
    integral = 0.0
    d_term = 0.0
    meas_prev = 0.0
    v_cmd = 0.0
    current = 0.0
    first = True
    n_c = 0 if lti is None else int(lti[0])
    xc = np.zeros(n_c)  # lti controller state (none for P/PI/PID)
    xcn = np.empty(n_c)
    w_meas = 0.0
    u_act = 0.0  # command held over the step before k (0 before the start)

    for k in range(n_steps + 1):
        l_c = x[2]
        tip = tip_height_scalar(l_c, x[3], x[4], p)
        if not (abs(tip - tip0) <= bound_m and l_lo < l_c < l_hi):
            return k, True
        h = tip - ground_h[k]

        if sensor_count == 0:
            sensor_count = sensor_every
            meas = _sense(h, noise[i_noise], first, meas, sensor_a)
            i_noise += 1
            if noise_w is not None:
                w_abs = tip_rate_scalar(l_c, x[3], x[4], x[5], x[6], x[0] if valve else u_act, p)
                w_meas = w_abs + noise_w[i_noise - 1]

        if ctrl_count == 0:
            ctrl_count = ctrl_every
            v_cmd, current, integral, d_term, meas_prev = _controller_sample(
                lti,
                xc,
                xcn,
                h_ref[k] - meas,
                meas,
                w_meas,
                _row(ff, k),
                first,
                integral,
                d_term,
                meas_prev,
                c_kind,
                kp,
                ki,
                kd,
                t_filt,
                dead_zone,
                aw,
                t_track,
                k_hydr,
                i_lim,
                dead_band,
                v_lim,
                t_ctrl,
            )
            first = False

        sensor_count -= 1
        ctrl_count -= 1
        slot, u_act = _delay_line(ring, slot, v_cmd)

        _record(out, k, h, h_ref[k], ground_h[k], meas, v_cmd, x[0] if valve else u_act, current)
        out[CH_THETA, k] = x[3]
        out[CH_HEAVE, k] = x[4]
        if noise_w is not None:
            out[CH_W_MEAS, k] = w_meas

        if k < n_steps:
            zf = ground_w[k, 0]
            zr = ground_w[k, 1]
            zfd = (ground_w[k + 1, 0] - zf) / dt
            zrd = (ground_w[k + 1, 1] - zr) / dt
            zf_mid = zf + 0.5 * dt * zfd
            zr_mid = zr + 0.5 * dt * zrd
            k1 = _nl_derivative(x, u_act, zf, zfd, zr, zrd, valve, w, zeta, p)
            k2 = _nl_derivative(
                _axpy7(x, 0.5 * dt, k1), u_act, zf_mid, zfd, zr_mid, zrd, valve, w, zeta, p
            )
            k3 = _nl_derivative(
                _axpy7(x, 0.5 * dt, k2), u_act, zf_mid, zfd, zr_mid, zrd, valve, w, zeta, p
            )
            k4 = _nl_derivative(
                _axpy7(x, dt, k3),
                u_act,
                ground_w[k + 1, 0],
                zfd,
                ground_w[k + 1, 1],
                zrd,
                valve,
                w,
                zeta,
                p,
            )
            h6 = dt / 6.0
            q = x[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            qd = x[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            pth = x[5] + h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
            pv = x[6] + h6 * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
            # the valve states and the momenta decay towards 0 at rest (in a dead zone):
            # flush them before they turn subnormal (that made such runs 3x slower)
            x = (
                q if abs(q) > _TINY else 0.0,
                qd if abs(qd) > _TINY else 0.0,
                x[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
                x[3] + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
                x[4] + h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
                pth if abs(pth) > _TINY else 0.0,
                pv if abs(pv) > _TINY else 0.0,
            )
    return n_steps + 1, False


@njit(cache=True)
def run_any(
    dims,
    pp,
    ctrl,
    lti,
    act,
    ctrl_every,
    sensor_every,
    sensor_a,
    delay_steps,
    n_steps,
    dt,
    h_ref,
    ground_h,
    ground_w,
    noise,
    noise_w,
    ff,
    initial_height_m,
    x0,
    bound_m,
    out,
):
    """:func:`run_loop_nonlinear` for kind ``PLANT_NONLINEAR_RK4``, else :func:`run_loop`."""
    if dims[0] == PLANT_NONLINEAR_RK4:
        return run_loop_nonlinear(
            dims,
            pp,
            ctrl,
            lti,
            act,
            ctrl_every,
            sensor_every,
            sensor_a,
            delay_steps,
            n_steps,
            dt,
            h_ref,
            ground_h,
            ground_w,
            noise,
            noise_w,
            ff,
            initial_height_m,
            x0,
            bound_m,
            out,
        )
    return run_loop(
        dims,
        pp,
        ctrl,
        lti,
        act,
        ctrl_every,
        sensor_every,
        sensor_a,
        delay_steps,
        n_steps,
        dt,
        h_ref,
        ground_h,
        ground_w,
        noise,
        noise_w,
        ff,
        initial_height_m,
        x0,
        bound_m,
        out,
    )


@njit(cache=True)
def strike_indices(h, n):
    """Indices where the header tip goes below ground (h < 0 after h >= 0, or at start)."""
    count = 0
    for k in range(n):
        if h[k] < 0.0 and (k == 0 or h[k - 1] >= 0.0):
            count += 1
    idx = np.empty(count, dtype=np.int64)
    count = 0
    for k in range(n):
        if h[k] < 0.0 and (k == 0 or h[k - 1] >= 0.0):
            idx[count] = k
            count += 1
    return idx


@njit(cache=True)
def loop_metrics(out, n, dt, band_m, start):
    """Metrics of samples ``start .. n - 1`` of a run, in the order of ``METRIC_NAMES``.

    The share outside the band is a share of samples, i.e. of distance at constant speed.
    Valve reversals count sign changes of the nonzero valve current.
    """
    res = np.zeros(len(METRIC_NAMES))
    if n <= start:
        res[:] = np.nan
        return res
    sq = 0.0
    mx = 0.0
    outside = 0
    hmin = np.inf
    vmax = 0.0
    effort = 0.0
    sq_i = 0.0
    reversals = 0
    last_sign = 0.0
    for k in range(start, n):
        err = out[CH_ERROR, k]
        sq += err * err
        if abs(err) > mx:
            mx = abs(err)
        if abs(err) > band_m:
            outside += 1
        if out[CH_H, k] < hmin:
            hmin = out[CH_H, k]
        if abs(out[CH_V, k]) > vmax:
            vmax = abs(out[CH_V, k])
        cur = out[CH_CURRENT, k]
        effort += abs(cur) * dt
        sq_i += cur * cur
        if cur != 0.0:
            s = 1.0 if cur > 0.0 else -1.0
            if last_sign != 0.0 and s != last_sign:
                reversals += 1
            last_sign = s
    m = n - start
    res[0] = np.sqrt(sq / m)
    res[1] = mx
    res[2] = outside / m
    res[3] = strike_indices(out[CH_H, start:], m).shape[0]
    res[4] = hmin
    res[5] = vmax
    res[6] = effort
    res[7] = np.sqrt(sq_i / m)
    res[8] = reversals
    return res


@njit(cache=True, parallel=True)
def run_batch(
    dims,
    pp,
    ctrl,
    lti,
    act,
    ctrl_every,
    sensor_every,
    sensor_a,
    delay_steps,
    n_steps,
    dt,
    h_ref,
    ground_h,
    ground_w,
    noise,
    noise_w,
    ff,
    initial_height_m,
    x0,
    bound_m,
    band_m,
    n_threads,
):
    """Many runs in parallel (``prange``, ``n_threads`` blocks); returns per-run metrics and divergence.

    ``ground_h`` (n_runs, n_steps + 1), ``ground_w`` (n_runs, n_steps + 1, n_w) and
    ``noise`` (n_runs, n_samples), ``noise_w`` (n_runs, n_samples) or None and ``ff``
    (n_runs, n_steps + 1) or None hold each run's inputs; the rest is shared.
    Returns ``(metrics (n_runs, len(METRIC_NAMES)), diverged_at_s (n_runs,), nan if not)``.
    """
    n_runs = ground_h.shape[0]
    metrics = np.empty((n_runs, len(METRIC_NAMES)))
    diverged_at = np.full(n_runs, np.nan)
    # runs split into one block per thread; each block reuses one recording buffer
    n_blocks = max(1, min(n_runs, n_threads))
    for blk in prange(n_blocks):
        out = np.empty((N_CHANNELS, n_steps + 1))
        for r in range(blk * n_runs // n_blocks, (blk + 1) * n_runs // n_blocks):
            n_rec, div = run_any(
                dims,
                pp,
                ctrl,
                lti,
                act,
                ctrl_every,
                sensor_every,
                sensor_a,
                delay_steps,
                n_steps,
                dt,
                h_ref,
                ground_h[r],
                ground_w[r],
                noise[r],
                _row(noise_w, r),
                _row(ff, r),
                initial_height_m,
                x0,
                bound_m,
                out,
            )
            metrics[r, :] = loop_metrics(out, n_rec, dt, band_m, 0)
            if div:
                diverged_at[r] = n_rec * dt
    return metrics, diverged_at


def numba_threads() -> int:
    """Threads numba uses for :func:`run_batch`."""
    return numba.get_num_threads()
