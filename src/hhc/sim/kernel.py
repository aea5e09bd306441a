"""The compiled closed loop: sensor -> controller -> actuator -> exact delay -> plant.

This is the time-domain loop of Fig. 2 with the hydraulics of Eqs. (21)-(23) (the delay of
Eq. (23) exact, any positive value, not a Pade approximation) and the controllers of
Section III-A (P with a position dead zone) and Section IV (PI of Eqs. 30-31, PID), or a
discrete LTI controller (kind "lti": LQG, Smith predictor, skyhook on the header's
absolute vertical velocity), plus an optional precomputed feedforward (look-ahead).

Timing
------
The controller is either **continuous** (``ControllerRec.period = 0``: its states, the
integrator and the derivative filter, are integrated with the plant in the same RK4
stages) or **sampled** (``period > 0``: an ECU that samples at t = j period and holds its
command; the period need not divide the step). The height sensor is exact and continuous
(``sensor_period = 0``) or sampled and held at its own period. Outputs are recorded at
the grid t = k dt; between grid points the integrator takes sub-steps that end at every
instant where an input of the plant or controller jumps or kinks: sensor and controller
samples, and the delayed images t + T of earlier such instants. So every RK4 sub-step
sees smooth inputs and keeps its 4th order.

The delayed command u(t - T) is read from a history of nodes (t, v-, v+, dv-, dv+): the
command and its time derivative on both sides, recorded at every grid point and at every
sub-step end where the command jumps or kinks. Between nodes it is the cubic Hermite
interpolant (4th order), so the delay T may be any positive value (continuous mode:
T = 0 or T >= dt). A kink at a node (a reference or terrain corner, a sensor sample)
is propagated to its delayed images for three generations (a jump makes a kink in the
height one delay later, that kink a jump in the second derivative, and so on), after
which it is below the method's order. Not located: the instants where the saturations,
the valve dead band, the P dead zone or the clamping anti-windup switch inside a step
(a kink or jump there costs order: see the README's accuracy section).

Records
-------
The kernel reads four typed records (numba named tuples), built by :mod:`hhc.sim.engine`:
:class:`PlantRec`, :class:`ControllerRec`, :class:`ActuatorRec` (actuator, delay and
sensor) and :class:`RunRec` (one run's inputs). A new controller or sensor option is a
field in one of them. They are read-only; the state, the history and the controller memory
are local arrays of each run, so runs are independent and deterministic.

Recorded channels are the rows ``CH_*`` of ``out`` (shape (N_CHANNELS, n_steps + 1)).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import njit, prange

from hhc.models.multibody import tip_height_scalar, velocity_rhs_tip_scalar

__all__ = [
    "PlantRec",
    "ControllerRec",
    "ActuatorRec",
    "RunRec",
    "run_loop",
    "run_batch",
    "loop_metrics",
    "strike_indices",
    "dense_output",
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
CH_H_DOT_L = 11  # d/dt of the height above ground just before t, m/s (left limit)
CH_H_DOT_R = 12  # d/dt of the height above ground just after t, m/s (right limit)
N_CHANNELS = 13


#: Plant kinds: linear (exact ZOH on held full steps, else RK4), linear RK4, nonlinear RK4.
PLANT_LINEAR_ZOH = 0
PLANT_LINEAR_RK4 = 1
PLANT_NONLINEAR_RK4 = 2

#: States below this magnitude are set to zero (far below any physical resolution).
_TINY = 1e-200
#: Kinks are propagated to delayed images up to this generation (0: a jump).
_MAX_GEN = 2
_NO_GEN = 99
#: Valve step coefficients kept per run (a whole step and the recurring shorter ones).
_N_VALVE_COEF = 16
#: numba target option for the allocation-free loop body: no reference counting (numba's
#: ``_nrt``; a function that needed it, e.g. one that allocates, would not compile).
_NO_REFCOUNT: dict[str, Any] = {"_nrt": False}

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


class PlantRec(NamedTuple):
    """The plant as the kernel reads it.

    Linear kinds: dx/dt = A x + B u + E w, h_abs = c_h x, actual cylinder velocity
    c_v x + d_v u, d/dt h_abs = c_hd x + d_hd u + e_hd w; ``ad_t``, ``bd``, ``ed_t`` the
    exact ZOH matrices of one step dt (transposed Ad, Ed), used on held full steps of a
    sampled controller (empty otherwise: never read); ``nl`` empty, or [1, omega, zeta]:
    the valve of Eq. (22), not in A, run through the delay history (a continuous controller
    with a delay only). Nonlinear kind: ``nl`` = [valve, omega, zeta, a, b, l_c_lo, l_c_hi,
    *multibody parameters] (:func:`hhc.sim.plant.pack_nonlinear`); the matrices are empty.
    """

    kind: int
    a: np.ndarray
    b: np.ndarray
    e: np.ndarray
    ad_t: np.ndarray
    bd: np.ndarray
    ed_t: np.ndarray
    c_h: np.ndarray
    c_v: np.ndarray
    d_v: float
    c_hd: np.ndarray
    d_hd: float
    e_hd: np.ndarray
    nl: np.ndarray


class ControllerRec(NamedTuple):
    """The controller: ``kind`` 0 P, 1 PI, 2 PID, 3 lti; ``period`` 0 continuous, else the
        sample period, s; ``aw`` 0 none, 1 clamping, 2 back-calculation; ``lti`` = [n, m, A,
        B, C, D] row-major (empty unless kind lti), ``aw_lti`` = the gain vector L (n) through
        which the applied command (after the current and velocity limits; not the dead band)
    enters the lti controller's state (anti-windup; empty: none):
        x+ = A x + B y + L (u_applied - u)."""

    kind: int
    kp: float
    ki: float
    kd: float
    t_filt: float
    dead_zone: float
    aw: int
    t_track: float
    period: float
    lti: np.ndarray
    aw_lti: np.ndarray


class ActuatorRec(NamedTuple):
    """Valve chain (k_hydr m/s/A, current limit A, dead band A, velocity limit m/s), the
    transport delay (s), and the height sensor: sample period (0: exact, continuous) and
    low-pass coefficient a of y_k = a y_{k-1} + (1 - a) m_k."""

    k_hydr: float
    i_lim: float
    dead_band: float
    v_lim: float
    delay: float
    sensor_period: float
    sensor_a: float


class RunRec(NamedTuple):
    """One run: ``n_steps`` steps of ``dt`` s; reference, ground under the header tip and
    feedforward (m/s, empty: none) at every grid point, linear in between; tire ground
    ``ground_w`` (n_steps + 1, n_w); sensor noise per sensor sample (height m, velocity
    m/s; ``noise_w`` empty unless a two-input lti controller reads it); ``h0`` the height
    datum of a linear plant; ``x0`` the initial state; divergence ``bound`` m."""

    n_steps: int
    dt: float
    h_ref: np.ndarray
    ground_h: np.ndarray
    ground_w: np.ndarray
    noise: np.ndarray
    noise_w: np.ndarray
    ff: np.ndarray
    h0: float
    x0: np.ndarray
    bound: float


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
    ``ff`` (m/s) is added to the controller output; anti-windup sees the sum.
    Returns ``(v_cmd, current, integral, d_term, meas_prev)``.
    """
    in_zone = abs(err) <= dead_zone
    e_c = 0.0 if in_zone else err
    if c_kind == 2:
        if first:
            meas_prev = meas
        d_term = (t_filt * d_term - kd * (meas - meas_prev)) / (t_filt + t_ctrl)
        meas_prev = meas
    u = kp * e_c + integral + d_term + ff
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


