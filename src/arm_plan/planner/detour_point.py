"""One link-aware detour point: where the tip can go so that a blocked link clears, for
:mod:`.link_detours` (its module docstring gives the method; the numbers are here).

:func:`detour_point` searches the candidates :math:`x = p + s \\ell u` ring by ring
(:data:`RINGS` times :math:`\\ell = \\max(R, f \\sum L)`, :data:`REACH_FRACTION` = f;
:data:`DIRECTIONS` unit vectors u, the clearance gradient's first, by central differences of step
:data:`GRADIENT_STEP`): the arm clear at x by the margin plus :data:`ROOM` radii, its pieces to the
knots either side routed around the inflated obstacles (:func:`.routing.route_segment`) and
sampled clear (:data:`PIECE_SAMPLES` per straight piece, at most :data:`MAX_SWEPT` candidates'
pieces). Metres and seconds.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from arm_plan.errors import UnreachableError
from arm_plan.planner.graph import segment_distances
from arm_plan.planner.options import TANGENT_TOLERANCE
from arm_plan.planner.routing import RouteVia, route_segment
from arm_plan.scenario import Scenario
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.clearance.engine import ClearanceEngine
    from arm_plan.planner.context import Context

__all__ = [
    "DIRECTIONS",
    "GRADIENT_STEP",
    "MAX_SWEPT",
    "PIECE_SAMPLES",
    "REACH_FRACTION",
    "RINGS",
    "ROOM",
    "Blocker",
    "Choice",
    "clearances_at",
    "detour_point",
    "piece_samples",
]

#: Clearance the arm and the tip keep at the via point beyond the margin, in radii of the
#: blocking obstacle.
ROOM = 0.1
#: Directions tried around the gradient's, evenly spaced.
DIRECTIONS = 16
#: Distances tried from the tip's position at the blocking instant, in units of max(R, f (L1 + L2)).
RINGS = (0.125, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0)
#: The rings' unit is the blocking obstacle's radius, but at least this fraction of the arm's
#: reach (L1 + L2): a small obstacle may need a long detour of the tip to free link 1.
REACH_FRACTION = 0.05
#: Samples per straight piece when the pieces either side of a candidate are swept.
PIECE_SAMPLES = 48
#: Most candidates whose pieces one search samples.
MAX_SWEPT = 64
#: Finite-difference step of the gradient, metres.
GRADIENT_STEP = 1e-5


def clearances_at(engine: ClearanceEngine, points: FloatArray, elbow: ElbowSign) -> FloatArray:
    """``(n, bodies, obstacles)`` clearances in metres with the tip at each of ``points`` (n, 2);
    ``-inf`` for a point out of reach (one batch, point by point only if the batch fails)."""
    try:
        return engine.at_points(points, elbow)[1]
    except UnreachableError:
        out = np.full((points.shape[0], len(engine.bodies), len(engine.obstacles)), -math.inf)
        for i, x in enumerate(points):
            try:
                out[i] = engine.at_points(x, elbow)[1][0]
            except UnreachableError:
                continue
        return out


def _gradient(engine: ClearanceEngine, point: FloatArray, elbow: ElbowSign, body: int, obstacle: int) -> FloatArray | None:
    """Central-difference gradient of body ``body``'s clearance to ``obstacle`` w.r.t. the tip point."""
    steps = GRADIENT_STEP * np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    d = clearances_at(engine, point + steps, elbow)[:, body, obstacle]
    g = np.array([d[0] - d[1], d[2] - d[3]]) / (2 * GRADIENT_STEP)
    return g if np.all(np.isfinite(g)) and float(np.hypot(*g)) > 0 else None


def _reachable(engine: ClearanceEngine, points: FloatArray) -> NDArray[np.bool_]:
    """Points strictly inside the annulus the two links reach (joint limits are left to the IK)."""
    arm = engine.arm
    assert arm is not None
    r = np.hypot(*(points - np.asarray(arm.base, dtype=float)[:2]).T)
    out: NDArray[np.bool_] = (r > arm.min_reach + 1e-6) & (r < arm.reach - 1e-6)
    return out


def piece_samples(points: Sequence[FloatArray]) -> FloatArray:
    """:data:`PIECE_SAMPLES` points per straight piece of the polyline through ``points``, its two
    ends left out (they are knots already judged)."""
    s = np.linspace(0.0, 1.0, PIECE_SAMPLES)[:, np.newaxis]
    return np.concatenate([a + s * (b - a) for a, b in itertools.pairwise(points)])[1:-1]


