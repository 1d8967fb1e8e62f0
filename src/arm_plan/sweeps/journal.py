"""The sweep journal: finished rows on disk as they arrive, so an interrupted sweep loses none.

Format: JSON lines (UTF-8). The first line is the header
``{"journal": "arm-plan sweep", "version": 2, "fingerprint": "<sha256>", "keys": [...], "points": N}``;
every further line is one :class:`~arm_plan.sweeps.result.SweepRow` as an object (non-finite
floats as the strings ``"inf"``, ``"-inf"``, ``"nan"``; finite floats as JSON numbers, which
Python writes with ``repr`` and reads back exactly) plus ``"sha256"``, the checksum of the row's
other fields (:func:`row_checksum`). Rows are appended a chunk at a time, then flushed and
``fsync``-ed.

On resume every row is checked: a line that is not a row, a row whose checksum does not match
(a value edited by hand), a row of a point outside the grid or with other values is **discarded
and computed again**, and :attr:`Journal.discarded` counts them (the command says so on one
line). The journal is then rewritten (atomically) with the good rows only. A line cut short by a
kill is one such row; an intact last row missing only its newline is kept; a file without a
complete header line (killed as it was created) is started afresh.

The fingerprint is the SHA-256 of everything that decides the rows: the scenario's content (every
field but its name, description and source), the URDF's bytes, the axes (keys and values, exact),
the arm's base values, the plan options and arm_plan's version (rows of two versions never mix).
A journal with another fingerprint belongs to another command: resuming from it is a :class:`~arm_plan.sweeps.grid.SweepError`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

from arm_plan import __version__
from arm_plan.sweeps.grid import Grid, SweepError
from arm_plan.sweeps.result import SweepRow

__all__ = ["Journal", "fingerprint", "journal_path", "row_checksum"]

_FORMAT = "arm-plan sweep"
_VERSION = 2
_SKIP = ("name", "description", "source")


def journal_path(out: str | Path) -> Path:
    """The journal beside an output file: ``sweep.csv`` -> ``sweep.csv.journal``."""
    target = Path(out)
    return target.with_name(target.name + ".journal")


def fingerprint(scenario: object, grid: Grid, robot: str | None, urdf_bytes: bytes | None, base_arm: object, options: object) -> str:
    """SHA-256 (hex) of what decides a sweep's rows (see the module docstring)."""
    assert dataclasses.is_dataclass(scenario)
    content = {f.name: repr(getattr(scenario, f.name)) for f in dataclasses.fields(scenario) if f.name not in _SKIP}
    document = {
        "scenario": content,
        "robot": robot,
        "urdf": None if urdf_bytes is None else hashlib.sha256(urdf_bytes).hexdigest(),
        "base_arm": repr(base_arm),
        "axes": [[a.key, [repr(v) for v in a.values]] for a in grid.axes],
        "options": repr(options),
        "arm_plan": __version__,
    }
    return hashlib.sha256(json.dumps(document, sort_keys=True).encode()).hexdigest()


