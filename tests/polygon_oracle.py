"""Independent planar oracles for polygon obstacles (no coal, no arm_plan geometry).

- :func:`point_polygon_sd`: signed distance of points to a convex polygon, by the winding test
  (cross products) and the nearest of the edges;
- :func:`convex_sd`: signed distance between two convex point sets (a point, a segment or a
  polygon each), by the separating axis theorem when they overlap (the penetration depth is the
  smallest overlap over the edge normals of both) and the nearest pair of features when apart;
- :func:`random_convex`: a random convex polygon (the hull of random points on an ellipse).
"""

from __future__ import annotations

import math

import numpy as np


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    denominator = float(ab @ ab)
    t = np.zeros(p.shape[:-1]) if denominator == 0 else np.clip(((p - a) @ ab) / denominator, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.sqrt(((p - closest) ** 2).sum(axis=-1))


def ccw_order(vertices) -> np.ndarray:
    v = np.asarray(vertices, dtype=float)
    area = 0.5 * sum(v[i, 0] * v[(i + 1) % len(v), 1] - v[(i + 1) % len(v), 0] * v[i, 1] for i in range(len(v)))
    return v if area > 0 else v[::-1]


def point_polygon_sd(points, vertices) -> np.ndarray:
    """``(n,)`` signed distances of ``points`` (n, 2) to the convex polygon ``vertices``."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    v = ccw_order(vertices)
    m = len(v)
    inside = np.ones(len(p), dtype=bool)
    nearest = np.full(len(p), np.inf)
    for i in range(m):
        a, b = v[i], v[(i + 1) % m]
        cross = (b[0] - a[0]) * (p[:, 1] - a[1]) - (b[1] - a[1]) * (p[:, 0] - a[0])
        inside &= cross > 0
        nearest = np.minimum(nearest, _segment_distance(p, a, b))
    return np.where(inside, -nearest, nearest)


def _edges(points: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    if len(points) == 1:
        return [(points[0], points[0])]
    if len(points) == 2:
        return [(points[0], points[1])]
    return [(points[i], points[(i + 1) % len(points)]) for i in range(len(points))]


def convex_sd(a_points, b_points) -> float:
    """Planar signed distance between the convex hulls of ``a_points`` and ``b_points`` (each a
    point, a segment's two ends or a convex polygon's vertices)."""
    a, b = np.atleast_2d(np.asarray(a_points, dtype=float)), np.atleast_2d(np.asarray(b_points, dtype=float))
    axes = []
    for points in (a, b):
        for p, q in _edges(points):
            d = q - p
            length = math.hypot(*d)
            if length > 0:
                axes.append(np.array([d[1], -d[0]]) / length)
    best = -math.inf
    for n in axes:
        for s in (1.0, -1.0):
            gap = max(float((s * n) @ x) for x in a) - min(float((s * n) @ y) for y in b)
            best = max(best, -gap)  # overlap along s n is `gap`; the separation is -gap
    if best <= 0 and axes:
        return best
    distance = math.inf
    for points, others in ((a, b), (b, a)):
        for p, q in _edges(others):
            distance = min(distance, float(np.min(_segment_distance(points, p, q))))
    return distance


def random_convex(rng: np.random.Generator, centre, size: float, count: int | None = None) -> np.ndarray:
    """A random convex polygon about ``centre``, ``size`` metres across (3 to 8 corners)."""
    count = int(rng.integers(3, 9)) if count is None else count
    angles = np.sort(rng.uniform(0, 2 * math.pi, count))
    while np.max(np.diff(np.concatenate([angles, angles[:1] + 2 * math.pi]))) > 0.9 * math.pi:
        angles = np.sort(rng.uniform(0, 2 * math.pi, count))
    stretch = rng.uniform(0.3, 1.0)
    turn = rng.uniform(0, math.pi)
    local = np.stack([np.cos(angles), stretch * np.sin(angles)], axis=1) * size / 2
    c, s = math.cos(turn), math.sin(turn)
    out = np.asarray(centre, dtype=float) + local @ np.array([[c, s], [-s, c]])
    return out[::-1] if rng.uniform() < 0.5 else out  # either winding


def segment_polygon_sd(a, b, vertices) -> np.ndarray:
    """``(n,)`` signed distances of segments ``a[i] -> b[i]`` (n, 2) to a convex polygon, vectorised:
    the separating axis theorem over the polygon's edge normals and each segment's normal."""
    a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float))
    v = ccw_order(vertices)
    m = len(v)
    normals = []
    for i in range(m):
        d = v[(i + 1) % m] - v[i]
        normals.append(np.broadcast_to(np.array([d[1], -d[0]]) / math.hypot(*d), a.shape))
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    segment_normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.where(length > 0, length, 1.0)[:, None]
    normals += [segment_normal, -segment_normal]
    best = np.full(len(a), -np.inf)
    for n in normals:
        low = np.minimum((a * n).sum(axis=1), (b * n).sum(axis=1))
        high = (v @ n.T).max(axis=0)
        best = np.maximum(best, low - high)
    apart = np.full(len(a), np.inf)
    for i in range(m):
        p, q = v[i], v[(i + 1) % m]
        apart = np.minimum(apart, _segment_distance(a, p, q))
        apart = np.minimum(apart, _segment_distance(b, p, q))
    for corner in v:
        ab2 = (d * d).sum(axis=1)
        t = np.clip((((corner - a) * d).sum(axis=1)) / np.where(ab2 > 0, ab2, 1.0), 0.0, 1.0)
        apart = np.minimum(apart, np.hypot(*(a + t[:, None] * d - corner).T))
    return np.where(best > 0, apart, best)