def _rings(p: FloatArray, g: FloatArray | None, unit: float) -> list[FloatArray]:
    """Per ring of :data:`RINGS` (times ``unit`` metres), the points ``p + s u``: ``u`` the
    gradient's direction first, then :data:`DIRECTIONS` around it in order of angle."""
    base = 0.0 if g is None else math.atan2(g[1], g[0])
    turns = sorted(range(DIRECTIONS), key=lambda j: min(j, DIRECTIONS - j))  # 0, 1, -1, 2, -2, ...
    angles = np.array([base + (j if j <= DIRECTIONS // 2 else j - DIRECTIONS) * 2 * math.pi / DIRECTIONS for j in turns])
    u = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return [p + ring * unit * u for ring in RINGS]


@dataclass(frozen=True)
class Blocker:
    """Where the arm is blocked: the tip ``point`` (metres), body and obstacle indices, the clearance (metres)."""

    point: FloatArray
    body: int
    obstacle: int
    clearance: float


@dataclass(frozen=True)
class Choice:
    """A via point ``x`` (metres), the corners of its two pieces, their sampled clearance (metres)
    and, when that is not above the margin, where it is smallest."""

    x: FloatArray
    first: list[RouteVia]
    second: list[RouteVia]
    swept: float
    blocker: Blocker | None


def detour_point(
    context: Context, before: FloatArray, after: FloatArray, blocker: Blocker, elbow: ElbowSign, inflated: FloatArray, budget: float
) -> Choice | None:
    """The via point replacing the blocked tip position between knots ``before`` and ``after``
    (module docstring): the shortest candidate whose pieces sample clear, searched ring by ring
    up to one ring past the first that holds one; failing that, the candidate whose pieces are
    clearest if that halves the shortfall of ``blocker``. Pieces ``budget`` metres long or longer
    are not considered, nor more than :data:`MAX_SWEPT` candidates' pieces sampled. None: no candidate.
    ``inflated``: per obstacle, its radius for routing the pieces, metres."""
    scenario, engine, margin, wrap = context.scenario, context.engine, context.margin, context.wrap
    radius = scenario.obstacles[blocker.obstacle].scale
    need = margin + ROOM * radius
    assert engine.arm is not None
    unit = max(radius, REACH_FRACTION * sum(engine.arm.link_lengths))
    clear: tuple[float, Choice] | None = None
    partial: Choice | None = None
    extra = 1  # rings searched after the first that holds a clear candidate
    swept_count = 0
    for ring in _rings(blocker.point, _gradient(engine, blocker.point, elbow, blocker.body, blocker.obstacle), unit):
        ring = ring[_reachable(engine, ring)]
        if ring.size:
            d = clearances_at(engine, ring, elbow).reshape(ring.shape[0], -1)
            ring = ring[d.min(axis=1) > need]  # every body, the tip included
        limit = budget if clear is None else min(clear[0], budget)
        ring = ring[np.hypot(*(ring - before).T) + np.hypot(*(after - ring).T) < limit]  # no path through x is shorter
        paths: list[tuple[FloatArray, list[RouteVia], list[RouteVia], float, FloatArray]] = []
        straight_in, straight_out = _straight(before, ring, scenario, inflated), _straight(after, ring, scenario, inflated)
        for i, x in enumerate(ring):
            first = [] if straight_in[i] else _piece(before, x, scenario, inflated, wrap)
            second = [] if straight_out[i] else _piece(x, after, scenario, inflated, wrap)
            if first is None or second is None:
                continue
            path = [
                before,
                *[np.asarray(v.position, dtype=float) for v in first],
                x,
                *[np.asarray(v.position, dtype=float) for v in second],
                after,
            ]
            length = float(np.sum(np.hypot(*np.diff(np.array(path), axis=0).T)))
            samples = piece_samples(path)
            if length < limit and np.all(_reachable(engine, samples)):
                paths.append((x, first, second, length, samples))
        paths = paths[: max(MAX_SWEPT - swept_count, 0)]
        swept_count += len(paths)
        if paths:
            d_all = clearances_at(engine, np.concatenate([q[4] for q in paths]), elbow)
            offset = 0
            for x, first, second, length, samples in paths:
                d = d_all[offset : offset + samples.shape[0]]
                offset += samples.shape[0]
                flat = d.reshape(samples.shape[0], -1)
                worst = int(np.argmin(flat.min(axis=1)))
                swept = float(flat[worst].min())
                if swept > margin:
                    if clear is None or length < clear[0]:
                        clear = (length, Choice(x, first, second, swept, None))
                elif clear is None and (partial is None or swept > partial.swept):
                    b, o = np.unravel_index(int(np.argmin(d[worst])), d.shape[1:])
                    partial = Choice(x, first, second, swept, Blocker(samples[worst], int(b), int(o), swept))
        if clear is not None:
            if extra == 0:
                break
            extra -= 1
        if swept_count >= MAX_SWEPT:
            break
    if clear is not None:
        return clear[1]
    halfway = (blocker.clearance + margin) / 2
    return partial if partial is not None and partial.swept > halfway else None


def _straight(a: FloatArray, ends: FloatArray, scenario: Scenario, inflated: FloatArray) -> NDArray[np.bool_]:
    """Per point of ``ends`` (n, 2), True when the straight piece from ``a`` to it clears every inflated obstacle."""
    centers = np.array([o.center for o in scenario.obstacles], dtype=float).reshape(-1, 2)
    if not len(inflated) or not ends.size:
        return np.ones(ends.shape[0], dtype=bool)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([a, ends.ravel(), centers.ravel()])))))
    gaps = segment_distances(np.broadcast_to(a, ends.shape), ends, centers)
    out: NDArray[np.bool_] = np.all(gaps >= inflated - TANGENT_TOLERANCE * scale, axis=1)
    return out


def _piece(a: FloatArray, b: FloatArray, scenario: Scenario, inflated: FloatArray, wrap: float) -> list[RouteVia] | None:
    """Corners routing ``a -> b`` around the inflated obstacles (none when the straight piece is clear); None: no route."""
    centers = np.array([o.center for o in scenario.obstacles], dtype=float).reshape(-1, 2)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([a, b, centers.ravel()])))))
    tol = TANGENT_TOLERANCE * scale
    if not len(inflated) or np.all(segment_distances(a[np.newaxis], b[np.newaxis], centers)[0] >= inflated - tol):
        return []
    found = route_segment(a.tolist(), b.tolist(), centers, inflated, 1, wrap)
    return list(found[0].vias) if found else None
