"""Sweep rows and results: one frozen :class:`SweepRow` per grid point, the CSV of design.md 6.2.

CSV columns: the varied keys (their values), then ``status`` (``planned``, ``infeasible``,
``invalid``), ``min_clearance``, ``certified_min_clearance``, ``path_length`` (metres),
``duration`` (seconds), ``elbow`` (+1, -1, empty for a point end-effector), ``shift`` (metres),
``peak_velocity_ratio`` (largest joint-speed peak over its limit; empty when unknown), ``error``
(one line when not planned) and ``seconds`` (wall time of the point). Floats are written with
``repr``: full precision, they read back to the same float. Empty means "none".
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from arm_plan.sweeps.grid import Grid

__all__ = ["RESULT_COLUMNS", "Status", "SweepResult", "SweepRow", "csv_text"]

Status = Literal["planned", "infeasible", "invalid"]
STATUSES: tuple[str, ...] = ("planned", "infeasible", "invalid")

#: The columns after the varied keys, in order.
RESULT_COLUMNS: tuple[str, ...] = (
    "status",
    "min_clearance",
    "certified_min_clearance",
    "path_length",
    "duration",
    "elbow",
    "shift",
    "peak_velocity_ratio",
    "error",
    "seconds",
)


@dataclass(frozen=True)
class SweepRow:
    """The outcome at one grid point.

    Attributes:
        index: the grid point (C order over the axes).
        values: the varied keys' values at this point, in axis order.
        status: ``"planned"``; ``"infeasible"`` (a valid problem without a feasible plan, exit-3
            class); ``"invalid"`` (the point's scenario or arm is bad input, exit-2 class).
        min_clearance: the plan's smallest clearance found, metres (None unless planned).
        certified_min_clearance: the plan's lower bound on the clearance over the continuous
            trajectory, metres (None unless planned with ``check="certified"``).
        path_length: tip path length, metres.
        duration: the trajectory's total time, seconds.
        elbow: the elbow sign held, or None (a point end-effector, or not planned).
        shift: the via points' common outward shift, metres.
        peak_velocity_ratio: the largest joint-speed peak over its limit (dimensionless), or None
            when the arm has no velocity limits or the dynamics module is absent.
        error: the one-line reason when not planned, else ``""``.
        seconds: wall time spent on this point (the only value that depends on the run).
    """

    index: int
    values: tuple[float, ...]
    status: Status
    min_clearance: float | None = None
    certified_min_clearance: float | None = None
    path_length: float | None = None
    duration: float | None = None
    elbow: int | None = None
    shift: float | None = None
    peak_velocity_ratio: float | None = None
    error: str = ""
    seconds: float = 0.0

    def outcome(self) -> tuple[object, ...]:
        """Every field except ``seconds``: equal for equal inputs, whatever ran the point."""
        return tuple(getattr(self, f.name) for f in fields(self) if f.name != "seconds")


@dataclass(frozen=True)
class SweepResult:
    """All rows of a sweep, in grid order.

    Attributes:
        grid: the axes swept.
        rows: one row per grid point, ``rows[i].index == i``.
        base: the original scenario's values of the varied keys (for marking it in a plot).
        margin: the margin of the original scenario (or the plan options' override), metres.
        evaluated: grid points computed by this call; the others came from the journal.
        discarded: journal rows that were unreadable or failed their checksum (computed again).
    """

    grid: Grid
    rows: tuple[SweepRow, ...]
    base: tuple[float, ...]
    margin: float
    evaluated: int
    discarded: int = 0

    def column(self, name: str) -> NDArray[np.float64]:
        """A numeric column (a key or a float field) as a float array in grid order; NaN where empty."""
        if name in self.grid.keys:
            k = self.grid.keys.index(name)
            return np.array([row.values[k] for row in self.rows], dtype=float)
        values = [getattr(row, name) for row in self.rows]
        return np.array([np.nan if v is None else float(v) for v in values], dtype=float)

    def counts(self) -> dict[str, int]:
        """How many rows have each status."""
        return {s: sum(row.status == s for row in self.rows) for s in STATUSES}


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_text(result: SweepResult) -> str:
    """The sweep CSV (design.md 6.2): a header, then one row per grid point in grid order."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*result.grid.keys, *RESULT_COLUMNS])
    for row in result.rows:
        writer.writerow([*(repr(v) for v in row.values), *(_cell(getattr(row, c)) for c in RESULT_COLUMNS)])
    return buffer.getvalue()
