"""Plants for the fixed-step engine: Eq. (20) and Eqs. (17)-(19) as state space, Eq. (22) valve.

The engine simulates a linear SISO plant

    dx/dt = A x + B u + E w,      h = C x + D u,

where ``u`` is the actual cylinder velocity dl_c/dt (m/s), ``h`` the header tip height
deviation (m) and ``w`` optional ground inputs (m) for plants that have them (the
published Eq. (20) and the linearized Eqs. (17)-(19) have none: ``E`` has zero columns
and the terrain under the header tip enters as the reference/disturbance
h_above_ground = h_abs - z_h, see :mod:`hhc.sim.engine`).

:func:`actuated` puts the valve of Eq. (22) (unit static gain, ``valve_bandwidth_hz``,
``valve_damping``) in front of the plant, so that the kernel sees one linear system from the
delayed, saturated velocity command to (h, dl_c/dt). :func:`discretize` gives its exact
zero-order-hold discretization by one matrix exponential.

The kernel selects the integrator with a plant-kind flag over flat parameter arrays
(:func:`pack`): ``PLANT_LINEAR_ZOH`` (exact discretization), ``PLANT_LINEAR_RK4`` (classic
RK4 on the continuous matrices, the path a nonlinear right-hand side ``f(t, x, u, params)``
such as ``hhc.models.multibody`` plugs into).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import control
import numpy as np
import scipy.linalg

from hhc.errors import InputError
from hhc.models import multibody as mb
from hhc.models.linearized import linearized_plant
from hhc.models.plants import PlantModel
from hhc.models.published import published_plant
from hhc.params.machine import MachineParams
from hhc.sim import kernel

__all__ = [
    "LinearPlant",
    "NonlinearPlant",
    "ActuatedPlant",
    "PLANT_NONLINEAR_RK4",
    "control_name",
    "pack_nonlinear",
    "PLANT_LINEAR_ZOH",
    "PLANT_LINEAR_RK4",
    "published",
    "linearized",
    "actuated",
    "discretize",
    "pack",
    "for_simulation",
    "as_plant",
]

#: Kernel plant kinds: linear with exact ZOH steps, linear with RK4 steps
#: (:func:`hhc.sim.kernel.run_loop`), nonlinear Eqs. (1)-(16) with RK4 steps
#: (:func:`hhc.sim.kernel.run_loop_nonlinear`).
PLANT_LINEAR_ZOH = 0
PLANT_LINEAR_RK4 = 1
PLANT_NONLINEAR_RK4 = kernel.PLANT_NONLINEAR_RK4


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LinearPlant:
    """A linear SISO plant, cylinder velocity (m/s) -> header height deviation (m).

    Attributes
    ----------
    a, b, c, d : numpy.ndarray
        State-space matrices, shapes (n, n), (n, 1), (1, n), (1, 1).
    e : numpy.ndarray
        Ground-input matrix, shape (n, n_w); ``n_w = 0`` for Eq. (20) and Eqs. (17)-(19).
    name : str
        A label.
    ground_inputs : tuple of str
        Names of the columns of ``w`` (subset of ``"z_front"``, ``"z_rear"``).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    e: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    name: str = "plant"
    ground_inputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        a = np.atleast_2d(np.asarray(self.a, dtype=float))
        n = a.shape[0]
        if a.shape != (n, n):
            raise InputError(f"plant {self.name}: A has shape {a.shape}; expected a square matrix")
        b = np.asarray(self.b, dtype=float).reshape(n, 1)
        c = np.asarray(self.c, dtype=float).reshape(1, n)
        d = np.asarray(self.d, dtype=float).reshape(1, 1)
        e = np.asarray(self.e, dtype=float)
        if e.size == 0:
            e = np.zeros((n, len(self.ground_inputs)))
        e = e.reshape(n, -1)
        if e.shape[1] != len(self.ground_inputs):
            raise InputError(
                f"plant {self.name}: E has {e.shape[1]} columns; expected one per ground input "
                f"{self.ground_inputs}"
            )
        for key, value in (("a", a), ("b", b), ("c", c), ("d", d), ("e", e)):
            if not np.all(np.isfinite(value)):
                raise InputError(
                    f"plant {self.name}: matrix {key.upper()} has non-finite entries; expected finite"
                )
            object.__setattr__(self, key, _readonly(value))

    @property
    def n_states(self) -> int:
        """Number of states n."""
        return self.a.shape[0]

    @classmethod
    def from_control(cls, sys: control.LTI, name: str | None = None) -> LinearPlant:
        """Realize a SISO python-control system (TF or SS) as a :class:`LinearPlant`."""
        ss = control.ss(sys)
        if ss.ninputs != 1 or ss.noutputs != 1:
            raise InputError(
                f"plant {name or ss.name}: {ss.ninputs} inputs, {ss.noutputs} outputs; expected SISO"
            )
        return cls(ss.A, ss.B, ss.C, ss.D, name=name or str(ss.name))

    def to_control(self) -> control.StateSpace:
        """The plant as a python-control state space (input ``l_c_dot``, output ``h``).

        python-control rejects system names with '.' (its separator of signal names), so
        the python-control name is :func:`control_name` of the label ``name``.
        """
        return control.ss(
            self.a,
            self.b,
            self.c,
            self.d,
            inputs="l_c_dot",
            outputs="h",
            name=control_name(self.name),
        )


