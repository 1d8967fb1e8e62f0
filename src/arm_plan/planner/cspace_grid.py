"""A certified cell decomposition of a two-joint arm's configuration space, one elbow half at a time.

For a two-joint arm the configuration space is a torus :math:`(q_1, q_2)`; one elbow sign is the
half where the relative elbow angle :math:`\\theta_2 = a_2 - a_1` lies in :math:`(0, \\pi)` (or
:math:`(-\\pi, 0)`), bounded by the singular configurations (stretched, folded) that a motion
holding its elbow sign never reaches. :class:`ElbowGrid` covers that half with a quadtree of cells,
each certified by a sound bound:

- **Lipschitz bound.** Between the centre :math:`c` of a cell of half-sizes :math:`(h_1, h_2)`
  radians and any configuration in it, link 1 turns by at most :math:`h_1` and link 2 by at most
  :math:`h_1 + h_2` (:math:`a_2 = s_1 q_1 + s_2 q_2 + \\varphi_2`). A point of body :math:`b`
  with levers :math:`(\\ell_{b,1}, \\ell_{b,2})` (:attr:`ClearanceEngine.levers`: its farthest
  point from joint1's axis for a link-1 body; :math:`L_1` and its farthest point from joint2's axis
  for a link-2 body and the tip) moves by at most
  :math:`\\delta_b = \\ell_{b,1}\\,\\mathrm{chord}(h_1) + \\ell_{b,2}\\,\\mathrm{chord}(h_1 + h_2)`
  metres, :math:`\\mathrm{chord}(x) = 2 \\sin(\\min(x, \\pi) / 2)`. A signed distance between
  convex sets changes by at most the largest displacement of a point of either (support
  functions), so every pair's clearance in the cell lies in :math:`d_{bk}(c) \\pm \\delta_b`.
- **Classification.** With the exact clearances at the centre (:meth:`ClearanceEngine.distances`,
  in batches): *clear* when :math:`\\min_{bk} d_{bk}(c) - \\delta_b > m` (every configuration of
  the closed cell is clear), *blocked* when some :math:`d_{bk}(c) + \\delta_b \\le m` (every
  configuration of the closed cell is blocked), *mixed* otherwise. Mixed cells are split in four
  (a quadtree) down to the finest level, the first whose largest :math:`\\delta_b` is at most the
  stated resolution (1 mm by default).
- **Search** (:func:`arm_plan.planner.cspace_search.connect`): A* over the leaves from the start configuration's leaf to
  the goal's, through clear leaves and mixed leaves that can still be split (a cell's cost grows
  near obstacles, :data:`CLOSE_WEIGHT`, so paths keep some clearance when they can); every mixed
  leaf on the path found is split and the search repeats, until a path of clear
  leaves (a certified joint path) or none. Then a breadth-first search through every leaf not
  surely blocked decides what "none" means: when it does not reach the goal either, every
  continuous motion in this elbow half meets a surely blocked (closed) cell, a **proof** that no
  clear motion exists at any resolution; otherwise only leaves undecided at the finest level
  separate them, and the answer is "not found at this resolution".

The first joint wraps (:math:`q_1` on a circle) when its limits span a whole turn or more,
otherwise the domain is its limit interval; the elbow half must lie within joint 2's limits (else
the grid refuses, :class:`GridUnsupported`). The decomposition is kept per elbow for one plan, so
its segments reuse the certified cells; nothing is cached between plans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.types import FloatArray

__all__ = [
    "BLOCKED",
    "CLEAR",
    "MIXED",
    "Connection",
    "ElbowGrid",
    "GridUnsupported",
    "chord",
    "displacement_bound",
]

#: Cell states.
CLEAR, BLOCKED, MIXED = 0, 1, 2
#: Cells of the root grid across joint 2's half turn (the first joint gets as many per radian).
ROOT_CELLS = 16
#: Deepest quadtree level allowed whatever the resolution asks.
MAX_LEVEL = 16
#: A* prefers clearance: crossing a cell costs its joint distance times 1 + CLOSE_WEIGHT (1 -
#: clearance / comfort), clipped to [1, 1 + CLOSE_WEIGHT], at the cell's centre; the comfort is
#: COMFORT times the arm's reach. The heuristic (joint distance) stays admissible.
CLOSE_WEIGHT = 2.0
COMFORT = 0.05
#: Levels split per refinement of a path's mixed leaves.
SPLIT_DEPTH = 1

Key = tuple[int, int, int]  # (level, i, j): cell i along joint 1, j along joint 2, at that level


class GridUnsupported(Exception):
    """The arm's joint limits do not contain the elbow half (the grid cannot cover it)."""


