"""The tangent visibility graph around discs, and its shortest paths of distinct homotopy.

Every node is a point on a circle with a travel orientation ``o`` (+1 counterclockwise, the disc
on the left; -1 clockwise); the two end points are circles of radius 0. The directed line tangent
to circle :math:`(c_i, r_i)` with orientation :math:`o_i` and to :math:`(c_j, r_j)` with :math:`o_j`
has a left normal :math:`n` with :math:`n \\cdot (c_j - c_i) = s_j - s_i`, :math:`s = o r`, so
:math:`n = u(\\alpha \\pm \\arccos((s_j - s_i)/|c_j - c_i|))`, the sign chosen so the direction
:math:`d = (n_y, -n_x)` points from :math:`i` to :math:`j`; it touches the circles at
:math:`T = c - s n`. A segment is an edge when it clears every disc (touching, up to a tolerance,
counts as clear); for overlapping discs only the outer tangents exist, so a cluster is wrapped as a
whole. Consecutive nodes on one circle with one orientation are joined by arc edges unless another
disc covers part of the arc.

**Homotopy.** Two paths with the same ends differ in winding about each centre by whole turns, so
:math:`k_j = \\mathrm{round}((W_j - W_j^{\\mathrm{straight}}) / 2\\pi)` (relative to the straight
segment between the same ends) names the class. A label-setting A* search (heuristic: the straight
distance to the goal) keeps at most ``alternatives`` labels per node, each of a different class;
labels winding a whole turn or more about an obstacle (loops) are dropped. Nodes and edges are
:math:`O(n^2)`, each edge checked against :math:`n` discs: :math:`O(n^3)` per segment.

**Polygons** (:class:`Polygons`). A convex polygon inflated by ``r > 0`` is the convex hull of the
discs of radius ``r`` at its corners: its boundary is the edges moved out by ``r`` and, at each
corner, the arc of that disc between the normals of its two edges (the corner's normal cone).
So a polygon enters the graph as its corner discs, whose arcs are allowed only inside their
normal cones; every tangent and arc must also keep ``r`` from the polygon itself (a segment
between two corner discs may not cut through it), and windings are counted about a point inside
the polygon, shared by its corners.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.types import FloatArray

__all__ = ["Arc", "Polygons", "segment_distances", "segment_polygon_distances", "shortest_paths"]

TWO_PI = 2.0 * math.pi
#: Arcs are cut into chords at most this wide (radians) to measure winding about other centres.
_WINDING_PIECE = math.radians(5.0)


@dataclass(frozen=True)
class Arc:
    """An arc of a geodesic: along circle ``disc`` with orientation ``orient`` (+1 counterclockwise),
    from angle ``start`` (radians) through ``sweep`` >= 0 radians."""

    disc: int
    orient: int
    start: float
    sweep: float


@dataclass(frozen=True)
class Polygons:
    """What polygon obstacles add to the discs of :func:`shortest_paths`.

    Attributes:
        shapes: per polygon, its corners counterclockwise ``(m, 2)`` and the clearance every
            tangent and arc keeps from it (its inflation, metres).
        winding: ``(n, 2)`` per disc, the point windings are counted about (a polygon's corner
            discs share a point inside it; a circle's is its centre), metres.
        cones: ``(n, 2)`` per disc, the arc its arcs must lie in: start angle and sweep >= 0,
            radians (a sweep of 2 pi or more: the whole circle).
    """

    shapes: tuple[tuple[FloatArray, float], ...]
    winding: FloatArray
    cones: FloatArray

    @staticmethod
    def none(centers: FloatArray) -> Polygons:
        """No polygon: windings about the discs' centres, whole circles."""
        return Polygons((), centers, np.tile([0.0, 4 * math.pi], (len(centers), 1)))

    def subset(self, discs: NDArray[np.intp], shapes: NDArray[np.intp]) -> Polygons:
        """The entries of some discs and some polygons."""
        return Polygons(tuple(self.shapes[int(k)] for k in shapes), self.winding[discs], self.cones[discs])


def segment_polygon_distances(a: FloatArray, b: FloatArray, ccw: FloatArray) -> FloatArray:
    """``(M,)`` distance from every segment ``a[m] -> b[m]`` to the convex polygon ``ccw`` (0 when they meet)."""
    from arm_plan.geometry.obstacles import polygon_signed_distance

    ends = np.maximum(np.minimum(polygon_signed_distance(a, ccw), polygon_signed_distance(b, ccw)), 0.0)
    corners = segment_distances(a, b, ccw).min(axis=1)
    p, q = ccw, np.concatenate([ccw[1:], ccw[:1]])

    def orient(u: FloatArray, v: FloatArray, w: FloatArray) -> FloatArray:
        out: FloatArray = (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])
        return out

    A, B = a[:, np.newaxis, :], b[:, np.newaxis, :]
    crosses = (np.sign(orient(A, B, p)) * np.sign(orient(A, B, q)) < 0) & (np.sign(orient(p, q, A)) * np.sign(orient(p, q, B)) < 0)
    out: FloatArray = np.where(crosses.any(axis=1), 0.0, np.minimum(ends, corners))
    return out


