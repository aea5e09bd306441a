"""The controllers hhc compares, designed for a plant and a delay (issue 5).

| name | feedback | preview |
|---|---|---|
| ``pi-eq30`` | PI of Eq. (30) | - |
| ``pi-tuned`` | PI tuned for the widest -3 dB sensitivity band, Ms <= 2, delay margin >= 0.1 s | - |
| ``smith`` | Smith predictor around a PI tuned for Ms <= 2 | - |
| ``lqg`` | sampled LQG on the delay-augmented plant (ref. [3]) | - |
| ``skyhook`` | PI on the height error plus damping on the header's absolute vertical velocity (an IMU), gains tuned like ``pi-tuned`` (ref. [4]) | - |
| ``lookahead-sensor`` | PI of Eq. (30) | forward terrain sensor, feedforward through an approximate plant inverse |
| ``lookahead-map`` | PI of Eq. (30) | terrain map through GNSS, same feedforward |
| ``mpc-preview`` | PI of Eq. (30) | forward terrain sensor, preview MPC within the cylinder's velocity and stroke limits (OSQP, :mod:`hhc.controllers.mpc`) |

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

import control
import numpy as np

from hhc.analysis.stability import stability
from hhc.analysis.tuning import grid_metrics, tune_pid
from hhc.controllers.forward_sensor import ForwardSensor
from hhc.controllers.lookahead import InverseKind, SelfMeasuredGround, TerrainMap, TerrainSensor
from hhc.controllers.lqg import lqg_delayed
from hhc.controllers.mpc import MpcSettings
from hhc.controllers.pid import PI_EQ30, PID
from hhc.controllers.smith import smith_predictor, tune_smith
from hhc.models.delayed import DelayedTF

__all__ = ["DESIGN_NAMES", "Design", "design_controller", "LoopFigures"]

DESIGN_NAMES = (
    "pi-eq30",
    "pi-tuned",
    "smith",
    "lqg",
    "skyhook",
    "lookahead-sensor",
    "lookahead-map",
    "mpc-preview",
)


@dataclass(frozen=True)
class LoopFigures:
    """Grid estimates of the feedback loop: stability, bandwidths (Hz), Ms, delay margin (s)."""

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
    inverse: InverseKind = "full"
    filter_s: float = 0.1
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

    @property
    def period_s(self) -> float | None:
        return None if self.statespace is None else float(self.statespace.dt)

    def loop_response(
        self, omega_rad_s: np.ndarray, plant: control.TransferFunction, delay_s: float
    ) -> np.ndarray:
        """L(j omega) = C(j omega) P(j omega) e^{-j omega T} broken at the plant input."""
        w = np.asarray(omega_rad_s, dtype=float)
        p = DelayedTF(control.tf(plant), delay_s).freqresp(w)
        if self.pid is not None:
            return DelayedTF(self.pid.tf()).freqresp(w) * p
        ts = self.period_s
        z = np.exp(1j * w * ts)
        zoh = np.where(w > 0, (1.0 - np.exp(-1j * w * ts)) / (1j * w * ts), 1.0)
        resp = np.asarray(self.statespace(z))  # shape (1, n_inputs, n_freq) or (n_freq,)
        resp = resp.reshape(-1, w.size) if resp.ndim > 1 else resp[None, :]
        c_e = resp[0]
        c_w = resp[1] if resp.shape[0] > 1 else 0.0
        # u = C_e e + C_w w with e = -h and w = s h (absolute tip velocity): L = (C_e - C_w s) P
        return (c_e - c_w * 1j * w) * zoh * p

    def figures(self, plant: control.TransferFunction, delay_s: float) -> LoopFigures:
        """Stability from the discrete closed loop (sampled designs) or the Nyquist count
        on the grid (PID), and the grid's bandwidths, Ms and delay margin."""
        omega = np.geomspace(2 * np.pi * 1e-4, 2 * np.pi * 45.0, 8000)
        loop = self.loop_response(omega, plant, delay_s)
        stable, bw, ms, dm = grid_metrics(loop, omega)
        _, bw3, _, _ = grid_metrics(loop, omega, level=1 / np.sqrt(2))
        if self.statespace is not None:
            stable = _sampled_loop_stable(self, plant, delay_s)
        else:
            # the grid count gives up (unstable) where it cannot resolve the phase; the
            # argument principle on the exact delay (as in ``hhc limits``) does not
            stable = stability(
                DelayedTF(control.tf([1.0], [1.0]), delay_s) * self.pid.tf() * control.tf(plant)
            ).stable
        return LoopFigures(stable, bw, bw3, ms, dm)


