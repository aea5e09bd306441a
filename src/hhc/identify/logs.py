"""Test logs: reading CSV, Parquet, ASAM MDF4 (asammdf) and CAN logs (.asc, .blf via
python-can, decoded with a DBC via cantools), checking them, and tidying them.

A log is a time series with the columns ``time_s``, ``valve_cmd`` (the logger's own
command unit), ``cylinder_pos_m``, ``height_m`` and optionally ``height_ref_m``. Other names
are mapped with ``--columns time_s=t[ms],height_m=hgt_mm,...`` (canonical=source). Every
column except ``valve_cmd`` must state its unit, in its name (``_s``, ``_ms``, ``_m``,
``_mm``, ``_cm``), in brackets (``height [mm]``), or in the file's metadata (MDF4 channel
unit, DBC signal unit); it is converted to SI.

Bad logs raise :class:`~hhc.errors.InputError` with one line naming the file, the column
and, for text files, the line: a non-monotonic time, NaN or a non-number, a missing
column, a unit-less column, too short a log, a file that is not UTF-8, an unknown format.

:func:`tidy` puts a log on a uniform grid at its median period (time-stamp jitter),
marks the samples inside gaps, and finds the height sensor's own update period (an
ultrasonic sensor holds each reading for several log samples).
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hhc.errors import InputError

__all__ = [
    "CANONICAL_COLUMNS",
    "REQUIRED_COLUMNS",
    "Log",
    "TidyLog",
    "parse_columns",
    "read_log",
    "tidy",
]

CANONICAL_COLUMNS = ("time_s", "valve_cmd", "cylinder_pos_m", "height_m", "height_ref_m")
REQUIRED_COLUMNS = ("time_s", "valve_cmd", "cylinder_pos_m", "height_m")
_QUANTITY = {
    "time_s": "time",
    "cylinder_pos_m": "length",
    "height_m": "length",
    "height_ref_m": "length",
    "valve_cmd": None,
}
_UNITS = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0},
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2},
}
_FORMATS = {
    ".csv": "CSV",
    ".txt": "CSV",
    ".parquet": "Parquet",
    ".pq": "Parquet",
    ".mf4": "MDF4",
    ".mdf": "MDF4",
    ".asc": "CAN",
    ".blf": "CAN",
}


@dataclass(frozen=True)
class Log:
    """A checked log in SI units (raw time stamps, possibly jittered and with gaps)."""

    source: str
    time_s: np.ndarray
    valve_cmd: np.ndarray
    cylinder_pos_m: np.ndarray
    height_m: np.ndarray
    height_ref_m: np.ndarray | None = None
    command_unit: str = ""

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])


@dataclass(frozen=True)
class TidyLog:
    """A log on a uniform grid: ``t_s = t0 + k * period_s``.

    ``valid`` is False inside gaps; ``height_every`` is the height sensor's update period
    in log samples and ``height_phase`` the index of its first fresh reading, so the fresh
    readings are ``height_m[height_phase::height_every]``.
    """

    source: str
    t_s: np.ndarray
    period_s: float
    valve_cmd: np.ndarray
    cylinder_pos_m: np.ndarray
    height_m: np.ndarray
    height_ref_m: np.ndarray | None
    valid: np.ndarray
    height_every: int
    height_phase: int
    gaps: tuple[tuple[float, float], ...]
    jitter_s: float
    command_unit: str = ""

    @property
    def height_period_s(self) -> float:
        return self.height_every * self.period_s

    def height_samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(indices, times, readings) of the fresh height readings on the grid."""
        idx = np.arange(self.height_phase, self.t_s.size, self.height_every)
        return idx, self.t_s[idx], self.height_m[idx]


def parse_columns(spec: str | None) -> dict[str, str]:
    """``"time_s=t[ms],height_m=hgt"`` -> {canonical: source}; None or "" -> {}."""
    out: dict[str, str] = {}
    if not spec:
        return out
    for part in spec.split(","):
        if not part.strip():
            continue
        if "=" not in part:
            raise InputError(
                f"--columns entry {part.strip()!r}: expected CANONICAL=SOURCE, e.g. height_m=hgt[mm]"
            )
        key, value = (x.strip() for x in part.split("=", 1))
        if key not in CANONICAL_COLUMNS:
            raise InputError(
                f"--columns key {key!r}: expected one of {', '.join(CANONICAL_COLUMNS)}"
            )
        if not value:
            raise InputError(f"--columns {key}=: expected the log's column name")
        out[key] = value
    return out


