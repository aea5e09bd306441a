"""Where a sweep keeps its rows: one lock, one fingerprint, rows made durable.

A sweep's table ``DIR/<name>.csv`` is appended row by row while it runs, so that a kill
loses at most the points in flight. Three things keep a resumed table honest:

- **a lock**: ``DIR/<name>.lock`` is held with ``flock`` for the whole run and names the
  process that holds it, so a second sweep on the same output is refused (the kernel
  releases the lock when the holder dies, even by ``kill -9``);
- **a fingerprint**: ``DIR/<name>.fingerprint.json`` records SHA-256 hashes of what the
  rows depend on: the sweep file as validated (its ``set`` table, parameters, grid or
  sample), the scenario as resolved (every key, so an edit of the scenario file shows),
  the content of any terrain CSV it reads and the hhc version. A resume under another
  fingerprint is refused, naming what changed;
- **durable rows**: each row is one ``write``, then ``flush`` and ``fsync``, so what the
  file holds after a crash is whole rows and at most one partial last line (dropped on
  resume).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from hhc.errors import InputError

__all__ = [
    "fingerprint",
    "check_fingerprint",
    "write_fingerprint",
    "fingerprint_path",
    "sweep_lock",
    "append_row",
]


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _canonical(obj: Any) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str).encode("utf-8")


def _csv_terrain_paths(obj: Any) -> Iterator[str]:
    """Every ``terrain.path`` of a CSV terrain in a scenario dump (base and cases)."""
    if isinstance(obj, dict):
        if obj.get("kind") == "csv" and isinstance(obj.get("path"), str):
            yield obj["path"]
        for value in obj.values():
            yield from _csv_terrain_paths(value)
    elif isinstance(obj, list):
        for value in obj:
            yield from _csv_terrain_paths(value)


def fingerprint(
    sweep: Any, scenario: Any, extra_files: dict[str, Path] | None = None
) -> dict[str, str]:
    """SHA-256 of each part a sweep's rows depend on.

    Parameters
    ----------
    sweep : pydantic model
        The validated sweep file (:class:`hhc.sweeps.schema.SweepSpec`).
    scenario : pydantic model
        The resolved scenario (:class:`hhc.scenarios.schema.Scenario`).
    extra_files : dict, optional
        Further files whose content the rows depend on, by label; a CSV terrain the
        scenario names is added on its own.
    """
    from hhc import __version__

    sweep_dump = sweep.model_dump(mode="json", by_alias=True)
    scenario_dump = scenario.model_dump(mode="json")
    parts = {
        "hhc_version": _sha256(__version__.encode("utf-8")),
        "set": _sha256(_canonical(sweep_dump.get("set", {}))),
        "points": _sha256(
            _canonical({k: v for k, v in sweep_dump.items() if k not in ("set", "description")})
        ),
        "scenario": _sha256(_canonical(scenario_dump)),
    }
    files = dict(extra_files or {})
    for csv_path in sorted(set(_csv_terrain_paths(scenario_dump))):
        files.setdefault(f"terrain file {csv_path}", Path(csv_path))
    for label, path in sorted(files.items()):
        try:
            parts[label] = _sha256(Path(path).read_bytes())
        except OSError:
            parts[label] = "unreadable"
    return parts


#: What each fingerprint part means, for the refusal message.
_PART_WORDS = {
    "hhc_version": "the hhc version",
    "set": "the sweep's set table",
    "points": "the sweep's parameters (grid or sample), scenario, case or controller",
    "scenario": "the scenario (its file was edited, or a key it resolves to changed)",
}


def fingerprint_path(csv_path: Path) -> Path:
    """The sidecar holding the fingerprint of ``csv_path``'s rows."""
    return csv_path.with_name(csv_path.stem + ".fingerprint.json")


def check_fingerprint(csv_path: Path, parts: dict[str, str], label: str) -> None:
    """Refuse to resume ``csv_path`` if its rows were made under another fingerprint.

    A table without rows has nothing to mix and is accepted.
    """
    side = fingerprint_path(csv_path)
    try:
        stored = json.loads(side.read_text(encoding="utf-8"))["parts"]
    except FileNotFoundError:
        stored = None
    except (OSError, ValueError, KeyError, TypeError):
        stored = {"unreadable": ""}
    if stored == parts:
        return
    if not _has_rows(csv_path):
        return
    if stored is None:
        what = f"it has no fingerprint file {side.name} (made by an older hhc or another tool)"
    else:
        changed = sorted(k for k in {*parts, *stored} if parts.get(k) != stored.get(k))
        what = "changed since its rows were made: " + "; ".join(
            _PART_WORDS.get(k, k) for k in changed
        )
    raise InputError(
        f"{label}: cannot resume {csv_path}: {what}; expected the same sweep to resume "
        "(pass --restart to start a new table, or choose another --out)"
    )


def _has_rows(csv_path: Path) -> bool:
    try:
        with open(csv_path, "rb") as fh:
            return fh.read().count(b"\n") >= 2
    except FileNotFoundError:
        return False


def write_fingerprint(csv_path: Path, parts: dict[str, str]) -> None:
    """Write the sidecar atomically (temporary name, fsync, rename)."""
    side = fingerprint_path(csv_path)
    tmp = side.with_name(f".{side.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump({"parts": parts}, fh, indent=2, sort_keys=True)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, side)


@contextmanager
def sweep_lock(csv_path: Path, label: str) -> Iterator[int]:
    """Hold ``<name>.lock`` beside ``csv_path`` for the block; yields the lock's descriptor.

    Refused with :class:`InputError` naming the holder when another process has it.
    """
    import fcntl

    lock_path = csv_path.with_name(csv_path.stem + ".lock")
    fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip() or "unknown"
            raise InputError(
                f"{label}: {csv_path} is in use by another sweep (process {holder}, lock file "
                f"{lock_path}); expected one sweep per output: wait for it to finish or "
                "choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        yield fd
    finally:
        os.close(fd)  # releases the lock


def append_row(fh: IO[str], line: str) -> None:
    """Append one whole CSV line and make it durable before the next point is counted."""
    fh.write(line)
    fh.flush()
    os.fsync(fh.fileno())
