"""Checked, atomic output: a failed run never damages the last good one.

Every command that writes follows the same two rules (SQLite's "write, then rename"):

1. **check before computing**: :func:`check_out_dir` refuses an ``--out`` that is a file,
   that cannot be created or written, or whose disk has less room than the output needs,
   with one line, before anything is computed;
2. **write, then rename**: :class:`StagedOutput` collects every file of a run in a hidden
   staging directory inside ``--out`` and moves them into place, one ``os.replace`` each,
   only when the whole run succeeded (:meth:`StagedOutput.commit`). A run that fails
   (bad result, an exception, a file that cannot be replaced) removes its staging
   directory and leaves the previous files byte for byte as they were.

:func:`replace_atomically` does the same for one file.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from types import TracebackType
from typing import Any, overload

import numpy as np

from hhc.errors import InputError

__all__ = [
    "check_out_dir",
    "check_out_file",
    "replace_atomically",
    "StagedOutput",
    "MIN_FREE_BYTES",
    "json_safe",
    "dumps_json",
    "write_json",
    "flag_nonfinite",
]

#: Room a run needs on the output's disk at least, bytes (figures and tables of one run are
#: a few MB; a larger need is passed to :func:`check_out_dir`).
MIN_FREE_BYTES = 50 * 2**20


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def check_out_dir(
    path: str | Path, option: str = "--out", need_bytes: int = MIN_FREE_BYTES
) -> None:
    """Refuse an output directory that cannot receive a run's files (one line).

    ``path`` may not exist yet (it is created when the run commits). It must not be a file,
    its nearest existing ancestor must be a directory in which a file can be created, and
    that disk must have ``need_bytes`` free.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{option} = '{p}': is a file; expected a directory (created if missing)")
    base = _existing_ancestor(p)
    if not base.is_dir():
        raise InputError(
            f"{option} = '{p}': '{base}' is a file, so the directory cannot be created; "
            "expected a directory path"
        )
    try:
        fd, probe = tempfile.mkstemp(prefix=".hhc-probe-", dir=base)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise InputError(
            f"{option} = '{p}': cannot write in '{base}' ({err.strerror}); "
            "expected a writable directory"
        ) from None
    free = shutil.disk_usage(base).free
    if free < need_bytes:
        raise InputError(
            f"{option} = '{p}': {free / 2**20:.0f} MB free on its disk; "
            f"expected at least {need_bytes / 2**20:.0f} MB for this run's output"
        )


