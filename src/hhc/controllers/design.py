"""The controllers hhc compares, designed for a plant and a delay.

The names, their factories (the ``*_design`` functions here) and their defaults are in
:mod:`hhc.controllers.registry`; :func:`design_controller` makes a design by name.

Through a scenario (:func:`hhc.scenarios.time_run.feedforward_series`) the look-ahead leads by
the delay a commissioning test measured on the machine (:mod:`hhc.controllers.commissioning`)
and predicts the body's motion from the ground the header's own height sensor measured on
the way (:class:`~hhc.controllers.lookahead.SelfMeasuredGround`); both can be switched off
in ``[controller.preview]``.

Every feedback part is a :class:`~hhc.controllers.pid.PID` or a discrete python-control
``StateSpace`` whose inputs are the height error e = h_ref - h_measured (m) and, for
skyhook, the absolute tip velocity w (m/s); the output is the cylinder velocity command.
:meth:`Design.loop_response` gives the loop gain at the plant input on a frequency grid
(continuous plant with the exact delay; a sampled controller is evaluated at
z = e^{j omega Ts} with its zero-order hold), from which bandwidth, Ms and margins follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from hhc.analysis.frequency import bandwidth_hz, peak_sensitivity
from hhc.analysis.margins import margins
from hhc.analysis.stability import stability
from hhc.analysis.tuning import tune_pid
from hhc.controllers.forward_sensor import ForwardSensor
from hhc.controllers.lookahead import InverseKind, SelfMeasuredGround, TerrainMap, TerrainSensor
from hhc.controllers.lqg import lqg_delayed
from hhc.controllers.mpc import MpcSettings
from hhc.controllers.pid import PI_EQ30, PID
from hhc.controllers.registry import FEEDFORWARD_DEFAULTS, design_entry, design_names
from hhc.controllers.smith import smith_anti_windup, smith_predictor, tune_smith
from hhc.models.delayed import DelayedTF

__all__ = ["DESIGN_NAMES", "Design", "design_controller", "LoopFigures"]

#: The design names of :data:`hhc.controllers.registry.DESIGNS`.
DESIGN_NAMES = design_names()


@dataclass(frozen=True)
class LoopFigures:
    """The feedback loop's stability, bandwidths (Hz), Ms and delay margin (s), delay exact."""

    stable: bool
    bandwidth_hz: float
    bandwidth_3db_hz: float
    ms: float
    delay_margin_s: float


