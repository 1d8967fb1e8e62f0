"""The free directions of an arm of 3 or more joints, chosen along the whole motion to stay clear.

The tip's trajectory p(t) is planned first (:mod:`.chain_plan`). This module chooses the
directions f(t) = (a_3, ..., a_N) of links 3..N (:mod:`arm_plan.robot.planar`). The goals are:
every body clear of the obstacles, the joints inside their limits, links 1 and 2 away from their
singularity, and f continuous, so that no joint ever jumps.

**Family.** The last link's direction a_N is searched on a grid over a whole turn:
:data:`DIRECTIONS` angles (5 degrees apart) for N = 3, :data:`CHAIN_DIRECTIONS` (10 degrees) for
N >= 4. For N >= 4 the links 3..N also bend as an arc, :math:`a_k = a_N - (N - k)
\\kappa`, with the bend :math:`\\kappa` on :data:`BENDS` values in [-:data:`MAX_BEND`,
:data:`MAX_BEND`] / (N - 3) rad, so that link 3 turns at most MAX_BEND from the last link. For N = 4
that covers the pairs (a_3, a_4) with |a_3 - a_4| <= MAX_BEND at the grid's resolution (not link 4
folded back over link 3). For more joints it is a two-parameter
slice of the N - 2 free directions. So the search is not complete for N >= 4 (docs/design.md 7).

Each layer (a time) has its grid turned by an offset. At a waypoint with an ``orientation`` the
offset puts a grid line exactly on it, and only that column is allowed. Between such waypoints
the offsets are interpolated linearly in time, so the columns of one layer continue into the next.

**Search.** Layers sit at the tip trajectory's knots and between them, at most
:data:`LAYER_DT` s apart. Each node (a layer, a grid cell) scores its configuration's smallest
clearance, capped at :data:`COMFORT` m because more room is not wanted beyond it (smoothness is).
A node scores -inf where the wrist is out of reach, links 1 and 2 are near straight or folded, or
some joint is not inside its limits with room to spare (:data:`TRIES`: the strict rule first). A
step between layers moves a_N by at most :data:`STEP` grid cells and the bend by at most one, and
may not change a joint limited to one turn by more than pi (that would cross its limit). Dynamic
programming first finds the path whose worst node is best (max-min), then, among the paths as
good, the one of least squared motion. Its corners are rounded off by a smoothing filter when the
smoothed path keeps the rule and most of its clearance. The path's values become the knots of
:class:`arm_plan.robot.motion.FreeDirections`, with the trajectory's order, velocities by central
differences (zero at the ends) and, for order >= 5, accelerations likewise. The caller checks the
whole motion: a node's clearance says nothing about what happens between layers.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import FreeDirections
from arm_plan.robot.planar import two_link
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import ElbowSign, FloatArray

__all__ = ["COMFORT", "FreeSearch", "choose_free_directions", "layer_times"]

#: Grid of a_N: this many directions over a whole turn (5 degrees apart) for N = 3 ...
DIRECTIONS = 72
#: ... and this many (10 degrees apart) for N >= 4, where every one has BENDS bends.
CHAIN_DIRECTIONS = 36
#: Bends kappa (N >= 4) on this many values in [-MAX_BEND, MAX_BEND] / (N - 3) radians.
BENDS = 9
MAX_BEND = 1.2
#: Clearance in metres beyond which a node is as good as any.
COMFORT = 1.0
#: Per try, (|sin(a_2 - a_1)| below which links 1 and 2 count as singular, radians a joint keeps
#: from its limits): the first is tried first (joint speeds stay within about |wrist speed| /
#: (L 0.3), and a joint limited to one turn cannot cross its seam between layers), the second if
#: no path keeps the first.
TRIES = ((0.3, 0.2), (0.1, 0.05))
#: Largest move of a_N between layers, in grid cells.
STEP = 2
#: Passes of the smoothing filter over the grid path, and the share of its worst clearance the
#: smoothed path must keep (else fewer passes).
SMOOTHING = 16
SMOOTH_KEEP = 0.9
#: Largest time between layers, seconds.
LAYER_DT = 0.15


def _directions(count: int) -> int:
    """Grid size of a_N for ``count`` = N - 2 free links."""
    return DIRECTIONS if count == 1 else CHAIN_DIRECTIONS


class FreeSearch(NamedTuple):
    """The free directions chosen for one elbow sign.

    Attributes:
        free: the free directions over the trajectory's time; None when no continuous choice keeps
            every layer feasible and above the margin.
        worst: the smallest node clearance along the chosen path (capped at :data:`COMFORT`),
            metres; without a path, the best any path reaches up to ``time`` (-inf: none is
            feasible there).
        time: when that node is, seconds (without a path: the first layer no path reaches above
            the margin).
    """

    free: FreeDirections | None
    worst: float
    time: float


def layer_times(trajectory: Trajectory, density: int = 1) -> FloatArray:
    """The trajectory's knots and, between each pair, times at most ``LAYER_DT / density`` s apart."""
    knots = trajectory.knots
    parts = [np.linspace(a, b, max(2, math.ceil((b - a) * density / LAYER_DT) + 1))[:-1] for a, b in itertools.pairwise(knots)]
    return np.concatenate([*parts, knots[-1:]])


