"""Refinements: retry tactics that map a failed attempt (a route, an elbow, its rejection) to a new route.

The search (:func:`~.search.plan`) places each route; when the placement fails, the strategy's
refinements (:class:`Tactics`) run in order, each for up to :attr:`Refinement.rounds` rounds
while it :meth:`~Refinement.applies`: it proposes a new route, the context places it, and the new
attempt replaces the failed one (only when clear, for a refinement that keeps failures out). A
refinement never places anything itself and never calls back into the search.

- :class:`Recorner` (``"optimal"``, smooth mode): the smooth curve cuts the corners; more via
  points (arcs of 1/2, then 1/3 of the usual width) hold it closer to the geodesic, each probed.
- :class:`FullPlacement` (``"optimal"``, smooth mode): after a probe, the route placed with the
  full outward search.
- :class:`Pin` (``"optimal"``, smooth mode): the curve of a segment without via points bulges into
  the obstacle that blocked the tip: a via point at the segment's point nearest it pins the curve.
- :class:`TangentPin` (``"seed"``, ``"bisect"``): a straight segment without via points that is
  tangent to an obstacle inflated by the margin (touching it, or within :data:`TANGENT_BAND` of it
  either side), when the judge found that obstacle blocking, goes around it: a via point at the
  intersection of the tangents from the segment's ends to that circle widened by twice the band.
- :class:`~.link_detours.LinkDetour` (``"optimal"`` with an arm, a last resort once every route and
  elbow has been tried): via points where a link, not the tip, was blocked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.clearance.engine import TIP
from arm_plan.geometry.tangents import point_segment_distance, via_candidates
from arm_plan.planner.outcome import Attempt, Placement
from arm_plan.planner.routing import Route, recorner
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Obstacle, Scenario

if TYPE_CHECKING:
    from arm_plan.planner.context import Context

__all__ = ["TANGENT_BAND", "FullPlacement", "Pin", "Recorner", "Refinement", "Tactics", "TangentPin", "refine"]

#: ``"seed"`` and ``"bisect"`` treat a straight segment passing within this of an obstacle inflated
#: by the margin (either side) as blocked by it when that obstacle blocks the attempt, metres: the
#: bisection's own resolution.
TANGENT_BAND = 1e-6


class Refinement:
    """A retry tactic: from a failed attempt, a new route (or None).

    Attributes:
        rounds: most new routes proposed in a row.
        probe: the new route is placed as a probe (given up at once if its start is blocked).
        replaces: a failed new attempt replaces the old one (else only a clear one does).
        chained: a round that proposes nothing ends the rounds (else the next round is tried).
    """

    rounds: int = 1
    probe: bool = False
    replaces: bool = True
    chained: bool = True

    def applies(self, attempt: Attempt) -> bool:
        """Whether this tactic may help ``attempt`` (it is rejected, for the reason it addresses)."""
        return attempt.rejection is not None

    def propose(self, context: Context, attempt: Attempt, round_: int, limit: float) -> Route | None:
        """The new route for round ``round_``, or None; ``limit``: metres no new route's polyline
        should reach (the shortest plan found so far)."""
        raise NotImplementedError

    def describe(self, label: str, before: Attempt, after: Attempt) -> str:
        """The label of the refined attempt, from the original's ``label``."""
        return label

    def unchanged(self, label: str, attempt: Attempt, limit: float) -> str:
        """Why nothing was proposed for ``attempt`` (labelled ``label``)."""
        return f"{label}: {attempt.rejection.reason if attempt.rejection else 'clear'}"


@dataclass(frozen=True)
class Tactics:
    """A strategy's retry tactics for one plan: whether the first placement is a probe, the
    refinements tried at once on a failed attempt, and those kept for last (after every route and
    elbow has been tried, pruned by the best plan found by then)."""

    opening_probe: bool = False
    refinements: tuple[Refinement, ...] = ()
    last_resort: tuple[Refinement, ...] = ()


def refine(context: Context, attempt: Attempt, refinements: tuple[Refinement, ...], limit: float = math.inf) -> Attempt:
    """``attempt`` after every refinement in turn (the same object when none changed it)."""
    for tactic in refinements:
        for round_ in range(tactic.rounds):
            if not tactic.applies(attempt):
                break
            route = tactic.propose(context, attempt, round_, limit)
            if route is None:
                if tactic.chained:
                    break
                continue
            tried = context.attempt(route, attempt.elbow, tactic.probe)
            if tactic.replaces or isinstance(tried.outcome, Placement):
                attempt = tried
    return attempt


