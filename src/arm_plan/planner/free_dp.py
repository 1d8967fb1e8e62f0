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


class _Moves:
    """Index arrays moving a layer's values (DIRECTIONS, bends) by every allowed step at once."""

    def __init__(self, directions: int, bends: int) -> None:
        self.bend_step = 1 if bends > 1 else 0
        self.da = np.arange(-STEP, STEP + 1)
        self.db = np.arange(-self.bend_step, self.bend_step + 1)
        self.rows = (np.arange(directions)[None, :] - self.da[:, None]) % directions  # (2 STEP + 1, D): wraps
        self.columns = np.arange(bends)[None, :] - self.db[:, None] + self.bend_step  # into a padded column axis

    def along_a(self, values: FloatArray) -> FloatArray:
        """``(2 STEP + 1, D, B)``: entry d holds ``values[i - da_d]`` (a whole turn wraps)."""
        out: FloatArray = values[self.rows]
        return out

    def along_b(self, values: FloatArray, fill: float) -> FloatArray:
        """``(2 w + 1, D, B)``: entry e holds ``values[:, j - db_e]`` (``fill`` outside)."""
        if not self.bend_step:
            return values[np.newaxis]
        edge = np.full((values.shape[0], self.bend_step), fill, dtype=values.dtype)
        padded = np.concatenate([edge, values, edge], axis=1)
        return np.moveaxis(padded[:, self.columns], 1, 0)


def best_path(scores: FloatArray, margin: float = -math.inf, seams: FloatArray | None = None) -> tuple[list[tuple[int, int]], float, int]:
    """Max-min, then least squared motion among the paths as good: each layer's cell, the worst
    node score, and its layer. No path (when no path reaches a layer above ``margin``): the best
    score reaching that layer (-inf: none at all) and the layer.

    A step moves a_N by at most STEP cells (a whole turn wraps) and the bend by at most one; the
    neighbourhood is a rectangle and the motion cost ``da^2 + db^2`` separable, so both passes run
    one axis at a time. With ``seams`` (:class:`arm_plan.planner.free_grid.Nodes`) a step must also keep every joint limited
    to one turn from changing by more than pi (crossing its limit): then each step is its own pass
    (slower: the caller asks for it only when the path without it crosses a limit)."""
    if seams is not None:
        return _best_path_seams(scores, margin, seams)
    layers, directions, bends = scores.shape
    moves = _Moves(directions, bends)
    best = scores[0].copy()
    if not best.max() > margin:  # the first layer itself: no path starts
        return [], float(best.max()), 0
    for i in range(1, layers):
        best = np.minimum(moves.along_b(moves.along_a(best).max(axis=0), -np.inf).max(axis=0), scores[i])
        if not best.max() > margin:  # the max-min only decreases: no path can beat the margin
            return [], float(best.max()), i
    bottleneck = float(best.max())
    allowed = scores >= bottleneck
    cost = np.where(allowed[0], 0.0, np.inf)
    da_cost = (moves.da**2)[:, None, None]
    db_cost = (moves.db**2)[:, None, None]
    back_a = np.zeros((layers, directions, bends), dtype=np.intp)
    back_b = np.zeros((layers, directions, bends), dtype=np.intp)
    rows, columns = np.arange(directions)[:, None], np.arange(bends)[None, :]
    for i in range(1, layers):
        along_a = moves.along_a(cost) + da_cost
        first = np.argmin(along_a, axis=0)
        along_b = moves.along_b(np.min(along_a, axis=0), np.inf) + db_cost
        back_b[i] = np.argmin(along_b, axis=0)
        back_a[i] = moves.along_b(first, 0)[back_b[i], rows, columns]
        cost = np.where(allowed[i], np.min(along_b, axis=0), np.inf)
    cell = np.unravel_index(int(np.argmin(cost)), cost.shape)
    path = [(int(cell[0]), int(cell[1]))]
    for i in range(layers - 1, 0, -1):
        a, b = path[-1]
        db = int(moves.db[back_b[i, a, b]])
        da = int(moves.da[back_a[i, a, b]])
        path.append(((a - da) % directions, b - db))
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