@njit(cache=True, inline="always")
def _sense(h, noise_k, first, meas, sensor_a):
    """One height-sensor sample: the reading h + noise through the sensor's first-order
    low-pass (the first reading taken as it is)."""
    m = h + noise_k
    return m if first else sensor_a * meas + (1.0 - sensor_a) * m


@njit(cache=True, inline="always")
def _lin(arr, k, f):
    """arr linear between grid samples: the value at t_k + f dt (f in [0, 1])."""
    if f == 0.0:
        return arr[k]
    if f == 1.0:
        return arr[k + 1]
    return arr[k] + f * (arr[k + 1] - arr[k])


@njit(cache=True, inline="always")
def _slope(arr, k, f, dt, left):
    """d/dt of :func:`_lin` at t_k + f dt; at a grid point (f = 0) the left or right slope."""
    n = arr.shape[0]
    if f == 0.0 and left:
        return 0.0 if k == 0 else (arr[k] - arr[k - 1]) / dt
    if k + 1 >= n:
        return 0.0
    return (arr[k + 1] - arr[k]) / dt


@njit(cache=True, inline="always")
def _lin_col(arr, j, k, f):
    """:func:`_lin` of column ``j`` of a 2-D array (no column view)."""
    if f == 0.0:
        return arr[k, j]
    if f == 1.0:
        return arr[k + 1, j]
    return arr[k, j] + f * (arr[k + 1, j] - arr[k, j])


@njit(cache=True, inline="always")
def _slope_col(arr, j, k, dt):
    """:func:`_slope` (right slope) of column ``j`` of a 2-D array."""
    if k + 1 >= arr.shape[0]:
        return 0.0
    return (arr[k + 1, j] - arr[k, j]) / dt


@njit(cache=True, error_model="numpy", inline="always")
def _plant_rhs(P, R, k, f, x, u_p, dx):
    """dx/dt of the plant at t_k + f dt with the actual (delayed) command ``u_p``; returns
    the tip's absolute vertical velocity for the nonlinear plant (NaN for a linear one:
    :func:`_tip_rate` is cheap there)."""
    dt = R.dt
    n = x.shape[0]
    if P.kind == PLANT_NONLINEAR_RK4:
        nl = P.nl
        valve = nl[0] != 0.0
        p = nl[7:]
        zf = _lin(R.ground_w[:, 0], k, f)
        zr = _lin(R.ground_w[:, 1], k, f)
        zfd = _slope(R.ground_w[:, 0], k, f, dt, False)
        zrd = _slope(R.ground_w[:, 1], k, f, dt, False)
        if valve:
            w = nl[1]
            zeta = nl[2]
            l_c_dot = x[0]
            dx[0] = x[1]
            dx[1] = w * w * (u_p - x[0]) - 2.0 * zeta * w * x[1]
        else:
            l_c_dot = u_p
            dx[0] = 0.0
            dx[1] = 0.0
        d0, d1, d2, d3, d4, _, tip_dot = velocity_rhs_tip_scalar(
            x[2], x[3], x[4], x[5], x[6], l_c_dot, zf, zfd, zr, zrd, p
        )
        dx[2] = d0
        dx[3] = d1
        dx[4] = d2
        dx[5] = d3
        dx[6] = d4
        return tip_dot
    nw = R.ground_w.shape[1]
    for i in range(n):
        s = P.b[i] * u_p
        for j in range(n):
            s += P.a[i, j] * x[j]
        for j in range(nw):
            s += P.e[i, j] * _lin(R.ground_w[:, j], k, f)
        dx[i] = s
    return math.nan


@njit(cache=True, error_model="numpy", inline="always")
def _height(P, R, k, f, x):
    """Header tip height above the ground under it at t_k + f dt, m; and h_abs (tip height
    in the level frame, for the divergence check: deviation for linear plants)."""
    zh = _lin(R.ground_h, k, f)
    if P.kind == PLANT_NONLINEAR_RK4:
        tip = tip_height_scalar(x[2], x[3], x[4], P.nl[7:])
        return tip - zh, tip
    h_abs = 0.0
    for j in range(x.shape[0]):
        h_abs += P.c_h[j] * x[j]
    return R.h0 + h_abs - zh, h_abs


@njit(cache=True, error_model="numpy", inline="always")
def _tip_rate(P, R, k, f, x, u_p):
    """The header tip's absolute vertical velocity, m/s (what an IMU on the header reads)."""
    if P.kind == PLANT_NONLINEAR_RK4:
        nl = P.nl
        l_c_dot = x[0] if nl[0] != 0.0 else u_p
        return tip_rate_scalar(x[2], x[3], x[4], x[5], x[6], l_c_dot, nl[7:])
    s = P.d_hd * u_p
    for j in range(x.shape[0]):
        s += P.c_hd[j] * x[j]
    for j in range(R.ground_w.shape[1]):
        s += P.e_hd[j] * _lin(R.ground_w[:, j], k, f)
    return s


