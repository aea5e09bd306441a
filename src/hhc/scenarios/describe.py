"""What a scenario case is, in words made from its resolved keys (never from stale prose).

A scenario's ``description`` is prose written for the shipped file; after ``--set
travel.speed_m_s=3`` it would still say "2.5 m/s". Titles, tables and ``summary.json`` use
:func:`describe_case` instead, which reads the keys as resolved (file, case, every
``--set``), and :func:`speed_text` shows a ground speed in m/s and km/h.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["describe_case", "speed_text", "KM_H_PER_M_S", "GROUND_SPEED_KEY", "setup"]

#: km/h in one m/s.
KM_H_PER_M_S = 3.6
#: The scenario key of the ground speed, m/s (tables show km/h beside it).
GROUND_SPEED_KEY = "travel.speed_m_s"


def speed_text(speed_m_s: float) -> str:
    """``2.5 m/s (9.0 km/h)``."""
    return f"{speed_m_s:g} m/s ({speed_m_s * KM_H_PER_M_S:.1f} km/h)"


def _terrain(t: Any) -> str:
    kind = t.kind
    if kind == "flat":
        return "level ground"
    if kind == "blocks":
        return f"{t.count} blocks of {100 * t.height_m:g} cm, {t.spacing_m:g} m apart"
    if kind == "step":
        return f"a {100 * t.height_m:g} cm step"
    if kind == "iso8608":
        return f"{t.length_m:g} m of ISO 8608 class {t.road_class} (seed {t.seed})"
    if kind == "csv":
        end = "" if t.beyond_end == "error" else ", last elevation held beyond its end"
        return f"measured profile {Path(t.path).name}{end}"
    if kind == "sine":
        return "a sine profile"
    if kind == "swept-sine":
        return "a swept-sine profile"
    if kind == "ramp":
        return "a ramp"
    return str(kind)


def _controller(c: Any) -> str:
    if c.design is not None:
        return f"design {c.design}"
    gains = {
        "p": f"P kp {c.kp_m_s_per_m:g}",
        "pi": f"PI kp {c.kp_m_s_per_m:g} ki {c.ki_m_s_per_m_s:g}",
        "pid": f"PID kp {c.kp_m_s_per_m:g} ki {c.ki_m_s_per_m_s:g} kd {c.kd_m_s_per_m_per_s:g}",
    }
    return gains.get(getattr(c, "kind", "pi"), f"{c.kind} controller")


def setup(
    spec: Any,
    delay_s: float | None = None,
    speed_m_s: float | None = None,
    duration_s: float | None = None,
) -> dict[str, Any]:
    """The resolved keys a reader of a result needs, JSON-ready (``speed_m_s`` and
    ``duration_s`` as run, when a study changed them)."""
    speed = spec.travel.speed_m_s if speed_m_s is None else speed_m_s
    out: dict[str, Any] = {
        "plant": spec.plant.kind,
        "controller": _controller(spec.controller),
        "terrain": _terrain(spec.terrain),
        "duration_s": spec.duration_s if duration_s is None else duration_s,
    }
    if spec.experiment == "time":
        out["speed_m_s"] = speed
        out["speed_km_h"] = speed * KM_H_PER_M_S
        out["tires_on_terrain"] = not spec.travel.header_only
    if delay_s is not None:
        out["delay_s"] = delay_s
    return out


def describe_case(
    spec: Any,
    delay_s: float | None = None,
    speed_m_s: float | None = None,
    duration_s: float | None = None,
) -> str:
    """One line from the resolved keys, e.g. ``nonlinear plant, PI kp 0.148 ki 0.018,
    500 m of ISO 8608 class C (seed 0) at 2.5 m/s (9.0 km/h), tires on the terrain, 200 s``."""
    speed = spec.travel.speed_m_s if speed_m_s is None else speed_m_s
    duration = spec.duration_s if duration_s is None else duration_s
    parts = [f"{spec.plant.kind} plant", _controller(spec.controller)]
    if delay_s is not None:
        parts.append(f"delay {delay_s:g} s")
    if spec.experiment == "time":
        where = _terrain(spec.terrain)
        if spec.terrain.kind != "flat":
            where += f" at {speed_text(speed)}"
        parts.append(where)
        if spec.terrain.kind != "flat":
            parts.append(
                "tires on level ground" if spec.travel.header_only else "tires on the terrain"
            )
        parts.append(f"{duration:g} s")
    else:
        parts.append("closed-loop sine sweeps, standing still")
    if spec.sensor.noise_std_m > 0:
        parts.append(f"sensor noise {1000 * spec.sensor.noise_std_m:g} mm")
    return ", ".join(parts)
