"""Link-aware detours: via points where a link, not the tip, sweeps into an obstacle mid-segment.

The routes of :mod:`.routing` go around the obstacles the *tip* meets. A link (any body of the
arm) may still cross an obstacle between two knots while the tip's path is clear. Then the
refinement :class:`LinkDetour` (:mod:`.refinements`) proposes the route with via points where
that happened (:func:`insert_link_via`; one via point at a time:
:func:`.detour_point.detour_point`); the search places and judges it again, up to
:data:`MAX_ATTEMPTS` times: each placement may reveal the next blocking instant.

**Candidates.** Let the blocked attempt have body :math:`b` at clearance :math:`d_{bk} \\le m`
(margin :math:`m`) from obstacle :math:`k` (radius :math:`R`) at time :math:`t`, the tip at
:math:`p = p(t)`. With the tip at :math:`x` and the elbow held, :math:`d_{bk}(x)` is the engine's
clearance (inverse kinematics, then the shadows' distances); its gradient
:math:`g = \\nabla_x d_{bk}(p)` (central differences, step :data:`~.detour_point.GRADIENT_STEP` metres) points
where the link clears fastest. The candidates are :math:`x = p + s \\ell u`, ``s`` over
:data:`~.detour_point.RINGS`, :math:`\\ell = \\max(R, f (L_1 + L_2))` (:math:`f` = :data:`~.detour_point.REACH_FRACTION`: a small
obstacle may need a long detour of the tip to free link 1), and ``u`` over :data:`~.detour_point.DIRECTIONS`
unit vectors, the gradient's first, then in order of their angle to it. A candidate counts when

- at :math:`x` every body of the arm and the tip are clear of every obstacle by more than
  :math:`m + \\rho R` (:math:`\\rho` = :data:`~.detour_point.ROOM`), and
- the pieces ``P -> x -> N`` to the knots either side (``P``, ``N``: the ends of the route's
  straight piece nearest :math:`p`; a piece that meets an obstacle inflated as for routing is
  routed around it, :func:`.routing.route_segment`, and its corners come along) keep the arm
  clear by more than :math:`m` at :data:`~.detour_point.PIECE_SAMPLES` points per straight piece.

The shortest such candidate wins (rings searched up to one past the first that holds one). The
search starts from :math:`p`, and failing that from where the straight piece ``P -> N`` enters
and where it leaves the stretch in which the arm is blocked (sampled): the deepest instant need
not be the best place for the detour. If
none has clear pieces, the candidate whose pieces are clearest is kept if it halves the blocked
attempt's shortfall below the margin, and its own worst sample is treated the same way, up to
:data:`MAX_POINTS` via points per insertion; an insertion whose pieces still sample blocked is
dropped. At most :data:`~.detour_point.MAX_SWEPT` candidates' pieces are sampled per search. A candidate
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
:data:`~.detour_point.MAX_SWEPT` candidates, :data:`MAX_POINTS` searches per insertion at most; at most
:data:`MAX_ATTEMPTS` placements per route and elbow, and none unless an insertion sampled clear.
It runs only for a (route, elbow) whose every plain attempt failed because of a body other than
the tip (about 0.1 to 0.3 s when it finds nothing for the two-link arm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.clearance.engine import TIP, ClearanceEngine, Worst
from arm_plan.planner.detour_point import Blocker, clearances_at, detour_point, piece_samples
from arm_plan.planner.graph import segment_distances
from arm_plan.planner.outcome import Attempt
from arm_plan.planner.refinements import Refinement
from arm_plan.planner.routing import Route, RouteVia, SegmentRoute
from arm_plan.planner.timing import HOLD_TOLERANCE
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Obstacle, Scenario
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.planner.context import Context

__all__ = ["MAX_ATTEMPTS", "MAX_POINTS", "LinkDetour", "insert_link_via"]

#: Most placements :class:`LinkDetour` tries for one route and elbow (one insertion before each).
MAX_ATTEMPTS = 3
#: Most via points one insertion adds where one blocking instant was (corners not counted).
MAX_POINTS = 3


def _segment_of(scenario: Scenario, time: float) -> int:
    """Index of the scenario segment that holds ``time`` (seconds; via points keep each segment's duration)."""
    ends = np.cumsum(scenario.durations)
    return min(int(np.searchsorted(ends, time, side="left")), len(ends) - 1)


def _side(a: FloatArray, b: FloatArray, x: FloatArray, centre: FloatArray) -> int:
    """+1 when the path through ``x`` passes left of ``centre`` seen along ``a -> b``, else -1."""
    d = b - a
    cross = d[0] * (centre[1] - x[1]) - d[1] * (centre[0] - x[0])
    return 1 if cross < 0 else -1


def _nearest_piece(points: Sequence[FloatArray], p: FloatArray) -> int:
    """Index ``i`` of the straight piece ``points[i] -> points[i + 1]`` nearest ``p``."""
    return int(np.argmin(segment_distances(np.array(points[:-1]), np.array(points[1:]), p[np.newaxis])[:, 0]))


def _seeds(engine: ClearanceEngine, start: FloatArray, end: FloatArray, worst: Worst, elbow: ElbowSign, margin: float) -> list[Blocker]:
    """Where to start: the blocking instant ``worst``, then where the straight piece ``start -> end``
    enters and leaves the blocked stretch (sampled; the deepest point need not be the best place)."""
    body = engine.bodies.index(worst.body)
    seeds = [Blocker(np.asarray(worst.point, dtype=float), body, worst.obstacle, worst.clearance)]
    samples = piece_samples([start, end])
    d = clearances_at(engine, samples, elbow)
    blocked = np.flatnonzero(d.reshape(samples.shape[0], -1).min(axis=1) <= margin)
    for index in dict.fromkeys((int(blocked[0]), int(blocked[-1]))) if blocked.size else ():
        b, o = np.unravel_index(int(np.argmin(d[index])), d.shape[1:])
        seeds.append(Blocker(samples[index], int(b), int(o), float(d[index, b, o])))
    return seeds


def _free(
    context: Context,
    start: FloatArray,
    end: FloatArray,
    blocker: Blocker | None,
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
        choice = detour_point(context, points[i], points[i + 1], blocker, elbow, inflated, budget - float(lengths.sum() - lengths[i]))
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
