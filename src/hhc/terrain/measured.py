"""Measured ground profiles from CSV (distance, elevation), e.g. a surveyed test track.

The paper's Section V runs on a proving ground; measured profiles let the same loop run on
real fields. The file has a header row; the distance and elevation columns are named
``distance_<unit>`` and ``elevation_<unit>`` (units m, cm, mm, km, ft, in), or plain
``distance`` / ``elevation`` with the units given as arguments. Distances must strictly
increase. Bad input raises :class:`hhc.errors.InputError` with a one-line message.
"""

from __future__ import annotations

import io
import math
import os

import numpy as np

from hhc.errors import InputError
from hhc.io import csv_rows, read_text
from hhc.resources import check_terrain_samples
from hhc.terrain.profiles import SampledTerrain

__all__ = ["read_terrain_csv", "check_within_profile", "LENGTH_UNITS_M"]

#: Largest elevation a profile may hold, m (above Everest: a survey in any datum fits; 1e300
#: is a broken file, and would overflow the run).
MAX_ELEVATION_M = 10_000.0

#: Length units accepted in headers and arguments, in metres.
LENGTH_UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "ft": 0.3048, "in": 0.0254}


def _column(header: list[str], field: str, unit_arg: str | None, source: str) -> tuple[int, float]:
    names = [h.strip().lower() for h in header]
    for i, name in enumerate(names):
        if name == field or name.startswith(field + "_"):
            unit = name[len(field) + 1 :] if name != field else None
            if unit is not None and unit not in LENGTH_UNITS_M:
                raise InputError(
                    f"{source}: column {header[i].strip()!r} has unit {unit!r}; expected one of {sorted(LENGTH_UNITS_M)}"
                )
            if unit_arg is not None:
                if unit_arg not in LENGTH_UNITS_M:
                    raise InputError(
                        f"{field}_unit = {unit_arg!r}: expected one of {sorted(LENGTH_UNITS_M)}"
                    )
                if unit is not None and unit != unit_arg:
                    raise InputError(
                        f"{source}: column {header[i].strip()!r} says {unit!r} but {field}_unit = {unit_arg!r}; "
                        "expected them to agree"
                    )
                unit = unit_arg
            if unit is None:
                raise InputError(
                    f"{source}: column {header[i].strip()!r} has no unit; expected a header like "
                    f"'{field}_m' or the argument {field}_unit"
                )
            return i, LENGTH_UNITS_M[unit]
    raise InputError(
        f"{source}: header {','.join(h.strip() for h in header)!r} has no {field} column; "
        f"expected a column named {field}_<unit>, e.g. {field}_m"
    )


def read_terrain_csv(
    source: str | os.PathLike[str] | io.TextIOBase,
    *,
    distance_unit: str | None = None,
    elevation_unit: str | None = None,
) -> SampledTerrain:
    """Read a measured profile; returns a :class:`SampledTerrain` in metres.

    Parameters
    ----------
    source : path or text stream
        CSV with a header row; other columns are ignored; lines starting with ``#`` skipped.
    distance_unit, elevation_unit : str, optional
        Units when the header does not state them (``m``, ``cm``, ``mm``, ``km``, ``ft``, ``in``).
    """
    if isinstance(source, (str, os.PathLike)):
        label = f"terrain CSV {os.fspath(source)!r}"
        text = read_text(source, label)  # UTF-8 (BOM accepted) or one line naming the byte
    else:
        label = "terrain CSV"
        text = source.read()
        if text.startswith("\ufeff"):
            text = text[1:]
    rows = list(csv_rows(text))  # (line number in the file, cells)
    if not rows:
        raise InputError(f"{label}: empty; expected a header row and at least two data rows")
    (_, header), data = rows[0], rows[1:]
    i_d, scale_d = _column(header, "distance", distance_unit, label)
    i_z, scale_z = _column(header, "elevation", elevation_unit, label)
    if len(data) < 2:
        raise InputError(f"{label}: {len(data)} data rows; expected at least 2")
    check_terrain_samples(f"{label}: rows", float(len(data)), 1.0)
    d = np.empty(len(data))
    z = np.empty(len(data))
    for k, (line, row) in enumerate(data):
        for col, field, target in ((i_d, "distance", d), (i_z, "elevation", z)):
            cell = row[col].strip() if col < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InputError(
                    f"{label} line {line}: {field} = {cell!r}; expected a finite number"
                )
            target[k] = value
        if k > 0 and d[k] <= d[k - 1]:
            raise InputError(
                f"{label} line {line}: distance = {row[i_d].strip()!r} after {d[k - 1]:g}; "
                "expected strictly increasing distance"
            )
        if abs(z[k] * scale_z) > MAX_ELEVATION_M:
            raise InputError(
                f"{label} line {line}: elevation = {row[i_z].strip()!r} is "
                f"{z[k] * scale_z:.3g} m; expected a height within +-{MAX_ELEVATION_M:g} m"
            )
    return SampledTerrain(d * scale_d, z * scale_z, name=label)


def check_within_profile(
    profile: SampledTerrain,
    start_m: float,
    speed_m_s: float,
    duration_s: float,
    beyond_end: str,
    source: str,
) -> None:
    """Refuse a run whose header tip would pass the last distance of a measured profile.

    Beyond its end a profile says nothing about the ground; holding the last elevation
    there silently under-states the error (a 300 m field driven for 540 m). The user chooses
    to hold it with ``beyond_end = "hold"``; a run of ``duration_s = "profile"`` ends there.
    """
    end_m = float(profile.distance_m[-1])
    reach_m = start_m + speed_m_s * duration_s
    # half a millimetre: the run's last step may land a rounding error past the end
    if beyond_end == "hold" or reach_m <= end_m + 5e-4:
        return
    raise InputError(
        f"{source}: the header would reach {reach_m:g} m (travel.start_m + travel.speed_m_s * "
        f"duration_s = {start_m:g} + {speed_m_s:g} * {duration_s:g}) but {profile.name} ends at "
        f"{end_m:g} m; expected duration_s <= {(end_m - start_m) / speed_m_s:.6g} s at this "
        'speed: set duration_s = "profile" to drive it to its end, or terrain.beyond_end = '
        '"hold" to hold its last elevation'
    )
