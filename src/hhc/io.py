"""Reading users' files: UTF-8 text and CSV rows with their real line numbers.

Every reader of hhc (machine files, scenarios, sweep files, terrain CSVs, sweep tables,
logs) goes through these, so each refuses the same way:

- a file must be UTF-8; a byte-order mark is accepted (Excel writes one). Anything else is
  one line naming the file, the byte offset, the line and the byte:
  ``terrain CSV 'field.csv': not UTF-8 text: byte 0xe9 at offset 41 (line 3); expected a
  UTF-8 file (re-save it as UTF-8)``;
- a file that cannot be read (missing, a directory, no permission) is one line;
- :func:`csv_rows` yields each CSV record with the number of the line it starts on in the
  file, counting the comment and blank lines it skips, so an error names the line a user
  sees in an editor.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator
from pathlib import Path

from hhc.errors import InputError

__all__ = ["read_text", "decode_text", "csv_rows"]

_BOM = b"\xef\xbb\xbf"


def decode_text(data: bytes, label: str) -> str:
    """``data`` as text: UTF-8, with or without a byte-order mark, else a one-line error."""
    body = data[len(_BOM) :] if data.startswith(_BOM) else data
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as err:
        offset = err.start + (len(data) - len(body))
        line = data[:offset].count(b"\n") + 1
        raise InputError(
            f"{label}: not UTF-8 text: byte 0x{data[offset]:02x} at offset {offset} "
            f"(line {line}); expected a UTF-8 file (re-save it as UTF-8)"
        ) from None


def read_text(path: str | os.PathLike[str], label: str | None = None) -> str:
    """Read a user's text file as UTF-8 (BOM accepted); every failure is one line.

    Parameters
    ----------
    path : path
        The file.
    label : str, optional
        How messages name it, e.g. ``"machine file 'combine.toml'"`` (default the path).
    """
    p = Path(path)
    label = label or f"'{p}'"
    try:
        data = p.read_bytes()
    except IsADirectoryError:
        raise InputError(f"{label}: is a directory; expected a file") from None
    except OSError as err:
        raise InputError(f"{label}: cannot be read ({err.strerror or err})") from None
    return decode_text(data, label)


def csv_rows(text: str, comment: str = "#") -> Iterator[tuple[int, list[str]]]:
    """Each non-empty CSV record of ``text`` with the 1-based line number it starts on.

    Lines whose first non-blank character is ``comment`` and blank lines are skipped but
    counted; a quoted field may span lines.
    """
    kept = [
        (number, line)
        for number, line in enumerate(text.splitlines(keepends=True), start=1)
        if line.strip() and not line.lstrip().startswith(comment)
    ]
    reader = csv.reader(line for _, line in kept)
    consumed = 0  # lines the reader had taken before the current record
    for row in reader:
        start = kept[consumed][0]
        consumed = reader.line_num
        if any(cell.strip() for cell in row):
            yield start, row
