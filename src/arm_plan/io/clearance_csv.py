"""The clearance CSV (design.md section 4.3): one row per sample time (seconds), the tip point and
joint angles, every (body, obstacle) clearance in metres, the smallest, and extra columns. Numbers
at full precision; non-finite ones are ``nan``, ``inf`` and ``-inf``, which ``numpy.loadtxt`` reads.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.clearance.engine import ClearanceProfile

__all__ = ["profile_csv", "write_csv"]


def profile_csv(profile: ClearanceProfile, extra: Mapping[str, ArrayLike] | None = None) -> str:
    """The clearance CSV (design.md section 4.3) as text.

    Columns ``t,x,y,q1..qN``, one ``clearance_<body>_<obstacle>`` per pair, ``min_clearance``, then
    one column per ``extra`` entry (name -> ``(n,)`` values, in the mapping's order). A point
    end-effector has ``nan`` joint angles ``q1,q2``; ``min_clearance`` is ``inf`` without obstacles.
    """
    n = profile.times.size
    n_obstacles = profile.clearances.shape[2]
    q = np.full((n, 2), np.nan) if profile.q is None else profile.q
    header = ["t", "x", "y", *(f"q{j + 1}" for j in range(q.shape[1]))]
    header += [f"clearance_{body}_{k}" for body in profile.bodies for k in range(n_obstacles)]
    header.append("min_clearance")
    columns = [profile.times[:, None], profile.points, q, profile.clearances.reshape(n, -1), profile.by_time[:, None]]
    for name, values in (extra or {}).items():
        column = np.asarray(values, dtype=float).reshape(-1)
        if column.size != n:
            raise ValueError(f"extra CSV column {name!r} has {column.size} values for {n} rows")
        header.append(name)
        columns.append(column[:, None])
    table = np.hstack(columns)
    lines = [",".join(header)]
    # every number at full precision: repr of a Python float is its shortest round-trip text,
    # ``nan``/``inf``/``-inf`` for non-finite values (twice as fast as a per-cell function)
    lines += [",".join(map(repr, row)) for row in table.tolist()]
    return "\n".join(lines) + "\n"


def write_csv(path: str | Path, profile: ClearanceProfile) -> Path:
    """Write the clearance CSV by the output rules of :mod:`arm_plan.output_files`."""
    from arm_plan.output_files import atomic_write

    return atomic_write(path, profile_csv(profile), option="--csv")
