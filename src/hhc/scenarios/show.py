"""``hhc show``: every key of a scenario with its value, unit, range and meaning.

The rows are read from the schema itself (:mod:`hhc.scenarios.schema`: types, bounds and
field descriptions) and from the machine parameters (:class:`hhc.params.MachineParams`), so
they cannot drift from what the validation accepts. :data:`MEANINGS` says what the keys the
schema leaves undescribed mean.
"""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel

__all__ = ["scenario_rows", "MEANINGS", "unit_of"]

#: What each scenario key means, where the schema's field has no description.
MEANINGS = {
    "name": "the scenario's name (shipped scenarios carry a version)",
    "version": "version of the scenario; a change of behaviour makes a new version",
    "description": "prose written with the file (titles use the resolved keys instead)",
    "experiment": "'time': a run over the terrain; 'sine-sweep': closed-loop sine sweeps (Fig. 9)",
    "band_m": "half-width of the error band whose share outside is reported",
    "plant.kind": "published: Eq. (20); linearized: Eqs. (17)-(19); nonlinear: Eqs. (1)-(16); "
    "testbed: G/s of Fig. 5",
    "actuator.current_limit_a": "valve current limit (none when unset)",
    "actuator.velocity_limit_m_s": "cylinder velocity limit (none when unset)",
    "actuator.dead_band_a": "valve dead band half-width",
    "sensor.period_s": "height sensor sampling period (continuous when unset)",
    "sensor.noise_std_m": "height sensor noise, standard deviation",
    "sensor.lowpass_cutoff_hz": "first-order low-pass on the measured height (none when unset)",
    "controller.design": "a named design (pi-eq30, pi-tuned, smith, lqg, skyhook, "
    "lookahead-sensor, lookahead-map) instead of the gains below",
    "controller.kind": "P (with dead zone), PI or PID on the height error",
    "controller.kp_m_s_per_m": "proportional gain: cylinder velocity per metre of error",
    "controller.ki_m_s_per_m_s": "integral gain: cylinder velocity per metre-second of error",
    "controller.kd_m_s_per_m_per_s": "derivative gain",
    "controller.derivative_filter_s": "time constant of the derivative's filter",
    "controller.dead_zone_m": "no command while |error| is below this (Fig. 7's test)",
    "controller.anti_windup": "how the integrator stops winding up when the command saturates "
    "(lqg, smith, skyhook: any value but none feeds the limited command back into their state)",
    "controller.tracking_time_s": "back-calculation tracking time of the integrator",
    "controller.period_s": "controller sampling period (continuous when unset)",
    "controller.preview.lead_m": "look-ahead sensor distance ahead of the header tip",
    "controller.preview.sample_rate_hz": "look-ahead sensor sample rate",
    "controller.preview.noise_std_m": "look-ahead sensor noise, standard deviation",
    "controller.preview.outlier_rate": "share of look-ahead samples that are crop-stubble outliers",
    "controller.preview.outlier_height_m": "height of those outliers",
    "controller.preview.median_window": "samples of the centred median filter on the look-ahead",
    "controller.preview.map_resolution_m": "terrain map grid",
    "controller.preview.map_noise_std_m": "terrain map noise per cell",
    "controller.preview.map_bias_m": "terrain map bias",
    "controller.preview.gnss_error_std_m": "GNSS position error, standard deviation",
    "controller.preview.gnss_correlation_s": "GNSS error correlation time",
    "controller.preview.latency_s": "map lookup latency",
    "controller.preview.inverse": "feedforward through a stable inverse of the plant",
    "controller.preview.filter_s": "time constant of the inverse's filter",
    "controller.preview.identify_delay": "measure the effective delay in a commissioning test",
    "controller.preview.identified_hedge_s": "spread of delays the command is hedged over",
    "controller.preview.tire_ground": "where the tires' ground comes from: self-measured or preview",
    "controller.preview.accel_noise_m_s2_rt_hz": "header accelerometer noise density",
    "controller.preview.ground_crossover_hz": "crossover of the complementary ground filters",
    "controller.preview.body_filter_s": "filter of the body-motion cancellation",
    "reference.height_m": "header height set point",
    "reference.step_to_m": "set point after the step (no step when unset)",
    "reference.step_at_s": "time of the set-point step",
    "travel.speed_m_s": "constant ground speed",
    "travel.header_lead_m": "header tip ahead of the front axle",
    "travel.start_m": "header tip position on the terrain at t = 0",
    "sweep": "the sine sweeps of experiment = 'sine-sweep' (unset for a time run)",
    "sweep.frequencies_hz": "the sine-sweep frequencies",
    "sweep.amplitude_m": "amplitude of the reference sine",
    "sweep.settle_cycles": "cycles run before measuring",
    "sweep.measure_cycles": "whole cycles the gain and phase are fitted over",
    "sweep.settle_min_s": "shortest settling time before measuring",
    "terrain.kind": "the ground profile: flat, blocks, step, ramp, sine, swept-sine, iso8608, csv",
    "terrain.height_m": "height of the blocks or step",
    "terrain.ramp_length_m": "length of each block's ramps",
    "terrain.top_length_m": "length of each block's top",
    "terrain.spacing_m": "distance between blocks",
    "terrain.count": "number of blocks",
    "terrain.start_m": "where the profile's feature starts",
    "terrain.road_class": "ISO 8608 road class (A smoothest to H)",
    "terrain.length_m": "length of the generated profile",
    "terrain.seed": "seed of the generated profile",
    "terrain.dx_m": "sample spacing of the generated profile",
    "terrain.distance_unit": "unit of the CSV's distance column when its header does not say",
    "terrain.elevation_unit": "unit of the CSV's elevation column when its header does not say",
    "terrain.amplitude_m": "amplitude of the profile",
    "terrain.wavelength_m": "wavelength of the sine profile",
    "terrain.start_cycles_m": "wavelength at the start of the swept sine",
    "terrain.end_cycles_m": "wavelength at the end of the swept sine",
    "terrain.slope": "slope of the ramp",
}