@dataclass(frozen=True, eq=False)
class Design:
    """A designed controller: feedback (PID or discrete state space) and optional preview."""

    name: str
    description: str
    pid: PID | None = None
    statespace: control.StateSpace | None = None
    preview: TerrainSensor | TerrainMap | ForwardSensor | None = None
    #: The preview MPC's settings (``mpc-preview``), else None: the look-ahead feedforward.
    mpc: MpcSettings | None = None
    #: The look-ahead feedforward's plant inverse and filter time constant, s (defaults:
    #: :data:`~hhc.controllers.registry.FEEDFORWARD_DEFAULTS`).
    inverse: InverseKind = FEEDFORWARD_DEFAULTS["inverse"]
    filter_s: float = FEEDFORWARD_DEFAULTS["filter_s"]
    #: The feedforward's delay uncertainty, s: the preview target is hedged over the delay
    #: +- this (:func:`~hhc.controllers.lookahead.hedged_target`); 0.1 s is the half-range
    #: of the delays the design must stand (0.2-0.4 s, :mod:`hhc.studies.robustness`).
    timing_hedge_s: float = 0.1
    #: Identify the machine's effective delay by a commissioning test
    #: (:func:`~hhc.controllers.commissioning.identify_delay`) and lead the feedforward by
    #: it instead of the design delay; the target is then hedged by ``identified_hedge_s``
    #: (the identification's error) instead of ``timing_hedge_s``.
    identify_delay: bool = False
    identified_hedge_s: float = 0.02
    #: Ground under the tires for the body-motion prediction: self-measured (height sensor
    #: and header accelerometer, :class:`~hhc.controllers.lookahead.SelfMeasuredGround`),
    #: or None: the preview source's reading of it.
    tire_ground: SelfMeasuredGround | None = None
    #: Filter time constant of the inverse for the body-motion part of the feedforward, s
    #: (None: ``filter_s``). The prediction is smooth (the body filters the ground) and,
    #: from the self-measured ground, quiet, so it can be filtered less than the preview.
    body_filter_s: float | None = None
    #: Anti-windup of a sampled design, on its states (empty: none). ``aw_model``: the
    #: input column through which the applied (limited) command drives the design's own
    #: model (the LQG's observer and delay pipe, the Smith predictor's P0 (1 - z^-N));
    #: ``aw_integrator``: the back-calculation of its integrator, with the integral time
    #: kp / ki of its PI as the tracking time. :meth:`anti_windup_gain` sums them.
    aw_model: tuple[float, ...] = ()
    aw_integrator: tuple[float, ...] = ()

    def anti_windup_gain(self) -> tuple[float, ...]:
        """The gain L of the engine's ``lti_anti_windup`` (x+ = A x + B y + L (u_applied -
        u)): ``aw_model + aw_integrator``; empty without anti-windup."""
        if self.statespace is None or not (self.aw_model or self.aw_integrator):
            return ()
        n = self.statespace.nstates
        model = np.array(self.aw_model or (0.0,) * n, dtype=float)
        integ = np.array(self.aw_integrator or (0.0,) * n, dtype=float)
        return tuple(float(v) for v in model + integ)

    @property
    def period_s(self) -> float | None:
        return None if self.statespace is None else float(self.statespace.dt)

    def sampled(self) -> tuple[control.StateSpace, float]:
        """The discrete state-space controller and its period, s (a design without a PID)."""
        if self.statespace is None:
            raise ValueError(f"design {self.name!r}: a PID, not a sampled state-space controller")
        return self.statespace, float(self.statespace.dt)

    def loop_response(
        self, omega_rad_s: np.ndarray, plant: control.TransferFunction, delay_s: float
    ) -> np.ndarray:
        """L(j omega) = C(j omega) P(j omega) e^{-j omega T} broken at the plant input."""
        return self.loop_on_path(omega_rad_s, DelayedTF(control.tf(plant), delay_s))

    def loop_on_path(self, omega_rad_s: np.ndarray, path: DelayedTF) -> np.ndarray:
        """L(j omega) = C(j omega) G(j omega) with G the actuator path and plant (delay exact)."""
        w = np.asarray(omega_rad_s, dtype=float)
        p = path.freqresp(w)
        if self.pid is not None:
            return DelayedTF(self.pid.tf()).freqresp(w) * p
        ss, ts = self.sampled()
        z = np.exp(1j * w * ts)
        zoh = np.where(w > 0, (1.0 - np.exp(-1j * w * ts)) / (1j * w * ts), 1.0)
        resp = np.asarray(ss(z))  # shape (1, n_inputs, n_freq) or (n_freq,)
        resp = resp.reshape(-1, w.size) if resp.ndim > 1 else resp[None, :]
        c_e = resp[0]
        c_w = resp[1] if resp.shape[0] > 1 else 0.0
        # u = C_e e + C_w w with e = -h and w = s h (absolute tip velocity): L = (C_e - C_w s) P
        return (c_e - c_w * 1j * w) * zoh * p

    def figures(
        self,
        plant: control.TransferFunction,
        delay_s: float,
        actuator: DelayedTF | None = None,
    ) -> LoopFigures:
        """Stability, bandwidths, Ms and delay margin of the feedback loop, the delay exact.

        Every number comes from the exact-delay analysis of ``hhc limits``
        (:mod:`hhc.analysis.frequency`, :mod:`hhc.analysis.margins`); a sampled design's
        loop is evaluated at z = e^{j omega Ts} with its zero-order hold. Stability: the
        argument principle on the exact delay (PID) or the poles of the discretized closed
        loop (sampled designs). ``actuator`` is the path from velocity command to cylinder
        velocity (default: the pure delay ``delay_s``; with a valve, Eq. 22 in it).

        Examples
        --------
        >>> import hhc
        >>> d = design_controller("pi-eq30", hhc.published_plant(), 0.3)
        >>> round(d.figures(hhc.published_plant(), 0.3).bandwidth_hz, 4)  # as in hhc limits
        0.1759
        """
        path = actuator if actuator is not None else DelayedTF(control.tf([1.0], [1.0]), delay_s)
        if self.pid is not None:
            loop: Any = path * self.pid.tf() * control.tf(plant)
            stable = stability(loop).stable
        else:
            loop = _SampledLoop(self, path * control.tf(plant))
            stable = _sampled_loop_stable(
                self, control.tf(path.rational) * control.tf(plant), path.delay_s
            )
        dm = margins(loop).delay_margin_s if stable else float("nan")
        return LoopFigures(
            bool(stable),
            bandwidth_hz(loop, "S=0dB"),
            bandwidth_hz(loop, "S=-3dB"),
            peak_sensitivity(loop)[0],
            dm,
        )


class _SampledLoop:
    """The loop of a sampled design in the shape the exact-delay analysis takes (the
    ``freqresp``, ``poles``, ``zeros`` and ``delay_s`` of a :class:`DelayedTF`)."""

    def __init__(self, design: Design, path: DelayedTF) -> None:
        self.design, self.path, self.delay_s = design, path, path.delay_s

    def freqresp(self, omega_rad_s: np.ndarray) -> np.ndarray:
        w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        return self.design.loop_on_path(w, self.path)

    def poles(self) -> np.ndarray:
        return np.asarray(self.path.rational.poles())

    def zeros(self) -> np.ndarray:
        return np.asarray(self.path.rational.zeros())


