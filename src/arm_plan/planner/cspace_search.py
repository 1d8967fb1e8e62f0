"""Searches over a two-joint arm's certified cell decomposition (:class:`.cspace_grid.ElbowGrid`).

- :func:`connect`: A* over the leaves from the start configuration's leaf to the goal's, through
  clear leaves and mixed leaves that can still be split; every mixed leaf on the path found is
  split and the search repeats, until a path of clear leaves (a certified joint path) or none,
  then a breadth-first search decides what "none" means (a proof, or undecided at the finest
  level): the rules are in :mod:`.cspace_grid`.
- :func:`segment_clear`: whether a straight joint segment is clear, proven by bisection with the
  bodies' displacement bounds.

Joint angles in radians, clearances in metres.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections import Counter as Tally
from collections import deque

import numpy as np

from arm_plan.planner.cspace_grid import BLOCKED, CLEAR, MIXED, Connection, ElbowGrid, Key, displacement_bound
from arm_plan.types import FloatArray

__all__ = ["connect", "segment_clear"]


def connect(grid: ElbowGrid, start: FloatArray, goal: FloatArray, max_rounds: int = 500) -> Connection:
    """A certified joint path from ``start`` to ``goal`` (joint angles, radians, each clear)
    in this elbow half, or why none: a proof, or not found at the resolution or budget."""
    s, g = grid.wrap(start), grid.wrap(goal)
    for name, q in (("start", s), ("goal", g)):
        if not grid.contains(q):
            return Connection(None, False, reason=f"the {name} configuration is outside the elbow {grid.elbow:+d} half")
    for _ in range(max_rounds):
        if grid.classified > grid.max_cells:
            return Connection(None, False, reason=f"budget of {grid.max_cells} cells spent")
        leaves = _astar(grid, s, g)
        if leaves is None:
            return _no_path(grid, s, g)
        mixed = [k for k in leaves if grid.status[k] == MIXED and k[0] < grid.finest]
        if not mixed:
            path = _polyline(grid, leaves, s, g)
            for end, (a, b) in ((leaves[0], (0, 1)), (leaves[-1], (-1, -2))):
                if grid.status[end] != CLEAR and not segment_clear(grid, path[a], path[b], grid.margin):
                    return Connection(None, False, reason="a waypoint's configuration is within the resolution of an obstacle")
            return Connection(path, False)
        grid.split(mixed)
    return Connection(None, False, reason=f"budget of {max_rounds} refinements spent")


def _astar(grid: ElbowGrid, s: FloatArray, g: FloatArray) -> list[Key] | None:
    """Leaves from ``s``'s to ``g``'s through clear leaves and mixed ones that can still be
    split (A*, centre-to-centre joint distance, the torus distance to ``g`` as heuristic)."""
    start, goal = grid.leaf_at(s), grid.leaf_at(g)
    g1, g2 = float(g[0]), float(g[1])
    turn = 2 * math.pi if grid.periodic else math.inf
    status, finest, centre, neighbours, weight = grid.status, grid.finest, grid.centre, grid.neighbours, grid.weight
    best: dict[Key, float] = {start: 0.0}
    parent: dict[Key, Key] = {}
    heap: list[tuple[float, int, Key]] = [(0.0, 0, start)]
    count = 0
    done: set[Key] = set()
    while heap:
        key = heapq.heappop(heap)[2]
        if key == goal:
            out = [key]
            while out[-1] in parent:
                out.append(parent[out[-1]])
            return out[::-1]
        if key in done:
            continue
        done.add(key)
        x, y = centre(key)
        here, w = best[key], weight[key]
        for other in neighbours(key):
            if other in done:
                continue
            state = status[other]
            if other != goal and not (state == CLEAR or (state == MIXED and other[0] < finest)):
                continue
            ox, oy = centre(other)
            dx = abs(ox - x)
            cost = here + math.hypot(min(dx, turn - dx), oy - y) * (w + weight[other]) / 2
            if cost < best.get(other, math.inf):
                best[other], parent[other] = cost, key
                count += 1
                hx = abs(g1 - ox)
                heapq.heappush(heap, (cost + math.hypot(min(hx, turn - hx), g2 - oy), count, other))
    return None


def _no_path(grid: ElbowGrid, s: FloatArray, g: FloatArray) -> Connection:
    """No path through clear (or splittable) leaves: a proof if no leaf that is not surely
    blocked connects them either, else undecided at the finest level."""
    start, goal = grid.leaf_at(s), grid.leaf_at(g)
    seen = {start}
    queue = deque([start])
    walls: Tally[int] = Tally()
    while queue:
        key = queue.popleft()
        for other in grid.neighbours(key):
            if grid.status[other] == BLOCKED:
                walls[grid.blocker[other]] += 1
            elif other not in seen:
                seen.add(other)
                queue.append(other)
    count = len(grid.engine.obstacles)
    blockers = tuple((grid.engine.bodies[p // count], p % count) for p, _ in walls.most_common())
    if goal in seen:
        undecided = sum(1 for k in seen if grid.status[k] == MIXED)
        return Connection(None, False, blockers, f"{undecided} cells undecided at the finest level separate them")
    return Connection(None, True, blockers, "every motion meets a surely blocked cell")


def _box(grid: ElbowGrid, key: Key) -> tuple[float, float, float, float]:
    (c1, c2), (h1, h2) = grid.centre(key), grid.half(key[0])
    return c1 - h1, c1 + h1, c2 - h2, c2 + h2


def _polyline(grid: ElbowGrid, leaves: list[Key], s: FloatArray, g: FloatArray) -> FloatArray:
    """Joint path through the leaves: the start, then the midpoint of each shared edge and each
    inner leaf's centre, then the goal; joint 1 unwrapped (continuous)."""
    points = [np.array(s, dtype=float)]

    def add(q: tuple[float, float]) -> None:
        last = points[-1]
        d1, d2 = grid.step((float(last[0]), float(last[1])), q)
        points.append(np.array([last[0] + d1, last[1] + d2]))

    for n, (a, b) in enumerate(itertools.pairwise(leaves)):
        ax0, ax1, ay0, ay1 = _box(grid, a)
        ca, cb = grid.centre(a), grid.centre(b)
        d1, _ = grid.step(ca, cb)
        shift = (ca[0] + d1) - cb[0]  # b's box moved by whole turns next to a's
        bx0, bx1, by0, by1 = _box(grid, b)
        bx0, bx1 = bx0 + shift, bx1 + shift
        edge = ((max(ax0, bx0) + min(ax1, bx1)) / 2, (max(ay0, by0) + min(ay1, by1)) / 2)
        if n > 0:
            add(ca)
        add(edge)
    add((float(g[0]), float(g[1])))
    return np.array(points)