def _offsets(times: FloatArray, fixed: dict[int, float], cell: float) -> FloatArray:
    """Per layer, the grid's turn (radians): an orientation on a grid line where one is given,
    linear in time between, constant before the first and after the last."""
    if not fixed:
        return np.zeros(times.size)
    index = sorted(fixed)
    raw = np.array([(fixed[i] + math.pi) % cell for i in index])
    unwrapped = np.concatenate([[raw[0]], raw[0] + np.cumsum((np.diff(raw) + cell / 2) % cell - cell / 2)])
    out: FloatArray = np.interp(times, times[index], unwrapped)
    return out


def _grid(count: int, offset: float) -> FloatArray:
    """``(directions, bends, N - 2)`` one layer's free directions (bends = 1 for N = 3)."""
    directions = _directions(count)
    last = -math.pi + offset + np.arange(directions) * (2 * math.pi / directions)
    bends = np.zeros(1) if count == 1 else np.linspace(-MAX_BEND, MAX_BEND, BENDS) / (count - 1)
    behind = np.arange(count)[::-1]  # links 3..N: N - k bends behind the last
    return np.asarray(last[:, None, None] - bends[None, :, None] * behind[None, None, :], dtype=float)


class _Nodes(NamedTuple):
    """Every node of one elbow sign: its capped clearance (-inf where links 1 and 2 cannot reach
    the wrist or some joint cannot be inside its limits), ``|sin(a_2 - a_1)|`` and the joints'
    smallest room to their limits (radians), each ``(layers, directions, bends)``; ``seams``:
    ``(layers, directions, bends, k)`` the angles of the k joints limited to one turn or less, in
    [lower, lower + 2 pi) (a step between layers may not change one by more than pi: it would cross
    the limit), or None when no joint is so limited."""

    clearance: FloatArray
    sine: FloatArray
    room: FloatArray
    seams: FloatArray | None = None

    def scores(self, rule: tuple[float, float]) -> FloatArray:
        """The clearances of the nodes that keep ``rule`` = (smallest sine, room), -inf elsewhere."""
        keep = (self.sine >= rule[0]) & (self.room >= rule[1])
        return np.where(keep, self.clearance, -np.inf)


def _room(arm: Arm, q: FloatArray) -> FloatArray:
    """``(n,)`` the smallest room (radians) any joint has to its limits, after the best whole turn
    of each (negative: outside them); ``q`` wrapped into [-pi, pi)."""
    room = np.full(q.shape[0], np.inf)
    for j in range(arm.dof):
        low, high = float(arm.lower[j]), float(arm.upper[j])
        best = np.full(q.shape[0], -np.inf)
        for turns in (0, -1, 1, -2, 2):
            value = q[:, j] + 2 * math.pi * turns
            best = np.maximum(best, np.minimum(value - low, high - value))
        room = np.minimum(room, best)
    return room