def control_name(label: str) -> str:
    """``label`` as a python-control system name: runs of characters other than letters,
    digits and '_' become one '_' (e.g. "published Eq. (20)" -> "published_Eq_20")."""
    name = re.sub(r"[^0-9A-Za-z_]+", "_", label).strip("_")
    return name or "plant"


def published(zero_damping: float | None = None) -> LinearPlant:
    """Eq. (20), P_com(s), realized as a well-scaled state space (order 5).

    ``zero_damping``: the what-if of :func:`hhc.models.published.published_plant`.

    The controllable canonical form of Eq. (20) has output weights up to 8e4 and states of
    order 1e-6 m, which costs accuracy in any integrator; this realization is the cascade
    K / s -> (zero pair 1 / pole pair 1) -> (zero pair 2 / pole pair 2) of Eq. (20)'s
    factors, each biproper section in companion form with O(1-100) coefficients.
    """
    tf = published_plant(zero_damping)
    zeros = np.asarray(tf.zeros())
    poles = np.asarray(tf.poles())
    gain = float(np.real(tf.num[0][0][0] / tf.den[0][0][0]))
    z_pairs = sorted((z for z in zeros if z.imag > 0), key=lambda z: -abs(z))
    p_pairs = sorted((p for p in poles if p.imag > 0), key=lambda p: -abs(p))
    if len(z_pairs) != 2 or len(p_pairs) != 2 or np.sum(np.abs(poles) < 1e-9) != 1:
        raise InputError(
            "published plant: expected Eq. (20)'s structure (an integrator, two pole and two zero pairs)"
        )
    sys = control.tf([gain], [1.0, 0.0])
    for z, p in zip(z_pairs, p_pairs, strict=False):
        num = np.real(np.poly([z, np.conj(z)]))
        den = np.real(np.poly([p, np.conj(p)]))
        sys = control.series(sys, control.ss(control.tf(num, den)))
    sys = control.ss(sys)
    check = np.abs(control.evalfr(sys, 1j * 7.0) - control.evalfr(tf, 1j * 7.0))
    if check > 1e-9 * abs(control.evalfr(tf, 1j * 7.0)):
        raise AssertionError("cascade realization of Eq. (20) does not match the transfer function")
    name = (
        "published Eq. (20)"
        if zero_damping is None
        else f"published Eq. (20), zeros at damping {zero_damping:g}"
    )
    return LinearPlant(sys.A, sys.B, sys.C, sys.D, name=name)


def linearized(params: MachineParams | None = None) -> LinearPlant:
    """Eqs. (17)-(19) with the output of :mod:`hhc.models.linearized` (order 7)."""
    return LinearPlant.from_control(linearized_plant(params), name="linearized Eqs. (17)-(19)")


@dataclass(frozen=True, eq=False)
class ActuatedPlant:
    """Valve (optional) in series with a plant: command velocity -> (h, dl_c/dt).

    ``a, b, e`` are the continuous matrices of the series connection; ``c_out`` (2, n) and
    ``d_out`` (2, 1) give the outputs ``h`` (row 0) and the actual cylinder velocity
    ``l_c_dot`` (row 1). ``n_valve`` is 2 with the valve, else 0.
    """

    a: np.ndarray
    b: np.ndarray
    e: np.ndarray
    c_out: np.ndarray
    d_out: np.ndarray
    n_valve: int
    plant: LinearPlant

    @property
    def n_states(self) -> int:
        return self.a.shape[0]

    @property
    def n_ground(self) -> int:
        return self.e.shape[1]


