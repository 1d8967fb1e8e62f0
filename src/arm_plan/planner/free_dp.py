"""The best path of an arm's free directions through the layers of its search grid.

A step between layers moves a_N by at most :data:`STEP` grid cells (a whole turn wraps) and the
bend by at most one (:mod:`.free_grid`), and may not change a joint limited to one turn by more
than pi (that would cross its limit). Dynamic programming first finds the path whose worst node is
best (max-min), then, among the paths as good, the one of least squared motion.
"""

from __future__ import annotations

import math

import numpy as np

from arm_plan.types import FloatArray

__all__ = ["STEP", "best_path", "crosses"]

#: Largest move of a_N between layers, in grid cells.
STEP = 2


def _wrapped(values: FloatArray) -> FloatArray:
    """``(D + 2 STEP, ...)``: entry j holds ``values[(j - STEP) % D]`` (a whole turn wraps)."""
    return np.concatenate([values[-STEP:], values, values[:STEP]])


def _along_b(values: FloatArray, db: int, fill: float) -> FloatArray:
    """``values`` (D, B) moved by ``db`` bends: entry (i, j) holds ``values[i, j - db]`` (``fill``
    outside)."""
    if db == 0:
        return values
    out = np.full_like(values, fill)
    if db > 0:
        out[:, db:] = values[:, :-db]
    else:
        out[:, :db] = values[:, -db:]
    return out


def _reach(best: FloatArray, bend_steps: tuple[int, ...]) -> FloatArray:
    """``(D, B)`` the best value any allowed step reaches each cell from: the maximum of
    ``best[i - da, j - db]`` over the steps."""
    directions = best.shape[0]
    wrapped = _wrapped(best)
    out = wrapped[:directions].copy()
    for k in range(1, 2 * STEP + 1):
        np.maximum(out, wrapped[k : k + directions], out=out)
    if len(bend_steps) == 1:
        return out
    return np.maximum(np.maximum(_along_b(out, -1, -np.inf), out), _along_b(out, 1, -np.inf))