def _nodes(engine: ClearanceEngine, points: FloatArray, grids: FloatArray, elbow: ElbowSign) -> _Nodes:
    """:class:`_Nodes` of the layers' tips ``points`` (layers, 2) and free directions ``grids``
    (layers, directions, bends, N - 2): the distances only where the loosest rule of
    :data:`TRIES` holds."""
    arm = engine.arm
    assert arm is not None
    layers, directions, bends, count = grids.shape
    free = grids.reshape(-1, count)
    tips = np.repeat(points, directions * bends, axis=0)
    planar = arm.planar
    w = planar.wrist(tips, free)
    l1, l2 = planar.lengths[0], planar.lengths[1]
    cosine = ((w[:, 0] - planar.axes[0, 0]) ** 2 + (w[:, 1] - planar.axes[0, 1]) ** 2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    sine = np.where(np.abs(cosine) < 1.0, np.sqrt(np.clip(1.0 - cosine * cosine, 0.0, 1.0)), -1.0)
    a1, a2 = two_link(planar, w, elbow)
    q = planar.joints_from_angles(np.concatenate([a1[:, None], a2[:, None], free], axis=1))
    q = q - 2 * math.pi * np.floor((q + math.pi) / (2 * math.pi))
    room = _room(arm, q)
    loose = min(TRIES)
    ok: NDArray[np.bool_] = (sine >= loose[0]) & (room >= loose[1])
    clearance = np.where(ok, COMFORT, -np.inf)
    if np.any(ok) and engine.obstacles:  # without obstacles every feasible node is comfortable
        distances = engine._distances(q[ok], tips[ok], exact_below=COMFORT)
        clearance[ok] = np.minimum(distances.reshape(int(ok.sum()), -1).min(axis=1), COMFORT)
    shape = (layers, directions, bends)
    limited = np.flatnonzero(arm.upper - arm.lower < 2 * math.pi + 1e-9)
    seams = None
    if limited.size:
        low = arm.lower[limited]
        seams = (low + np.mod(q[:, limited] - low, 2 * math.pi)).reshape(*shape, limited.size)
    return _Nodes(clearance.reshape(shape), sine.reshape(shape), room.reshape(shape), seams)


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


def _best_path(scores: FloatArray, margin: float = -math.inf, seams: FloatArray | None = None) -> tuple[list[tuple[int, int]], float, int]:
    """Max-min, then least squared motion among the paths as good: each layer's cell, the worst
    node score, and its layer. No path (when no path reaches a layer above ``margin``): the best
    score reaching that layer (-inf: none at all) and the layer.

    A step moves a_N by at most STEP cells (a whole turn wraps) and the bend by at most one; the
    neighbourhood is a rectangle and the motion cost ``da^2 + db^2`` separable, so both passes run
    one axis at a time. With ``seams`` (:class:`_Nodes`) a step must also keep every joint limited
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
    """:func:`_best_path` where a step may not change a limited joint by more than pi: one pass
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


def _crosses(path: list[tuple[int, int]], seams: FloatArray | None) -> bool:
    """Whether a step of ``path`` changes a joint limited to one turn by more than pi."""
    if seams is None or len(path) < 2:
        return False
    values = np.array([seams[i, a, b] for i, (a, b) in enumerate(path)])
    return bool(np.any(np.abs(np.diff(values, axis=0)) > math.pi))


def _steps(bends: int) -> list[tuple[int, int]]:
    """Every allowed step (da, db) between layers."""
    return [(da, db) for da in range(-STEP, STEP + 1) for db in ((-1, 0, 1) if bends > 1 else (0,))]


def _interpolate(times: FloatArray, values: FloatArray, order: int) -> FreeDirections:
    """Piecewise polynomials of ``order`` through ``values`` (m, N - 2) at ``times``: central
    differences for velocity (zero at the ends), likewise acceleration for order >= 5."""
    if order < 3:
        return FreeDirections.through(times, values, np.zeros((0, *values.shape)))
    velocity = np.zeros_like(values)
    velocity[1:-1] = (values[2:] - values[:-2]) / (times[2:] - times[:-2])[:, None]
    derivatives = [velocity]
    if order >= 5:
        acceleration = np.zeros_like(values)
        acceleration[1:-1] = (velocity[2:] - velocity[:-2]) / (times[2:] - times[:-2])[:, None]
        derivatives.append(acceleration)
    derivatives += [np.zeros_like(values)] * ((order + 1) // 2 - 1 - len(derivatives))
    return FreeDirections.through(times, values, np.array(derivatives))


def choose_free_directions(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: ElbowSign,
    orientations: dict[float, float],
    margin: float = 0.0,
    density: int = 1,
) -> FreeSearch:
    """The free directions along ``trajectory`` (the tip's, seconds and metres) for ``elbow``.

    Args:
        engine: the arm's clearance engine (its arm has 3 or more joints).
        trajectory: the tip's trajectory.
        elbow: the elbow sign of links 1 and 2.
        orientations: waypoint time (seconds, a knot of the trajectory) -> the last link's direction
            there (radians).
        margin: the clearance to exceed, metres: the first of :data:`TRIES` whose best path
            exceeds it is kept (else the best of them).
        density: layers per :data:`LAYER_DT` seconds.
    """
    assert engine.arm is not None and engine.arm.dof >= 3
    times = layer_times(trajectory, density)
    fixed = {int(np.argmin(np.abs(times - t))): angle for t, angle in orientations.items()}
    count = engine.arm.dof - 2
    directions = _directions(count)
    cell = 2 * math.pi / directions
    offsets = _offsets(times, fixed, cell)
    grids = np.stack([_grid(count, float(offset)) for offset in offsets])
    points = trajectory.position(times)
    tries = []
    nodes = _nodes(engine, points, grids, elbow)
    for rule in TRIES:
        scores = nodes.scores(rule)
        for i, angle in fixed.items():  # only the column on the orientation
            column = round(float(angle + math.pi - offsets[i]) / cell) % directions
            keep = scores[i, column].copy()
            scores[i] = -np.inf
            scores[i, column] = keep
        found = _best_path(scores, margin)
        if found[0] and _crosses(found[0], nodes.seams):  # rare: only then the slower, seam-aware pass
            found = _best_path(scores, margin, nodes.seams)
        tries.append((*found, rule))
        if tries[-1][0]:
            break
    path, worst, layer, rule = max(tries, key=lambda t: t[1])
    if not path:
        return FreeSearch(None, worst, float(times[layer]))
    values = np.array([grids[i, a, b] for i, (a, b) in enumerate(path)])
    values = np.unwrap(values, axis=0)
    for i, angle in fixed.items():  # exactly the orientation (the grid line holds it to rounding)
        values[i, -1] = angle + 2 * math.pi * round((values[i, -1] - angle) / (2 * math.pi))
    values = _smoothed(engine, points, values, elbow, set(fixed), rule, min(worst, COMFORT))
    return FreeSearch(_interpolate(times, values, trajectory.order), worst, float(times[layer]))


def _smoothed(
    engine: ClearanceEngine,
    points: FloatArray,
    values: FloatArray,
    elbow: ElbowSign,
    fixed: set[int],
    rule: tuple[float, float],
    worst: float,
) -> FloatArray:
    """The grid path ``values`` (layers, N - 2) with its corners rounded off: :data:`SMOOTHING`
    passes of ``(v[i-1] + 2 v[i] + v[i+1]) / 4`` on every layer but the ends and the oriented
    ones, kept only if every layer still keeps ``rule`` and a clearance of at least
    ``SMOOTH_KEEP * worst``; else half as many passes, down to none (the grid path itself)."""
    inner = np.array([i for i in range(1, values.shape[0] - 1) if i not in fixed], dtype=np.intp)
    passes = SMOOTHING
    while passes and inner.size:
        smooth = values.copy()
        for _ in range(passes):
            smooth[inner] = (smooth[inner - 1] + 2 * smooth[inner] + smooth[inner + 1]) / 4
        scores = _nodes(engine, points, smooth[:, None, None, :], elbow).scores(rule)
        if float(scores.min()) >= SMOOTH_KEEP * worst:
            return smooth
        passes //= 2
    return values
