"""Link-aware detours: via points where a link, not the tip, sweeps into an obstacle mid-segment.

The routes of :mod:`.routing` go around the obstacles the *tip* meets. A link (any body of the
arm) may still cross an obstacle between two knots while the tip's path is clear. Then the
refinement :class:`LinkDetour` (:mod:`.refinements`) proposes the route with via points where
that happened (:func:`insert_link_via`); the search places and judges it again, up to
:data:`MAX_ATTEMPTS` times: each placement may reveal the next blocking instant.

**Candidates.** Let the blocked attempt have body :math:`b` at clearance :math:`d_{bk} \\le m`
(margin :math:`m`) from obstacle :math:`k` (radius :math:`R`) at time :math:`t`, the tip at
:math:`p = p(t)`. With the tip at :math:`x` and the elbow held, :math:`d_{bk}(x)` is the engine's
clearance (inverse kinematics, then the shadows' distances); its gradient
:math:`g = \\nabla_x d_{bk}(p)` (central differences, step :data:`GRADIENT_STEP` metres) points
where the link clears fastest. The candidates are :math:`x = p + s \\ell u`, ``s`` over
:data:`RINGS`, :math:`\\ell = \\max(R, f (L_1 + L_2))` (:math:`f` = :data:`REACH_FRACTION`: a small
obstacle may need a long detour of the tip to free link 1), and ``u`` over :data:`DIRECTIONS`
unit vectors, the gradient's first, then in order of their angle to it. A candidate counts when

- at :math:`x` every body of the arm and the tip are clear of every obstacle by more than
  :math:`m + \\rho R` (:math:`\\rho` = :data:`ROOM`), and
- the pieces ``P -> x -> N`` to the knots either side (``P``, ``N``: the ends of the route's
  straight piece nearest :math:`p`; a piece that meets an obstacle inflated as for routing is
  routed around it, :func:`.routing.route_segment`, and its corners come along) keep the arm
  clear by more than :math:`m` at :data:`PIECE_SAMPLES` points per straight piece.

The shortest such candidate wins (rings searched up to one past the first that holds one). The
search starts from :math:`p`, and failing that from where the straight piece ``P -> N`` enters
and where it leaves the stretch in which the arm is blocked (sampled): the deepest instant need
not be the best place for the detour. If
none has clear pieces, the candidate whose pieces are clearest is kept if it halves the blocked
attempt's shortfall below the margin, and its own worst sample is treated the same way, up to
:data:`MAX_POINTS` via points per insertion; an insertion whose pieces still sample blocked is
dropped. At most :data:`MAX_SWEPT` candidates' pieces are sampled per search. A candidate
that would make the route's polyline at least ``limit`` (the best plan found so far) is skipped.

**The new route.** The via points go into the scenario segment that holds :math:`t`, between
``P`` and ``N``. Each :class:`~.result.ViaPoint` names the obstacle it was placed for, its
segment, and the side of that obstacle the tip passes (+1 left, seen along the scenario segment,
as for :func:`~.refinements.pinned`'s); ``position == tangent`` as for every routed via point, so
placement moves it along the ray from that obstacle's centre if needed. The
:class:`~.routing.Route` keeps the parent's ``geodesic`` (a lower bound, used only to prune) and
gets its new polyline length and the changed segment's :class:`~.routing.SegmentRoute` (no
arcs: it is not re-cornered).

Cost: per search ``len(RINGS) * DIRECTIONS`` clearances of a single configuration (one batch
per ring) and ``2 * PIECE_SAMPLES`` (more where corners were added) for each of at most
:data:`MAX_SWEPT` candidates, :data:`MAX_POINTS` searches per insertion at most; at most
:data:`MAX_ATTEMPTS` placements per route and elbow, and none unless an insertion sampled clear.
It runs only for a (route, elbow) whose every plain attempt failed because of a body other than
the tip (about 0.1 to 0.3 s when it finds nothing for the two-link arm).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import TIP, ClearanceEngine, Worst
from arm_plan.errors import UnreachableError
from arm_plan.planner.graph import segment_distances
from arm_plan.planner.options import TANGENT_TOLERANCE
from arm_plan.planner.outcome import Attempt
from arm_plan.planner.refinements import Refinement
from arm_plan.planner.routing import Route, RouteVia, SegmentRoute, route_segment
from arm_plan.planner.timing import HOLD_TOLERANCE
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Obstacle, Scenario
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.planner.context import Context

__all__ = [
    "DIRECTIONS",
    "GRADIENT_STEP",
    "MAX_ATTEMPTS",
    "MAX_POINTS",
    "MAX_SWEPT",
    "PIECE_SAMPLES",
    "REACH_FRACTION",
    "RINGS",
    "ROOM",
    "LinkDetour",
    "insert_link_via",
]

#: Most placements one :func:`detour` tries for one route and elbow (one insertion before each).
MAX_ATTEMPTS = 3
#: Most via points one insertion adds where one blocking instant was (corners not counted).
MAX_POINTS = 3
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


def _many(engine: ClearanceEngine, points: FloatArray, elbow: ElbowSign) -> FloatArray:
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
    d = _many(engine, point + steps, elbow)[:, body, obstacle]
    g = np.array([d[0] - d[1], d[2] - d[3]]) / (2 * GRADIENT_STEP)
    return g if np.all(np.isfinite(g)) and float(np.hypot(*g)) > 0 else None


def _reachable(engine: ClearanceEngine, points: FloatArray) -> NDArray[np.bool_]:
    """Points strictly inside the annulus the two links reach (joint limits are left to the IK)."""
    arm = engine.arm
    assert arm is not None
    r = np.hypot(*(points - np.asarray(arm.base, dtype=float)[:2]).T)
    out: NDArray[np.bool_] = (r > arm.min_reach + 1e-6) & (r < arm.reach - 1e-6)
    return out


def _samples(points: Sequence[FloatArray]) -> FloatArray:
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
class _Blocker:
    """Where the arm is blocked: the tip ``point`` (metres), body and obstacle indices, the clearance (metres)."""

    point: FloatArray
    body: int
    obstacle: int
    clearance: float


@dataclass(frozen=True)
class _Choice:
    """A via point ``x`` (metres), the corners of its two pieces, their sampled clearance (metres)
    and, when that is not above the margin, where it is smallest."""

    x: FloatArray
    first: list[RouteVia]
    second: list[RouteVia]
    swept: float
    blocker: _Blocker | None


def _detour_point(
    context: Context, before: FloatArray, after: FloatArray, blocker: _Blocker, elbow: ElbowSign, inflated: FloatArray, budget: float
) -> _Choice | None:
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
    clear: tuple[float, _Choice] | None = None
    partial: _Choice | None = None
    extra = 1  # rings searched after the first that holds a clear candidate
    swept_count = 0
    for ring in _rings(blocker.point, _gradient(engine, blocker.point, elbow, blocker.body, blocker.obstacle), unit):
        ring = ring[_reachable(engine, ring)]
        if ring.size:
            d = _many(engine, ring, elbow).reshape(ring.shape[0], -1)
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
            samples = _samples(path)
            if length < limit and np.all(_reachable(engine, samples)):
                paths.append((x, first, second, length, samples))
        paths = paths[: max(MAX_SWEPT - swept_count, 0)]
        swept_count += len(paths)
        if paths:
            d_all = _many(engine, np.concatenate([q[4] for q in paths]), elbow)
            offset = 0
            for x, first, second, length, samples in paths:
                d = d_all[offset : offset + samples.shape[0]]
                offset += samples.shape[0]
                flat = d.reshape(samples.shape[0], -1)
                worst = int(np.argmin(flat.min(axis=1)))
                swept = float(flat[worst].min())
                if swept > margin:
                    if clear is None or length < clear[0]:
                        clear = (length, _Choice(x, first, second, swept, None))
                elif clear is None and (partial is None or swept > partial.swept):
                    b, o = np.unravel_index(int(np.argmin(d[worst])), d.shape[1:])
                    partial = _Choice(x, first, second, swept, _Blocker(samples[worst], int(b), int(o), swept))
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


def _segment_of(scenario: Scenario, time: float) -> int:
    """Index of the scenario segment that holds ``time`` (seconds; via points keep each segment's duration)."""
    ends = np.cumsum(scenario.durations)
    return min(int(np.searchsorted(ends, time, side="left")), len(ends) - 1)


def _side(a: FloatArray, b: FloatArray, x: FloatArray, centre: FloatArray) -> int:
    """+1 when the path through ``x`` passes left of ``centre`` seen along ``a -> b``, else -1."""
    d = b - a
    cross = d[0] * (centre[1] - x[1]) - d[1] * (centre[0] - x[0])
    return 1 if cross < 0 else -1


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


def _nearest_piece(points: Sequence[FloatArray], p: FloatArray) -> int:
    """Index ``i`` of the straight piece ``points[i] -> points[i + 1]`` nearest ``p``."""
    return int(np.argmin(segment_distances(np.array(points[:-1]), np.array(points[1:]), p[np.newaxis])[:, 0]))


def _seeds(engine: ClearanceEngine, start: FloatArray, end: FloatArray, worst: Worst, elbow: ElbowSign, margin: float) -> list[_Blocker]:
    """Where to start: the blocking instant ``worst``, then where the straight piece ``start -> end``
    enters and leaves the blocked stretch (sampled; the deepest point need not be the best place)."""
    body = engine.bodies.index(worst.body)
    seeds = [_Blocker(np.asarray(worst.point, dtype=float), body, worst.obstacle, worst.clearance)]
    samples = _samples([start, end])
    d = _many(engine, samples, elbow)
    blocked = np.flatnonzero(d.reshape(samples.shape[0], -1).min(axis=1) <= margin)
    for index in dict.fromkeys((int(blocked[0]), int(blocked[-1]))) if blocked.size else ():
        b, o = np.unravel_index(int(np.argmin(d[index])), d.shape[1:])
        seeds.append(_Blocker(samples[index], int(b), int(o), float(d[index, b, o])))
    return seeds


def _free(
    context: Context,
    start: FloatArray,
    end: FloatArray,
    blocker: _Blocker | None,
    segment: tuple[FloatArray, FloatArray],
    elbow: ElbowSign,
    inflated: FloatArray,
    budget: float,
) -> list[RouteVia] | None:
    """The via points (and corners) between knots ``start`` and ``end`` that free the arm from
    ``blocker`` and every blocking sample after it, at most :data:`MAX_POINTS` searches, the
    pieces shorter than ``budget`` metres in all; None if that fails."""
    middle: list[RouteVia] = []
    for _ in range(MAX_POINTS):
        assert blocker is not None
        points = [start, *[np.asarray(v.position, dtype=float) for v in middle], end]
        i = _nearest_piece(points, blocker.point)
        lengths = np.hypot(*np.diff(np.array(points), axis=0).T)
        choice = _detour_point(context, points[i], points[i + 1], blocker, elbow, inflated, budget - float(lengths.sum() - lengths[i]))
        if choice is None:
            return None
        centre = np.asarray(context.scenario.obstacles[blocker.obstacle].center, dtype=float)
        x = RouteVia((float(choice.x[0]), float(choice.x[1])), blocker.obstacle, _side(*segment, choice.x, centre))
        middle[i:i] = [*choice.first, x, *choice.second]
        blocker = choice.blocker
        if blocker is None:
            return middle
    return None


def insert_link_via(context: Context, route: Route, elbow: ElbowSign, worst: Worst, limit: float = math.inf) -> Route | None:
    """``route`` with via points where ``worst`` (a body other than the tip) blocked it, moved to
    where the arm is clear with room, plus any corners their pieces need (module docstring).

    Args:
        context: the plan's scenario, engine (the arm holds ``elbow``, +1 or -1), margin (metres),
            inflation (per obstacle, metres added to its radius for routing the new pieces) and
            wrap (largest arc per corner of those pieces, radians).
        route: the route whose placement was blocked.
        worst: the blocking clearance: time (s), body, obstacle, tip point (m).
        limit: metres; no new route whose polyline is this long or longer (a shorter plan is
            known already).

    Returns:
        The new route, or None when no candidate frees the arm within ``limit``, a new piece has
        no route, or the pieces still sample blocked after :data:`MAX_POINTS` via points; None
        too in a scene with polygon obstacles (the pieces are routed around discs only).
    """
    scenario, engine = context.scenario, context.engine
    if worst.body == TIP or not scenario.obstacles or engine.arm is None:
        return None
    if not all(isinstance(o, Obstacle) for o in scenario.obstacles):
        return None  # the pieces are routed around discs only: no link detours among polygons (yet)
    k = _segment_of(scenario, worst.time)
    a, b = (np.asarray(q, dtype=float) for q in scenario.positions[k : k + 2])
    if float(np.hypot(*(b - a))) <= HOLD_TOLERANCE:
        return None  # a hold: the tip rests, no via point goes in
    before = [v for v in route.vias if v.segment < k]
    inside = [v for v in route.vias if v.segment == k]
    after = [v for v in route.vias if v.segment > k]
    chain = [a, *[np.asarray(v.position, dtype=float) for v in inside], b]
    p = np.asarray(worst.point, dtype=float)
    j = _nearest_piece(chain, p)  # the new via points go between chain[j] and chain[j + 1]
    inflated = np.array([o.radius for o in scenario.obstacles if isinstance(o, Obstacle)], dtype=float) + np.asarray(
        context.inflation, dtype=float
    )
    rest = route.polyline - float(np.hypot(*(chain[j + 1] - chain[j])))  # the route's polyline outside that piece
    middle: list[RouteVia] | None = None
    for blocker in _seeds(engine, chain[j], chain[j + 1], worst, elbow, context.margin):
        middle = _free(context, chain[j], chain[j + 1], blocker, (a, b), elbow, inflated, limit - rest)
        if middle is not None:
            break
    if middle is None:
        return None
    added = [ViaPoint(v.position, v.position, v.obstacle, k, v.side) for v in middle]
    vias = (*before, *inside[:j], *added, *inside[j:], *after)
    knots = [a, *[np.asarray(v.position, dtype=float) for v in vias if v.segment == k], b]
    length = float(np.sum(np.hypot(*np.diff(np.array(knots), axis=0).T)))
    segments = list(route.segments)
    polyline = route.polyline
    if k < len(segments):
        old = segments[k]
        segments[k] = SegmentRoute(
            tuple(RouteVia(v.position, v.obstacle, v.side) for v in vias if v.segment == k), old.geodesic, length, old.key, ()
        )
        polyline += length - old.polyline
    return Route(tuple(vias), route.geodesic, polyline, tuple(segments))


class LinkDetour(Refinement):
    """The last resort of ``"optimal"`` with an arm: while a body other than the tip blocks the
    attempt, the route with link-aware via points (:func:`insert_link_via`, polylines shorter than
    the best plan found), at most :data:`MAX_ATTEMPTS` times."""

    rounds = MAX_ATTEMPTS

    def applies(self, attempt: Attempt) -> bool:
        """A body other than the tip blocked an arm's attempt."""
        rejection = attempt.rejection
        return attempt.elbow is not None and rejection is not None and rejection.worst is not None and rejection.worst.body != TIP

    def propose(self, context: Context, attempt: Attempt, round_: int, limit: float) -> Route | None:
        """The route with link-aware via points where the link was blocked, or None."""
        assert attempt.elbow is not None and attempt.rejection is not None and attempt.rejection.worst is not None
        return insert_link_via(context, attempt.route, attempt.elbow, attempt.rejection.worst, limit)

    def describe(self, label: str, before: Attempt, after: Attempt) -> str:
        """``label`` saying how many via points were added for the arm."""
        return label[:-1] + f"; {len(after.route.vias) - len(before.route.vias)} more via points for the arm]"

    def unchanged(self, label: str, attempt: Attempt, limit: float) -> str:
        """No link-aware via point frees the blocked body (on a path shorter than ``limit`` metres)."""
        assert attempt.rejection is not None and attempt.rejection.worst is not None
        w = attempt.rejection.worst
        shorter = f" on a path shorter than {limit:.6f} m" if math.isfinite(limit) else ""
        return f"{label}: no link-aware via point frees {w.body} from obstacle {w.obstacle} at t = {w.time:.6g} s{shorter}"
