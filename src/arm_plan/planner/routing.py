"""Routing: the shortest routes around the obstacles, one per homotopy class, as via points.

The shortest path between two points among discs (each inflated by the clearance to keep) is
made of straight segments tangent to the discs and arcs along their circles; :mod:`.graph` finds
it, and the shortest path of each further homotopy class (which side of each obstacle), on a
tangent visibility graph. Each scenario segment is routed alone, with only the clusters of
touching or overlapping discs that matter to it (those its straight line meets, then those any
route found meets, until none is left out), and the best combinations over segments are
enumerated lazily by total length, never as a product: polynomial in obstacles and segments.

**Via points.** An arc of sweep :math:`\\sigma` becomes :math:`m = \\lceil \\sigma / w \\rceil`
corners at the intersections of the tangents at :math:`m + 1` equally spaced points, i.e. at
radius :math:`r / \\cos(\\sigma / 2m)` in the middle of each piece; the straight lines between them
are tangent to the circle and the polyline is longer than the geodesic by
:math:`2 m r \\tan(\\sigma/2m) - r \\sigma` per arc. The polyline is checked again, and refined
(more corners) where another disc of a cluster intrudes.

**Polygons.** A convex polygon inflated by ``r`` is routed as the discs of radius ``r`` at its
corners, their arcs limited to each corner's normal cone, every segment kept ``r`` from the polygon
(:class:`.graph.Polygons`): via points are the corners rounded by ``r`` (the tangent intersections
of each corner's arc). A via point names the scenario obstacle it goes around; ``r`` must be > 0
(``"optimal"`` always inflates by at least its slack).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NoReturn

import numpy as np
from numpy.typing import NDArray

from arm_plan.errors import PlanningError
from arm_plan.planner.graph import Arc, Polygons, segment_distances, segment_polygon_distances, shortest_paths
from arm_plan.planner.messages import fmt, waypoint_names
from arm_plan.planner.obstacle_field import ObstacleField, clusters_of
from arm_plan.planner.options import TANGENT_TOLERANCE
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Scenario, Vec2
from arm_plan.types import FloatArray

__all__ = ["Arc", "NoGap", "Route", "RouteVia", "SegmentRoute", "fmt", "recorner", "route_segment", "routes", "waypoint_names"]


class NoGap(PlanningError):
    """No path at all around the (inflated) discs between two waypoints: the obstacles leave no gap."""


@dataclass(frozen=True)
class RouteVia:
    """A corner of a routed polyline: ``position`` (metres), the ``obstacle`` it goes around and
    ``side`` (+1: the path passes left of it, -1 right)."""

    position: Vec2
    obstacle: int
    side: int


@dataclass(frozen=True)
class SegmentRoute:
    """One route for one straight segment.

    Attributes:
        vias: the corners, in order.
        geodesic: length of the graph path (tangents and arcs), metres: no clear path of the same
            homotopy class is shorter.
        polyline: length through the corners, metres.
        key: the homotopy class (whole turns about each obstacle relative to the straight segment).
        arcs: the geodesic's arcs, from which the corners are made.
    """

    vias: tuple[RouteVia, ...]
    geodesic: float
    polyline: float
    key: tuple[int, ...]
    arcs: tuple[Arc, ...] = ()


@dataclass(frozen=True)
class Route:
    """One route for the whole scenario: the via points of every segment, in time order.

    Attributes:
        vias: via points (``position == tangent``: routing places them, placement moves them).
        geodesic: sum of the segments' geodesic lengths, metres.
        polyline: sum of the segments' polyline lengths, metres.
        segments: the route of every scenario segment.
    """

    vias: tuple[ViaPoint, ...]
    geodesic: float
    polyline: float
    segments: tuple[SegmentRoute, ...] = ()

    def label(self) -> str:
        """E.g. ``"left of obstacle 0, right of obstacle 2"`` (one entry per obstacle wrapped)."""
        parts: list[str] = []
        for v in self.vias:
            text = f"{'left' if v.side > 0 else 'right'} of obstacle {v.obstacle}"
            if not parts or parts[-1] != text:
                parts.append(text)
        return ", ".join(parts) or "no via point"


#: A polygon corner's arc is cut into pieces of at most this (radians), whatever the wrap: its
#: corners stay within twice the inflation of the polygon's corner (more would be via points a
#: fraction of the inflation apart, segments of almost no duration).
CORNER_WRAP = 2 * math.pi / 3


def _corners(arcs: Sequence[Arc], centers: FloatArray, radii: FloatArray, wrap: float, polygons: Polygons | None = None) -> list[RouteVia]:
    """Via points standing for ``arcs``: at most ``wrap`` radians of arc each (a polygon corner's:
    :data:`CORNER_WRAP`)."""
    vias: list[RouteVia] = []
    for arc in arcs:
        corner = polygons is not None and polygons.cones[arc.disc, 1] < 2 * math.pi
        m = max(1, math.ceil(arc.sweep / (CORNER_WRAP if corner else wrap) - 1e-9))
        half = arc.sweep / (2 * m)
        for q in range(m):
            a = arc.start + arc.orient * (2 * q + 1) * half
            p = centers[arc.disc] + radii[arc.disc] / math.cos(half) * np.array([math.cos(a), math.sin(a)])
            vias.append(RouteVia((float(p[0]), float(p[1])), arc.disc, -arc.orient))
    return vias


def _polyline_clear(points: FloatArray, centers: FloatArray, radii: FloatArray, tol: float, polygons: Polygons | None = None) -> bool:
    if polygons is not None:
        for ccw, inflation in polygons.shapes:
            if np.any(segment_polygon_distances(points[:-1], points[1:], ccw) < inflation - tol):
                return False
    if not len(radii):
        return True
    return bool(np.all(segment_distances(points[:-1], points[1:], centers) >= radii[np.newaxis, :] - tol))


def route_segment(
    a: Sequence[float],
    b: Sequence[float],
    centers: FloatArray,
    radii: FloatArray,
    alternatives: int,
    wrap: float,
    polygons: Polygons | None = None,
) -> list[SegmentRoute]:
    """The shortest routes from ``a`` to ``b`` around the discs ``(centers, radii)`` (metres, already
    inflated), one per homotopy class, shortest first, at most ``alternatives``.

    ``wrap`` is the largest arc (radians) one corner stands for; ``polygons``: what polygon
    obstacles add (their corner discs are among the discs). An empty list: no route exists.
    """
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([pa, pb, centers.ravel()])))))
    tol = TANGENT_TOLERANCE * scale
    if np.hypot(*(pb - pa)) <= 1e-12:
        return [SegmentRoute((), 0.0, 0.0, (0,) * len(radii), ())]
    if not len(radii) or _polyline_clear(np.array([pa, pb]), centers, radii, tol, polygons):
        length = float(np.hypot(*(pb - pa)))
        direct = [SegmentRoute((), length, length, (0,) * len(radii), ())]
        if not len(radii):
            return direct
    else:
        direct = []
    found: list[SegmentRoute] = []
    for arcs, key, length in shortest_paths(pa, pb, centers, radii, alternatives, tol, polygons):
        route = _to_route(arcs, pa, pb, centers, radii, wrap, tol, key, length, polygons)
        if route is not None:
            found.append(route)
        if len(found) >= alternatives:
            break
    if direct and (not found or found[0].vias):
        found = [direct[0], *[f for f in found if f.vias]][:alternatives]
    return found


def _to_route(
    arcs: Sequence[Arc],
    a: FloatArray,
    b: FloatArray,
    centers: FloatArray,
    radii: FloatArray,
    wrap: float,
    tol: float,
    key: tuple[int, ...],
    geodesic: float,
    polygons: Polygons | None = None,
) -> SegmentRoute | None:
    """The route through corners for ``arcs``, refined (more corners) until its polyline is clear."""
    for _ in range(5):
        vias = _corners(arcs, centers, radii, wrap, polygons)
        points = np.array([a, *[v.position for v in vias], b])
        if _polyline_clear(points, centers, radii, tol, polygons):
            polyline = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
            return SegmentRoute(tuple(vias), geodesic, polyline, key, tuple(arcs))
        wrap /= 2
    return None


def _route_locally(
    a: Vec2, b: Vec2, field: ObstacleField, clusters: NDArray[np.intp], alternatives: int, wrap: float
) -> list[SegmentRoute]:
    """Route a -> b with only the clusters that matter: those the straight segment meets, then any
    cluster a route found so far meets, until no route meets a cluster left out. The routes' via
    points and arcs name discs of ``field``."""
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    tol = TANGENT_TOLERANCE * _scale(pa, pb, field.centers)
    used = set(clusters[field.near(pa[np.newaxis], pb[np.newaxis], tol)[0]].tolist())
    while True:
        chosen = np.isin(clusters, sorted(used))
        subset = np.flatnonzero(chosen[field.owner])
        shapes = np.flatnonzero(chosen[field.shape_owner])
        polygons = field.polygons.subset(subset, shapes)
        found = route_segment(a, b, field.centers[subset], field.radii[subset], alternatives, wrap, polygons)
        hit: set[int] = set()
        for route in found:
            points = np.array([pa, *[v.position for v in route.vias], pb])
            hit |= set(clusters[np.any(field.near(points[:-1], points[1:], tol), axis=0)].tolist()) - used
        if not hit:
            return [
                SegmentRoute(
                    tuple(RouteVia(v.position, int(subset[v.obstacle]), v.side) for v in r.vias),
                    r.geodesic,
                    r.polyline,
                    r.key,
                    tuple(Arc(int(subset[c.disc]), c.orient, c.start, c.sweep) for c in r.arcs),
                )
                for r in found
            ]
        used |= hit


def _scale(a: FloatArray, b: FloatArray, centers: FloatArray) -> float:
    return max(1.0, float(np.max(np.abs(np.concatenate([a, b, centers.ravel()])))))


def _owned(route: SegmentRoute, field: ObstacleField) -> SegmentRoute:
    """``route`` (via points naming discs) with via points naming scenario obstacles."""
    vias = tuple(RouteVia(v.position, int(field.owner[v.obstacle]), v.side) for v in route.vias)
    return SegmentRoute(vias, route.geodesic, route.polyline, route.key, route.arcs)


def routes(scenario: Scenario, inflation: Sequence[float], alternatives: int, wrap: float) -> list[Route]:
    """The best ``alternatives`` routes of the whole scenario, shortest polyline first.

    Each segment is routed alone, with only the clusters of obstacles that matter to it; the best
    combinations over segments are enumerated lazily by total length (never as a product).

    Args:
        scenario: waypoints and obstacles.
        inflation: per obstacle, metres added to it (the margin, plus any slack; > 0 for a polygon).
        alternatives: most routes returned (and kept per segment).
        wrap: largest arc per corner, radians.

    Raises:
        NoGap: a segment has no path at all ("the obstacles leave no gap").
        PlanningError: a segment has paths, but none whose via points clear the obstacles.
    """
    field = ObstacleField.of(scenario.obstacles, inflation)
    clusters = clusters_of(field)
    names = waypoint_names(len(scenario.waypoints))
    per_segment: list[list[SegmentRoute]] = []
    for k in range(len(scenario.waypoints) - 1):
        a, b = scenario.positions[k], scenario.positions[k + 1]
        found = [_owned(r, field) for r in _route_locally(a, b, field, clusters, alternatives, wrap)]
        if not found:
            _no_route(a, b, field, f"segment {names[k]}{names[k + 1]} from {fmt(a)} to {fmt(b)}")
        per_segment.append(found)
    return [_combine(per_segment, choice) for choice in _best_combinations([[r.polyline for r in s] for s in per_segment], alternatives)]


def _no_route(a: Vec2, b: Vec2, field: ObstacleField, segment: str) -> NoReturn:
    """Why ``segment`` has no route: no path at all (:class:`NoGap`), or paths whose via points
    (corners of at most 1/16 of the usual arc) never clear the obstacles (a plain PlanningError: a
    gap narrower than the corners stick out is still a gap).

    Raises:
        NoGap: no path around the obstacles of ``field`` (inflated) from ``a`` to ``b``.
        PlanningError: a path exists, but no polyline of via points along it is clear.
    """
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    tol = TANGENT_TOLERANCE * _scale(pa, pb, field.centers)
    shortest = next(shortest_paths(pa, pb, field.centers, field.radii, 1, tol, field.polygons), None)
    if shortest is not None:
        along = sorted({int(field.owner[arc.disc]) for arc in shortest[0]})
        raise PlanningError(
            f"no route for {segment}: the shortest path ({shortest[2]:.6f} m, along obstacles {along}) passes a gap "
            "too narrow for via points that clear the obstacles by the margin"
        )
    blocking = np.flatnonzero(field.near(pa[np.newaxis], pb[np.newaxis], 0.0)[0]).tolist()
    raise NoGap(f"the obstacles leave no gap for {segment}: no path around obstacles {blocking} clears them by the margin")


def _best_combinations(lengths: list[list[float]], count: int) -> list[tuple[int, ...]]:
    """The ``count`` index tuples of smallest total length, one index per list (lazy heap, no product)."""
    start = tuple(0 for _ in lengths)
    heap = [(sum(s[0] for s in lengths), start)]
    seen = {start}
    out: list[tuple[int, ...]] = []
    while heap and len(out) < count:
        total, choice = heapq.heappop(heap)
        out.append(choice)
        for k, options in enumerate(lengths):
            if choice[k] + 1 < len(options):
                nxt = (*choice[:k], choice[k] + 1, *choice[k + 1 :])
                if nxt not in seen:
                    seen.add(nxt)
                    heapq.heappush(heap, (total - options[choice[k]] + options[choice[k] + 1], nxt))
    return out


def _combine(per_segment: list[list[SegmentRoute]], choice: tuple[int, ...]) -> Route:
    vias: list[ViaPoint] = []
    geodesic = polyline = 0.0
    for k, index in enumerate(choice):
        r = per_segment[k][index]
        geodesic += r.geodesic
        polyline += r.polyline
        vias.extend(ViaPoint(v.position, v.position, v.obstacle, k, v.side) for v in r.vias)
    return Route(tuple(vias), geodesic, polyline, tuple(per_segment[k][index] for k, index in enumerate(choice)))


def recorner(scenario: Scenario, route: Route, inflation: Sequence[float], wrap: float) -> Route | None:
    """``route`` with its arcs cut into corners of at most ``wrap`` radians (more via points, a
    polyline closer to the geodesic); None when that polyline is not clear."""
    field = ObstacleField.of(scenario.obstacles, inflation)
    segments = []
    for k, part in enumerate(route.segments):
        if not part.arcs:
            segments.append(part)
            continue
        a, b = (np.asarray(p, dtype=float) for p in scenario.positions[k : k + 2])
        tol = TANGENT_TOLERANCE * _scale(a, b, field.centers)
        refined = _to_route(part.arcs, a, b, field.centers, field.radii, wrap, tol, part.key, part.geodesic, field.polygons)
        if refined is None:
            return None
        segments.append(_owned(refined, field))
    return _combine([[s] for s in segments], tuple(0 for _ in segments))
