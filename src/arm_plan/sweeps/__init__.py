"""Sweeps: many plans over a grid of scenario variants (``arm-plan sweep``, design.md 6.2).

The grid is the product of ``--vary KEY=START:STOP:COUNT`` axes over obstacle centres and radii,
waypoint coordinates, durations, the margin and the arm's link lengths (any number of joints)
and radius (:mod:`.grid`). Every grid point is planned independently, in chunks on local processes or a Dask
cluster (:mod:`.run`, :mod:`.executors`); finished rows go to a journal at once (:mod:`.journal`), so an interrupted
sweep resumes without recomputing them; the result is one :class:`SweepRow` per point in grid
order (:mod:`.result`), written as CSV. The ``arm-plan sweep`` command is in :mod:`arm_plan.cli.sweep`.

Example::

    from arm_plan import load_scenario
    from arm_plan.sweeps import sweep

    result = sweep(load_scenario("report-task3"), ["robot.l1=8:10:5", "robot.l2=8:10:5"], workers=2)
    clear = [row.values for row in result.rows if row.status == "planned" and row.min_clearance >= 0.05]

The names below load lazily, so the command line can register ``sweep`` without importing the
planner.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from arm_plan.sweeps.grid import ARM_KEYS, Axis, Grid, SweepError, parse_vary
    from arm_plan.sweeps.result import RESULT_COLUMNS, SweepResult, SweepRow, csv_text
    from arm_plan.sweeps.run import sweep

_EXPORTS = {
    "ARM_KEYS": "grid",
    "Axis": "grid",
    "Grid": "grid",
    "SweepError": "grid",
    "parse_vary": "grid",
    "RESULT_COLUMNS": "result",
    "SweepResult": "result",
    "SweepRow": "result",
    "csv_text": "result",
    "sweep": "run",
}

__all__ = ["ARM_KEYS", "RESULT_COLUMNS", "Axis", "Grid", "SweepError", "SweepResult", "SweepRow", "csv_text", "parse_vary", "sweep"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'arm_plan.sweeps' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
