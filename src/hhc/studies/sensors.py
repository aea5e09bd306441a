"""What the look-ahead's sensors see in a real field: the ground each forward
sensor kind extracts from the crop, and the header vibration the self-measured ground rejects.

:func:`sensor_study` takes a built case (e.g. ``field-iso-c-v3``: crop, dropouts, vibration)
and, over its run:

- for each forward sensor kind (the ``simple`` bare-ground sensor of
  :class:`~hhc.controllers.lookahead.TerrainSensor`, ``lidar`` and ``ultrasonic`` of
  :class:`~hhc.controllers.forward_sensor.ForwardSensor` over the case's crop and dropouts),
  the RMS of its ground estimate against the true ground, its mean confidence and the share
  of spots in fallback;
- the self-measured tire ground (:class:`~hhc.controllers.lookahead.SelfMeasuredGround`)
  without vibration, with the case's vibration, and with it notched at the knife frequency:
  the RMS error of each and its spectrum (for the figure). Its part below the crossover
  comes from the preview; the study gives it the true ground, so that the error is the
  self-measured part alone (in the run, the forward sensor's error below the crossover adds
  to it).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy import signal

from hhc.controllers.forward_sensor import FALLBACK_CONFIDENCE, Dropouts, ForwardSensor
from hhc.controllers.vibration import HeaderVibration
from hhc.errors import InputError
from hhc.scenarios.case import Case
from hhc.scenarios.parts import (
    DROPOUT_SEED_OFFSET,
    SENSOR_PREVIEW_SEED_OFFSET,
    _crop,
    bare_ground_sensor,
    header_vibration,
    self_measured_ground,
)

__all__ = ["SensorStudy", "sensor_study"]

KINDS: tuple[Literal["simple", "lidar", "ultrasonic"], ...] = ("simple", "lidar", "ultrasonic")


@dataclass(frozen=True, eq=False)
class SensorStudy:
    """Ground-estimate errors per sensor kind and the vibration's effect (module docstring).

    ``extraction`` holds a 30 m stretch for the figure: the returns of the lidar
    (position m, surface m), the true ground and the lidar's and the ultrasonic's estimates;
    ``spectra`` the frequency grid (Hz) and the self-measured ground error's PSD (m^2/Hz)
    without vibration, with it and with it notched.
    """

    scenario: str
    speed_m_s: float
    sensors: list[dict[str, Any]]
    vibration: dict[str, Any]
    extraction: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    spectra: dict[str, np.ndarray] = field(repr=False, default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "speed_m_s": self.speed_m_s,
            "sensors": self.sensors,
            "vibration": self.vibration,
        }


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(e))))


def sensor_study(case: Case) -> SensorStudy:
    """The study of the module docstring on ``case`` (it needs terrain; crop and vibration
    are taken from the case's scenario, defaults when it has none)."""
    terrain = case.terrain
    if terrain is None:
        raise InputError(f"{case.name}: terrain.kind = 'flat': the sensor study needs a terrain")
    spec = case.spec
    p = spec.controller.preview
    t = np.arange(case.step.n_steps + 1) * case.step.dt_s
    x_h = case.travel.positions_m(t)[0]
    seed = case.seed
    crop = _crop(spec)
    x_lo, x_hi = float(x_h[0]) + p.lead_m + 1.0, float(x_h[-1])
    rows = []
    estimates: dict[str, Any] = {}
    for kind in KINDS:
        if kind == "simple":
            sensor = bare_ground_sensor(p, seed)
            _, x_r, z_r = sensor.readings(terrain, t, x_h)
            keep = (x_r >= x_lo) & (x_r <= x_hi)
            err = z_r[keep] - np.asarray(terrain.elevation_m(x_r[keep]))
            rows.append(
                {
                    "kind": kind,
                    "sees_crop": False,
                    "ground_rms_m": _rms(err),
                    "mean_confidence": None,
                    "fallback_share": None,
                }
            )
            continue
        fwd = ForwardSensor(
            kind,
            p.lead_m,
            crop=crop,
            sample_rate_hz=p.forward_rate_hz,
            returns_per_sweep=1 if kind == "ultrasonic" else p.returns_per_sweep,
            noise_std_m=p.range_noise_std_m,
            window_m=p.ground_window_m if kind == p.forward_sensor else None,
            dropouts=Dropouts(p.dropout_share, p.dropout_max_gap_s, seed + DROPOUT_SEED_OFFSET),
            seed=seed + SENSOR_PREVIEW_SEED_OFFSET,
        )
        est = fwd.estimate(terrain, t, x_h)
        keep = (est.x_m >= x_lo) & (est.x_m <= x_hi)
        estimates[kind] = (fwd, est)
        rows.append(
            {
                "kind": kind,
                "sees_crop": crop is not None,
                "ground_rms_m": est.error_rms_m(terrain, x_lo, x_hi),
                "mean_confidence": float(np.mean(est.confidence[keep])),
                "fallback_share": float(np.mean(est.confidence[keep] < FALLBACK_CONFIDENCE)),
            }
        )
    # a 30 m stretch for the figure, from the middle of the run
    mid = 0.5 * (x_lo + x_hi)
    lidar, lidar_est = estimates["lidar"]
    _, xr, zr = lidar.returns(terrain, t, x_h)
    sel = (xr > mid) & (xr < mid + 30.0)
    xs = np.linspace(mid, mid + 30.0, 1200)
    extraction = {
        "returns_x_m": xr[sel][::4],
        "returns_z_m": zr[sel][::4],
        "x_m": xs,
        "ground_m": np.asarray(terrain.elevation_m(xs), dtype=float),
        "lidar_m": np.interp(xs, lidar_est.x_m, lidar_est.z_m),
        "ultrasonic_m": np.interp(
            xs, estimates["ultrasonic"][1].x_m, estimates["ultrasonic"][1].z_m
        ),
    }
    # the self-measured tire ground, the front tire's spots, without/with/notched vibration
    vib = header_vibration(spec) or HeaderVibration()
    ground = self_measured_ground(spec, p, seed)
    query = x_h - case.travel.header_lead_m
    truth = np.asarray(terrain.elevation_m(query), dtype=float)
    # the low-passed part comes from the preview; the true ground there isolates the
    # self-measured part (height sensor and accelerometer) that the vibration reaches
    preview = truth
    settle = t > min(10.0, 0.5 * t[-1])
    errors = {}
    for label, g in (
        ("quiet", ground),
        ("vibration", dataclasses.replace(ground, vibration=vib)),
        ("notched", dataclasses.replace(ground, vibration=vib, notch_hz=vib.knife_frequency_hz)),
    ):
        errors[label] = (g.estimate(terrain, t, x_h, query, preview) - truth)[settle]
    quiet = _rms(errors["quiet"])
    fs = 1.0 / case.step.dt_s
    spectra: dict[str, np.ndarray] = {}
    for label, e in errors.items():
        f, psd = signal.welch(e, fs=fs, nperseg=min(16384, e.size))
        spectra["frequency_hz"] = f
        spectra[label] = psd
    vibration = {
        "knife_frequency_hz": vib.knife_frequency_hz,
        "knife_accel_m_s2": vib.knife_accel_m_s2,
        "broadband_rms_m_s2": vib.broadband_rms_m_s2,
        "quiet_rms_m": quiet,
        "vibration_rms_m": _rms(errors["vibration"]),
        "notched_rms_m": _rms(errors["notched"]),
        "growth_vibration": _rms(errors["vibration"]) / quiet - 1.0,
        "growth_notched": _rms(errors["notched"]) / quiet - 1.0,
    }
    return SensorStudy(spec.name, case.travel.speed_m_s, rows, vibration, extraction, spectra)