def _clear_of_polygons(a: FloatArray, b: FloatArray, polygons: Polygons, tol: float) -> NDArray[np.bool_]:
    """Per segment, True when it keeps every polygon's clearance (up to ``tol``). Only segments
    whose bounding box meets the polygon's, grown by its clearance, are measured."""
    ok = np.ones(a.shape[0], dtype=bool)
    low, high = np.minimum(a, b), np.maximum(a, b)
    for ccw, inflation in polygons.shapes:
        reach = inflation + tol
        near = np.all((low <= ccw.max(axis=0) + reach) & (high >= ccw.min(axis=0) - reach), axis=1)
        if np.any(near):
            ok[near] &= segment_polygon_distances(a[near], b[near], ccw) >= inflation - tol
    return ok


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


def segment_distances(a: FloatArray, b: FloatArray, centers: FloatArray) -> FloatArray:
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


def _clear(ti: FloatArray, tj: FloatArray, centers: FloatArray, radii: FloatArray, tol: float, polygons: Polygons) -> NDArray[np.bool_]:
    """Per segment ``ti -> tj``, True when it clears every disc and polygon (touching, up to ``tol``, counts)."""
    ok: NDArray[np.bool_] = np.ones(ti.shape[0], dtype=bool)
    if len(radii):
        ok &= np.all(segment_distances(ti, tj, centers) >= radii[np.newaxis, :] - tol, axis=1)
    if polygons.shapes:
        ok[ok] &= _clear_of_polygons(ti[ok], tj[ok], polygons, tol)
    return ok


def _build_graph(a: FloatArray, b: FloatArray, centers: FloatArray, radii: FloatArray, tol: float, polygons: Polygons) -> _Graph:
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
    ok &= _clear(ti, tj, centers, radii, tol, polygons)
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

    winding = _windings(ti, tj, polygons.winding)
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
    _add_arcs(graph, centers, radii, tol, polygons)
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


def _in_cone(cone: FloatArray, start: float, sweep: float, tol: float) -> bool:
    """True when the counterclockwise arc [start, start + sweep] lies in the cone (start, sweep)."""
    if cone[1] >= TWO_PI:
        return True
    offset = (start - cone[0] + tol) % TWO_PI - tol
    return bool(offset >= -tol and offset + sweep <= cone[1] + tol)


