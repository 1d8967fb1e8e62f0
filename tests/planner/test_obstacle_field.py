"""The router's obstacle field: planar gaps and clusters of touching obstacles."""

from __future__ import annotations

import math

import numpy as np

from arm_plan import Obstacle
from arm_plan.geometry.obstacles import Rectangle
from arm_plan.planner.obstacle_field import ObstacleField, clusters_of, planar_gap, touching

from conftest import oracle_point_segment


def test_gaps_are_the_planar_distances():
    a, b = Obstacle((0.0, 0.0), 1.0), Obstacle((5.0, 0.0), 2.0)
    box = Rectangle((0.0, 6.0), (2.0, 2.0))  # [-1, 1] x [5, 7]
    assert planar_gap(a, b) == 2.0
    assert math.isclose(planar_gap(a, box), 4.0, abs_tol=1e-12) and math.isclose(planar_gap(box, a), 4.0, abs_tol=1e-12)
    far = Rectangle((4.0, 6.0), (2.0, 2.0))  # [3, 5] x [5, 7]: 2 m from the first box
    assert math.isclose(planar_gap(box, far), 2.0, abs_tol=1e-12)


def test_clusters_are_the_connected_components_of_touching_obstacles():
    rng = np.random.default_rng(5)
    merged = 0
    for _ in range(30):
        obstacles = [Obstacle((float(x), float(y)), float(r)) for x, y, r in rng.uniform([0, 0, 0.2], [10, 10, 1.0], (8, 3))]
        inflation = rng.uniform(0.0, 0.5, 8)
        labels = clusters_of(ObstacleField.of(obstacles, inflation))
        # the oracle: union-find over pairs whose discs, inflated, touch
        oracle = list(range(8))
        for i in range(8):
            for j in range(i + 1, 8):
                d = math.dist(obstacles[i].center, obstacles[j].center)
                if d - obstacles[i].radius - obstacles[j].radius <= inflation[i] + inflation[j]:
                    old, new = oracle[i], oracle[j]
                    oracle = [new if label == old else label for label in oracle]
        for i in range(8):
            for j in range(8):
                assert (labels[i] == labels[j]) == (oracle[i] == oracle[j])
        merged += len(set(oracle)) < 8
    assert merged >= 10


def test_near_and_touching_measure_each_obstacle_as_alone():
    from arm_plan.scenario import Polygon

    rng = np.random.default_rng(21)
    discs = [
        Obstacle((float(x), float(y)), float(r)) for x, y, r in zip(*rng.uniform(-10, 10, (2, 40)), rng.uniform(0.2, 1.5, 40), strict=True)
    ]
    square = Polygon(((2.0, 2.0), (3.0, 2.0), (3.0, 3.0), (2.0, 3.0)))
    triangle = Polygon(((-4.0, -1.0), (-2.0, -1.0), (-3.0, 1.0)))
    obstacles = [*discs[:20], square, *discs[20:], triangle]
    inflation = rng.uniform(0.01, 0.5, len(obstacles))
    field = ObstacleField.of(obstacles, inflation)
    a, b = rng.uniform(-12, 12, (300, 2)), rng.uniform(-12, 12, (300, 2))
    tol = 1e-9
    near = field.near(a, b, tol)
    for k, o in enumerate(obstacles):  # independent oracle: the closest point of each segment, sampled finely and polished
        if isinstance(o, Obstacle):
            c = np.broadcast_to(np.array(o.center), a.shape)
            distance, resolution = oracle_point_segment(c, a, b) - o.radius, 1e-9
        else:
            t = np.linspace(0.0, 1.0, 4001)
            points = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
            distance, resolution = np.maximum(o.signed_distance(points), 0.0).min(axis=1), 0.02  # samples every <= 9 mm
        clear_cut = np.abs(distance - (inflation[k] - tol)) > resolution  # away from the threshold the oracle decides
        assert np.array_equal(near[clear_cut, k], (distance < inflation[k] - tol)[clear_cut]), k
    touch = touching(field)
    n = len(obstacles)
    brute = np.array(
        [
            [i == j or planar_gap(obstacles[min(i, j)], obstacles[max(i, j)]) <= inflation[i] + inflation[j] for j in range(n)]
            for i in range(n)
        ]
    )
    assert np.array_equal(touch, brute)
    assert 100 < near.sum() < near.size - 100 and 0 < (touch.sum() - len(obstacles)) < touch.size // 2