@njit(cache=True, error_model="numpy", inline="always")
def _ctrl_cont(C, A, R, k, f, h, meas, xi, xf):
    """The continuous P/PI/PID at t_k + f dt: returns (v_cmd, current, u, active, dxi, dxf,
    e, in_zone): the command after the valve chain, the current, the raw output, whether the
    chain passes du/dt (not saturated, outside the dead band), the controller states'
    rates, the error and whether it is inside the dead zone."""
    r = _lin(R.h_ref, k, f)
    e = r - meas
    in_zone = C.dead_zone > 0.0 and abs(e) <= C.dead_zone
    e_c = 0.0 if in_zone else e
    d = 0.0
    dxf = 0.0
    if C.kind == 2:
        d = -C.kd * (meas - xf) / C.t_filt
        dxf = (meas - xf) / C.t_filt
    u = C.kp * e_c + xi + d
    if R.ff.shape[0] > 0:
        u += _lin(R.ff, k, f)
    v_cmd, current, i_raw = _valve_chain(u, A.k_hydr, A.i_lim, A.dead_band, A.v_lim)
    saturated = abs(i_raw) > A.i_lim or abs(A.k_hydr * current) > A.v_lim
    active = not saturated and (A.dead_band == 0.0 or abs(current) > A.dead_band)
    dxi = 0.0
    if C.kind >= 1 and not in_zone:
        if C.aw == 1:
            if not (saturated and e * u > 0.0):
                dxi = C.ki * e
        elif C.aw == 2:
            u_sat = _clip(A.k_hydr * current, A.v_lim) if saturated else u
            dxi = C.ki * e + (u_sat - u) / C.t_track
        else:
            dxi = C.ki * e
    return v_cmd, current, u, active, dxi, dxf, e, in_zone


@njit(cache=True, error_model="numpy", inline="always")
def _cmd_rate(C, A, R, k, f, y, n, h, meas, sens_cont, tip_rate, left):
    """(v, dv/dt, current) of the continuous controller at t_k + f dt on one side; ``h`` is
    the height above ground there (:func:`_height` of ``y``, computed once by the caller),
    ``tip_rate`` the tip's absolute vertical velocity on that side (:func:`_tip_rate`)."""
    m = h if sens_cont else meas
    v, current, u, active, dxi, dxf, e, in_zone = _ctrl_cont(C, A, R, k, f, h, m, y[n], y[n + 1])
    if not active:
        return v, 0.0, current
    dm = tip_rate - _slope(R.ground_h, k, f, R.dt, left) if sens_cont else 0.0
    de = _slope(R.h_ref, k, f, R.dt, left) - dm
    du = dxi + (0.0 if in_zone else C.kp * de)
    if C.kind == 2:
        du += -C.kd * (dm - dxf) / C.t_filt
    if R.ff.shape[0] > 0:
        du += _slope(R.ff, k, f, R.dt, left)
    return v, du, current


@njit(cache=True, error_model="numpy", inline="always")
def _hist(tau, left, eps, ht, hva, hvb, hda, hdb, ptr):
    """The recorded command at time ``tau`` (left or right limit at a node): cubic Hermite
    between nodes. ``ptr`` = [count, q, pending]: q the node starting the interval read
    last (reads move forward in time, so the search is a few steps)."""
    cnt = ptr[0]
    cap = ht.shape[0]
    mask = cap - 1
    q = ptr[1]
    if left:
        while q + 1 < cnt and ht[(q + 1) & mask] < tau - eps:
            q += 1
        while q > cnt - cap and q > 0 and ht[q & mask] >= tau - eps:
            q -= 1
    else:
        while q + 1 < cnt and ht[(q + 1) & mask] <= tau + eps:
            q += 1
        while q > cnt - cap and q > 0 and ht[q & mask] > tau + eps:
            q -= 1
    ptr[1] = q
    i0 = q & mask
    if q + 1 >= cnt:
        return hvb[i0]
    i1 = (q + 1) & mask
    if hdb[i0] == 0.0 and hda[i1] == 0.0 and hva[i1] == hvb[i0]:
        return hvb[i0]  # held (a sampled controller's command): exactly constant
    t0 = ht[i0]
    hh = ht[i1] - t0
    s = (tau - t0) / hh
    if s <= 0.0:
        return hvb[i0]
    if s >= 1.0:
        return hva[i1]
    s2 = s * s
    s3 = s2 * s
    return (
        (2.0 * s3 - 3.0 * s2 + 1.0) * hvb[i0]
        + (s3 - 2.0 * s2 + s) * hh * hdb[i0]
        + (-2.0 * s3 + 3.0 * s2) * hva[i1]
        + (s3 - s2) * hh * hda[i1]
    )


@njit(cache=True)
def _push(t, va, vb, da, db, gen, ht, hva, hvb, hda, hdb, hgen, ptr):
    """Append a history node (t, v-, v+, dv-, dv+, generation)."""
    cnt = ptr[0]
    cap = ht.shape[0]
    if cnt - ptr[1] >= cap - 1 or cnt - ptr[2] >= cap - 1:
        raise RuntimeError("hhc kernel: the delay history overflowed its buffer")
    i = cnt & (cap - 1)
    ht[i] = t
    hva[i] = va
    hvb[i] = vb
    hda[i] = da
    hdb[i] = db
    hgen[i] = gen
    ptr[0] = cnt + 1


@njit(cache=True, error_model="numpy")
def tip_rate_scalar(l_c, th, v, p_th, p_v, l_c_dot, p):
    """d/dt of :func:`hhc.models.multibody.tip_height_scalar`, m/s, by the chain rule.

    tip = H + v + l_t1 sin(theta - phi_t1) - l_h sin(a) - tip_offset cos(a) with
    a = gamma_0 - gamma(l_c) - theta + zeta_h; theta' and v' from the momenta
    (:func:`~hhc.models.multibody.velocity_rhs_tip_scalar`, whose 7th value it is; they do
    not depend on the ground).
    """
    return velocity_rhs_tip_scalar(l_c, th, v, p_th, p_v, l_c_dot, 0.0, 0.0, 0.0, 0.0, p)[6]