def _encode(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    return value


def _decode_float(value: Any) -> float | None:
    if value is None:
        return None
    return float(value)


def row_checksum(fields: dict[str, Any]) -> str:
    """SHA-256 (hex) of a journal row's fields (every one but ``sha256``), keys sorted."""
    content = {k: v for k, v in fields.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(content, sort_keys=True, allow_nan=False).encode()).hexdigest()


def _row_to_json(row: SweepRow) -> str:
    fields = {f.name: _encode(getattr(row, f.name)) for f in dataclasses.fields(row)}
    return json.dumps({**fields, "sha256": row_checksum(fields)}, allow_nan=False)


def _row_from_json(data: dict[str, Any]) -> SweepRow:
    floats = ("min_clearance", "certified_min_clearance", "path_length", "duration", "shift", "peak_velocity_ratio")
    return SweepRow(
        index=int(data["index"]),
        values=tuple(float(v) for v in data["values"]),
        status=data["status"],
        elbow=None if data["elbow"] is None else int(data["elbow"]),
        error=str(data["error"]),
        seconds=float(data["seconds"]),
        **{name: _decode_float(data[name]) for name in floats},
    )


def _sync_folder(folder: Path) -> None:
    """Make a new file's directory entry durable too (where the platform allows a folder fsync)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _torn_header(data: bytes) -> bool:
    """True for an empty file or a journal header cut short (no newline yet): nothing was journaled."""
    start = json.dumps({"journal": _FORMAT}).encode()[:-1]
    return b"\n" not in data and (start.startswith(data) or data.startswith(start))


class Journal:
    """An append-only journal of finished rows (see the module docstring).

    Args:
        path: the journal file.
        fingerprint: the command's fingerprint.
        grid: the grid swept (its keys and size go in the header).
    """

    def __init__(self, path: str | Path, fingerprint: str, grid: Grid):
        self.path = Path(path)
        self.fingerprint = fingerprint
        self.grid = grid
        self._file: IO[str] | None = None
        #: Rows of the file that were unreadable or failed their checksum (set by :meth:`open`).
        self.discarded = 0

    def open(self) -> dict[int, SweepRow]:
        """Open for appending; returns the rows an earlier run of the same command finished
        (:attr:`discarded` counts the rows that could not be trusted).

        Raises:
            SweepError: the file is not a sweep journal, or belongs to another command.
        """
        rows: dict[int, SweepRow] = {}
        self.discarded = 0
        if self.path.exists() and _torn_header(self.path.read_bytes()):
            self.path.unlink()  # killed before its header line was complete: no row was ever journaled
        if self.path.exists():
            first, rows = self._read()
            self._rewrite(first, rows)
            self._file = open(self.path, "a", encoding="utf-8")
        else:
            self._file = open(self.path, "x", encoding="utf-8")
            header = {
                "journal": _FORMAT,
                "version": _VERSION,
                "fingerprint": self.fingerprint,
                "keys": list(self.grid.keys),
                "points": self.grid.size,
            }
            self._write([json.dumps(header)])
            _sync_folder(self.path.parent)
        return rows

    def _row(self, line: bytes) -> SweepRow | None:
        """The row of a journal line, or None when it cannot be trusted."""
        try:
            fields = json.loads(line)
            if not isinstance(fields, dict) or fields.get("sha256") != row_checksum(fields):
                return None
            row = _row_from_json(fields)
        except (ValueError, KeyError, TypeError, RecursionError):
            return None
        if not 0 <= row.index < self.grid.size or row.values != self.grid.point(row.index):
            return None
        return row

    def _read(self) -> tuple[str, dict[int, SweepRow]]:
        """The header line and the trusted rows; :attr:`discarded` counts the others."""
        lines = self.path.read_bytes().split(b"\n")
        try:
            header = json.loads(lines[0])
            ok = header.get("journal") == _FORMAT and header.get("version") == _VERSION
        except (ValueError, AttributeError, RecursionError):
            ok = False
        if not ok:
            raise SweepError(f"{self.path} is not an arm-plan sweep journal (version {_VERSION}); move it away or delete it")
        if header.get("fingerprint") != self.fingerprint:
            raise SweepError(
                f"{self.path} is the journal of another sweep (keys {', '.join(map(str, header.get('keys', [])))}, other "
                "scenario, ranges or options): resume with the same command, or delete the journal"
            )
        rows: dict[int, SweepRow] = {}
        for line in lines[1:]:
            if not line.strip():
                continue
            row = self._row(line)
            if row is None:
                self.discarded += 1
            else:
                rows[row.index] = row
        return lines[0].decode("utf-8"), rows

    def _rewrite(self, header: str, rows: dict[int, SweepRow]) -> None:
        """Replace the journal by its header and the trusted rows (a temporary file renamed over it)."""
        temporary = self.path.with_name(f".{self.path.name}.tmp")
        with open(temporary, "w", encoding="utf-8") as stream:
            stream.write(header + "\n" + "".join(_row_to_json(rows[i]) + "\n" for i in sorted(rows)))
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, self.path)
        _sync_folder(self.path.parent)

    def append(self, rows: Iterable[SweepRow]) -> None:
        """Write rows, flush and fsync: on disk before this returns."""
        self._write([_row_to_json(row) for row in rows])

    def _write(self, lines: list[str]) -> None:
        assert self._file is not None, "Journal.open() first"
        self._file.write("".join(line + "\n" for line in lines))
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file (it stays on disk)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def remove(self) -> None:
        """Close and delete the journal (after the result is safely written)."""
        self.close()
        self.path.unlink(missing_ok=True)