MEANINGS.update(
    {
        "controller.preview.dropout_max_gap_s": "longest gap of a forward-sensor dropout",
        "controller.mpc": "tuning of the preview MPC of design mpc-preview (unset: the registry's)",
        "controller.mpc.step_s": "MPC prediction grid (move-blocking step)",
        "controller.mpc.preview_s": "MPC horizon beyond the delay",
        "controller.mpc.rate_weight_s2": "MPC weight on command changes against the height error",
        "controller.mpc.velocity_share": "share of the velocity limit the MPC plans with",
        "controller.mpc.constrained": "false: the unconstrained LQ-preview variant of the cost",
        "crop": "standing crop over the ground, seen by a lidar or ultrasonic forward sensor",
        "crop.mean_height_m": "mean crop height above the ground",
        "crop.height_std_m": "spread of the crop height",
        "crop.correlation_m": "distance over which the crop height is correlated",
        "crop.ground_return_share": "share of forward-sensor returns from the ground",
        "crop.density_gain": "how crop density lowers the ground returns",
        "crop.min_ground_return_share": "lowest share of ground returns",
        "crop.stubble_height_m": "height of the stubble",
        "crop.stubble_share": "share of returns from stubble",
        "crop.seed": "seed of the crop",
        "vibration": "vibration at the header accelerometer (knife drive, thresher, engine)",
        "vibration.knife_frequency_hz": "knife drive frequency",
        "vibration.knife_accel_m_s2": "knife drive acceleration amplitude",
        "vibration.second_harmonic": "knife second harmonic, relative to the first",
        "vibration.wander_share": "relative wander of the knife frequency",
        "vibration.broadband_rms_m_s2": "broadband vibration, RMS",
        "vibration.seed": "seed of the vibration",
    }
)


def _comment_docs(model: type[BaseModel]) -> dict[str, str]:
    """``#:`` comments written above a field in the schema's source, by field name."""
    import inspect
    import re

    try:
        lines = inspect.getsource(model).splitlines()
    except (OSError, TypeError):
        return {}
    docs: dict[str, str] = {}
    pending: list[str] = []
    for line in lines:
        text = line.strip()
        if text.startswith("#:"):
            pending.append(text[2:].strip())
            continue
        m = re.match(r"([A-Za-z_][A-Za-z0-9_]*)\s*:", text)
        if m and pending:
            docs[m.group(1)] = " ".join(pending)
        pending = []
    return docs


#: Units by key suffix, longest first.
_UNITS = (
    ("_m_s_per_m_per_s", "m/s per m/s"),
    ("_m_s_per_m_s", "m/s per m s"),
    ("_m_s_per_m", "m/s per m"),
    ("_m_s2_rt_hz", "m/s^2/sqrt(Hz)"),
    ("_m_s", "m/s"),
    ("_hz", "Hz"),
    ("_s", "s"),
    ("_m", "m"),
    ("_a", "A"),
)


def unit_of(key: str) -> str:
    """The SI unit a key's name carries (``""`` for a pure number or a name)."""
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return ""


def _bounds(meta: list[Any]) -> list[str]:
    out = []
    for m in meta:
        if hasattr(m, "metadata") and isinstance(m.metadata, list):  # a Field(...) in Annotated
            out += _bounds(m.metadata)
        for attr, sign in (
            ("gt", ">"),
            ("ge", ">="),
            ("lt", "<"),
            ("le", "<="),
            ("min_length", "len >="),
        ):
            v = getattr(m, attr, None)
            if v is not None:
                out.append(f"{sign} {v:g}" if isinstance(v, (int, float)) else f"{sign} {v}")
    return out