def _sampled_loop_stable(design: Design, plant: control.TransferFunction, delay_s: float) -> bool:
    """Closed-loop poles of the discretized plant, delay line and controller inside |z| < 1
    (a marginal hidden mode at z = 1, e.g. the Smith predictor's model integrator, is allowed)."""
    ts = design.period_s
    n = round(delay_s / ts)
    pd = control.c2d(control.ss(plant), ts)
    plant_d = (
        control.ss(pd * control.tf([1.0], np.r_[1.0, np.zeros(n)], dt=ts)) if n else control.ss(pd)
    )
    ss = design.statespace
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


def design_controller(
    name: str,
    plant: control.TransferFunction,
    delay_s: float,
    period_s: float = 0.01,
    preview: TerrainSensor | TerrainMap | ForwardSensor | None = None,
    ms_max: float = 2.0,
    mpc: MpcSettings | None = None,
) -> Design:
    """Design ``name`` (one of :data:`DESIGN_NAMES`) for ``plant`` (cylinder velocity ->
    height) with the transport delay ``delay_s``; sampled designs run at ``period_s``."""
    if name not in DESIGN_NAMES:
        raise ValueError(f"controller = {name!r}: expected one of {', '.join(DESIGN_NAMES)}")
    act = DelayedTF(control.tf([1.0], [1.0]), delay_s)
    if name == "pi-eq30":
        return Design(name, "PI of Eq. (30)", pid=PI_EQ30)
    if name == "pi-tuned":
        tuned = tune_pid(plant, act, "PI", ms_max=ms_max)
        return Design(
            name,
            f"PI tuned: kp {tuned.controller.kp:.4g}, ki {tuned.controller.ki:.3g}",
            pid=tuned.controller,
        )
    if name == "smith":
        pi = tune_smith(plant, delay_s, ms_max=ms_max)
        sp = smith_predictor(plant, pi, delay_s, period_s)
        return Design(
            name, f"Smith predictor around PI kp {pi.kp:.4g}, ki {pi.ki:.3g}", statespace=sp
        )
    if name == "lqg":
        d = lqg_delayed(plant, delay_s, period_s)
        return Design(name, "sampled LQG, delay-augmented Kalman filter", statespace=d.controller)
    if name == "skyhook":
        tuned = tune_pid(plant, act, "PID", ms_max=ms_max).controller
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
            name,
            f"skyhook: kp {tuned.kp:.4g}, ki {tuned.ki:.3g}, sky damping {tuned.kd:.3g} s",
            statespace=ss,
        )
    source = (
        preview
        if preview is not None
        else (TerrainMap() if name == "lookahead-map" else TerrainSensor())
    )
    if name in ("lookahead-sensor", "mpc-preview") and isinstance(source, TerrainMap):
        raise ValueError(f"{name} needs a forward sensor preview, not a map")
    if name == "lookahead-map" and not isinstance(source, TerrainMap):
        raise ValueError("lookahead-map needs a TerrainMap preview")
    if isinstance(source, TerrainMap):
        what = f"map {source.resolution_m:g} m grid"
    elif isinstance(source, ForwardSensor):
        what = f"{source.kind} {source.lead_m:g} m ahead"
    else:
        what = f"sensor {source.lead_m:g} m ahead"
    if name == "mpc-preview":
        settings = mpc or MpcSettings()
        kind = "preview MPC (OSQP)" if settings.constrained else "LQ preview (unconstrained)"
        return Design(
            name,
            f"PI of Eq. (30) + {kind} from a {what}, {settings.preview_s:g} s beyond the delay",
            pid=PI_EQ30,
            preview=source,
            mpc=settings,
        )
    return Design(name, f"PI of Eq. (30) + feedforward from a {what}", pid=PI_EQ30, preview=source)