def _unit_of(name: str, metadata_unit: str | None) -> str | None:
    m = re.search(r"[\[(]\s*([A-Za-z]+)\s*[\])]\s*$", name)
    if m:
        return m.group(1)
    m = re.search(r"_([A-Za-z]+)$", name)
    if m and m.group(1).lower() in {u for units in _UNITS.values() for u in units}:
        return m.group(1)
    return metadata_unit or None


def _factor(source: str, canonical: str, column: str, unit: str | None) -> float:
    quantity = _QUANTITY[canonical]
    if quantity is None:
        return 1.0
    units = _UNITS[quantity]
    if unit is None:
        raise InputError(
            f"{source}: column {column!r} (for {canonical}) has no unit; expected a {quantity} "
            f"unit in its name or metadata ({', '.join(units)}), e.g. '{canonical}' or "
            f"--columns {canonical}={column}[{next(iter(units))}]"
        )
    factor = units.get(unit) if unit in units else units.get(unit.lower())
    if factor is None:
        raise InputError(
            f"{source}: column {column!r} (for {canonical}) has unit {unit!r}; expected a "
            f"{quantity} unit: {', '.join(units)}"
        )
    return factor


def _strip_unit(name: str) -> str:
    return re.sub(r"\s*[\[(][^\])]*[\])]\s*$", "", name).strip()


def _find(available: Mapping[str, object], wanted: str) -> str | None:
    if wanted in available:
        return wanted
    bare = _strip_unit(wanted)
    for name in available:
        if _strip_unit(name) == bare:
            return name
    return None


def _decode(path: Path, source: str) -> str:
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise InputError(
            f"{source}: line {line}: byte 0x{data[err.start]:02x} is not UTF-8; expected a UTF-8 text file"
        ) from None


def _read_csv(path: Path, source: str) -> tuple[dict[str, np.ndarray], dict[str, str], int]:
    text = _decode(path, source)
    if not text.strip():
        raise InputError(f"{source}: the file is empty; expected a header line and data rows")
    try:
        df = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        raise InputError(
            f"{source}: not a readable CSV table ({' '.join(str(err).split())})"
        ) from None
    cols = {str(c).strip(): df[c].to_numpy() for c in df.columns}
    return cols, {}, 2  # data starts on line 2


def _read_parquet(path: Path, source: str) -> tuple[dict[str, np.ndarray], dict[str, str], int]:
    try:
        df = pd.read_parquet(path)
    except Exception as err:  # pyarrow raises several types for a bad file
        raise InputError(f"{source}: not a readable Parquet file ({type(err).__name__})") from None
    return {str(c).strip(): df[c].to_numpy() for c in df.columns}, {}, 0