def _range(info: Any) -> str:
    ann = info.annotation
    meta = list(info.metadata)
    choices: list[str] = []
    optional = False
    kinds: set[str] = set()
    for arg in _flatten(ann):
        if arg is type(None):
            optional = True
            continue
        if typing.get_origin(arg) is typing.Literal:
            choices += [repr(a) for a in typing.get_args(arg)]
            continue
        if typing.get_origin(arg) is typing.Annotated:
            meta += list(arg.__metadata__)
            arg = typing.get_args(arg)[0]
        kinds.add(
            {bool: "true or false", int: "a whole number", float: "a number", str: "text"}.get(
                arg, "a list" if typing.get_origin(arg) is list else "a value"
            )
        )
    if choices:
        text = "one of " + ", ".join(choices)
    else:
        bounds = _bounds(meta)
        text = " or ".join(sorted(kinds)) + (" " + " and ".join(bounds) if bounds else "")
    return text + (" or unset" if optional else "")


def _flatten(ann: Any) -> list[Any]:
    origin = typing.get_origin(ann)
    if origin is typing.Union or isinstance(ann, types.UnionType):
        return [x for a in typing.get_args(ann) for x in _flatten(a)]
    return [ann]


def _model_of(ann: Any) -> type[BaseModel] | None:
    for arg in _flatten(ann):
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            return arg
    return None


def _rows(model: BaseModel, prefix: str) -> list[dict[str, Any]]:
    rows = []
    comments = _comment_docs(type(model))
    for key, info in type(model).model_fields.items():
        if key in ("cases", "machine"):
            continue
        path = prefix + key
        value = getattr(model, key)
        if isinstance(value, BaseModel):
            rows += _rows(value, path + ".")
            continue
        sub = _model_of(info.annotation)
        if value is None and sub is not None:
            rows.append(
                {
                    "key": path,
                    "value": None,
                    "unit": "",
                    "range": "a table or unset",
                    "meaning": info.description
                    or MEANINGS.get(path, "")
                    or (sub.__doc__ or "").strip().split("\n")[0],
                }
            )
            rows += _class_rows(sub, path + ".")  # the keys it would take, with defaults
            continue
        rows.append(
            {
                "key": path,
                "value": value,
                "unit": unit_of(key),
                "range": _range(info),
                "meaning": info.description or MEANINGS.get(path) or comments.get(key, ""),
            }
        )
    return rows


def _class_rows(model: type[BaseModel], prefix: str) -> list[dict[str, Any]]:
    """The keys of an unset table: their defaults (``None`` where a key is required)."""
    rows = []
    comments = _comment_docs(model)
    for key, info in model.model_fields.items():
        path = prefix + key
        sub = _model_of(info.annotation)
        if sub is not None:
            rows += _class_rows(sub, path + ".")
            continue
        default = None if info.is_required() else info.get_default(call_default_factory=True)
        rows.append(
            {
                "key": path,
                "value": default,
                "unit": unit_of(key),
                "range": _range(info),
                "meaning": (info.description or MEANINGS.get(path) or comments.get(key, ""))
                + f" (default; the [{prefix.rstrip('.')}] table is unset)",
            }
        )
    return rows


def scenario_rows(scenario: Any) -> list[dict[str, Any]]:
    """Every key of ``scenario`` (as resolved), its machine and its cases' keys: one
    ``{"key", "value", "unit", "range", "meaning"}`` per key."""
    from hhc.params import MachineParams
    from hhc.params.io import machine_from_mapping

    rows = _rows(scenario, "")
    for row in rows:
        if row["key"] == "dt_s":  # a number or "auto" (parsed before the schema sees it)
            row["range"] += " or 'auto'"
            if scenario.dt_auto:
                row["value"] = "auto"
                row["meaning"] += (
                    f"; here auto: chosen when each case is built, for tol_m = {scenario.tol:g} m"
                )
        elif row["key"] == "tol_m" and scenario.dt_auto and row["value"] is None:
            row["value"] = scenario.tol
            row["meaning"] += " (here the default)"
    params = machine_from_mapping(scenario.machine, source="machine")
    for row in MachineParams.describe():
        key = row["key"]
        rows.append(
            {
                "key": f"machine.{key}",
                "value": getattr(params, key),
                "unit": row["unit"],
                "range": row["expected"],
                "meaning": f"{row['description']} ({row['source']})"
                + ("" if key not in scenario.machine else "; set by the scenario"),
            }
        )
    for case in scenario.cases:
        for key, value in case.set.items():
            rows.append(
                {
                    "key": f"cases.{case.name}: {key}",
                    "value": value,
                    "unit": unit_of(key.rsplit(".", 1)[-1]),
                    "range": "as the key above",
                    "meaning": f"case {case.name!r} sets {key}"
                    + (f" ({case.description})" if case.description else ""),
                }
            )
    return rows
