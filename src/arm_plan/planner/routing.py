"""Routing on a graph: shortest routes around circular obstacles, one per homotopy class.

**Tangent visibility graph.** The shortest path between two points among discs (each inflated by
the clearance to keep) is made of straight segments tangent to the discs and arcs along their
circles. Every node is a point on a circle with a travel orientation ``o`` (+1 counterclockwise,
the disc on the left; -1 clockwise); the two end points are circles of radius 0. The directed
line tangent to circle :math:`(c_i, r_i)` with orientation :math:`o_i` and to :math:`(c_j, r_j)`
with :math:`o_j` has a left normal :math:`n` with :math:`n \\cdot (c_j - c_i) = s_j - s_i`,
:math:`s = o r`, so :math:`n = u(\\alpha \\pm \\arccos((s_j - s_i)/|c_j - c_i|))`, the sign chosen
so the direction :math:`d = (n_y, -n_x)` points from :math:`i` to :math:`j`; it touches the
circles at :math:`T = c - s n`. A segment is an edge when it clears every disc (touching, up to
:data:`~arm_plan.planner.options.TANGENT_TOLERANCE`, counts as clear); for overlapping discs only
the outer tangents exist, so a cluster is wrapped as a whole. Consecutive nodes on one circle with
one orientation are joined by arc edges unless another disc covers part of the arc.

**Homotopy.** Which side of each obstacle a path takes is told by its winding angle about each
centre: two paths with the same ends differ in winding by whole turns, so
:math:`k_j = \\mathrm{round}((W_j - W_j^{\\mathrm{straight}}) / 2\\pi)` (relative to the straight
segment between the same ends) names the class. A label-setting A* search (heuristic: the straight
distance to the goal) keeps at most ``alternatives`` labels per node, each of a different class,
and returns the shortest path of each of the first ``alternatives`` classes to reach the goal.
Labels that wind a whole turn or more about an obstacle (loops) are dropped. Nodes are :math:`O(n^2)` and edges
:math:`O(n^2)`, each checked against :math:`n` discs: :math:`O(n^3)` per segment, and scenario
segments are routed independently (the best combinations are enumerated lazily by total length,
never as a product).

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

import numpy as np
from numpy.typing import NDArray

from ..errors import PlanningError
from ..scenario import Obstacle, Scenario, Vec2
from .options import TANGENT_TOLERANCE
from .result import ViaPoint

__all__ = ["Arc", "Route", "RouteVia", "SegmentRoute", "fmt", "recorner", "route_segment", "routes", "waypoint_names"]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi
#: Arcs are cut into chords at most this wide (radians) to measure winding about other centres.
_WINDING_PIECE = math.radians(5.0)


def waypoint_names(count: int) -> list[str]:
    """"A", "B", ... for waypoints (``#i`` beyond Z)."""
    return [chr(ord("A") + i) if i < 26 else f"#{i}" for i in range(count)]


def fmt(p: Sequence[float] | FloatArray) -> str:
    """``(x, y)`` with 6 significant digits."""
    return f"({p[0]:.6g}, {p[1]:.6g})"


@dataclass(frozen=True)
class RouteVia:
    """A corner of a routed polyline: ``position`` (metres), the ``obstacle`` it goes around and
    ``side`` (+1: the path passes left of it, -1 right)."""

    position: Vec2
    obstacle: int
    side: int


@dataclass(frozen=True)
class Arc:
    """An arc of a geodesic: along circle ``disc`` with orientation ``orient`` (+1 counterclockwise),
    from angle ``start`` (radians) through ``sweep`` >= 0 radians."""

    disc: int
    orient: int
    start: float
    sweep: float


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


@dataclass
class _Graph:
    pos: FloatArray  # (N, 2)
    disc: NDArray[np.intp]  # (N,) -1 for the two end points
    orient: NDArray[np.intp]  # (N,)
    angle: FloatArray  # (N,)
    edges: list[list[tuple[int, float, FloatArray, bool]]]  # per node: (target, length, winding, is_arc)


def _windings(p: FloatArray, q: FloatArray, centers: FloatArray) -> FloatArray:
    """Angle swept about each centre by the segments ``p -> q`` (``(..., 2)``), radians, ``(..., n)``."""
    u = p[..., np.newaxis, :] - centers
    v = q[..., np.newaxis, :] - centers
    return np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0], u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1])


