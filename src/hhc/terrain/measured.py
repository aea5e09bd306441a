"""Measured ground profiles from CSV (distance, elevation), e.g. a surveyed test track.

The paper's Section V runs on a proving ground; measured profiles let the same loop run on
real fields. The file has a header row; the distance and elevation columns are named
``distance_<unit>`` and ``elevation_<unit>`` (units m, cm, mm, km, ft, in), or plain
``distance`` / ``elevation`` with the units given as arguments. Distances must strictly
increase. Bad input raises :class:`hhc.errors.InputError` with a one-line message.

The file may carry the crop over the ground too (:class:`~hhc.terrain.crop.CropProfile`),
each column optional: ``crop_height_<unit>`` (the canopy height above the ground, a length
unit as above, 0-5 m), ``ground_return_share`` (the share of a forward sensor's returns
that reach the ground, 0-1) and ``crop_density`` or ``crop_density_<unit>`` (any unit,
e.g. ``crop_density_plants_m2``, >= 0; standardised over the file). A scenario with such a
file has a crop layer whatever its ``[crop]`` table, which sets the rest (stubble, and what
the file does not give).
"""

from __future__ import annotations

import io
import math
import os

import numpy as np

from hhc.errors import InputError
from hhc.io import csv_rows, read_text
from hhc.resources import check_terrain_samples
from hhc.terrain.crop import MAX_CROP_HEIGHT_M, CropProfile
from hhc.terrain.profiles import SampledTerrain

__all__ = ["read_terrain_csv", "check_within_profile", "LENGTH_UNITS_M", "CROP_COLUMNS"]

#: The optional crop columns: (what the header names, profile field, expected range text)
CROP_COLUMNS = (
    ("crop_height", "height_m", f"a crop height in [0, {MAX_CROP_HEIGHT_M:g}] m"),
    ("ground_return_share", "ground_return_share", "a ground-return share in [0, 1]"),
    ("crop_density", "density", "a crop density >= 0"),
)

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


def _bad_byte_cell(path: str | os.PathLike[str], label: str) -> str | None:
    """The one-line error for a data cell that is not UTF-8 (its line, column and value with
    the bad bytes as \\xNN), or None when the bad byte is not in a data cell."""
    with open(path, "rb") as f:
        text = f.read().decode("utf-8", errors="surrogateescape")
    rows = list(csv_rows(text))
    if len(rows) < 2:
        return None
    header = rows[0][1]
    for line, row in rows[1:]:
        for i, cell in enumerate(row):
            if any("\udc80" <= ch <= "\udcff" for ch in cell):
                name = header[i].strip() if i < len(header) else f"#{i + 1}"
                value = cell.strip().encode("utf-8", errors="surrogateescape")
                value_text = repr(value)[2:-1]
                expected = next(
                    (w for f, _, w in CROP_COLUMNS if name.lower().startswith(f)),
                    "a number",
                )
                return (
                    f"{label} line {line}, column {name!r}: value '{value_text}' is not UTF-8 "
                    f"text; expected {expected} (re-save the file as UTF-8)"
                )
    return None


def _crop_columns(header: list[str], source: str) -> dict[str, tuple[int, float, str]]:
    """{profile field: (column index, scale to SI, header name)} of the crop columns."""
    found: dict[str, tuple[int, float, str]] = {}
    for i, raw in enumerate(header):
        name = raw.strip().lower()
        for field, target, _ in CROP_COLUMNS:
            if not (name == field or name.startswith(field + "_")):
                continue
            if target in found:
                raise InputError(
                    f"{source}: columns {found[target][2]!r} and {raw.strip()!r} both give "
                    f"{field}; expected one"
                )
            unit = name[len(field) + 1 :] if name != field else None
            scale = 1.0
            if field == "crop_height":
                if unit not in LENGTH_UNITS_M:
                    says = "no unit" if unit is None else f"unit {unit!r}"
                    raise InputError(
                        f"{source}: column {raw.strip()!r} has {says}; expected "
                        f"crop_height_<unit> with a unit of {sorted(LENGTH_UNITS_M)}"
                    )
                scale = LENGTH_UNITS_M[unit]
            elif field == "ground_return_share" and unit is not None:
                raise InputError(
                    f"{source}: column {raw.strip()!r}: a share has no unit; expected "
                    "'ground_return_share'"
                )
            found[target] = (i, scale, raw.strip())
    return found


def _crop_value(cell: str, field: str, scale: float, what: str, where: str) -> float:
    """One crop cell in SI units, or a one-line error naming the line, column and value."""
    try:
        value = float(cell) * scale
    except ValueError:
        value = math.nan
    high = {"height_m": MAX_CROP_HEIGHT_M, "ground_return_share": 1.0, "density": math.inf}
    if not (math.isfinite(value) and 0.0 <= value <= high[field]):
        raise InputError(f"{where} = {cell!r}; expected {what}")
    return value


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
        try:
            text = read_text(source, label)  # UTF-8 (BOM accepted) or one line naming the byte
        except InputError as err:
            where = _bad_byte_cell(source, label) if "not UTF-8" in str(err) else None
            raise (err if where is None else InputError(where)) from None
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
    crop_cols = _crop_columns(header, label)
    crop = {target: np.empty(len(data)) for target in crop_cols}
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
        for field, what in ((f, w) for _, f, w in CROP_COLUMNS if f in crop_cols):
            col, scale, name = crop_cols[field]
            cell = row[col].strip() if col < len(row) else ""
            where = f"{label} line {line}, column {name!r}: value"
            crop[field][k] = _crop_value(cell, field, scale, what, where)
    profile = None
    if crop:
        profile = CropProfile(d * scale_d, **crop, name=f"crop of {label}")
    return SampledTerrain(d * scale_d, z * scale_z, name=label, crop=profile)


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
