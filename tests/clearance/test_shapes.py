"""Polygon and rectangle obstacles in coal: every body's clearance is the planar signed distance.

The oracle (tests/polygon_oracle.py) uses neither coal nor arm_plan's geometry: the separating
axis theorem for overlapping shapes, the nearest pair of features for separated ones.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine
from arm_plan.geometry.obstacles import Obstacle, Polygon, Rectangle
from polygon_oracle import convex_sd, point_polygon_sd, random_convex
from urdf_family import family, oracle_positions, planar_description, write_family


@pytest.fixture(scope="module")
def shapes_arm(tmp_path_factory):
    return Arm(write_family(tmp_path_factory.mktemp("shapes"))["shapes"])


def _world_shapes(member, q):
    """Per body (engine order): (world points, swept radius) at configuration q."""
    rank = {"base_link": 0, "link1": 1, "link2": 2, "gripper": 2}
    a1, a2, elbow, tip = oracle_positions(member, q)
    out = []
    for g in sorted(member.geometries, key=lambda g: rank[g.link]):
        _kind, points, radius = planar_description(member, g)
        if rank[g.link] == 0:
            out.append((np.asarray(points), radius))
            continue
        angle, origin = (a1[0], np.asarray(member.base[:2])) if rank[g.link] == 1 else (a2[0], elbow[0])
        c, s = math.cos(angle), math.sin(angle)
        out.append((origin + np.asarray(points) @ np.array([[c, s], [-s, c]]), radius))
    out.append((tip[0].reshape(1, 2), 0.0))
    return out


def _random_obstacles(rng, near):
    """Rectangles and convex polygons around points ``near`` (k, 2): overlapping the bodies often."""
    out = []
    for i, c in enumerate(near):
        size = float(rng.uniform(0.2, 3.0))
        if i % 2:
            out.append(Rectangle((float(c[0]), float(c[1])), (size, float(rng.uniform(0.1, 2.0))), float(rng.uniform(-4, 4))))
        else:
            out.append(Polygon(tuple(map(tuple, random_convex(rng, c, size)))))
    return out


def test_every_body_against_polygons_matches_the_planar_distance(shapes_arm):
    """Disc, stadium, rectangle and hexagon bodies of the family's 'shapes' arm, and the tip,
    against random rectangles and convex polygons placed on and near them: coal's signed
    distances (EPA for the penetrating ones) equal the oracle's to 1e-9 m."""
    member = family()["shapes"]
    rng = np.random.default_rng(7)
    worst, penetrating, separated = 0.0, 0, 0
    for _ in range(40):
        q = rng.uniform(-math.pi, math.pi, 2)
        shapes = _world_shapes(member, q)
        pool = np.concatenate([points for points, _ in shapes])
        near = pool[rng.integers(0, len(pool), 6)] + rng.normal(0.0, 0.3, (6, 2))
        obstacles = _random_obstacles(rng, near)
        got = ClearanceEngine(obstacles, shapes_arm).distances(q)[0]
        for k, o in enumerate(obstacles):
            for b, (points, radius) in enumerate(shapes):
                expected = convex_sd(points, o.ccw) - radius
                worst = max(worst, abs(float(got[b, k]) - expected))
                penetrating += expected < 0
                separated += expected > 0
    assert worst <= 1e-9, worst
    assert penetrating > 300 and separated > 300, (penetrating, separated)


def test_point_end_effector_against_polygons():
    rng = np.random.default_rng(11)
    obstacles = [Rectangle((1.0, 2.0), (3.0, 1.0), 0.4), Polygon(((-3.0, 0.0), (-1.0, -1.0), (-2.0, 2.0))), Obstacle((4.0, -2.0), 1.0)]
    points = rng.uniform(-5, 5, (5000, 2))
    got = ClearanceEngine(obstacles).distances(points)[:, 0, :]
    for k, o in enumerate(obstacles[:2]):
        np.testing.assert_allclose(got[:, k], point_polygon_sd(points, o.ccw), rtol=0, atol=1e-12)
        assert np.sum(got[:, k] < 0) > 50
    np.testing.assert_allclose(got[:, 2], np.hypot(*(points - (4.0, -2.0)).T) - 1.0, atol=1e-12)


def test_polygon_signed_distance_matches_the_oracle():
    rng = np.random.default_rng(3)
    inside = 0
    for _ in range(200):
        vertices = random_convex(rng, rng.uniform(-5, 5, 2), float(rng.uniform(0.1, 6)))
        polygon = Polygon(tuple(map(tuple, vertices)))
        points = polygon.center + rng.normal(0, 2, (200, 2))
        expected = point_polygon_sd(points, vertices)
        np.testing.assert_allclose(polygon.signed_distance(points), expected, rtol=0, atol=1e-12)
        inside += int(np.sum(expected < 0))
        assert polygon.depth >= -float(np.min(expected)) - 1e-12  # no point is deeper than `depth`
    assert inside > 4000