def _segment_distances(a: FloatArray, b: FloatArray, centers: FloatArray) -> FloatArray:
    """``(M, n)`` distance from every centre to every segment ``a[m] -> b[m]``."""
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    rel = centers[np.newaxis, :, :] - a[:, np.newaxis, :]
    t = np.einsum("mnk,mk->mn", rel, ab) / np.where(length2 > 0, length2, 1.0)[:, np.newaxis]
    t = np.clip(np.where(length2[:, np.newaxis] > 0, t, 0.0), 0.0, 1.0)
    closest = a[:, np.newaxis, :] + t[..., np.newaxis] * ab[:, np.newaxis, :]
    gap = centers[np.newaxis] - closest
    out: FloatArray = np.hypot(gap[..., 0], gap[..., 1])
    return out


def _build_graph(a: FloatArray, b: FloatArray, centers: FloatArray, radii: FloatArray, tol: float) -> _Graph:
    n = len(radii)
    # Sources: a, then (disc, +1), (disc, -1); targets: b, then the same discs.
    src_c = np.vstack([a[np.newaxis], centers, centers])
    src_s = np.concatenate([[0.0], radii, -radii])
    src_d = np.concatenate([[-1], np.arange(n), np.arange(n)])
    src_o = np.concatenate([[0], np.ones(n, int), -np.ones(n, int)])
    dst_c = np.vstack([b[np.newaxis], centers, centers])
    i, j = (g.ravel() for g in np.meshgrid(np.arange(2 * n + 1), np.arange(2 * n + 1), indexing="ij"))
    keep = (src_d[i] != src_d[j]) | (src_d[i] < 0)
    # Inner tangents (opposite orientations) of touching or overlapping discs do not exist.
    ci, cj = src_c[i], dst_c[j]
    w = cj - ci
    dist = np.hypot(w[:, 0], w[:, 1])
    si, sj = src_s[i], src_s[j]
    both = (src_d[i] >= 0) & (src_d[j] >= 0)
    inner = both & (src_o[i] != src_o[j])
    keep &= ~(inner & (dist <= np.abs(si) + np.abs(sj) + tol))
    keep &= dist > 0
    cos = np.where(dist > 0, (sj - si) / np.where(dist > 0, dist, 1.0), 2.0)
    keep &= np.abs(cos) < 1.0
    i, j, ci, cj, w, si, sj = i[keep], j[keep], ci[keep], cj[keep], w[keep], si[keep], sj[keep]
    cos = cos[keep]
    alpha = np.arctan2(w[:, 1], w[:, 0])
    half = np.arccos(cos)
    best_t = None
    for sign in (1.0, -1.0):
        beta = alpha + sign * half
        nrm = np.stack([np.cos(beta), np.sin(beta)], axis=1)
        d = np.stack([nrm[:, 1], -nrm[:, 0]], axis=1)
        forward = np.einsum("ij,ij->i", d, w) > 0
        ti = ci - si[:, np.newaxis] * nrm
        tj = cj - sj[:, np.newaxis] * nrm
        if best_t is None:
            best_t = (ti.copy(), tj.copy(), forward.copy())
        else:
            ti0, tj0, f0 = best_t
            take = forward & ~f0
            ti0[take], tj0[take] = ti[take], tj[take]
            best_t = (ti0, tj0, f0 | forward)
    assert best_t is not None
    ti, tj, ok = best_t
    # Both end points of every tangent segment lie on the circle they touch (or are a, b).
    ti = np.where((src_d[i] < 0)[:, np.newaxis], a, ti)
    tj = np.where((src_d[j] < 0)[:, np.newaxis], b, tj)
    if n:
        clear = np.all(_segment_distances(ti, tj, centers) >= radii[np.newaxis, :] - tol, axis=1)
        ok &= clear
    i, j, ti, tj = i[ok], j[ok], ti[ok], tj[ok]

    pos: list[FloatArray] = [a, b]
    disc: list[int] = [-1, -1]
    orient: list[int] = [0, 0]
    edges: list[list[tuple[int, float, FloatArray, bool]]] = [[], []]

    def node(k: int, point: FloatArray) -> int:
        if src_d[k] < 0:
            return 0
        pos.append(point)
        disc.append(int(src_d[k]))
        orient.append(int(src_o[k]))
        edges.append([])
        return len(pos) - 1

    winding = _windings(ti, tj, centers)
    lengths = np.hypot(*(tj - ti).T)
    for m in range(len(i)):
        u = node(int(i[m]), ti[m])
        v = 1 if src_d[int(j[m])] < 0 else node(int(j[m]), tj[m])
        edges[u].append((v, float(lengths[m]), winding[m], False))
    p = np.asarray(pos)
    d_arr, o_arr = np.asarray(disc, dtype=np.intp), np.asarray(orient, dtype=np.intp)
    ang = np.zeros(len(pos))
    on = d_arr >= 0
    if np.any(on):
        rel = p[on] - centers[d_arr[on]]
        ang[on] = np.arctan2(rel[:, 1], rel[:, 0])
    graph = _Graph(p, d_arr, o_arr, ang, edges)
    _add_arcs(graph, centers, radii, tol)
    return graph