@njit(cache=True, error_model="numpy", inline="always")
def _controller_sample(C, A, xc, xcn, err, meas, w_meas, ff_k, first, integral, d_term, meas_prev):
    """One sample of the sampled controller: the lti controller (with its anti-windup
    feedback of the applied command, if any) or the P/PI/PID of :func:`_command`.
    Returns ``(v_cmd, current, integral, d_term, meas_prev)``."""
    if C.kind == 3:
        u_c = _lti_sample(C.lti, xc, xcn, err, w_meas)
        v_cmd, current, _ = _valve_chain(u_c + ff_k, A.k_hydr, A.i_lim, A.dead_band, A.v_lim)
        if C.aw_lti.shape[0] > 0:
            # the command as the current and velocity limits leave it; the dead band is
            # left out: fed back, it would hold an integrator inside the band (an offset)
            v_sat = v_cmd
            if A.dead_band > 0.0:
                v_sat, _, _ = _valve_chain(u_c + ff_k, A.k_hydr, A.i_lim, 0.0, A.v_lim)
            du = (v_sat - ff_k) - u_c
            for i in range(xc.shape[0]):
                xc[i] += C.aw_lti[i] * du
        return v_cmd, current, integral, d_term, meas_prev
    return _command(
        err,
        meas,
        first,
        integral,
        d_term,
        meas_prev,
        C.kind,
        C.kp,
        C.ki,
        C.kd,
        C.t_filt,
        C.dead_zone,
        C.aw,
        C.t_track,
        A.k_hydr,
        A.i_lim,
        A.dead_band,
        A.v_lim,
        C.period,
        ff_k,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _deriv(P, C, A, R, k, f, y, n, cont, meas, sens_cont, u_p, t0, dy):
    """dy/dt of the loop state y = (plant x, integrator, derivative filter) at t_k + f dt.

    ``u_p`` is the actual command at that time (the delayed one); with ``t0`` (no delay,
    continuous controller) the controller's own command at the stage is used instead.

    Returns ``(h, h_abs, tip_rate)``: the height above ground and h_abs of :func:`_height`
    (continuous controller; NaN otherwise) and the tip's absolute vertical velocity of
    :func:`_tip_rate` (nonlinear plant, or continuous controller; NaN otherwise)."""
    x = y[:n]
    # the cylinder velocity known before the controller's command (the valve's state, or
    # the delayed command): one evaluation of the linkage gives the rates and the tip
    nl_first = cont and P.kind == PLANT_NONLINEAR_RK4 and (P.nl[0] != 0.0 or not t0)
    h = math.nan
    h_abs = math.nan
    rate = math.nan
    d0 = d1 = d2 = d3 = d4 = 0.0
    if nl_first:
        dt = R.dt
        zf = _lin_col(R.ground_w, 0, k, f)
        zr = _lin_col(R.ground_w, 1, k, f)
        zfd = _slope_col(R.ground_w, 0, k, dt)
        zrd = _slope_col(R.ground_w, 1, k, dt)
        l_c_dot = x[0] if P.nl[0] != 0.0 else u_p
        d0, d1, d2, d3, d4, h_abs, rate = velocity_rhs_tip_scalar(
            x[2], x[3], x[4], x[5], x[6], l_c_dot, zf, zfd, zr, zrd, P.nl[7:]
        )
        h = h_abs - _lin(R.ground_h, k, f)
    elif cont:
        h, h_abs = _height(P, R, k, f, x)
        if P.kind != PLANT_NONLINEAR_RK4:
            rate = _tip_rate(P, R, k, f, x, u_p)
    if cont:  # one copy of the controller (each inlined copy costs compilation time)
        m = h if sens_cont else meas
        v, _, _, _, dxi, dxf, _, _ = _ctrl_cont(C, A, R, k, f, h, m, y[n], y[n + 1])
        if t0:
            u_p = v
        dy[n] = dxi
        dy[n + 1] = dxf
    else:
        dy[n] = 0.0
        dy[n + 1] = 0.0
    if nl_first:
        if P.nl[0] != 0.0:
            w = P.nl[1]
            dy[0] = x[1]
            dy[1] = w * w * (u_p - x[0]) - 2.0 * P.nl[2] * w * x[1]
        else:
            dy[0] = 0.0
            dy[1] = 0.0
        dy[2] = d0
        dy[3] = d1
        dy[4] = d2
        dy[5] = d3
        dy[6] = d4
    else:
        r = _plant_rhs(P, R, k, f, x, u_p, dy[:n])
        if P.kind == PLANT_NONLINEAR_RK4:
            rate = r
    return h, h_abs, rate


@njit(cache=True, error_model="numpy", **_NO_REFCOUNT)
def _deriv_called(P, C, A, R, k, f, y, n, cont, meas, sens_cont, u_p, t0, dy):
    """:func:`_deriv` compiled once as a function, for the loop's less frequent call sites
    (each inlined copy of the dynamics costs the loop seconds of compilation)."""
    return _deriv(P, C, A, R, k, f, y, n, cont, meas, sens_cont, u_p, t0, dy)


@njit(cache=True, error_model="numpy")
def run_loop(P, C, A, R, out):
    """Run one closed loop for ``R.n_steps`` steps, recording ``out[CH_*, k]`` at t = k dt.

    Returns ``(n_recorded, diverged)``: with divergence, samples ``0 .. n_recorded - 1``
    are valid and the height left +-``R.bound`` (around its start for the nonlinear
    plant, around the datum for a linear one) at ``t = n_recorded * dt``; the nonlinear
    run also diverges when the cylinder leaves the open triangle of Eq. (1). A run also
    diverges at the first grid point where a recorded channel (command, current, cylinder
    velocity, measurement) is not finite, even if the height is still bounded. Compiled
    with numpy's error model: a division by zero in a diverging run gives inf/NaN, which
    the divergence check reports, instead of raising.

    The absolute tip velocity read by a two-input lti controller is the exact rate of the
    tip height at the sample (linear: C (A x + B u + E w); nonlinear: the chain rule on
    Eqs. 1-9), with the actual command's left limit there.
    """
    n = R.x0.shape[0]
    ny = n + 2
    cap = _history_capacity(R.dt, A.delay, A.sensor_period, C.period)
    n_c = int(C.lti[0]) if C.kind == 3 else 0
    vfold = P.nl.shape[0] >= 3 and P.nl[0] != 0.0 and C.period == 0.0 and A.delay > 0.0
    if P.kind != PLANT_NONLINEAR_RK4 and P.nl.shape[0] >= 3 and P.nl[0] != 0.0 and not vfold:
        raise ValueError("hhc kernel: a linear plant's valve is folded only with a delay")
    P_run = P
    if vfold:
        # the valve is linear and follows the delay: the two commute, so the valve filters
        # the command where it is made and the plant reads the filtered command (the
        # cylinder velocity) through the delay, with the valve's states off the RK4 state
        nl = P.nl.copy()
        nl[0] = 0.0
        P_run = PlantRec(
            P.kind,
            P.a,
            P.b,
            P.e,
            P.ad_t,
            P.bd,
            P.ed_t,
            P.c_h,
            P.c_v,
            P.d_v,
            P.c_hd,
            P.d_hd,
            P.e_hd,
            nl,
        )
    coef = np.zeros((_N_VALVE_COEF, 2, 6))
    coef_h = np.full(_N_VALVE_COEF, -1.0)
    if vfold:
        _valve_coef(P.nl[1], P.nl[2], R.dt, np.empty((4, 6, 6)), coef[0])
        coef_h[0] = R.dt
    return _loop(
        P_run,
        C,
        A,
        R,
        out,
        vfold,
        coef,
        coef_h,
        np.empty((4, 6, 6)),
        np.empty((6, ny)),
        np.empty(n),
        np.empty((5, cap)),
        np.empty(cap, dtype=np.int64),
        np.zeros(3, dtype=np.int64),
        np.zeros(n_c),
        np.empty(n_c),
    )


@njit(cache=True, inline="always")
def _matmul6(a, b, out):
    """out = a @ b for the small square work matrices of :func:`_valve_coef`."""
    m = a.shape[0]
    for i in range(m):
        for j in range(m):
            s = 0.0
            for q in range(m):
                s += a[i, q] * b[q, j]
            out[i, j] = s


@njit(cache=True)
def _valve_coef(w, zeta, hs, W, coef):
    """The exact step of the valve of Eq. (22) over ``hs`` s for a cubic command.

    The valve q'' = w^2 (v - q) - 2 zeta w q' in the scaled state z = (q, q' / w), with
    v(s) = a0 + a1 sigma + a2 sigma^2 + a3 sigma^3 (sigma = s / hs), is exactly
    z(hs) = E z(0) + G (a0, a1, 2 a2, 6 a3): E and G are blocks of the exponential of the
    6 x 6 matrix that appends the chain of the polynomial's basis sigma^j / j! to the valve
    (scaling and squaring, Taylor to degree 12 at norm <= 1/2: error about 1e-14).
    ``coef`` (2, 6) receives [E | G]; ``W`` (4, 6, 6) is scratch."""
    a = W[0]
    a[:, :] = 0.0
    wh = w * hs
    a[0, 1] = wh
    a[1, 0] = -wh
    a[1, 1] = -2.0 * zeta * wh
    a[1, 2] = wh
    a[2, 3] = 1.0
    a[3, 4] = 1.0
    a[4, 5] = 1.0
    norm = 0.0
    for i in range(6):
        r = 0.0
        for j in range(6):
            r += abs(a[i, j])
        norm = max(norm, r)
    sq = 0
    while norm > 0.5:
        norm *= 0.5
        sq += 1
    scale = 0.5**sq
    for i in range(6):
        for j in range(6):
            a[i, j] *= scale
    # Horner: e = I + a (I + a/2 (I + a/3 (... (I + a/12))))
    e = W[1]
    t = W[2]
    e[:, :] = 0.0
    for i in range(6):
        e[i, i] = 1.0
    for d in range(12, 0, -1):
        _matmul6(a, e, t)
        for i in range(6):
            for j in range(6):
                e[i, j] = t[i, j] / d + (1.0 if i == j else 0.0)
    for _ in range(sq):
        _matmul6(e, e, t)
        e[:, :] = t
    for i in range(2):
        for j in range(6):
            coef[i, j] = e[i, j]


@njit(cache=True, inline="always")
def _valve_step(coef, z, hs, v0, d0, v1, d1):
    """Advance the valve state ``z`` (q, q'/w) in place over ``hs`` s with the cubic
    Hermite command (v0, d0) -> (v1, d1) (:func:`_valve_coef`'s ``coef``)."""
    a1 = hs * d0
    a2 = 3.0 * (v1 - v0) - 2.0 * hs * d0 - hs * d1
    a3 = 2.0 * (v0 - v1) + hs * d0 + hs * d1
    z0 = coef[0, 0] * z[0] + coef[0, 1] * z[1]
    z0 += coef[0, 2] * v0 + coef[0, 3] * a1 + 2.0 * coef[0, 4] * a2 + 6.0 * coef[0, 5] * a3
    z1 = coef[1, 0] * z[0] + coef[1, 1] * z[1]
    z1 += coef[1, 2] * v0 + coef[1, 3] * a1 + 2.0 * coef[1, 4] * a2 + 6.0 * coef[1, 5] * a3
    z[0] = z0 if abs(z0) > _TINY else 0.0
    z[1] = z1 if abs(z1) > _TINY else 0.0


@njit(cache=True)
def _history_capacity(dt, T, Ps, period):
    """Nodes the command history must hold: the nodes of one delay (a grid point and up to
    three kink images per step, the samples), with margin; a power of two, so that the
    ring buffer's index is a bit mask (an integer division cost more than a plant stage)."""
    cap = 64
    if T > 0.0:
        cap += 4 * (int(T / dt) + 4)
        if Ps > 0.0:
            cap += 4 * int(T / Ps) + 8
        if period > 0.0:
            cap += 2 * int(T / period) + 8
    size = 64
    while size < cap:
        size *= 2
    return size


@njit(cache=True, error_model="numpy", **_NO_REFCOUNT)
def _loop(P, C, A, R, out, vfold, coef, coef_h, vwork, work, xn, hist, hgen, ptr, xc, xcn):
    """The body of :func:`run_loop` on preallocated work arrays: ``work`` rows y, k1-k4,
    tmp; ``hist`` rows t, v-, v+, dv-, dv+ of the command history, ``hgen`` its kink
    generations, ``ptr`` = [count, read pointer, pending-image pointer]; ``xc``, ``xcn``
    the lti controller's state and scratch.

    ``vfold``: the valve of Eq. (22) is folded into the history (continuous controller,
    delay > 0; ``P`` then has its valve flag off): the history holds the
    valve's output q (the cylinder velocity, and q'), advanced exactly from node to node
    over the cubic Hermite command (:func:`_valve_coef`: ``coef[i]`` for the interval
    ``coef_h[i]`` s, [0] a whole step dt, the others a cache of shorter ones, which repeat:
    the delayed images of the grid fall at the same offsets; ``vwork`` scratch). The
    valve's stiff poles then no longer bound the step.

    Compiled without numba's reference counting (``_nrt=False``): it allocates nothing,
    and the array views it takes (``y[:n]``, the records' arrays passed to the inlined
    helpers) then cost nothing. With reference counting, the atomic increments and
    decrements of those views were ~90 % of the time of a step (measured with perf).
    """
    dt = R.dt
    N = R.n_steps
    n = R.x0.shape[0]
    nonlin = P.kind == PLANT_NONLINEAR_RK4
    cont = C.period == 0.0
    T = A.delay
    Ps = A.sensor_period
    sens_cont = Ps == 0.0
    eps = 1e-9 * dt
    has_ff = R.ff.shape[0] > 0
    two_in = C.kind == 3 and C.lti[1] == 2.0
    t0 = cont and T == 0.0
    zoh = P.kind == PLANT_LINEAR_ZOH
    nw = R.ground_w.shape[1]
    node_first = cont and T > 0.0 and sens_cont

    ny = n + 2
    y = work[0]
    k1 = work[1]
    k2 = work[2]
    k3 = work[3]
    k4 = work[4]
    tmp = work[5]
    y[:] = 0.0
    for i in range(n):
        y[i] = R.x0[i]
    tip0 = 0.0
    l_lo = 0.0
    l_hi = 0.0
    if nonlin:
        a_m = P.nl[3]
        b_m = P.nl[4]
        l_lo = P.nl[5]
        l_hi = P.nl[6]
        zf0 = R.ground_w[0, 0]
        zr0 = R.ground_w[0, 1]
        y[3] += (zf0 - zr0) / (a_m + b_m)
        y[4] += (b_m * zf0 + a_m * zr0) / (a_m + b_m)
        tip0 = tip_height_scalar(y[2], y[3], y[4], P.nl[7:])
    h_start, _ = _height(P, R, 0, 0.0, y[:n])
    y[n + 1] = h_start  # the derivative filter starts at the first measurement: no kick

    # history of the command (nodes), ring buffer
    cap = hist.shape[1]
    mask = cap - 1
    ht = hist[0]
    hva = hist[1]
    hvb = hist[2]
    hda = hist[3]
    hdb = hist[4]
    ptr[:] = 0
    _push(-T - 10.0 * dt - 1.0, 0.0, 0.0, 0.0, 0.0, _NO_GEN, ht, hva, hvb, hda, hdb, hgen, ptr)
    # folded valve: its state z = (q, q' / w) at the last node, and that node's command
    zv = vwork[3, 0]
    zv[0] = 0.0
    zv[1] = 0.0
    w_v = P.nl[1] if vfold else 0.0
    z_v = P.nl[2] if vfold else 0.0
    tv_prev = 0.0
    v_slot = 0
    v_prev = 0.0
    dv_prev = 0.0
    k1_ok = False  # k1 holds the rates at (tc, y) with the step's first input already

    # sensor, sampled-controller memory
    meas = 0.0
    first_s = True
    i_s = 0
    w_meas = 0.0
    j_c = 0
    first = True
    integral = 0.0
    d_term = 0.0
    meas_prev = 0.0
    xc[:] = 0.0
    v_hold = 0.0
    cur_hold = 0.0
    v_cmd = 0.0
    current = 0.0

    tc = 0.0
    k = 0
    f = 0.0
    tip_r = 0.0
    tip_l = 0.0
    grid = True
    started = False
    while True:
        if started:
            # --- the next break: grid point, sample, or delayed image of a kink ---
            t_grid = (k + 1) * dt
            nb = t_grid
            if not sens_cont:
                ts = i_s * Ps
                if ts < nb:
                    nb = ts
            if not cont:
                tcs = j_c * C.period
                if tcs < nb:
                    nb = tcs
            if T > 0.0:
                while ptr[2] < ptr[0]:
                    ii = ptr[2] & mask
                    if hgen[ii] > _MAX_GEN or (not cont and hgen[ii] > 0):
                        ptr[2] += 1
                        continue
                    ti = ht[ii] + T
                    if ti < nb:
                        nb = ti
                    break
            grid = nb > t_grid - eps
            if grid:
                nb = t_grid
            hs = nb - tc
            fa = f
            fb = 1.0 if grid else (nb - k * dt) / dt
            if hs > eps:
                fm = 0.5 * (fa + fb)
                if cont:
                    u1 = (
                        _hist(tc - T, False, eps, ht, hva, hvb, hda, hdb, ptr)
                        if T > 0.0 and not k1_ok
                        else 0.0
                    )
                    um = (
                        _hist(tc + 0.5 * hs - T, False, eps, ht, hva, hvb, hda, hdb, ptr)
                        if T > 0.0
                        else 0.0
                    )
                    u4 = _hist(nb - T, True, eps, ht, hva, hvb, hda, hdb, ptr) if T > 0.0 else 0.0
                else:
                    u1 = (
                        _hist(tc - T, False, eps, ht, hva, hvb, hda, hdb, ptr)
                        if T > 0.0
                        else v_hold
                    )
                    um = u1
                    u4 = u1
                if zoh and not cont and abs(hs - dt) <= eps:
                    # held input over a whole step: the exact ZOH x+ = Ad x + Bd u + Ed w
                    for i in range(n):
                        xn[i] = P.bd[i] * u1
                    for j in range(n):
                        xj = y[j]
                        for i in range(n):
                            xn[i] += P.ad_t[j, i] * xj
                    for j in range(nw):
                        wj = R.ground_w[k, j]
                        for i in range(n):
                            xn[i] += P.ed_t[j, i] * wj
                    for i in range(n):
                        y[i] = xn[i] if abs(xn[i]) > _TINY else 0.0
                else:
                    # the four stages through one call site of the inlined dynamics (four
                    # copies of it made the loop's compilation twice as long)
                    for st in range(4):
                        if st == 0:
                            if k1_ok:
                                continue
                            for i in range(ny):
                                tmp[i] = y[i]
                            fs = fa
                            us = u1
                        else:
                            c_st = 1.0 if st == 3 else 0.5
                            prev = work[st]
                            for i in range(ny):
                                tmp[i] = y[i] + c_st * hs * prev[i]
                            fs = fb if st == 3 else fm
                            us = u4 if st == 3 else um
                        _deriv(
                            P, C, A, R, k, fs, tmp, n, cont, meas, sens_cont, us, t0, work[st + 1]
                        )
                    h6 = hs / 6.0
                    for i in range(ny):
                        yi = y[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                        y[i] = yi if abs(yi) > _TINY else 0.0
            tc = nb
            if grid:
                k += 1
                f = 0.0
            else:
                f = fb
        started = True
        k1_ok = False

        x = y[:n]
        u_right = v_hold
        if node_first:
            # the rates at (tc, y) with the right-hand input, first: the height, the tip's
            # velocity and the next step's first stage from one evaluation
            u_right = _hist(tc - T, False, eps, ht, hva, hvb, hda, hdb, ptr)
            h, h_abs, tip_r = _deriv(P, C, A, R, k, f, y, n, cont, meas, sens_cont, u_right, t0, k1)
            k1_ok = True
        else:
            h, h_abs = _height(P, R, k, f, x)
        if grid:
            if nonlin:
                if not (abs(h_abs - tip0) <= R.bound and l_lo < y[2] < l_hi):
                    return k, True
            elif not (abs(h_abs) <= R.bound):
                return k, True

        # --- delayed images of kinks that fall on this instant ---
        g_img = _NO_GEN
        if T > 0.0:
            while ptr[2] < ptr[0]:
                ii = ptr[2] & mask
                if hgen[ii] > _MAX_GEN or (not cont and hgen[ii] > 0):
                    ptr[2] += 1
                    continue
                if ht[ii] + T <= tc + eps:
                    g_img = min(g_img, hgen[ii] + 1)
                    ptr[2] += 1
                    continue
                break
        u_left = v_hold
        if T > 0.0:
            u_left = _hist(tc - T, True, eps, ht, hva, hvb, hda, hdb, ptr)
            if not node_first:
                u_right = _hist(tc - T, False, eps, ht, hva, hvb, hda, hdb, ptr)

        # --- events: sensor sample, then controller sample ---
        sensed = False
        v_m = 0.0
        dv_m = 0.0
        v_l0 = 0.0
        if cont and T > 0.0:
            # the command's left side, on the reading before a sensor sample at this
            # instant (the tip's rate enters only with the exact sensor: node_first; a
            # sampled sensor's command does not read it, and tip_r is not yet known there)
            tip_l = 0.0
            if node_first:
                tip_l = tip_r if u_left == u_right else _tip_rate(P, R, k, f, x, u_left)
            v_m, dv_m, _ = _cmd_rate(C, A, R, k, f, y, n, h, meas, sens_cont, tip_l, True)
        if not sens_cont and abs(tc - i_s * Ps) <= eps:
            if cont and T == 0.0 and grid:  # no delay: the command acting just before this sample
                v_l0 = _ctrl_cont(C, A, R, k, f, h, meas, y[n], y[n + 1])[0]
            meas = _sense(h, R.noise[i_s], first_s, meas, A.sensor_a)
            if two_in:
                w_meas = _tip_rate(P, R, k, f, x, u_left) + R.noise_w[i_s]
            first_s = False
            i_s += 1
            sensed = True
        if cont:
            if T > 0.0:
                if not node_first:  # (after the sensor sample: the controller reads it)
                    _, _, tip_r = _deriv_called(
                        P, C, A, R, k, f, y, n, cont, meas, sens_cont, u_right, t0, k1
                    )
                    k1_ok = True
                v_p, dv_p, current = _cmd_rate(
                    C, A, R, k, f, y, n, h, meas, sens_cont, tip_r, False
                )
                gen = _NO_GEN
                if sensed or (grid and k == 0):
                    gen = 0
                    if k == 0 and grid:
                        v_m = 0.0
                        dv_m = 0.0
                elif grid and 0 < k < N:
                    d2 = abs(R.h_ref[k + 1] - 2.0 * R.h_ref[k] + R.h_ref[k - 1]) + abs(
                        R.ground_h[k + 1] - 2.0 * R.ground_h[k] + R.ground_h[k - 1]
                    )
                    scale = abs(R.h_ref[k]) + abs(R.ground_h[k]) + 1e-3
                    if has_ff:
                        d2 += abs(R.ff[k + 1] - 2.0 * R.ff[k] + R.ff[k - 1])
                        scale += abs(R.ff[k])
                    if d2 > 1e-12 * scale:
                        gen = 1
                gen = min(gen, g_img)
                if grid or gen <= _MAX_GEN + 1:
                    if vfold:
                        # the valve from the last node to this one, on the command between
                        if k > 0 or not grid:
                            hv = tc - tv_prev
                            slot = -1
                            for ci in range(_N_VALVE_COEF):
                                if abs(coef_h[ci] - hv) <= 1e-12 * dt:
                                    slot = ci
                                    break
                            if slot < 0:
                                slot = 1 + v_slot % (_N_VALVE_COEF - 1)
                                v_slot += 1
                                _valve_coef(w_v, z_v, hv, vwork, coef[slot])
                                coef_h[slot] = hv
                            _valve_step(coef[slot], zv, hv, v_prev, dv_prev, v_m, dv_m)
                        tv_prev = tc
                        v_prev = v_p
                        dv_prev = dv_p
                        qd = w_v * zv[1]
                        _push(tc, zv[0], zv[0], qd, qd, gen, ht, hva, hvb, hda, hdb, hgen, ptr)
                    else:
                        _push(tc, v_m, v_p, dv_m, dv_p, gen, ht, hva, hvb, hda, hdb, hgen, ptr)
                v_cmd = v_p
            else:
                m = h if sens_cont else meas
                v_cmd, current, _, _, _, _, _, _ = _ctrl_cont(C, A, R, k, f, h, m, y[n], y[n + 1])
        elif abs(tc - j_c * C.period) <= eps:
            m = h if sens_cont else meas
            if sens_cont and two_in:
                w_meas = _tip_rate(P, R, k, f, x, u_left)
            ff_k = _lin(R.ff, k, f) if has_ff else 0.0
            v_old = v_hold
            v_hold, cur_hold, integral, d_term, meas_prev = _controller_sample(
                C,
                A,
                xc,
                xcn,
                _lin(R.h_ref, k, f) - m,
                m,
                w_meas,
                ff_k,
                first,
                integral,
                d_term,
                meas_prev,
            )
            first = False
            j_c += 1
            if T > 0.0:
                _push(tc, v_old, v_hold, 0.0, 0.0, 0, ht, hva, hvb, hda, hdb, hgen, ptr)
            else:
                u_right = v_hold
            v_cmd = v_hold
            current = cur_hold

        if grid:
            u_now = u_right
            u_before = u_left
            if T == 0.0 and cont:
                u_now = v_cmd
                u_before = v_l0 if sensed else v_cmd
            elif T == 0.0:
                u_now = v_cmd
            # the rate of the height on both sides of this instant (the slopes of the
            # dense output, SimulationResult.h_at): free in the continuous loop (the next
            # step's first stage), the same stage for a sampled one
            if not (cont and T > 0.0):
                if nonlin:
                    _, _, tip_r = _deriv_called(
                        P, C, A, R, k, f, y, n, cont, meas, sens_cont, u_now, t0, k1
                    )
                    k1_ok = True
                else:
                    tip_r = _tip_rate(P, R, k, f, x, u_now)
            tip_l = tip_r
            if u_before != u_now and (P.nl[0] == 0.0 if nonlin else P.d_hd != 0.0):
                tip_l = _tip_rate(P, R, k, f, x, u_before)
            h_dot_l = tip_l - _slope(R.ground_h, k, 0.0, dt, True)
            h_dot_r = tip_r - _slope(R.ground_h, k, 0.0, dt, False)
            if nonlin:
                v_act = y[0] if P.nl[0] != 0.0 else u_now
            else:
                v_act = P.d_v * u_now
                for j in range(n):
                    v_act += P.c_v[j] * y[j]
            m_k = h if sens_cont else meas
            if not (
                math.isfinite(v_cmd)
                and math.isfinite(current)
                and math.isfinite(v_act)
                and math.isfinite(m_k)
                and math.isfinite(h_dot_l)
                and math.isfinite(h_dot_r)
                and (not two_in or math.isfinite(w_meas))
            ):
                return k, True  # a recorded channel overflowed (a gain of 1e308, say)
            out[CH_H, k] = h
            out[CH_H_REF, k] = R.h_ref[k]
            out[CH_GROUND, k] = R.ground_h[k]
            out[CH_ERROR, k] = R.h_ref[k] - h
            out[CH_H_MEAS, k] = m_k
            out[CH_V_CMD, k] = v_cmd
            out[CH_V, k] = v_act
            out[CH_CURRENT, k] = current
            out[CH_H_DOT_L, k] = h_dot_l
            out[CH_H_DOT_R, k] = h_dot_r
            if nonlin:
                out[CH_THETA, k] = y[3]
                out[CH_HEAVE, k] = y[4]
            if two_in:
                out[CH_W_MEAS, k] = w_meas
            if k == N:
                break
    return N + 1, False


@njit(cache=True)
def dense_output(t, dt, y, dy_right, dy_left, out):
    """``out[i]`` = the cubic Hermite interpolant at ``t[i]`` of samples ``y`` on the grid
    k dt with the one-sided slopes ``dy_right`` (just after a sample) and ``dy_left`` (just
    before). Returns -1, or the index of the first time outside [0, t_end] (or not finite),
    where it stops."""
    n = y.shape[0]
    t_end = (n - 1) * dt
    for i in range(t.shape[0]):
        ti = t[i]
        if not (0.0 <= ti <= t_end + 1e-12 * (t_end + dt)):
            return i
        if n < 2:
            out[i] = y[0]
            continue
        pos = min(ti / dt, n - 1.0)
        kr = round(pos)
        if abs(pos - kr) <= 1e-9:  # a sample (t / dt need not round to an integer)
            out[i] = y[int(kr)]
            continue
        k = min(int(pos), n - 2)
        s = pos - k
        s2 = s * s
        s3 = s2 * s
        out[i] = (
            (2.0 * s3 - 3.0 * s2 + 1.0) * y[k]
            + (s3 - 2.0 * s2 + s) * dt * dy_right[k]
            + (-2.0 * s3 + 3.0 * s2) * y[k + 1]
            + (s3 - s2) * dt * dy_left[k + 1]
        )
    return -1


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
def run_batch(P, C, A, R, ground_h, ground_w, noise, noise_w, ff, h0, band_m, n_threads):
    """Many runs in parallel (``prange``, ``n_threads`` blocks); returns per-run metrics and divergence.

    ``R`` is the shared run record (its per-run arrays are replaced); ``ground_h``
    (n_runs, n_steps + 1), ``ground_w`` (n_runs, n_steps + 1, n_w), ``noise`` and
    ``noise_w`` (n_runs, n_samples; ``noise_w`` (n_runs, 0) unless read), ``ff``
    (n_runs, n_steps + 1, or (n_runs, 0): none) and ``h0`` (n_runs,) hold each run's inputs.
    Returns ``(metrics (n_runs, len(METRIC_NAMES)), diverged_at_s (n_runs,), nan if not)``.
    """
    n_runs = ground_h.shape[0]
    n_steps = R.n_steps
    metrics = np.empty((n_runs, len(METRIC_NAMES)))
    diverged_at = np.full(n_runs, np.nan)
    n_blocks = max(1, min(n_runs, n_threads))
    for blk in prange(n_blocks):
        out = np.empty((N_CHANNELS, n_steps + 1))
        for r in range(blk * n_runs // n_blocks, (blk + 1) * n_runs // n_blocks):
            rr = RunRec(
                R.n_steps,
                R.dt,
                R.h_ref,
                ground_h[r],
                ground_w[r],
                noise[r],
                noise_w[r],
                ff[r],
                h0[r],
                R.x0,
                R.bound,
            )
            n_rec, div = run_loop(P, C, A, rr, out)
            metrics[r, :] = loop_metrics(out, n_rec, R.dt, band_m, 0)
            if div:
                diverged_at[r] = n_rec * R.dt
    return metrics, diverged_at


def writable(rec: Any) -> Any:
    """``rec`` (a kernel record) with every array writable and C-contiguous (copied where not).

    numba compiles a kernel once per distinct argument type, and a read-only array (a frozen
    parameter's, a cached series') is another type than a writable one: without this, the
    linear and the nonlinear plant's records compiled the whole loop twice (about a minute
    each on this project's machine, in every fresh test process)."""
    return type(rec)(*(_writable(v) for v in rec))


def _writable(v: Any) -> Any:
    if isinstance(v, np.ndarray) and not (v.flags.writeable and v.flags.c_contiguous):
        return np.array(v, order="C")  # a copy: writable
    return v


def numba_threads() -> int:
    """Threads numba uses for :func:`run_batch`."""
    return numba.get_num_threads()