def _sampled_loop_stable(design: Design, plant: control.TransferFunction, delay_s: float) -> bool:
    """Closed-loop poles of the discretized plant, delay line and controller inside |z| < 1
    (a marginal hidden mode at z = 1, e.g. the Smith predictor's model integrator, is allowed)."""
    ss, ts = design.sampled()
    n = round(delay_s / ts)
    pd = control.c2d(control.ss(plant), ts)
    plant_d = (
        control.ss(pd * control.tf([1.0], np.r_[1.0, np.zeros(n)], dt=ts)) if n else control.ss(pd)
    )
    # negative feedback closes u = -loop(u): the first controller input is e = -h, the second
    # (skyhook) w = +(h[k] - h[k-1]) / Ts, so the second channel carries -diff
    if ss.ninputs == 1:
        loop = ss * plant_d
    else:
        # state: the previous h; outputs [h, -(h - h_prev) / Ts]
        channels = control.ss([[0.0]], [[1.0]], [[0.0], [1.0 / ts]], [[1.0], [-1.0 / ts]], dt=ts)
        loop = control.ss(ss) * channels * plant_d
    poles = control.feedback(loop, 1).poles()
    mags = np.abs(poles)
    return bool(np.all((mags < 1.0) | (np.abs(poles - 1.0) < 1e-6)))


def pi_eq30_design(plant: control.TransferFunction, delay_s: float, **_: Any) -> Design:
    """The PI of Eq. (30), whatever the plant."""
    return Design("pi-eq30", "PI of Eq. (30)", pid=PI_EQ30)


def pi_tuned_design(
    plant: control.TransferFunction,
    delay_s: float,
    *,
    ms_max: float,
    delay_margin_min_s: float,
    rejection_frequency_hz: float,
    rejection_max_db: float,
    **_: Any,
) -> Design:
    """PI with the widest -3 dB band under the registry's constraints (exact delay)."""
    tuned = tune_pid(
        plant,
        _delay(delay_s),
        "PI",
        ms_max=ms_max,
        delay_margin_min_s=delay_margin_min_s,
        rejection_frequency_hz=rejection_frequency_hz,
        rejection_max_db=rejection_max_db,
    )
    return Design(
        "pi-tuned",
        f"PI tuned: kp {tuned.controller.kp:.4g}, ki {tuned.controller.ki:.3g}",
        pid=tuned.controller,
    )


def smith_design(
    plant: control.TransferFunction, delay_s: float, *, ms_max: float, period_s: float, **_: Any
) -> Design:
    """Smith predictor around a PI tuned for Ms <= ``ms_max`` on the exact Smith sensitivity."""
    pi = tune_smith(plant, delay_s, ms_max=ms_max)
    sp = smith_predictor(plant, pi, delay_s, period_s)
    model, integrator = smith_anti_windup(plant, pi, delay_s, period_s)
    integrator = integrator / (pi.kp / pi.ki)  # tracking time T_t = T_i = kp / ki
    return Design(
        "smith",
        f"Smith predictor around PI kp {pi.kp:.4g}, ki {pi.ki:.3g}",
        statespace=sp,
        aw_model=tuple(float(v) for v in model),
        aw_integrator=tuple(float(v) for v in integrator),
    )


def lqg_design(
    plant: control.TransferFunction, delay_s: float, *, period_s: float, **_: Any
) -> Design:
    """Sampled LQG on the delay-augmented plant."""
    d = lqg_delayed(plant, delay_s, period_s)
    assert d.B is not None
    return Design(
        "lqg",
        "sampled LQG, delay-augmented Kalman filter",
        statespace=d.controller,
        aw_model=tuple(float(v) for v in d.B),
    )


def skyhook_design(
    plant: control.TransferFunction, delay_s: float, *, ms_max: float, period_s: float, **_: Any
) -> Design:
    """PI on the height error plus sky damping on the absolute tip velocity, tuned as a PID."""
    tuned = tune_pid(plant, _delay(delay_s), "PID", ms_max=ms_max).controller
    # forward-Euler integrator x+ = x + Ts e; u = ki x + kp e - kd w
    ss = control.ss(
        [[1.0]],
        [[period_s, 0.0]],
        [[tuned.ki]],
        [[tuned.kp, -tuned.kd]],
        dt=period_s,
        inputs=["e", "w_abs"],
        outputs="l_c_dot_cmd",
        name="skyhook",
    )
    return Design(
        "skyhook",
        f"skyhook: kp {tuned.kp:.4g}, ki {tuned.ki:.3g}, sky damping {tuned.kd:.3g} s",
        statespace=ss,
        # back-calculation, tracking time T_t = T_i = kp / ki: ki dx = Ts / T_t (u_a - u)
        aw_integrator=(period_s / tuned.kp,),
    )