def chord(angle: FloatArray | float) -> FloatArray:
    """``2 sin(min(angle, pi) / 2)``: the largest distance a point at unit radius moves when turned
    by at most ``angle`` radians."""
    return np.asarray(2.0 * np.sin(np.minimum(np.abs(angle), math.pi) / 2.0), dtype=float)


def displacement_bound(levers: FloatArray, h1: float | FloatArray, h2: float | FloatArray) -> FloatArray:
    """Per body (rows of ``levers``, metres), the largest displacement in metres of any of its points
    between two configurations whose joint angles differ by at most ``h1`` and ``h2`` radians.

    ``h1``, ``h2`` may be arrays ``(n,)``: the result is then ``(n, bodies)``."""
    a1 = np.asarray(h1, dtype=float)
    a2 = np.asarray(h1, dtype=float) + np.asarray(h2, dtype=float)
    return np.asarray(np.multiply.outer(chord(a1), levers[:, 0]) + np.multiply.outer(chord(a2), levers[:, 1]), dtype=float)


@dataclass(frozen=True)
class Connection:
    """What the search decided between two configurations.

    Attributes:
        path: the joint path (``(n, 2)`` radians, the first joint unwrapped: continuous) through
            certified clear leaves from the start to the goal, or None.
        proof: True when no path exists (every motion meets a surely blocked cell).
        blockers: ``(body, obstacle)`` pairs that blocked the cells around the start's reachable
            region, most frequent first (for a proof's message).
        reason: why no path, one line (empty when a path was found).
    """

    path: FloatArray | None
    proof: bool
    blockers: tuple[tuple[str, int], ...] = ()
    reason: str = ""


