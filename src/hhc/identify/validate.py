"""Validation on a known machine: both tests' logs from hhc's own nonlinear simulator.

:func:`simulate_pulse_log` and :func:`simulate_closed_loop_log` run the test programs of
:mod:`hhc.identify.signals` on the nonlinear model (Eqs. 1-16, :class:`~hhc.sim.NonlinearPlant`)
with the valve of Eq. (22), a dead band and the exact transport delay, and record them as a
logger on the machine would (:class:`Logger`): a slow height sensor that holds each
reading, sensor noise, an offset, quantised readings, jitter in the time stamps, and
optionally a gap. :func:`truth` gives what identification should find: the machine's own
linearization at the test's height (exact delay), and :func:`compare_with_truth` the
errors, the quantities identification is judged by.

The identification sees the logs only, never the machine.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import pandas as pd

from hhc.errors import InputError, check_number
from hhc.identify.signals import MultisineDesign, PulseDesign, multisine_program, pulse_program
from hhc.params.machine import MachineParams

__all__ = [
    "KnownMachine",
    "Logger",
    "simulate_pulse_log",
    "simulate_closed_loop_log",
    "truth",
    "compare_with_truth",
    "truth_cramer_rao",
    "loop_figures",
]

_DT_S = 0.001


@dataclass(frozen=True)
class KnownMachine:
    """A simulated machine: its parameters (mechanics, k_hydr, delay, valve) and a dead band.

    ``dead_band`` is the valve dead band in the command unit (the simulator's valve current
    in A); the valve's own parameters are the machine's ``k_hydr_m_s_A``, ``delay_s``,
    ``valve_bandwidth_hz`` and ``valve_damping``. The delay must be a whole number of ms
    (the simulator's step), not of the log period.
    """

    params: MachineParams
    dead_band: float = 0.0

    def __post_init__(self) -> None:
        check_number("dead_band", self.dead_band, low=0.0)
        steps = self.params.delay_s / _DT_S
        if abs(steps - round(steps)) > 1e-6:
            raise InputError(
                f"delay_s = {self.params.delay_s}: expected a whole number of ms for the simulator"
            )


@dataclass(frozen=True)
class Logger:
    """How the machine's logger records: rates, sensor, offsets, quantisation, jitter, a gap.

    Attributes
    ----------
    log_period_s : float
        Logger sample period, s (100 Hz by default).
    height_period_s : float
        Height sensor update period, s (20 Hz: each reading held for several log samples).
    height_noise_m : float
        Standard deviation of the height sensor's white noise, m.
    height_offset_m : float
        Offset added to every height reading, m.
    height_quantum_m, position_quantum_m : float
        Resolution of the height and cylinder position readings, m (0: none).
    jitter_s : float
        Standard deviation of the time stamps' jitter, s (values are sampled on time).
    gap : tuple of float or None
        (start_s, length_s) of a span where the logger recorded nothing.
    seed : int
        Seed of the noise and the jitter.
    """

    log_period_s: float = 0.01
    height_period_s: float = 0.05
    height_noise_m: float = 0.004
    height_offset_m: float = 0.02
    height_quantum_m: float = 0.001
    position_quantum_m: float = 0.0001
    jitter_s: float = 0.0005
    gap: tuple[float, float] | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        check_number("log_period_s", self.log_period_s, low=0.0, strict=True)
        check_number("height_period_s", self.height_period_s, low=0.0, strict=True)
        for name in ("height_noise_m", "height_quantum_m", "position_quantum_m", "jitter_s"):
            check_number(name, getattr(self, name), low=0.0)
        check_number("height_offset_m", self.height_offset_m)
        if self.jitter_s >= 0.2 * self.log_period_s:
            raise InputError(
                f"jitter_s = {self.jitter_s}: expected below 0.2 log_period_s (time must stay monotonic)"
            )

    def _quantise(self, x: np.ndarray, q: float) -> np.ndarray:
        return np.round(x / q) * q if q > 0 else x

    def record(
        self, t: np.ndarray, columns: dict[str, np.ndarray], rng: np.random.Generator
    ) -> pd.DataFrame:
        """Sample the simulator's 1 ms series at the log period; add jitter and the gap."""
        every = int(round(self.log_period_s / _DT_S))
        idx = np.arange(0, t.size, every)
        out = {"time_s": t[idx] + self.jitter_s * rng.standard_normal(idx.size)}
        out["time_s"][0] = t[0]
        for key, value in columns.items():
            out[key] = value[idx]
        out["height_m"] = self._quantise(
            out["height_m"] + self.height_offset_m, self.height_quantum_m
        )
        out["cylinder_pos_m"] = self._quantise(out["cylinder_pos_m"], self.position_quantum_m)
        df = pd.DataFrame(out)
        if self.gap is not None:
            lo, length = self.gap
            df = df[(df["time_s"] < lo) | (df["time_s"] >= lo + length)].reset_index(drop=True)
        return df


def _zoh(program_t: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    i = np.clip(np.searchsorted(program_t, t + 1e-9, side="right") - 1, 0, program_t.size - 1)
    return values[i]


def _run(
    machine: KnownMachine,
    height_m: float,
    duration_s: float,
    kp_m_s_per_m: float,
    reference_m: np.ndarray | None,
    feedforward_m_s: np.ndarray,
    logger: Logger,
    seed: int,
) -> dict[str, np.ndarray]:
    from hhc.sim import (
        ActuatorConfig,
        ControllerConfig,
        NonlinearPlant,
        SensorConfig,
        StepConfig,
        prepare,
    )

    p = machine.params
    plant = NonlinearPlant(p, height_m=height_m)
    actuator = ActuatorConfig.from_machine(p, valve=True, dead_band_a=machine.dead_band)
    sensor = SensorConfig(period_s=logger.height_period_s, noise_std_m=logger.height_noise_m)
    controller = ControllerConfig.p(kp_m_s_per_m, period_s=logger.log_period_s)
    step = StepConfig(duration_s=duration_s, dt_s=_DT_S, divergence_bound_m=2.0)
    loop = prepare(plant, controller, actuator, sensor, step)
    res = loop.run(reference_m, seed=seed, band_m=1.0, feedforward_m_s=feedforward_m_s)
    if res.diverged:
        raise InputError(f"the simulated test diverged at {res.diverged_at_s:.2f} s")
    v = res.l_c_dot_m_s
    pos = plant.equilibrium.l_c_m + np.concatenate(
        [[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * _DT_S)]
    )
    return {
        "t": res.t_s,
        "valve_cmd": res.current_a,
        "cylinder_pos_m": pos,
        "height_m": res.h_measured_m,
        "height_ref_m": res.h_ref_m,
    }


def simulate_pulse_log(
    machine: KnownMachine,
    design: PulseDesign | None = None,
    logger: Logger | None = None,
    height_m: float | None = None,
) -> pd.DataFrame:
    """The pulse test on the standing machine (feedback off), as logged.

    Columns: time_s, valve_cmd (A), cylinder_pos_m, height_m.
    """
    design = design or PulseDesign()
    logger = logger or Logger()
    prog = pulse_program(design)
    t = np.arange(int(round(design.duration_s / _DT_S)) + 1) * _DT_S
    u = _zoh(prog["time_s"].to_numpy(), prog["valve_cmd"].to_numpy(), t)
    k = machine.params.k_hydr_m_s_A
    rng = np.random.default_rng(logger.seed)
    s = _run(
        machine,
        height_m if height_m is not None else machine.params.h_set_m,
        t[-1],
        0.0,
        None,
        k * u,
        logger,
        logger.seed,
    )
    cols = {key: s[key] for key in ("valve_cmd", "cylinder_pos_m", "height_m")}
    return logger.record(s["t"], cols, rng)


def simulate_closed_loop_log(
    machine: KnownMachine,
    design: MultisineDesign | None = None,
    logger: Logger | None = None,
) -> pd.DataFrame:
    """The closed-loop multisine test: a P controller of ``design.kp`` command units per m
    holds the header at the program's reference; the valve part adds to its command.

    Columns: time_s, valve_cmd (A, the total), cylinder_pos_m, height_m, height_ref_m.
    """
    design = design or MultisineDesign()
    logger = logger or Logger()
    prog = multisine_program(design)
    t = np.arange(int(round(design.duration_s / _DT_S))) * _DT_S
    pt = prog["time_s"].to_numpy()
    ref = _zoh(pt, prog["height_ref_m"].to_numpy(), t)
    u = _zoh(pt, prog["valve_cmd"].to_numpy(), t)
    k = machine.params.k_hydr_m_s_A
    rng = np.random.default_rng(logger.seed + 1)
    s = _run(
        machine, design.height_set_m, t[-1], design.kp * k, ref, k * u, logger, logger.seed + 1
    )
    cols = {key: s[key] for key in ("valve_cmd", "cylinder_pos_m", "height_m", "height_ref_m")}
    return logger.record(s["t"], cols, rng)


def truth(machine: KnownMachine, height_m: float) -> dict[str, Any]:
    """What identification should find: the linearization at ``height_m`` and the valve."""
    from hhc.analysis.linearize import nonlinear_plant
    from hhc.analysis.modes import transmission_modes

    p = machine.params
    tf = control.minreal(control.tf(nonlinear_plant(p, height_m)), tol=1e-6, verbose=False)
    poles, zeros = transmission_modes(tf)
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(tf.den[0][0], dtype=float), "f")
    w = 2 * math.pi * p.valve_bandwidth_hz
    return {
        "plant": tf,
        "poles": [{"wn_hz": m.wn_hz, "zeta": m.zeta} for m in poles],
        "zeros": [{"wn_hz": m.wn_hz, "zeta": m.zeta} for m in zeros],
        "hf_gain": float(num[0] / den[0]),
        "delay_s": p.delay_s,
        "effective_delay_s": p.delay_s + 2 * p.valve_damping / w,
        "k_hydr": p.k_hydr_m_s_A,
        "deadband": machine.dead_band,
        "params": p,
    }


def loop_figures(plant: control.TransferFunction, params: MachineParams) -> dict[str, float]:
    """Bandwidth (|S| = 0 dB, Hz) and Ms of the PI of Eq. (30) on ``plant`` with the
    machine's valve (Eq. 22) and exact delay."""
    from hhc.analysis.frequency import bandwidth_hz, peak_sensitivity
    from hhc.controllers.pid import PI_EQ30
    from hhc.models.hydraulics import velocity_command_path

    loop = velocity_command_path(params, "valve") * PI_EQ30.tf() * control.tf(plant)
    return {
        "bandwidth_hz": float(bandwidth_hz(loop, "S=0dB")),
        "ms": float(peak_sensitivity(loop)[0]),
    }


def truth_cramer_rao(result: Any, tr: dict[str, Any]) -> dict[str, list[dict[str, float]]]:
    """The Cramer-Rao bound of the closed-loop test at the truth: for each true pole and
    zero pair (ascending in frequency), the 1-sigma bound on the relative frequency error
    (``wn_rel_sd``) and on the damping (``zeta_sd``), for the noise level the test measured
    (:func:`hhc.identify.plant.cramer_rao`; the fit's latency is kept, it is no plant
    parameter). A fit error within about 2 of these is the test's information limit; a
    larger one is a bias."""
    from hhc.identify.plant import cramer_rao

    po = sorted(tr["poles"], key=lambda m: m["wn_hz"])
    ze = sorted(tr["zeros"], key=lambda m: m["wn_hz"])
    if len(po) != 2 or len(ze) != 2:
        return {"poles": [], "zeros": []}
    theta = np.array(
        [tr["hf_gain"]]
        + [x for m in po for x in (m["wn_hz"], m["zeta"])]
        + [x for m in ze for x in (m["wn_hz"], m["zeta"])]
        + [result.plant.value("latency_s")]
    )
    sd = np.sqrt(np.maximum(np.diag(cramer_rao(result.plant.frf, theta)), 0.0))
    return {
        kind: [
            {"wn_rel_sd": float(sd[i] / theta[i]), "zeta_sd": float(sd[i + 1])}
            for i in (base, base + 2)
        ]
        for kind, base in (("poles", 1), ("zeros", 5))
    }


def compare_with_truth(result: Any, machine: KnownMachine, height_m: float) -> dict[str, Any]:
    """Errors of an :class:`~hhc.identify.Identification` against :func:`truth`: relative
    frequency errors and absolute damping errors of poles and zeros (each true mode,
    ascending, with the found one of the likeliest assignment under the bounds), their Cramer-Rao bounds
    (:func:`truth_cramer_rao`, key ``crb``),
    the effective delay (delay + 2 zeta / omega), k_hydr, dead band and the PI Eq. (30)
    bandwidth and Ms."""
    tr = truth(machine, height_m)

    d = result.to_dict()
    crb = truth_cramer_rao(result, tr)

    def pair(
        found: list[dict[str, float]], true: list[dict[str, float]], sd: list[dict[str, float]]
    ) -> list[dict[str, float]]:
        # each true mode (ascending) with the found mode of the assignment that is most
        # likely under the Cramer-Rao bounds: a poorly determined, nearly cancelling pair may
        # be found on the other side of a resolved mode, and sorting both lists would then
        # pair it wrongly
        b = sorted(true, key=lambda m: m["wn_hz"])
        if len(found) != len(b):
            return [{"wn_rel": math.inf, "zeta_abs": math.inf}]
        w = [(q["wn_rel_sd"], q["zeta_sd"]) for q in sd] if len(sd) == len(b) else [(1, 1)] * len(b)

        def cost(p: tuple[dict[str, float], ...]) -> float:
            return sum(
                (math.log(x["wn_hz"] / y["wn_hz"]) / sf) ** 2 + ((x["zeta"] - y["zeta"]) / sz) ** 2
                for x, y, (sf, sz) in zip(p, b, w, strict=True)
            )

        a = min(itertools.permutations(found), key=cost)
        return [
            {
                "wn_rel": abs(x["wn_hz"] / y["wn_hz"] - 1),
                "zeta_abs": abs(x["zeta"] - y["zeta"]),
                "found_wn_hz": x["wn_hz"],
                "found_zeta": x["zeta"],
            }
            for x, y in zip(a, b, strict=True)
        ]

    ident_params = result.machine()
    true_loop = loop_figures(tr["plant"], tr["params"])
    found_loop = loop_figures(result.plant_tf(), ident_params)
    return {
        "poles": pair(d["poles"], tr["poles"], crb["poles"]),
        "zeros": pair(d["zeros"], tr["zeros"], crb["zeros"]),
        "effective_delay_abs_s": abs(result.effective_delay_s - tr["effective_delay_s"]),
        "k_hydr_rel": abs(d["k_hydr"] / tr["k_hydr"] - 1),
        "deadband_abs": abs(d["deadband"] - tr["deadband"]),
        "bandwidth_rel": abs(found_loop["bandwidth_hz"] / true_loop["bandwidth_hz"] - 1),
        "ms_rel": abs(found_loop["ms"] / true_loop["ms"] - 1),
        "crb": crb,
        "true": {k: v for k, v in tr.items() if k not in ("plant", "params")},
        "true_loop": true_loop,
        "found_loop": found_loop,
    }