def lookahead_design(
    plant: control.TransferFunction,
    delay_s: float,
    *,
    name: str,
    preview: TerrainSensor | TerrainMap | ForwardSensor | None = None,
    inverse: InverseKind,
    filter_s: float,
    **_: Any,
) -> Design:
    """PI of Eq. (30) plus feedforward from the preview source (default: its defaults)
    through the plant ``inverse`` with the filter ``filter_s`` (the registry's defaults)."""
    source = _preview_source(name, preview)
    return Design(
        name,
        f"PI of Eq. (30) + feedforward from a {_what(source)}",
        pid=PI_EQ30,
        preview=source,
        inverse=inverse,
        filter_s=filter_s,
    )


def mpc_design(
    plant: control.TransferFunction,
    delay_s: float,
    *,
    name: str,
    preview: TerrainSensor | ForwardSensor | None = None,
    **settings: Any,
) -> Design:
    """PI of Eq. (30) plus the preview MPC of :mod:`hhc.controllers.mpc` (settings: the
    registry's, see :class:`~hhc.controllers.mpc.MpcSettings`)."""
    source = _preview_source(name, preview)
    mpc = MpcSettings(**{k: settings[k] for k in MpcSettings.__dataclass_fields__})
    kind = "preview MPC (OSQP)" if mpc.constrained else "LQ preview (unconstrained)"
    return Design(
        name,
        f"PI of Eq. (30) + {kind} from a {_what(source)}, {mpc.preview_s:g} s beyond the delay",
        pid=PI_EQ30,
        preview=source,
        mpc=mpc,
    )


def _preview_source(
    name: str, preview: TerrainSensor | TerrainMap | ForwardSensor | None
) -> TerrainSensor | TerrainMap | ForwardSensor:
    kind = design_entry(name).preview
    source = (
        preview if preview is not None else (TerrainSensor() if kind == "sensor" else TerrainMap())
    )
    if kind == "sensor" and not isinstance(source, (TerrainSensor, ForwardSensor)):
        raise ValueError(f"{name} needs a forward sensor preview (TerrainSensor or ForwardSensor)")
    if kind == "map" and not isinstance(source, TerrainMap):
        raise ValueError(f"{name} needs a TerrainMap preview")
    return source


def _what(source: TerrainSensor | TerrainMap | ForwardSensor) -> str:
    if isinstance(source, TerrainMap):
        return f"map {source.resolution_m:g} m grid"
    if isinstance(source, ForwardSensor):
        return f"{source.kind} {source.lead_m:g} m ahead"
    return f"sensor {source.lead_m:g} m ahead"


def _delay(delay_s: float) -> DelayedTF:
    return DelayedTF(control.tf([1.0], [1.0]), delay_s)


def design_controller(
    name: str,
    plant: control.TransferFunction,
    delay_s: float,
    period_s: float | None = None,
    preview: TerrainSensor | TerrainMap | ForwardSensor | None = None,
    ms_max: float | None = None,
    **settings: Any,
) -> Design:
    """Design ``name`` (see :mod:`hhc.controllers.registry`) for ``plant`` with a delay.

    Parameters
    ----------
    name : str
        A design of :data:`hhc.controllers.registry.DESIGNS`.
    plant : control.TransferFunction
        Cylinder velocity (m/s) -> header height (m).
    delay_s : float
        Transport delay, s.
    period_s, ms_max, **settings
        Override the design's registry defaults (``period_s`` of the sampled designs,
        ``ms_max`` of the tuned ones, ...); None keeps the default.
    preview : TerrainSensor, TerrainMap or ForwardSensor, optional
        The preview source of a ``lookahead-*`` or ``mpc-preview`` design.

    Examples
    --------
    >>> import hhc
    >>> d = design_controller("pi-eq30", hhc.published_plant(), 0.3)
    >>> d.pid.kp, d.pid.ki
    (0.1482, 0.018)
    """
    entry = design_entry(name)
    given = {"period_s": period_s, "ms_max": ms_max, **settings}
    unknown = sorted(k for k, v in given.items() if v is not None and k not in entry.defaults)
    if unknown:
        raise ValueError(
            f"controller {name!r}: setting {unknown[0]!r} not known; expected one of "
            f"{sorted(entry.defaults) or 'none'}"
        )
    values = {**entry.defaults, **{k: v for k, v in given.items() if v is not None}}
    return entry.resolve()(plant, delay_s, name=name, preview=preview, **values)