def segment_clear(grid: ElbowGrid, qa: FloatArray, qb: FloatArray, threshold: float, max_evaluations: int = 20_000) -> bool:
    """Whether every configuration on the straight joint segment ``qa`` to ``qb`` (radians) has
    every clearance above ``threshold`` metres, proven by bisection: a piece of half-length
    ``(h1, h2)`` radians is clear when its midpoint's clearances minus the bodies' displacement
    bounds exceed the threshold. False when a midpoint is at or below it, or the budget ends."""
    if not grid.engine.obstacles:
        return True
    a, step = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float) - np.asarray(qa, dtype=float)
    lo, hi = np.zeros(1), np.ones(1)
    spent = 0
    while lo.size:
        mid, halfs = (lo + hi) / 2, (hi - lo) / 2
        n = mid.size
        d = grid.engine.distances(a + mid[:, np.newaxis] * step).reshape(n, len(grid.engine.bodies), -1)
        spent += n
        if float(d.min()) <= threshold or spent > max_evaluations:
            return False
        delta = displacement_bound(grid.levers, halfs * abs(step[0]), halfs * abs(step[1]))
        open_ = (d - delta[:, :, np.newaxis]).reshape(n, -1).min(axis=1) <= threshold
        lo, hi = np.concatenate([lo[open_], mid[open_]]), np.concatenate([mid[open_], hi[open_]])
    return True