def _hold_at(t: np.ndarray, ts: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The last value at or before each of ``t`` (the reading a logger holds)."""
    i = np.searchsorted(ts, t, side="right") - 1
    out = values[np.clip(i, 0, values.size - 1)].astype(float)
    out[i < 0] = np.nan
    return out


def _read_mdf(path: Path, source: str, wanted: list[str]):
    try:
        from asammdf import MDF

        mdf = MDF(str(path))
    except Exception as err:
        raise InputError(f"{source}: not a readable MDF4 file ({type(err).__name__})") from None
    with mdf:
        names = set(mdf.channels_db)
        sigs = {}
        for name in wanted:
            found = _find({n: None for n in names}, name)
            if found is not None:
                sigs[name] = mdf.get(found)
    return _series_to_columns(
        source, {k: (s.timestamps, s.samples, s.unit) for k, s in sigs.items()}, wanted
    )


def _read_can(path: Path, source: str, dbc: Path | None, wanted: list[str]):
    if dbc is None:
        raise InputError(f"{source}: a CAN log needs --dbc FILE to decode its signals")
    import can
    import cantools

    try:
        db = cantools.database.load_file(str(dbc))
    except Exception as err:
        raise InputError(f"DBC file '{dbc}': not readable ({type(err).__name__}: {err})") from None
    if not isinstance(db, cantools.database.can.Database):
        raise InputError(f"DBC file '{dbc}': a diagnostics database; expected CAN messages")
    series: dict[str, tuple[list[float], list[float]]] = {}
    units: dict[str, str] = {}
    for msg in db.messages:
        for sig in msg.signals:
            units[sig.name] = sig.unit or ""
    try:
        with can.LogReader(str(path)) as reader:
            for m in reader:
                try:
                    decoded = db.decode_message(
                        m.arbitration_id, bytes(m.data), decode_choices=False
                    )
                except (KeyError, ValueError):
                    continue  # frames the DBC does not describe, or malformed
                if not isinstance(decoded, dict):
                    continue  # a container frame: hhc's logs carry plain signals
                for key, value in decoded.items():
                    if not isinstance(value, (int, float)):
                        continue  # decode_choices=False gives numbers; nothing else is a reading
                    ts, vs = series.setdefault(key, ([], []))
                    ts.append(float(m.timestamp))
                    vs.append(float(value))
    except InputError:
        raise
    except Exception as err:
        raise InputError(f"{source}: not a readable CAN log ({type(err).__name__})") from None
    found = {}
    for name in wanted:
        signal = _find(series, name)
        if signal is not None:
            ts, vs = series[signal]
            found[name] = (np.asarray(ts), np.asarray(vs), units.get(signal, ""))
    return _series_to_columns(source, found, wanted)


def _series_to_columns(source, sigs: dict[str, tuple[np.ndarray, np.ndarray, str]], wanted):
    """Channels with their own rasters -> one table on the time base of the densest channel
    (each other channel held at its last value, as a logger does)."""
    if not sigs:
        raise InputError(
            f"{source}: none of the channels {', '.join(wanted)} found; map them with --columns"
        )
    base = max(sigs, key=lambda k: sigs[k][0].size)
    t = np.asarray(sigs[base][0], dtype=float)
    # start where every channel has its first value (bus frames arrive in turn)
    first = max(float(np.asarray(v[0], dtype=float)[0]) for v in sigs.values() if len(v[0]))
    t = t[t >= first]
    t0 = float(t[0]) if t.size else 0.0
    t = t - t0
    cols: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, (ts, vs, unit) in sigs.items():
        ts = np.asarray(ts, dtype=float) - t0
        order_ok = ts.size < 2 or bool(np.all(np.diff(ts) > 0))
        if not order_ok:
            raise InputError(
                f"{source}: channel {name!r} has time stamps that do not increase; expected a monotonic time"
            )
        cols[name] = _hold_at(t, ts, np.asarray(vs, dtype=float))
        units[name] = unit
    cols["__time__"] = t
    return cols, units, 0


def read_log(
    path: str | Path,
    columns: Mapping[str, str] | None = None,
    dbc: str | Path | None = None,
    min_duration_s: float = 0.0,
    what: str = "log",
) -> Log:
    """Read and check a test log; see the module for formats, columns and units."""
    path = Path(path)
    source = f"{what} '{path}'"
    if not path.is_file():
        raise InputError(f"{source}: no such file")
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(
            f"{source}: unknown format {path.suffix or '(no extension)'!r}; expected "
            f"{', '.join(sorted(_FORMATS))}"
        )
    mapping = {c: c for c in CANONICAL_COLUMNS}
    mapping.update(columns or {})
    if fmt == "CSV":
        raw, meta_units, first_line = _read_csv(path, source)
    elif fmt == "Parquet":
        raw, meta_units, first_line = _read_parquet(path, source)
    elif fmt == "MDF4":
        raw, meta_units, first_line = _read_mdf(
            path, source, [mapping[c] for c in CANONICAL_COLUMNS[1:]]
        )
    else:
        raw, meta_units, first_line = _read_can(
            path, source, Path(dbc) if dbc else None, [mapping[c] for c in CANONICAL_COLUMNS[1:]]
        )
    data: dict[str, np.ndarray] = {}
    unit_of_cmd = ""
    for canonical in CANONICAL_COLUMNS:
        name = mapping[canonical]
        if canonical == "time_s" and "__time__" in raw:
            data[canonical] = np.asarray(raw["__time__"], dtype=float)
            continue
        found = _find(raw, name)
        stem = re.sub(r"_(s|m)$", "", canonical)
        if found is None and canonical == name and stem != canonical and stem in raw:
            _factor(source, canonical, stem, None)  # a unit-less header: says so
        if found is None:
            if canonical in REQUIRED_COLUMNS:
                have = ", ".join(k for k in raw if k != "__time__") or "none"
                raise InputError(
                    f"{source}: missing column {name!r} ({canonical}); the log has: {have} "
                    f"(map names with --columns {canonical}=NAME)"
                )
            continue
        unit = _unit_of(found, meta_units.get(found) or meta_units.get(name))
        if canonical == "valve_cmd":
            unit_of_cmd = unit or meta_units.get(found, "") or ""
        factor = _factor(source, canonical, found, unit)
        data[canonical] = _numbers(raw[found], source, found, first_line) * factor
    t = data["time_s"]
    n = t.size
    if n < 10:
        raise InputError(f"{source}: {n} rows; expected a log of at least 10 rows")
    if fmt != "CSV":
        for key, value in data.items():
            bad = ~np.isfinite(value)
            if bad.any():
                i = int(np.argmax(bad))
                raise InputError(
                    f"{source}: column {mapping.get(key, key)!r} row {i + 1}: {value[i]!r}; expected a finite number"
                )
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        where = f"line {i + first_line}" if first_line else f"row {i + 1}"
        raise InputError(
            f"{source}: {where}: time_s = {t[i]:.6g} s after {t[i - 1]:.6g} s; expected a "
            "strictly increasing time"
        )
    if t[-1] - t[0] < min_duration_s:
        raise InputError(
            f"{source}: {t[-1] - t[0]:.3g} s long; expected at least {min_duration_s:.3g} s for this test"
        )
    return Log(
        source=source,
        time_s=t,
        valve_cmd=data["valve_cmd"],
        cylinder_pos_m=data["cylinder_pos_m"],
        height_m=data["height_m"],
        height_ref_m=data.get("height_ref_m"),
        command_unit=unit_of_cmd,
    )


def _numbers(values: np.ndarray, source: str, column: str, first_line: int) -> np.ndarray:
    """Column -> finite floats, or one line naming the first bad cell (CSV: its line)."""
    if values.dtype.kind in "fiu":
        out = values.astype(float)
    else:
        strings = np.asarray(values, dtype=str)
        out = pd.to_numeric(pd.Series(strings), errors="coerce").to_numpy(dtype=float)
        bad_text = np.isnan(out) & ~np.isin(
            np.char.lower(np.char.strip(strings)), ["nan", "+nan", "-nan"]
        )
        if bad_text.any():
            i = int(np.argmax(bad_text))
            where = f"line {i + first_line}" if first_line else f"row {i + 1}"
            raise InputError(
                f"{source}: {where}: column {column!r} = {strings[i]!r}; expected a number"
            )
    bad = ~np.isfinite(out)
    if bad.any() and first_line:
        i = int(np.argmax(bad))
        raise InputError(
            f"{source}: line {i + first_line}: column {column!r} = {out[i]!r}; expected a finite number"
        )
    return out


def _hold_period(x: np.ndarray, valid: np.ndarray) -> tuple[int, int]:
    """The sensor's update period in samples and the index of its first fresh reading."""
    change = np.flatnonzero(np.diff(x) != 0) + 1
    change = change[valid[change]]
    if change.size < 10:
        return 1, 0
    runs = np.diff(change)
    every = int(np.bincount(runs[runs < 50]).argmax()) if np.any(runs < 50) else 1
    if every <= 1:
        return 1, 0
    phase = int(np.bincount(change % every).argmax())
    return every, phase


def tidy(log: Log) -> TidyLog:
    """Uniform grid at the median period (nearest sample for held or piecewise constant
    signals, linear for the cylinder position), gaps (> 2.5 periods) marked invalid, and the
    height sensor's update period found from its held readings."""
    t = log.time_s
    dt = np.diff(t)
    med = float(np.median(dt))
    period = float(np.mean(dt[dt <= 2.5 * med]))  # the mean of the regular steps: no drift
    step = max(period, 1e-9)
    grid_n = int(math.floor((t[-1] - t[0]) / step + 0.5)) + 1
    grid = t[0] + np.arange(grid_n) * step
    gap_i = np.flatnonzero(dt > 2.5 * step)
    gaps = tuple((float(t[i]), float(t[i + 1])) for i in gap_i)
    valid = np.ones(grid_n, dtype=bool)
    for lo, hi in gaps:
        valid[(grid > lo + 0.5 * step) & (grid < hi - 0.5 * step)] = False
    nearest = np.clip(np.searchsorted(t, grid - 0.5 * step, side="left"), 0, t.size - 1)
    jitter = float(np.std(dt[dt <= 2.5 * step] - period)) if dt.size > 1 else 0.0

    def hold(x: np.ndarray) -> np.ndarray:
        return x[nearest]

    height = hold(log.height_m)
    every, phase = _hold_period(height, valid)
    return TidyLog(
        source=log.source,
        t_s=grid,
        period_s=period,
        valve_cmd=hold(log.valve_cmd),
        cylinder_pos_m=np.interp(grid, t, log.cylinder_pos_m),
        height_m=height,
        height_ref_m=None if log.height_ref_m is None else hold(log.height_ref_m),
        valid=valid,
        height_every=every,
        height_phase=phase,
        gaps=gaps,
        jitter_s=jitter,
        command_unit=log.command_unit,
    )
