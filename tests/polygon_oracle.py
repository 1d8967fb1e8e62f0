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