def actuated(
    plant: LinearPlant, valve_omega_rad_s: float | None = None, valve_damping: float = 0.7
) -> ActuatedPlant:
    """Series connection of the Eq. (22) valve (if ``valve_omega_rad_s``) and ``plant``.

    The valve is omega^2 / (s^2 + 2 zeta omega s + omega^2) with unit static gain, from the
    (delayed, saturated) velocity command k_hydr I to the actual cylinder velocity.
    """
    n = plant.n_states
    n_w = plant.e.shape[1]
    if valve_omega_rad_s is None:
        c_out = np.vstack([plant.c, np.zeros((1, n))])
        d_out = np.vstack([plant.d, np.ones((1, 1))])
        return ActuatedPlant(
            _readonly(plant.a),
            _readonly(plant.b),
            _readonly(plant.e),
            _readonly(c_out),
            _readonly(d_out),
            0,
            plant,
        )
    w = float(valve_omega_rad_s)
    if not (np.isfinite(w) and w > 0):
        raise InputError(
            f"valve_omega_rad_s = {valve_omega_rad_s!r}: expected a finite number > 0 rad/s"
        )
    if not (np.isfinite(valve_damping) and valve_damping > 0):
        raise InputError(f"valve_damping = {valve_damping!r}: expected a finite number > 0")
    # valve states q (velocity, m/s) and q' ; q'' = w^2 (u - q) - 2 zeta w q'
    a = np.zeros((n + 2, n + 2))
    a[0, 1] = 1.0
    a[1, 0] = -w * w
    a[1, 1] = -2.0 * valve_damping * w
    a[2:, 2:] = plant.a
    a[2:, 0] = plant.b[:, 0]  # plant driven by the valve output q
    b = np.zeros((n + 2, 1))
    b[1, 0] = w * w
    e = np.zeros((n + 2, n_w))
    e[2:, :] = plant.e
    c_out = np.zeros((2, n + 2))
    c_out[0, 2:] = plant.c[0]
    c_out[0, 0] = plant.d[0, 0]
    c_out[1, 0] = 1.0
    d_out = np.zeros((2, 1))
    return ActuatedPlant(
        _readonly(a), _readonly(b), _readonly(e), _readonly(c_out), _readonly(d_out), 2, plant
    )