def check_out_file(path: str | Path, option: str) -> None:
    """Refuse an output file path that is a directory or whose directory cannot be written."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{option} = '{p}': is a directory; expected a file path")
    check_out_dir(p.parent, option=f"{option} = '{p}': its directory", need_bytes=2**20)


def replace_atomically(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary name beside ``path``, then rename it onto ``path``.

    If ``write`` raises, the temporary file is removed and ``path`` is untouched.
    """
    target = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        write(tmp)
        _fsync_file(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_file(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _remove_stale_staging(out: Path) -> None:
    """Remove staging directories left by runs that were killed (their process is gone)."""
    for entry in out.glob(".hhc-staging-*"):
        parts = entry.name.split("-")
        pid = int(parts[2]) if len(parts) > 3 and parts[2].isdigit() else None
        if pid is None or pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(entry, ignore_errors=True)
        except PermissionError:
            pass  # another user's live process


class StagedOutput:
    """A run's output, staged and moved into ``out`` only on success.

    Use as a context manager::

        with StagedOutput(out) as stage:
            write_figures(result, stage.dir)     # any files, any subdirectories
            stage.commit()                       # only when the whole result is good
        paths = stage.final(paths_in_stage)      # where the files are now

    Leaving the block without :meth:`commit` (an exception, or a result refused by the
    caller) deletes the staging directory; ``out`` keeps exactly what it had.
    """

    def __init__(self, out: str | Path, option: str = "--out", need_bytes: int = MIN_FREE_BYTES):
        self.out = Path(out)
        self.option = option
        check_out_dir(self.out, option, need_bytes)
        self._dir: Path | None = None
        self._existed = True
        self._staged_root = Path("/nonexistent-hhc-staging")
        self.committed: list[Path] = []

    def __enter__(self) -> StagedOutput:
        self._existed = self.out.exists()
        self.out.mkdir(parents=True, exist_ok=True)
        _remove_stale_staging(self.out)
        self._dir = Path(tempfile.mkdtemp(prefix=f".hhc-staging-{os.getpid()}-", dir=self.out))
        self._staged_root = self._dir
        return self

    @property
    def dir(self) -> Path:
        """The staging directory to write the run's files into."""
        if self._dir is None:
            raise RuntimeError("StagedOutput used outside its with-block")
        return self._dir

    @overload
    def moved(self, path: str | Path) -> Path: ...
    @overload
    def moved(self, path: None) -> None: ...
    def moved(self, path: str | Path | None) -> Path | None:
        """Where one file written under :attr:`dir` is after the commit (None stays None)."""
        if path is None:
            return None
        p = Path(path)
        return (
            self.out / p.relative_to(self._staged_root)
            if p.is_relative_to(self._staged_root)
            else p
        )

    def final(self, paths: Iterable[str | Path]) -> list[Path]:
        """Where files written under :attr:`dir` are after the commit."""
        return [self.out / Path(p).relative_to(self.dir) for p in paths]

    def commit(self) -> list[Path]:
        """Move every staged file into ``out`` (subdirectories kept); returns their paths.

        Every target is checked first (none may be a directory), so that a file that
        cannot be replaced refuses the whole commit rather than half of it.
        """
        staged = sorted(p for p in self.dir.rglob("*") if p.is_file())
        targets = self.final(staged)
        for target in targets:
            if target.is_dir():
                raise InputError(
                    f"{self.option} = '{self.out}': '{target}' is a directory, so the new file "
                    "cannot replace it; expected a file or nothing at that path"
                )
            for parent in target.parents:
                if parent == self.out:
                    break
                if parent.exists() and not parent.is_dir():
                    raise InputError(
                        f"{self.option} = '{self.out}': '{parent}' is a file; expected a directory"
                    )
        for src, target in zip(staged, targets, strict=True):
            _fsync_file(src)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, target)
        self.committed = targets
        return targets

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None
        try:  # a failed first run leaves no empty directory behind
            if not self._existed and not self.committed and not any(self.out.iterdir()):
                self.out.rmdir()
        except OSError:
            pass


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, inf, also NumPy's) as ``None``.

    JSON has no NaN or inf; hhc reports a value that is not finite as ``null`` and the run
    it belongs to as diverged, never as ``inf``.
    """
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, numbers.Integral):
        return int(obj)
    if isinstance(obj, numbers.Real):
        value = float(obj)
        return value if math.isfinite(value) else None
    return obj


def dumps_json(obj: Any) -> str:
    """Indented JSON of :func:`json_safe` (``obj``), strict (no NaN/inf can slip through)."""
    return json.dumps(json_safe(obj), indent=2, allow_nan=False)


def write_json(path: str | Path, obj: Any) -> Path:
    """Write :func:`dumps_json` (``obj``) to ``path`` atomically."""
    text = dumps_json(obj)
    return replace_atomically(path, lambda tmp: tmp.write_text(text + "\n", encoding="utf-8"))


def flag_nonfinite(summary: dict[str, Any]) -> dict[str, Any]:
    """Mark a run's summary ``diverged`` when any of its numbers is not finite.

    A result that overflowed (gains of 1e308, say) is a diverged run, reported as such; its
    non-finite numbers become ``None`` in JSON (:func:`json_safe`).
    """

    def finite(v: Any) -> bool:
        if isinstance(v, (list, tuple)):
            return all(finite(x) for x in v)
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            return True
        return math.isfinite(float(v))

    if not all(finite(v) for k, v in summary.items() if k != "diverged_at_s"):
        summary["diverged"] = True
    return summary