class ElbowGrid:
    """The quadtree decomposition of one elbow half of a two-joint arm's configuration space.

    Args:
        engine: the clearance engine of the arm and the obstacles (exact clearances in batches).
        elbow: +1 or -1.
        margin: a configuration is clear when every clearance exceeds this, metres.
        resolution: finest cells have every body point within this many metres of where it is at
            the cell's centre (the largest :math:`\\delta_b`), unless :data:`MAX_LEVEL` stops first.
        max_cells: most cells classified (the budget).

    Raises:
        GridUnsupported: joint 2's limits do not contain the elbow half.
    """

    def __init__(self, engine: ClearanceEngine, elbow: int, margin: float, resolution: float = 1e-3, max_cells: int = 400_000):
        arm = engine.arm
        assert arm is not None, "the grid needs an arm"
        self.engine, self.elbow, self.margin, self.max_cells = engine, elbow, margin, max_cells
        self.levers: FloatArray = np.asarray(engine.levers, dtype=float)
        lower, upper = np.asarray(arm.lower, dtype=float), np.asarray(arm.upper, dtype=float)
        self.periodic = bool(upper[0] - lower[0] >= 2 * math.pi)
        low1 = -math.pi if self.periodic else float(lower[0])
        span1 = 2 * math.pi if self.periodic else float(upper[0] - lower[0])
        low2 = self._elbow_interval(arm.axis_signs[1], arm.two_link[1], float(lower[1]), float(upper[1]))
        self.lower = (low1, low2)
        self.span = (span1, math.pi)
        self.root = (max(1, round(ROOT_CELLS * span1 / math.pi)), ROOT_CELLS)
        self.width = (span1 / self.root[0], math.pi / self.root[1])  # root cell sizes, radians
        self.finest = next((lv for lv in range(MAX_LEVEL + 1) if float(np.max(self.delta(lv), initial=0.0)) <= resolution), MAX_LEVEL)
        self.status: dict[Key, int] = {}
        self.blocker: dict[Key, int] = {}  # blocked leaf -> pair index (body * obstacles + obstacle)
        self.weight: dict[Key, float] = {}  # cost per radian of crossing a cell (more near obstacles)
        #: Clearance (metres above the margin) beyond which a cell costs no more than its length.
        self.comfort = COMFORT * arm.reach
        self.internal: set[Key] = set()
        self._adjacent: dict[Key, list[Key]] = {}  # neighbours of a leaf, dropped when one of them splits
        self.classified = 0
        self._classify([(0, i, j) for i in range(self.root[0]) for j in range(self.root[1])])

    def _elbow_interval(self, sign2: int, offsets: tuple[float, float], low: float, high: float) -> float:
        """Lower end of the open q2 interval of length pi of this elbow, inside joint 2's limits."""
        dphi = offsets[1] - offsets[0]
        theta_low = 0.0 if self.elbow > 0 else -math.pi  # theta2 = s2 q2 + dphi in (theta_low, theta_low + pi)
        start = theta_low - dphi if sign2 > 0 else -(theta_low + math.pi) + dphi
        for turns in (0, -1, 1, -2, 2):
            s = start + 2 * math.pi * turns
            if s >= low - 1e-12 and s + math.pi <= high + 1e-12:
                return s
        raise GridUnsupported(f"joint 2's limits [{low:.6g}, {high:.6g}] rad do not contain the elbow {self.elbow:+d} half turn")

    # -- geometry of cells ------------------------------------------------------------------------
    def half(self, level: int) -> tuple[float, float]:
        """Half-sizes (radians) of a cell at ``level``."""
        return self.width[0] / 2 ** (level + 1), self.width[1] / 2 ** (level + 1)

    def delta(self, level: int) -> FloatArray:
        """Per body, the largest displacement (metres) of a point between a cell's centre and any
        configuration of the cell at ``level``."""
        h1, h2 = self.half(level)
        return displacement_bound(self.levers, h1, h2)

    @property
    def cell_size(self) -> float:
        """Largest side of a finest cell, radians."""
        return float(max(self.width) / 2**self.finest)

    @property
    def body_resolution(self) -> float:
        """Largest displacement of any body point within a finest cell from its centre, metres."""
        return float(np.max(self.delta(self.finest), initial=0.0))

    def centre(self, key: Key) -> tuple[float, float]:
        """Joint angles (radians) of a cell's centre."""
        level, i, j = key
        scale = 2**level
        return (self.lower[0] + (i + 0.5) * self.width[0] / scale, self.lower[1] + (j + 0.5) * self.width[1] / scale)

    def wrap(self, q: FloatArray) -> FloatArray:
        """``q`` (2,) with joint 1 by whole turns into the domain (periodic) and joint 2 into the elbow half."""
        out = np.array(q, dtype=float)
        if self.periodic:
            out[0] = self.lower[0] + (out[0] - self.lower[0]) % (2 * math.pi)
        out[1] = self.lower[1] + (out[1] - self.lower[1]) % (2 * math.pi)
        return out

    def contains(self, q: FloatArray) -> bool:
        """Whether ``q`` (already wrapped) lies in the domain."""
        inside1 = self.lower[0] - 1e-12 <= q[0] <= self.lower[0] + self.span[0] + 1e-12
        return bool(inside1 and self.lower[1] < q[1] < self.lower[1] + math.pi)

    def leaf_at(self, q: FloatArray) -> Key:
        """The leaf containing the wrapped configuration ``q``."""
        i = min(max(int((q[0] - self.lower[0]) / self.width[0]), 0), self.root[0] - 1)
        j = min(max(int((q[1] - self.lower[1]) / self.width[1]), 0), self.root[1] - 1)
        key: Key = (0, i, j)
        while key in self.internal:
            level = key[0] + 1
            x = (q[0] - self.lower[0]) / self.width[0] * 2**level
            y = (q[1] - self.lower[1]) / self.width[1] * 2**level
            ci = min(max(int(x) - 2 * key[1], 0), 1)
            cj = min(max(int(y) - 2 * key[2], 0), 1)
            key = (level, 2 * key[1] + ci, 2 * key[2] + cj)
        return key

    # -- classification ---------------------------------------------------------------------------
    def _classify(self, keys: list[Key]) -> None:
        """Classify new leaves in one batch of exact clearances (see the module docstring)."""
        if not keys:
            return
        centres = np.array([self.centre(k) for k in keys], dtype=float)
        levels = np.array([k[0] for k in keys])
        d = self.engine.distances(centres)  # (n, bodies, obstacles)
        n, _, obstacles = d.shape
        self.classified += n
        if obstacles == 0:
            self.status.update(dict.fromkeys(keys, CLEAR))
            self.weight.update(dict.fromkeys(keys, 1.0))
            return
        nearest = d.reshape(n, -1).min(axis=1)
        weights = 1.0 + CLOSE_WEIGHT * np.clip(1.0 - (nearest - self.margin) / self.comfort, 0.0, 1.0)
        self.weight.update(zip(keys, weights.tolist(), strict=True))
        deltas = np.stack([self.delta(int(lv)) for lv in range(int(levels.max()) + 1)])[levels]  # (n, bodies)
        low = (d - deltas[:, :, np.newaxis]).reshape(n, -1).min(axis=1)
        high = (d + deltas[:, :, np.newaxis]).reshape(n, -1)
        worst = np.argmin(high, axis=1)
        blocked = high[np.arange(n), worst] <= self.margin
        for k, key in enumerate(keys):
            if blocked[k]:
                self.status[key] = BLOCKED
                self.blocker[key] = int(worst[k])
            else:
                self.status[key] = CLEAR if low[k] > self.margin else MIXED

    def split(self, keys: list[Key], depth: int = SPLIT_DEPTH) -> None:
        """Split mixed leaves ``keys`` into four, classify the children, and split their mixed
        children again, ``depth`` levels in all (never below the finest level)."""
        for _ in range(depth):
            children: list[Key] = []
            keys = [k for k in keys if self.status.get(k) == MIXED and k[0] < self.finest]
            stale = {other for key in keys for other in self.neighbours(key)}
            for key in stale.union(keys):
                self._adjacent.pop(key, None)
            for key in keys:
                level, i, j = key
                del self.status[key]
                self.internal.add(key)
                children.extend((level + 1, 2 * i + a, 2 * j + b) for a in (0, 1) for b in (0, 1))
            self._classify(children)
            keys = [c for c in children if self.status[c] == MIXED]
            if not keys:
                return

    # -- adjacency --------------------------------------------------------------------------------
    def neighbours(self, key: Key) -> list[Key]:
        """The leaves sharing an edge (or part of one) with leaf ``key``."""
        cached = self._adjacent.get(key)
        if cached is None:
            cached = self._adjacent[key] = self._find_neighbours(key)
        return cached

    def _find_neighbours(self, key: Key) -> list[Key]:
        level, i, j = key
        n1, n2 = self.root[0] << level, self.root[1] << level
        out: list[Key] = []
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            ni, nj = i + di, j + dj
            if not 0 <= nj < n2:
                continue  # the singular boundary of the elbow half
            if not 0 <= ni < n1:
                if not self.periodic:
                    continue
                ni %= n1
            other: Key = (level, ni, nj)
            if other in self.status:
                out.append(other)
            elif other in self.internal:
                out.extend(self._facing(other, -di, -dj))
            else:
                lv, a, b = level, ni, nj
                while (lv, a, b) not in self.status and lv > 0:
                    lv, a, b = lv - 1, a >> 1, b >> 1
                if (lv, a, b) in self.status:
                    out.append((lv, a, b))
        return out

    def _facing(self, key: Key, di: int, dj: int) -> list[Key]:
        """The leaves under internal cell ``key`` touching its side in direction ``(di, dj)``."""
        out: list[Key] = []
        stack = [key]
        a_choices = (1,) if di > 0 else (0,) if di < 0 else (0, 1)
        b_choices = (1,) if dj > 0 else (0,) if dj < 0 else (0, 1)
        while stack:
            level, i, j = stack.pop()
            for a in a_choices:
                for b in b_choices:
                    child: Key = (level + 1, 2 * i + a, 2 * j + b)
                    if child in self.status:
                        out.append(child)
                    elif child in self.internal:
                        stack.append(child)
        return out

    def step(self, a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
        """``b - a`` in joint space with joint 1's whole turns removed (periodic domain)."""
        d1 = b[0] - a[0]
        if self.periodic:
            d1 -= 2 * math.pi * round(d1 / (2 * math.pi))
        return d1, b[1] - a[1]