def _arc_blocked(k: int, start: float, sweep: float, centers: FloatArray, radii: FloatArray, tol: float) -> bool:
    """True when another disc covers part of the counterclockwise arc [start, start + sweep] of circle k."""
    c, r = centers[k], radii[k]
    for m in range(len(radii)):
        if m == k:
            continue
        w = centers[m] - c
        dist = float(np.hypot(*w))
        if dist >= r + radii[m] - tol or dist + radii[m] <= r + tol:
            continue  # apart, or disc m inside disc k
        if dist + r <= radii[m]:
            return True  # circle k inside disc m
        psi = math.atan2(w[1], w[0])
        gamma = math.acos(max(-1.0, min(1.0, (r * r + dist * dist - radii[m] ** 2) / (2 * r * dist)))) - tol / r
        if gamma <= 0:
            continue
        lo = psi - gamma
        if (lo - start) % TWO_PI < sweep or (start - lo) % TWO_PI < 2 * gamma:
            return True
    return False


def _add_arcs(graph: _Graph, centers: FloatArray, radii: FloatArray, tol: float) -> None:
    arcs: list[tuple[int, int, int, int, float]] = []  # (u, v, disc, orientation, sweep)
    for k in range(len(radii)):
        for o in (1, -1):
            members = np.flatnonzero((graph.disc == k) & (graph.orient == o))
            if members.size < 2:
                continue
            order = members[np.argsort(o * graph.angle[members], kind="stable")]
            for s in range(order.size):
                u, v = int(order[s]), int(order[(s + 1) % order.size])
                sweep = float((o * (graph.angle[v] - graph.angle[u])) % TWO_PI)
                if s == order.size - 1 and sweep == 0.0:
                    continue
                start = float(graph.angle[u] if o > 0 else graph.angle[v])
                if not _arc_blocked(k, start, sweep, centers, radii, tol):
                    arcs.append((u, v, k, o, sweep))
    if not arcs:
        return
    table = np.array([(graph.angle[u], o * sweep, k) for u, _, k, o, sweep in arcs])
    pieces = math.ceil(TWO_PI / _WINDING_PIECE)
    angles = table[:, :1] + table[:, 1:2] * np.linspace(0.0, 1.0, pieces + 1)  # (arcs, pieces + 1)
    disc = table[:, 2].astype(np.intp)
    points = centers[disc][:, np.newaxis, :] + radii[disc][:, np.newaxis, np.newaxis] * np.stack([np.cos(angles), np.sin(angles)], -1)
    winding = _windings(points[:, :-1], points[:, 1:], centers).sum(axis=1)  # (arcs, n)
    for (u, v, k, _, sweep), w in zip(arcs, winding, strict=True):
        graph.edges[u].append((v, float(radii[k] * sweep), w, True))


@dataclass(frozen=True)
class _Label:
    cost: float
    node: int
    winding: FloatArray
    parent: _Label | None
    arc: bool  # the edge into this node is an arc