class Recorner(Refinement):
    """More via points, arcs of 1/2 then 1/3 of the strategy's width, each probed; kept only if clear."""

    rounds = 2
    probe = True
    replaces = False
    chained = False
    factors = (2, 3)

    def propose(self, context: Context, attempt: Attempt, round_: int, limit: float) -> Route | None:
        """The route re-cornered finer, if that adds via points."""
        finer = recorner(context.scenario, attempt.route, context.inflation, context.wrap / self.factors[round_])
        return finer if finer is not None and len(finer.vias) > len(attempt.route.vias) else None


class FullPlacement(Refinement):
    """The same route placed again with the full outward search (after a probe)."""

    def propose(self, context: Context, attempt: Attempt, round_: int, limit: float) -> Route | None:
        """The route itself."""
        return attempt.route


class Pin(Refinement):
    """A via point on the straight segment nearest the obstacle that blocked the tip (twice at most)."""

    rounds = 2

    def applies(self, attempt: Attempt) -> bool:
        """A tip blocked by an obstacle."""
        rejection = attempt.rejection
        return rejection is not None and rejection.worst is not None and rejection.worst.body == TIP

    def propose(self, context: Context, attempt: Attempt, round_: int, limit: float) -> Route | None:
        """:func:`pinned` at the blocking obstacle."""
        assert attempt.rejection is not None and attempt.rejection.worst is not None
        return pinned(context.scenario, attempt.route, attempt.rejection.worst.obstacle)


def pinned(scenario: Scenario, route: Route, obstacle: int) -> Route | None:
    """``route`` with one more via point on the straight segment without via points that passes
    nearest ``obstacle``, at its point nearest the obstacle: the smooth curve must go through it
    (placement then moves it away from the obstacle if needed). None if no such segment."""
    c = np.asarray(scenario.obstacles[obstacle].center, dtype=float)
    used = {v.segment for v in route.vias}
    best: tuple[float, int, np.ndarray] | None = None
    for k in range(len(scenario.waypoints) - 1):
        a, b = (np.asarray(p, dtype=float) for p in scenario.positions[k : k + 2])
        ab = b - a
        length2 = float(ab @ ab)
        if k in used or length2 <= 0:
            continue
        t = min(max(float((c - a) @ ab) / length2, 0.05), 0.95)
        p = a + t * ab
        d = float(np.hypot(*(p - c)))
        if best is None or d < best[0]:
            best = (d, k, p)
    if best is None:
        return None
    _, k, p = best
    a, b = (np.asarray(q, dtype=float) for q in scenario.positions[k : k + 2])
    cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    via = ViaPoint((float(p[0]), float(p[1])), (float(p[0]), float(p[1])), obstacle, k, -1 if cross > 0 else 1)
    return _with(route, [via])


def _with(route: Route, added: list[ViaPoint]) -> Route:
    """``route`` with ``added`` via points, each in its segment (stable: the order within a segment kept)."""
    vias = sorted([*route.vias, *added], key=lambda v: v.segment)
    return Route(tuple(vias), route.geodesic, route.polyline, route.segments)


class TangentPin(Refinement):
    """``"seed"``/``"bisect"``: a via point around an obstacle that a straight segment without via
    points is tangent to (module docstring), twice at most."""

    rounds = 2

    def applies(self, attempt: Attempt) -> bool:
        """Blocked by an obstacle (by any body: with an arm, the last link ends at the tip, and its
        clearance is the tip's or less)."""
        rejection = attempt.rejection
        return rejection is not None and rejection.worst is not None

    def propose(self, context: Context, attempt: Attempt, round_: int, limit: float) -> Route | None:
        """The route with a via point around the blocking obstacle on the tangent segment, or None."""
        assert attempt.rejection is not None and attempt.rejection.worst is not None
        k = attempt.rejection.worst.obstacle
        obstacle = context.scenario.obstacles[k]
        if not isinstance(obstacle, Obstacle):
            return None  # the tangent construction below is a circle's
        radius = obstacle.radius + context.inflation[k]
        c = np.asarray(obstacle.center, dtype=float)
        used = {v.segment for v in attempt.route.vias}
        for s in range(len(context.scenario.waypoints) - 1):
            a, b = (np.asarray(p, dtype=float) for p in context.scenario.positions[s : s + 2])
            if s in used or not abs(float(point_segment_distance(c, a, b)) - radius) <= TANGENT_BAND:
                continue
            cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            side = -1 if cross > 0 else 1  # +1: the path passes left of the obstacle
            try:
                corner = via_candidates(a, b, c, radius + 2 * TANGENT_BAND)[side]
            except ValueError:  # an end within the widened circle
                continue
            if corner is None:
                continue
            point = (float(corner[0]), float(corner[1]))
            return _with(attempt.route, [ViaPoint(point, point, k, s, side)])
        return None
