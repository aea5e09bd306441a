"""Where a report came from: hhc version, date, command, and the machine file with its hash.

A report read months later, or sent to a colleague, must say which code and which machine
made it: :func:`provenance` records them when the report is run, and the page shows them
at its top (``report.json`` carries them too).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import html
import shlex
import sys
from pathlib import Path
from typing import Any

__all__ = ["provenance", "provenance_html"]


def provenance(machine_file: str | Path | None, argv: list[str] | None = None) -> dict[str, Any]:
    """``{"hhc_version", "date_utc", "command", "machine_file", "machine_sha256"}``.

    ``argv`` is the command line (default ``sys.argv``), shown as ``hhc ARGS``.
    """
    from hhc import __version__

    args = list(sys.argv[1:] if argv is None else argv)
    digest = None
    if machine_file is not None:
        digest = hashlib.sha256(Path(machine_file).read_bytes()).hexdigest()
    return {
        "hhc_version": __version__,
        "date_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "command": shlex.join(["hhc", *args]),
        "machine_file": None if machine_file is None else str(machine_file),
        "machine_sha256": digest,
    }


def provenance_html(p: dict[str, Any] | None) -> str:
    """The provenance block at the top of the page (empty without provenance)."""
    if not p:
        return ""
    machine = (
        f"machine file <code>{html.escape(p['machine_file'])}</code>, SHA-256 "
        f"<code data-key='provenance.machine_sha256'>{html.escape(p['machine_sha256'])}</code>"
        if p.get("machine_file")
        else "machine: the paper's combine (no machine file)"
    )
    return (
        "<p class='provenance' id='provenance'>"
        f"hhc {html.escape(p['hhc_version'])}, {html.escape(p['date_utc'])}; command "
        f"<code>{html.escape(p['command'])}</code>; {machine}</p>"
    )