def _arcs(graph: _Graph, path: list[_Label]) -> list[Arc]:
    """The arcs of a graph path (consecutive arc edges merged), in order."""
    arcs: list[Arc] = []
    s = 0
    while s < len(path):
        if s + 1 < len(path) and path[s + 1].arc:
            k, o = int(graph.disc[path[s].node]), int(graph.orient[path[s].node])
            start = float(graph.angle[path[s].node])
            sweep = 0.0
            while s + 1 < len(path) and path[s + 1].arc:
                sweep += float((o * (graph.angle[path[s + 1].node] - graph.angle[path[s].node])) % TWO_PI)
                s += 1
            if sweep > 1e-12:
                arcs.append(Arc(k, o, start, sweep))
        s += 1
    return arcs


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
    return bool(np.all(_segment_distances(points[:-1], points[1:], centers) >= radii[np.newaxis, :] - tol))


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
    graph = _build_graph(pa, pb, centers, radii, tol)
    straight = _windings(np.broadcast_to(pa, graph.pos.shape), graph.pos, centers)
    goal = graph.pos[1]
    heuristic = np.hypot(*(graph.pos - goal).T)
    heap: list[tuple[float, int, _Label]] = []
    counter = 0
    heapq.heappush(heap, (float(heuristic[0]), counter, _Label(0.0, 0, np.zeros(len(radii)), None, False)))
    settled: dict[int, set[bytes]] = {}
    found: list[SegmentRoute] = []
    while heap and len(found) < alternatives:
        _, _, label = heapq.heappop(heap)
        if (np.abs(label.winding) >= TWO_PI).any():
            continue  # a loop about an obstacle: never the shortest of a class that matters
        turns = np.rint((label.winding - straight[label.node]) * (1 / TWO_PI)).astype(np.int8)
        key = turns.tobytes()
        keys = settled.setdefault(label.node, set())
        if key in keys or len(keys) >= alternatives:
            continue
        keys.add(key)
        if label.node == 1:
            path: list[_Label] = []
            cursor: _Label | None = label
            while cursor is not None:
                path.append(cursor)
                cursor = cursor.parent
            path.reverse()
            route = _to_route(_arcs(graph, path), pa, pb, centers, radii, wrap, tol, tuple(int(t) for t in turns), label.cost)
            if route is not None:
                found.append(route)
            continue
        for v, length, wind, arc in graph.edges[label.node]:
            counter += 1
            cost = label.cost + length
            heapq.heappush(heap, (cost + float(heuristic[v]), counter, _Label(cost, v, label.winding + wind, label, arc)))
    if direct and (not found or found[0].vias):
        found = [direct[0], *[f for f in found if f.vias]][:alternatives]
    return found


def _to_route(arcs: Sequence[Arc], a: FloatArray, b: FloatArray, centers: FloatArray, radii: FloatArray,
              wrap: float, tol: float, key: tuple[int, ...], geodesic: float) -> SegmentRoute | None:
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


def _route_locally(a: Vec2, b: Vec2, centers: FloatArray, radii: FloatArray, clusters: NDArray[np.intp],
                   alternatives: int, wrap: float) -> list[SegmentRoute]:
    """Route a -> b with only the clusters that matter: those the straight segment meets, then any
    cluster a route found so far meets, until no route meets a cluster left out."""
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([pa, pb, centers.ravel()])))))
    tol = TANGENT_TOLERANCE * scale
    distances = _segment_distances(pa[np.newaxis], pb[np.newaxis], centers)[0] if len(radii) else np.empty(0)
    used = set(clusters[distances < radii - tol].tolist())
    while True:
        subset = np.flatnonzero(np.isin(clusters, sorted(used)))
        found = route_segment(a, b, centers[subset], radii[subset], alternatives, wrap)
        hit: set[int] = set()
        for route in found:
            points = np.array([pa, *[v.position for v in route.vias], pb])
            near = _segment_distances(points[:-1], points[1:], centers) < radii[np.newaxis, :] - tol
            hit |= set(clusters[np.any(near, axis=0)].tolist()) - used
        if not hit:
            return [SegmentRoute(tuple(RouteVia(v.position, int(subset[v.obstacle]), v.side) for v in r.vias), r.geodesic,
                                 r.polyline, r.key, tuple(Arc(int(subset[c.disc]), c.orient, c.start, c.sweep) for c in r.arcs))
                    for r in found]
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
        PlanningError: a segment has no route at all ("the obstacles leave no gap").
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
            pa, pb = np.asarray(a), np.asarray(b)
            blocking = [m for m in range(len(radii))
                        if _segment_distances(pa[np.newaxis], pb[np.newaxis], centers[m : m + 1])[0, 0] < radii[m]]
            raise PlanningError(
                f"the obstacles leave no gap for segment {names[k]}{names[k + 1]} from {fmt(a)} to {fmt(b)}: no path "
                f"around obstacles {blocking} clears them by the margin"
            )
        per_segment.append(found)
    return [_combine(per_segment, choice) for choice in _best_combinations([[r.polyline for r in s] for s in per_segment], alternatives)]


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
