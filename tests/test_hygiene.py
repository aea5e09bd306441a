"""The code and its documentation cite only what a reader of the repository has.

No tracker issue numbers ("issue 5") and no paths outside the repository (the project's
private notes) in the sources, tests, benchmarks, examples or README: the facts they cite
live in ``tests/reference/README.md``. An upstream project's issue may be cited when the
project is named next to it (python-control's issue #628: no time delay).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUFFIXES = {".py", ".md", ".toml", ".txt", ".ipynb", ".cfg", ".ini"}
TRACKER = re.compile(r"\bissues?\s+#?\d+", re.IGNORECASE)
OUTSIDE = re.compile(r"seed[- ]notes|shared/notes|\.\./shared|/work/", re.IGNORECASE)
#: an upstream project named within this many characters before its issue number
UPSTREAM = re.compile(r"python-control|numba|scipy|matplotlib|numpy|pydantic|dask", re.IGNORECASE)


def _files() -> list[Path]:
    found = [ROOT / "README.md", ROOT / "pyproject.toml"]
    for folder in ("src", "tests", "benchmarks", "examples"):
        found += [p for p in (ROOT / folder).rglob("*") if p.suffix in SUFFIXES and p.is_file()]
    return [p for p in found if p.exists() and p != Path(__file__).resolve()]


def _findings(text: str) -> list[str]:
    out = []
    for m in TRACKER.finditer(text):
        if not UPSTREAM.search(text[max(0, m.start() - 120) : m.start()]):
            out.append(m.group(0))
    out += [m.group(0) for m in OUTSIDE.finditer(text)]
    return out


def test_the_scan_can_fail():
    assert _findings("Sweeps (issue 6): see ../shared/notes/seed-notes.md") == [
        "issue 6",
        "../shared",
        "seed-notes",
    ]
    assert _findings("# Issue #12 acceptance, shared/notes") == ["Issue #12", "shared/notes"]
    assert _findings("python-control has no time delay (its open issue #628)") == []


def test_no_tracker_numbers_or_outside_paths():
    files = _files()
    assert len(files) > 50  # the scan sees the repository
    bad = {}
    for path in files:
        found = _findings(path.read_text(encoding="utf-8", errors="replace"))
        if found:
            bad[str(path.relative_to(ROOT))] = found
    assert not bad, f"cite tests/reference/README.md instead: {bad}"