def discretize(sys: ActuatedPlant, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization (Ad, Bd, Ed) by one matrix exponential.

    exp([[A, B, E], [0, 0, 0]] dt) = [[Ad, Bd, Ed], [0, I, 0]].
    """
    n = sys.n_states
    m = 1 + sys.n_ground
    big = np.zeros((n + m, n + m))
    big[:n, :n] = sys.a
    big[:n, n : n + 1] = sys.b
    big[:n, n + 1 :] = sys.e
    phi = scipy.linalg.expm(big * dt_s)
    return phi[:n, :n], phi[:n, n : n + 1], phi[:n, n + 1 :]


def pack(sys: ActuatedPlant, kind: int, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Flat parameter arrays for the kernel: ``(dims, params)``.

    ``dims = [kind, n, n_w]``; ``params`` is A (n*n), B (n), E (n*n_w), C_out (2n), D_out (2),
    then C_h A (n), C_h B (1), C_h E (n_w) row-major, with A, B, E the discrete ZOH matrices
    for ``PLANT_LINEAR_ZOH`` and the continuous ones for ``PLANT_LINEAR_RK4``; the last three
    are always from the continuous matrices (C_h the height row of C_out): the time
    derivative of the height, d/dt (C_h x) = C_h (A x + B u + E w), exact for D_h = 0.
    """
    if kind == PLANT_LINEAR_ZOH:
        a, b, e = discretize(sys, dt_s)
    elif kind == PLANT_LINEAR_RK4:
        a, b, e = sys.a, sys.b, sys.e
    else:
        raise InputError(
            f"plant kind = {kind!r}: expected {PLANT_LINEAR_ZOH} (linear ZOH) or {PLANT_LINEAR_RK4} (linear RK4)"
        )
    dims = np.array([kind, sys.n_states, sys.n_ground], dtype=np.int64)
    rate = sys.c_out[0] @ np.hstack([sys.a, sys.b, sys.e])  # C_h A, C_h B, C_h E
    params = np.concatenate(
        [a.ravel(), b.ravel(), e.ravel(), sys.c_out.ravel(), sys.d_out.ravel(), rate]
    )
    return dims, np.ascontiguousarray(params, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class NonlinearPlant:
    """The nonlinear combine + header model (Eqs. 1-16, :mod:`hhc.models.multibody`).

    Velocity input (flow-control valve): the cylinder velocity dl_c/dt drives the header;
    the body heaves and pitches on its tires, driven by the ground under the front and rear
    tires (``ground_inputs``) and by the header's reaction. A run starts at the static
    equilibrium of the set point ``height_m`` (:func:`hhc.analysis.equilibrium.equilibrium`),
    and the plant output is the header tip height above the ground under it.

    Attributes
    ----------
    params : MachineParams
        The machine.
    height_m : float or None
        Header height set point of the initial equilibrium, m (None: ``params.h_set_m``).
    name : str
        A label.
    """

    params: MachineParams = field(default_factory=MachineParams)
    height_m: float | None = None
    name: str = "nonlinear Eqs. (1)-(16)"

    #: Columns of the ground input: under the front and the rear tire.
    ground_inputs: ClassVar[tuple[str, ...]] = ("z_front", "z_rear")

    def __post_init__(self) -> None:
        if not isinstance(self.params, MachineParams):
            raise InputError(f"params = {self.params!r}: expected a hhc.params.MachineParams")
        self.equilibrium  # noqa: B018  (fail early on an unreachable set point)

    @cached_property
    def equilibrium(self):
        """The static equilibrium of the set point on flat ground (:class:`~hhc.analysis.equilibrium.Equilibrium`)."""
        from hhc.analysis.equilibrium import equilibrium

        return equilibrium(self.height_m, self.params)

    @property
    def set_point_m(self) -> float:
        """Header height above ground at the initial equilibrium, m."""
        return float(self.equilibrium.h_m)

    @property
    def n_states(self) -> int:
        """Number of mechanical states (:data:`hhc.models.multibody.VELOCITY_STATES`)."""
        return len(mb.VELOCITY_STATES)

    def linearization(self) -> LinearPlant:
        """The SISO linearization at the set point (:func:`hhc.analysis.linearize.nonlinear_plant`)."""
        from hhc.analysis.linearize import nonlinear_plant

        return LinearPlant.from_control(
            nonlinear_plant(self.params, self.equilibrium.h_m), name=f"linearized {self.name}"
        )


def pack_nonlinear(
    plant: NonlinearPlant, valve_omega_rad_s: float | None = None, valve_damping: float = 0.7
) -> tuple[np.ndarray, np.ndarray, tuple[float, ...]]:
    """``(dims, pp, x0)`` of a nonlinear plant for :func:`hhc.sim.kernel.run_loop_nonlinear`.

    ``pp`` = [valve (0/1), omega (rad/s), zeta, a, b (m), open-triangle limits of l_c (m),
    *:func:`hhc.models.multibody.pack_params`]; ``x0`` = (q, q', *equilibrium state), the
    valve states at rest.
    """
    p = plant.params
    valve = valve_omega_rad_s is not None
    if valve_omega_rad_s is not None and not (
        np.isfinite(valve_omega_rad_s) and valve_omega_rad_s > 0
    ):
        raise InputError(
            f"valve_omega_rad_s = {valve_omega_rad_s!r}: expected a finite number > 0 rad/s"
        )
    if not (np.isfinite(valve_damping) and valve_damping > 0):
        raise InputError(f"valve_damping = {valve_damping!r}: expected a finite number > 0")
    head = [
        1.0 if valve else 0.0,
        0.0 if valve_omega_rad_s is None else float(valve_omega_rad_s),
        float(valve_damping),
        p.a_m,
        p.b_m,
        abs(p.l_ins_m - p.l_f_m),
        p.l_ins_m + p.l_f_m,
    ]
    pp = np.ascontiguousarray(np.concatenate([head, mb.pack_params(p)]), dtype=np.float64)
    dims = np.array([PLANT_NONLINEAR_RK4, 2 + plant.n_states, 2], dtype=np.int64)
    x0 = (0.0, 0.0) + tuple(float(v) for v in plant.equilibrium.x)
    return dims, pp, x0


def for_simulation(model: PlantModel) -> LinearPlant | NonlinearPlant:
    """The kernel's plant for a plant of the factory (:func:`hhc.models.plants.make_plant`).

    ``published`` is the well-scaled cascade of :func:`published`; ``linearized`` the
    7-state Eqs. (17)-(19) of :func:`linearized`; ``nonlinear`` the nonlinear model itself
    (not its linearization), started at the equilibrium of the model's height; any other
    kind (the test bed, an identified plant) is realized from its transfer function.
    """
    if model.kind == "published":
        return published(model.options.get("zero_damping"))
    if model.kind == "linearized":
        return linearized(model.machine)
    if model.kind == "nonlinear":
        return NonlinearPlant(model.machine, height_m=model.height_m)
    return LinearPlant.from_control(model.tf, name=model.label)


_PLANT_NAMES = (
    "'published', 'linearized', 'nonlinear', a LinearPlant, a NonlinearPlant or a linear system"
)


def as_plant(
    plant: LinearPlant | NonlinearPlant | control.LTI | str,
) -> LinearPlant | NonlinearPlant:
    """A plant kind of the factory (:func:`hhc.models.plants.make_plant`: ``"published"``,
    ``"linearized"``, ``"nonlinear"`` of the default machine at its set point, ...), a
    python-control system, or a plant, packed for the kernel."""
    if isinstance(plant, (LinearPlant, NonlinearPlant)):
        return plant
    if isinstance(plant, str):
        from hhc.models.plants import PLANT_KINDS, make_plant

        if plant not in PLANT_KINDS:
            raise InputError(f"plant = {plant!r}: expected {_PLANT_NAMES}")
        return for_simulation(make_plant(plant, warn=False))
    if isinstance(plant, control.LTI):
        return LinearPlant.from_control(plant)
    raise InputError(f"plant = {plant!r}: expected {_PLANT_NAMES}")