def _nearby_polygons(centers: FloatArray, radii: FloatArray, polygons: Polygons, tol: float) -> list[Polygons]:
    """Per disc, the polygons its circle can come within their clearance of (a corner's own polygon,
    whose clearance its normal cone keeps, left out)."""
    from arm_plan.geometry.obstacles import polygon_signed_distance

    near = np.zeros((len(radii), len(polygons.shapes)), dtype=bool)
    for j, (ccw, inflation) in enumerate(polygons.shapes):
        own = np.any(np.all(centers[:, np.newaxis, :] == ccw[np.newaxis], axis=2), axis=1)
        near[:, j] = ~own & (polygon_signed_distance(centers, ccw) < radii + inflation + tol)
    return [Polygons(tuple(polygons.shapes[j] for j in np.flatnonzero(row)), polygons.winding, polygons.cones) for row in near]


def _arc_clear_of_polygons(c: FloatArray, r: float, start: float, sweep: float, polygons: Polygons, tol: float) -> bool:
    """True when points every few degrees along the arc keep every polygon's clearance."""
    if not polygons.shapes:
        return True
    angles = start + sweep * np.linspace(0.0, 1.0, max(2, math.ceil(sweep / _WINDING_PIECE) + 1))
    points = c + r * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return bool(np.all(_clear_of_polygons(points, points, polygons, tol)))


def _add_arcs(graph: _Graph, centers: FloatArray, radii: FloatArray, tol: float, polygons: Polygons) -> None:
    arcs: list[tuple[int, int, int, int, float]] = []  # (u, v, disc, orientation, sweep)
    nearby = _nearby_polygons(centers, radii, polygons, tol) if polygons.shapes else [polygons] * len(radii)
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
                angle_tol = tol / radii[k]
                if (
                    _in_cone(polygons.cones[k], start, sweep, angle_tol)
                    and not _arc_blocked(k, start, sweep, centers, radii, tol)
                    and _arc_clear_of_polygons(centers[k], float(radii[k]), start, sweep, nearby[k], tol)
                ):
                    arcs.append((u, v, k, o, sweep))
    if not arcs:
        return
    table = np.array([(graph.angle[u], o * sweep, k) for u, _, k, o, sweep in arcs])
    pieces = math.ceil(TWO_PI / _WINDING_PIECE)
    angles = table[:, :1] + table[:, 1:2] * np.linspace(0.0, 1.0, pieces + 1)  # (arcs, pieces + 1)
    disc = table[:, 2].astype(np.intp)
    points = centers[disc][:, np.newaxis, :] + radii[disc][:, np.newaxis, np.newaxis] * np.stack([np.cos(angles), np.sin(angles)], -1)
    winding = _windings(points[:, :-1], points[:, 1:], polygons.winding).sum(axis=1)  # (arcs, n)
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


def shortest_paths(
    a: FloatArray,
    b: FloatArray,
    centers: FloatArray,
    radii: FloatArray,
    alternatives: int,
    tol: float,
    polygons: Polygons | None = None,
) -> Iterator[tuple[list[Arc], tuple[int, ...], float]]:
    """The shortest path from ``a`` to ``b`` of each homotopy class, shortest first: its arcs, its
    class (whole turns about each disc) and its length in metres (tangents and arcs). ``polygons``:
    what polygon obstacles add (None: discs only)."""
    polygons = Polygons.none(centers) if polygons is None else polygons
    graph = _build_graph(a, b, centers, radii, tol, polygons)
    straight = _windings(np.broadcast_to(a, graph.pos.shape), graph.pos, polygons.winding)
    goal = graph.pos[1]
    heuristic = np.hypot(*(graph.pos - goal).T)
    heap: list[tuple[float, int, _Label]] = []
    counter = 0
    heapq.heappush(heap, (float(heuristic[0]), counter, _Label(0.0, 0, np.zeros(len(radii)), None, False)))
    settled: dict[int, set[bytes]] = {}
    while heap:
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
            yield _arcs(graph, path), tuple(int(t) for t in turns), label.cost
            continue
        for v, length, wind, arc in graph.edges[label.node]:
            counter += 1
            cost = label.cost + length
            heapq.heappush(heap, (cost + float(heuristic[v]), counter, _Label(cost, v, label.winding + wind, label, arc)))