def _cheapest(cost: FloatArray, bend_steps: tuple[int, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(D, B)`` the least ``cost[i - da, j - db] + da^2 + db^2`` over the steps, and the ``da`` and
    ``db`` of that step (the first in ascending order among equals)."""
    directions = cost.shape[0]
    wrapped = _wrapped(cost)
    least, best_da = np.full(cost.shape, np.inf), np.zeros(cost.shape)
    for da in range(-STEP, STEP + 1):
        moved = wrapped[STEP - da : STEP - da + directions] + da * da
        better = moved < least
        least, best_da = np.where(better, moved, least), np.where(better, da, best_da)
    out, out_da, out_db = np.full(cost.shape, np.inf), np.zeros(cost.shape), np.zeros(cost.shape)
    for db in bend_steps:
        moved = _along_b(least, db, np.inf) + db * db
        better = moved < out
        out, out_db = np.where(better, moved, out), np.where(better, db, out_db)
        out_da = np.where(better, _along_b(best_da, db, 0.0), out_da)
    return out, out_da, out_db


def best_path(scores: FloatArray, margin: float = -math.inf, seams: FloatArray | None = None) -> tuple[list[tuple[int, int]], float, int]:
    """Max-min, then least squared motion among the paths as good: each layer's cell, the worst
    node score, and its layer. No path (when no path reaches a layer above ``margin``): the best
    score reaching that layer (-inf: none at all) and the layer.

    A step moves a_N by at most STEP cells (a whole turn wraps) and the bend by at most one; the
    neighbourhood is a rectangle and the motion cost ``da^2 + db^2`` separable, so both passes run
    one axis at a time. With ``seams`` (:class:`arm_plan.planner.free_grid.Nodes`) a step must also
    keep every joint limited to one turn from changing by more than pi (crossing its limit): then
    each step is its own pass (slower: the caller asks for it only when the path without it crosses
    a limit)."""
    if seams is not None:
        return _best_path_seams(scores, margin, seams)
    layers, directions, bends = scores.shape
    bend_steps = (-1, 0, 1) if bends > 1 else (0,)
    best = scores[0].copy()
    if not best.max() > margin:  # the first layer itself: no path starts
        return [], float(best.max()), 0
    for i in range(1, layers):
        best = np.minimum(_reach(best, bend_steps), scores[i])
        if not best.max() > margin:  # the max-min only decreases: no path can beat the margin
            return [], float(best.max()), i
    bottleneck = float(best.max())
    allowed = scores >= bottleneck
    cost = np.where(allowed[0], 0.0, np.inf)
    back_a = np.zeros((layers, directions, bends))
    back_b = np.zeros((layers, directions, bends))
    for i in range(1, layers):
        least, back_a[i], back_b[i] = _cheapest(cost, bend_steps)
        cost = np.where(allowed[i], least, np.inf)
    cell = np.unravel_index(int(np.argmin(cost)), cost.shape)
    path = [(int(cell[0]), int(cell[1]))]
    for i in range(layers - 1, 0, -1):
        a, b = path[-1]
        path.append(((a - int(back_a[i, a, b])) % directions, b - int(back_b[i, a, b])))
    path.reverse()
    worst = int(np.argmin([scores[i, a, b] for i, (a, b) in enumerate(path)]))
    return path, bottleneck, worst


def _shift(values: FloatArray, da: int, db: int, fill: float) -> FloatArray:
    """``values`` (D, B, ...) moved by ``da`` cells of a_N (wrapping) and ``db`` bends: the entry at
    (i, j) holds ``values[i - da, j - db]`` (``fill`` where j - db is outside)."""
    out = np.roll(values, da, axis=0)
    if db:
        out = np.roll(out, db, axis=1)
        if db > 0:
            out[:, :db] = fill
        else:
            out[:, db:] = fill
    return out


def _best_path_seams(scores: FloatArray, margin: float, seams: FloatArray) -> tuple[list[tuple[int, int]], float, int]:
    """:func:`best_path` where a step may not change a limited joint by more than pi: one pass
    per step (da, db), each masked by that step's seam test."""
    layers, directions, bends = scores.shape
    steps = _steps(bends)
    allowed_steps = []  # per layer i >= 1 and step: (D, B) where the step from layer i - 1 keeps every seam
    for i in range(1, layers):
        allowed_steps.append([np.all(np.abs(seams[i] - _shift(seams[i - 1], da, db, np.nan)) <= math.pi, axis=-1) for da, db in steps])
    best = scores[0].copy()
    if not best.max() > margin:
        return [], float(best.max()), 0
    for i in range(1, layers):
        reach = np.max(
            [np.where(ok, _shift(best, da, db, -np.inf), -np.inf) for (da, db), ok in zip(steps, allowed_steps[i - 1], strict=True)], axis=0
        )
        best = np.minimum(reach, scores[i])
        if not best.max() > margin:
            return [], float(best.max()), i
    bottleneck = float(best.max())
    allowed = scores >= bottleneck
    cost = np.where(allowed[0], 0.0, np.inf)
    back = np.zeros((layers, directions, bends), dtype=np.intp)
    for i in range(1, layers):
        moved = np.array(
            [
                np.where(ok, _shift(cost, da, db, np.inf) + (da * da + db * db), np.inf)
                for (da, db), ok in zip(steps, allowed_steps[i - 1], strict=True)
            ]
        )
        back[i] = np.argmin(moved, axis=0)
        cost = np.where(allowed[i], moved.min(axis=0), np.inf)
    cell = np.unravel_index(int(np.argmin(cost)), cost.shape)
    path = [(int(cell[0]), int(cell[1]))]
    for i in range(layers - 1, 0, -1):
        a, b = path[-1]
        da, db = steps[int(back[i, a, b])]
        path.append(((a - da) % directions, b - db))
    path.reverse()
    worst = int(np.argmin([scores[i, a, b] for i, (a, b) in enumerate(path)]))
    return path, bottleneck, worst


def crosses(path: list[tuple[int, int]], seams: FloatArray | None) -> bool:
    """Whether a step of ``path`` changes a joint limited to one turn by more than pi."""
    if seams is None or len(path) < 2:
        return False
    values = np.array([seams[i, a, b] for i, (a, b) in enumerate(path)])
    return bool(np.any(np.abs(np.diff(values, axis=0)) > math.pi))


def _steps(bends: int) -> list[tuple[int, int]]:
    """Every allowed step (da, db) between layers."""
    return [(da, db) for da in range(-STEP, STEP + 1) for db in ((-1, 0, 1) if bends > 1 else (0,))]
