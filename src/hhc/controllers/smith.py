"""The Smith predictor: feedback on a model of the delay-free plant (Section IV-C's delay).

With a model P0 of the plant and the delay T = N Ts, the controller feeds back the
measured height plus P0 (1 - z^-N) u: the prediction of what the command already sent
will still do. With a perfect model the loop behaves like the delay-free loop C P0,
delayed by T. From the height error e = h_ref - h_measured the controller is

    u = C / (1 + C P0 (1 - z^-N)) e,

a discrete python-control ``StateSpace`` (the order of C and P0 plus N delay states).
For this integrating plant the predictor works for output disturbances such as the
terrain; a constant load disturbance at the plant input would leave an offset.

Anti-windup (:func:`smith_anti_windup`): the internal model P0 (1 - z^-N) is driven by the
command the cylinder really got (after the current and velocity limits), so the
prediction stays true while a limit binds, and the PI's integrator is back-calculated
towards the applied command with a tracking time constant.
"""

from __future__ import annotations

import control
import numpy as np

from hhc.controllers.pid import PID

__all__ = ["smith_anti_windup", "smith_predictor", "tune_smith"]


def smith_predictor(
    plant_model: control.TransferFunction | control.StateSpace,
    controller: PID,
    delay_s: float,
    period_s: float = 0.01,
) -> control.StateSpace:
    """Discrete Smith predictor around ``controller`` with the delay-free ``plant_model``.

    The model is discretized with a zero-order hold at ``period_s``; the delay must be a
    whole number of periods.
    """
    n = round(delay_s / period_s)
    if n < 0 or abs(n * period_s - delay_s) > 1e-9:
        raise ValueError(
            f"delay_s = {delay_s!r}: expected a whole multiple >= 0 of period_s = {period_s!r}"
        )
    c_d = control.c2d(controller.tf(), period_s, method="tustin")
    p_d = control.c2d(control.ss(plant_model), period_s, method="zoh")
    z = control.tf([1.0, 0.0], [1.0], dt=period_s)
    pipe = 1 - control.tf([1.0], np.r_[1.0, np.zeros(n)], dt=period_s) if n else 0 * z
    sp = control.feedback(*_parts(c_d, p_d, pipe), sign=-1)
    return control.ss(
        sp.A, sp.B, sp.C, sp.D, dt=period_s, inputs="e", outputs="l_c_dot_cmd", name="smith"
    )


def _parts(
    c_d: control.TransferFunction, p_d: control.StateSpace, pipe: object
) -> tuple[control.StateSpace, control.StateSpace]:
    """The PI (first states of the loop, python-control's ``feedback`` order) and the
    internal model P0 (1 - z^-N) (the states after them)."""
    return control.ss(c_d), control.ss(p_d) * control.ss(pipe)


def smith_anti_windup(
    plant_model: control.TransferFunction | control.StateSpace,
    controller: PID,
    delay_s: float,
    period_s: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """Anti-windup gains of :func:`smith_predictor` (same arguments), on its states.

    Returns ``(model, integrator)``: the state corrections per m/s of (applied - own)
    command. ``model`` drives the internal model P0 (1 - z^-N) with the applied command
    (its input column; through a feedthrough of the model the PI's input changes too);
    ``integrator`` is the back-calculation of the PI's integrator for a tracking time of
    1 s (divide by the tracking time in s): the integrator's output moves by
    Ts / T_t (u_applied - u) per sample.
    """
    n = round(delay_s / period_s)
    c_d = control.c2d(controller.tf(), period_s, method="tustin")
    p_d = control.c2d(control.ss(plant_model), period_s, method="zoh")
    pipe = 1 - control.tf([1.0], np.r_[1.0, np.zeros(n)], dt=period_s) if n else 0
    pi, inner = _parts(c_d, p_d, pipe)
    b1, c1 = np.asarray(pi.B, dtype=float), np.asarray(pi.C, dtype=float)
    b2, d2 = np.asarray(inner.B, dtype=float), np.asarray(inner.D, dtype=float)
    n1 = pi.nstates
    model = np.concatenate([-(b1 @ d2)[:, 0], b2[:, 0]])
    integrator = np.zeros(n1 + inner.nstates)
    if n1:
        # the PI's state whose output weight is largest carries its integral
        j = int(np.argmax(np.abs(c1[0])))
        integrator[j] = period_s / c1[0, j]
    return model, integrator


def tune_smith(
    plant_model: control.TransferFunction,
    delay_s: float,
    ms_max: float = 2.0,
    kp_range: tuple[float, float] = (1e-3, 3.0),
    ki_range: tuple[float, float] = (1e-4, 3.0),
    grid: int = 40,
) -> PID:
    """PI gains for the Smith predictor: the widest -3 dB sensitivity band with Ms <= ``ms_max``.

    With a perfect model the Smith loop's sensitivity is S = 1 - T0 e^{-sT}, T0 the
    delay-free complementary sensitivity, and its closed-loop poles are those of the
    delay-free loop C P0; both are evaluated exactly on a frequency grid over a log grid
    of (kp, ki). Robustness to model error is checked by simulation, not here.
    """
    from hhc.analysis.tuning import grid_metrics

    omega = np.geomspace(2 * np.pi * 1e-4, 2 * np.pi * 50.0, 5000)
    p_jw = control.tf(plant_model)(1j * omega)
    delay = np.exp(-1j * omega * delay_s)
    best: tuple[float, PID] | None = None
    for kp in np.geomspace(*kp_range, grid):
        for ki in np.geomspace(*ki_range, grid):
            l0 = (kp + ki / (1j * omega)) * p_jw
            stable, *_ = grid_metrics(l0, omega)
            if not stable:
                continue
            s = 1.0 - l0 / (1.0 + l0) * delay
            mag = np.abs(s)
            if mag.max() > ms_max:
                continue
            above = np.flatnonzero(mag >= 1 / np.sqrt(2))
            bw = omega[above[0]] / (2 * np.pi) if above.size else np.inf
            if best is None or bw > best[0]:
                best = (bw, PID(float(kp), float(ki)))
    if best is None:
        raise RuntimeError(f"no PI gains give a Smith predictor with Ms <= {ms_max}")
    return best[1]
