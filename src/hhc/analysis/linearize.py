"""Linearization of the nonlinear model (Eqs. 1-16) at an operating point: Eqs. (17)-(20).

The paper linearizes Eqs. (1)-(16) about Table II and obtains Eqs. (17)-(19) and the plant
P_com(s) of Eq. (20). Here the nonlinear model of :mod:`hhc.models.multibody` is
linearized about :func:`hhc.analysis.equilibrium.equilibrium` by central finite
differences at two step sizes; their Richardson extrapolation is the Jacobian, and their
difference is the reported error estimate (it is checked against a bound). The result is
a python-control ``StateSpace`` with named states, inputs and outputs, plus the SISO plant
from the actuator input to the header height with its poles, zeros and high-frequency gain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import control
import numpy as np

from hhc.analysis.equilibrium import Equilibrium, equilibrium
from hhc.analysis.modes import modes
from hhc.models import multibody as mb
from hhc.params.machine import MachineParams

__all__ = [
    "Linearization",
    "jacobians",
    "linearize",
    "minimal_order",
    "nonlinear_plant",
]

Actuator = Literal["velocity", "force"]

#: Relative tolerance on the finite-difference Jacobians (estimated error / entry scale).
FD_REL_TOL = 1e-6


def _fd(fun, z0: np.ndarray, steps: np.ndarray) -> np.ndarray:
    f0 = fun(z0)
    jac = np.empty((f0.size, z0.size))
    for j in range(z0.size):
        dz = np.zeros_like(z0)
        dz[j] = steps[j]
        jac[:, j] = (fun(z0 + dz) - fun(z0 - dz)) / (2 * steps[j])
    return jac


def jacobians(fun, z0: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, float]:
    """Central-difference Jacobian of ``fun`` at ``z0``, Richardson-extrapolated.

    Two central differences, with ``steps`` and ``steps / 2``, are combined; the error of
    the finer one is estimated as a third of their difference. Returns the Jacobian and
    that estimate relative to the largest entry of its column (columns scaled by the step).
    """
    j1 = _fd(fun, z0, steps)
    j2 = _fd(fun, z0, steps / 2)
    jac = (4 * j2 - j1) / 3
    scale = np.max(np.abs(jac), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    err = float(np.max(np.abs(j2 - j1) / 3 / scale[None, :])) if jac.size else 0.0
    return jac, err


@dataclass(frozen=True)
class Linearization:
    """The linearized model at one operating point.

    Attributes
    ----------
    ss
        Full MIMO ``StateSpace``: states, inputs and outputs named as the nonlinear model's,
        all deviations from the operating point.
    plant
        SISO ``StateSpace`` from the actuator input (``l_c_dot`` in m/s or ``F_l`` in N)
        to the header height ``h`` (m).
    operating_point
        The equilibrium linearized about.
    actuator
        ``"velocity"`` or ``"force"``.
    poles, zeros
        Of the SISO plant, 1/s, sorted by frequency.
    hf_gain
        First non-zero Markov parameter C A^(r-1) B of the SISO plant (r its relative
        degree): m per m of cylinder travel for the velocity input (Eq. 20's 3.5832).
    relative_degree
        r.
    fd_error
        Estimated relative error of the finite-difference Jacobians.
    """

    ss: control.StateSpace
    plant: control.StateSpace
    operating_point: Equilibrium
    actuator: str
    poles: np.ndarray
    zeros: np.ndarray
    hf_gain: float
    relative_degree: int
    fd_error: float

    @property
    def tf(self) -> control.TransferFunction:
        """The SISO plant as a transfer function."""
        return control.tf(self.plant)

    @property
    def lf_gain(self) -> float:
        """Low-frequency gain of s P(s) for the velocity input (Eq. 20: 6.27 m/m).

        The high-frequency gain times the zeros over the poles, the integrator excluded;
        NaN for the force input (no integrator, different units).
        """
        if self.actuator != "velocity":
            return float("nan")
        poles = sorted((complex(p) for p in self.poles), key=abs)[1:]
        return float(
            np.real(self.hf_gain * np.prod([-z for z in self.zeros]) / np.prod([-p for p in poles]))
        )

    @property
    def order(self) -> int:
        """Order of a minimal realization of the SISO plant."""
        return minimal_order(self.plant)

    def to_dict(self) -> dict[str, Any]:
        """Non-trivial poles and zeros (``wn_hz``, ``zeta``; one row per pair, as ``hhc
        limits`` gives them), gains and the operating point, JSON-ready."""
        lf = self.lf_gain
        return {
            "actuator": self.actuator,
            "order": self.order,
            "relative_degree": self.relative_degree,
            "hf_gain": self.hf_gain,
            "lf_gain": lf if np.isfinite(lf) else None,
            "poles": [m.to_dict() for m in modes(self.poles)],
            "zeros": [m.to_dict() for m in modes(self.zeros)],
            "fd_error": self.fd_error,
            "operating_point": self.operating_point.to_dict(),
        }


def minimal_order(sys: control.StateSpace, tol: float = 1e-6) -> int:
    """Order of a minimal realization of a SISO system.

    ``control.minreal`` on a state space needs slycot, so the system is converted to a
    transfer function and pole-zero pairs closer than ``tol`` times the pole magnitude
    (plus ``tol``) cancelled.
    """
    tf = control.tf(sys)
    num = np.atleast_1d(np.squeeze(tf.num[0][0]))
    den = np.atleast_1d(np.squeeze(tf.den[0][0]))
    poles = list(np.roots(den))
    zeros = list(np.roots(np.trim_zeros(num, "f"))) if np.any(num) else []
    order = len(poles)
    for z in zeros:
        if not poles:
            break
        dist = [abs(z - p) for p in poles]
        k = int(np.argmin(dist))
        if dist[k] < tol * (1 + abs(poles[k])):
            poles.pop(k)
            order -= 1
    return order


def _sorted(roots: np.ndarray) -> np.ndarray:
    roots = np.asarray(roots, dtype=complex)
    return roots[np.lexsort((roots.imag, np.abs(roots)))]


def _siso_zeros(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float) -> np.ndarray:
    """Invariant zeros of a SISO (A, B, C, D) from the generalized eigenvalue problem."""
    import scipy.linalg

    n = a.shape[0]
    big = np.block([[a, b], [c, np.array([[d]])]])
    e = np.zeros((n + 1, n + 1))
    e[:n, :n] = np.eye(n)
    # diagonal balancing leaves the pencil's eigenvalues unchanged (E is diagonal) but the
    # momentum states (~1e5) make the unbalanced problem lose about five digits
    _, (scale, _) = scipy.linalg.matrix_balance(big, permute=False, separate=True)
    big = big * (1.0 / scale)[:, None] * scale[None, :]
    w = scipy.linalg.eigvals(big, e)
    # the singular pencil's infinite eigenvalues may come out huge but finite
    bound = 1e6 * (1.0 + np.linalg.norm(a))
    return w[np.isfinite(w) & (np.abs(w) < bound)]


def _leading_gain(sys: control.StateSpace) -> tuple[float, int]:
    """High-frequency gain and relative degree of a SISO system, from its transfer function."""
    tf = control.tf(sys)
    num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
    # leading numerator coefficients below round-off of the conversion are zero
    keep = np.abs(num) > 1e-9 * np.max(np.abs(num))
    num = num[np.argmax(keep) :]
    return float(num[0] / den[0]), len(den) - len(num)


def linearize(
    height_m: float | None = None,
    params: MachineParams | None = None,
    *,
    actuator: Actuator = "velocity",
    l_c_m: float | None = None,
) -> Linearization:
    """Linearize the nonlinear model about its static equilibrium.

    Parameters
    ----------
    height_m
        Header height set point, m; default ``params.h_set_m``. Ignored if ``l_c_m`` given.
    params
        The machine; default the (calibrated) paper combine.
    actuator
        ``"velocity"`` (flow-control valve, input dl_c/dt, Eq. 20, order 5) or ``"force"``
        (pressure-control valve, input F_l, order 6, Section IV-A).
    l_c_m
        Linearize at this cylinder length instead of a height set point.

    Returns
    -------
    Linearization

    Raises
    ------
    hhc.errors.InputError
        For an unreachable set point or cylinder length.
    RuntimeError
        If the finite-difference error estimate exceeds :data:`FD_REL_TOL`.
    """
    from hhc.analysis.equilibrium import equilibrium_at_length

    params = params or MachineParams()
    op = (
        equilibrium_at_length(l_c_m, params) if l_c_m is not None else equilibrium(height_m, params)
    )
    packed = mb.pack_params(params)
    m_tot = params.total_mass_kg
    i_tot = params.I_com_kg_m2 + params.I_h_kg_m2
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    if actuator == "velocity":
        x0 = op.state
        u0 = op.input
        states, inputs = mb.VELOCITY_STATES, mb.VELOCITY_INPUTS
        f, g = mb.velocity_rhs_kernel, mb.velocity_output_kernel
        x_steps = np.array([1e-4, 1e-4, 1e-4, 1e-4 * i_tot, 1e-4 * m_tot])
        u_steps = np.array([1e-4] * len(inputs))
        act = "l_c_dot"
    elif actuator == "force":
        x0 = np.r_[op.state[:3], 0.0, 0.0, 0.0]
        u0 = np.zeros(len(mb.FORCE_INPUTS))
        u0[0] = op.F_l_N
        states, inputs = mb.FORCE_STATES, mb.FORCE_INPUTS
        f, g = mb.force_rhs_kernel, mb.force_output_kernel
        x_steps = np.array([1e-4] * 6)
        u_steps = np.array([1e-4 * op.weight_N] + [1e-4] * 5)
        act = "F_l"
    else:
        raise ValueError(f"actuator must be 'velocity' or 'force', not {actuator!r}")

    nx = x0.size
    z0 = np.r_[x0, u0]
    steps = np.r_[x_steps, u_steps]
    jf, ef = jacobians(lambda z: f(z[:nx], z[nx:], packed), z0, steps)
    jg, eg = jacobians(lambda z: g(z[:nx], z[nx:], packed), z0, steps)
    err = max(ef, eg)
    if err > FD_REL_TOL:
        raise RuntimeError(f"finite-difference Jacobian error estimate {err:.3g} > {FD_REL_TOL}")
    a, b = jf[:, :nx], jf[:, nx:]
    c, d = jg[:, :nx], jg[:, nx:]
    full = control.ss(
        a,
        b,
        c,
        d,
        states=list(states),
        inputs=list(inputs),
        outputs=list(mb.OUTPUTS),
        name=f"combine_{actuator}_lin",
    )
    iu = list(inputs).index(act)
    ih = list(mb.OUTPUTS).index("h")
    bs, cs, ds = b[:, [iu]], c[[ih], :], d[ih, iu]
    plant = control.ss(
        a, bs, cs, [[ds]], states=list(states), inputs=act, outputs="h", name=f"P_{actuator}"
    )
    poles = _sorted(np.linalg.eigvals(a))
    zeros = _sorted(_siso_zeros(a, bs, cs, ds))
    hf_gain, rel = _leading_gain(plant)
    return Linearization(
        ss=full,
        plant=plant,
        operating_point=op,
        actuator=actuator,
        poles=poles,
        zeros=zeros,
        hf_gain=hf_gain,
        relative_degree=rel,
        fd_error=err,
    )


def nonlinear_plant(
    params: MachineParams | None = None, height_m: float | None = None
) -> control.StateSpace:
    """SISO ``StateSpace`` from dl_c/dt (m/s) to h (m) of the linearized nonlinear model.

    The counterpart of :func:`hhc.models.published.published_plant` (Eq. 20) at the default
    operating point (``params.h_set_m``) of the calibrated paper combine.
    """
    return linearize(height_m, params, actuator="velocity").plant
