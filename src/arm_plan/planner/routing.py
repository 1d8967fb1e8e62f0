"""Routing: the shortest routes around circular obstacles, one per homotopy class, as via points.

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
from arm_plan.planner.graph import Arc, segment_distances, shortest_paths
from arm_plan.planner.messages import fmt, waypoint_names
from arm_plan.planner.options import TANGENT_TOLERANCE
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Obstacle, Scenario, Vec2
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


def _corners(arcs: Sequence[Arc], centers: FloatArray, radii: FloatArray, wrap: float) -> list[RouteVia]:
    """Via points standing for ``arcs``: at most ``wrap`` radians of arc each."""
    vias: list[RouteVia] = []
    for arc in arcs:
        m = max(1, math.ceil(arc.sweep / wrap - 1e-9))
        half = arc.sweep / (2 * m)
        for q in range(m):
            a = arc.start + arc.orient * (2 * q + 1) * half
            p = centers[arc.disc] + radii[arc.disc] / math.cos(half) * np.array([math.cos(a), math.sin(a)])
            vias.append(RouteVia((float(p[0]), float(p[1])), arc.disc, -arc.orient))
    return vias


def _polyline_clear(points: FloatArray, centers: FloatArray, radii: FloatArray, tol: float) -> bool:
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
) -> list[SegmentRoute]:
    """The shortest routes from ``a`` to ``b`` around the discs ``(centers, radii)`` (metres, already
    inflated), one per homotopy class, shortest first, at most ``alternatives``.

    ``wrap`` is the largest arc (radians) one corner stands for. An empty list: no route exists.
    """
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([pa, pb, centers.ravel()])))))
    tol = TANGENT_TOLERANCE * scale
    if np.hypot(*(pb - pa)) <= 1e-12:
        return [SegmentRoute((), 0.0, 0.0, (0,) * len(radii), ())]
    if not len(radii) or _polyline_clear(np.array([pa, pb]), centers, radii, tol):
        length = float(np.hypot(*(pb - pa)))
        direct = [SegmentRoute((), length, length, (0,) * len(radii), ())]
        if not len(radii):
            return direct
    else:
        direct = []
    found: list[SegmentRoute] = []
    for arcs, key, length in shortest_paths(pa, pb, centers, radii, alternatives, tol):
        route = _to_route(arcs, pa, pb, centers, radii, wrap, tol, key, length)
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
) -> SegmentRoute | None:
    """The route through corners for ``arcs``, refined (more corners) until its polyline is clear."""
    for _ in range(5):
        vias = _corners(arcs, centers, radii, wrap)
        points = np.array([a, *[v.position for v in vias], b])
        if _polyline_clear(points, centers, radii, tol):
            polyline = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
            return SegmentRoute(tuple(vias), geodesic, polyline, key, tuple(arcs))
        wrap /= 2
    return None


def _components(centers: FloatArray, radii: FloatArray) -> NDArray[np.intp]:
    """Cluster label of every disc: discs that touch or overlap share one."""
    n = len(radii)
    label = np.arange(n)
    dist = np.hypot(*(centers[:, np.newaxis, :] - centers[np.newaxis, :, :]).transpose(2, 0, 1))
    touching = dist <= radii[:, np.newaxis] + radii[np.newaxis, :]
    changed = True
    while changed:
        merged = np.array([label[touching[i]].min() for i in range(n)]) if n else label
        changed = bool(np.any(merged != label))
        label = merged[merged]
    return label


def _route_locally(
    a: Vec2, b: Vec2, centers: FloatArray, radii: FloatArray, clusters: NDArray[np.intp], alternatives: int, wrap: float
) -> list[SegmentRoute]:
    """Route a -> b with only the clusters that matter: those the straight segment meets, then any
    cluster a route found so far meets, until no route meets a cluster left out."""
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([pa, pb, centers.ravel()])))))
    tol = TANGENT_TOLERANCE * scale
    distances = segment_distances(pa[np.newaxis], pb[np.newaxis], centers)[0] if len(radii) else np.empty(0)
    used = set(clusters[distances < radii - tol].tolist())
    while True:
        subset = np.flatnonzero(np.isin(clusters, sorted(used)))
        found = route_segment(a, b, centers[subset], radii[subset], alternatives, wrap)
        hit: set[int] = set()
        for route in found:
            points = np.array([pa, *[v.position for v in route.vias], pb])
            near = segment_distances(points[:-1], points[1:], centers) < radii[np.newaxis, :] - tol
            hit |= set(clusters[np.any(near, axis=0)].tolist()) - used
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


def routes(scenario: Scenario, inflation: Sequence[float], alternatives: int, wrap: float) -> list[Route]:
    """The best ``alternatives`` routes of the whole scenario, shortest polyline first.

    Each segment is routed alone, with only the clusters of discs that matter to it; the best
    combinations over segments are enumerated lazily by total length (never as a product).

    Args:
        scenario: waypoints and obstacles.
        inflation: per obstacle, metres added to its radius (the margin, plus any slack).
        alternatives: most routes returned (and kept per segment).
        wrap: largest arc per corner, radians.

    Raises:
        NoGap: a segment has no path at all ("the obstacles leave no gap").
        PlanningError: a segment has paths, but none whose via points clear the obstacles.
    """
    obstacles: Sequence[Obstacle] = scenario.obstacles
    centers = np.array([o.center for o in obstacles], dtype=float).reshape(-1, 2)
    radii = np.array([o.radius for o in obstacles], dtype=float) + np.asarray(inflation, dtype=float)
    clusters = _components(centers, radii)
    names = waypoint_names(len(scenario.waypoints))
    per_segment: list[list[SegmentRoute]] = []
    for k in range(len(scenario.waypoints) - 1):
        a, b = scenario.positions[k], scenario.positions[k + 1]
        found = _route_locally(a, b, centers, radii, clusters, alternatives, wrap)
        if not found:
            _no_route(a, b, centers, radii, f"segment {names[k]}{names[k + 1]} from {fmt(a)} to {fmt(b)}")
        per_segment.append(found)
    return [_combine(per_segment, choice) for choice in _best_combinations([[r.polyline for r in s] for s in per_segment], alternatives)]


def _no_route(a: Vec2, b: Vec2, centers: FloatArray, radii: FloatArray, segment: str) -> NoReturn:
    """Why ``segment`` has no route: no path at all (:class:`NoGap`), or paths whose via points
    (corners of at most 1/16 of the usual arc) never clear the discs (a plain PlanningError: a gap
    narrower than the corners stick out is still a gap).

    Raises:
        NoGap: no path around the discs ``(centers, radii)`` (metres, inflated) from ``a`` to ``b``.
        PlanningError: a path exists, but no polyline of via points along it is clear.
    """
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([pa, pb, centers.ravel()])))))
    shortest = next(shortest_paths(pa, pb, centers, radii, 1, TANGENT_TOLERANCE * scale), None)
    if shortest is not None:
        along = sorted({arc.disc for arc in shortest[0]})
        raise PlanningError(
            f"no route for {segment}: the shortest path ({shortest[2]:.6f} m, along obstacles {along}) passes a gap "
            "too narrow for via points that clear the obstacles by the margin"
        )
    blocking = [m for m in range(len(radii)) if segment_distances(pa[np.newaxis], pb[np.newaxis], centers[m : m + 1])[0, 0] < radii[m]]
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
    centers = np.array([o.center for o in scenario.obstacles], dtype=float).reshape(-1, 2)
    radii = np.array([o.radius for o in scenario.obstacles], dtype=float) + np.asarray(inflation, dtype=float)
    segments = []
    for k, part in enumerate(route.segments):
        if not part.arcs:
            segments.append(part)
            continue
        a, b = (np.asarray(p, dtype=float) for p in scenario.positions[k : k + 2])
        scale = max(1.0, float(np.max(np.abs(np.concatenate([a, b, centers.ravel()])))))
        refined = _to_route(part.arcs, a, b, centers, radii, wrap, TANGENT_TOLERANCE * scale, part.key, part.geodesic)
        if refined is None:
            return None
        segments.append(refined)
    return _combine([[s] for s in segments], tuple(0 for _ in segments))
