"""The certificate with polygon and rectangle obstacles: sound for a point and for an arm.

Random scenes of rectangles, convex polygons and circles near random trajectories (orders 3 and 5):
whenever the certificate says clear, its bound is at or below the true minimum, which the test
finds itself every 1e-4 s with tests/polygon_oracle.py (SAT and feature distances, law-of-cosines
IK), and above the margin. A "collision" is a real one.
"""

from __future__ import annotations

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, make_two_link_urdf
from arm_plan.clearance.certify import certify
from arm_plan.geometry.obstacles import Obstacle, Polygon, Rectangle
from arm_plan.planner import given_trajectory
from arm_plan.scenario import Scenario, Waypoint
from polygon_oracle import point_polygon_sd, random_convex, segment_polygon_sd

from conftest import dense_times, oracle_ik

L1, L2, RADIUS = 7.0, 5.0, 0.3


@pytest.fixture(scope="module")
def fat_arm(tmp_path_factory):
    return Arm(make_two_link_urdf(tmp_path_factory.mktemp("fat") / "fat.urdf", L1, L2, radius=RADIUS))


def _scene(rng, path_points, count, spread):
    """Obstacles placed near points of the path (some overlap it)."""
    out = []
    for i in range(count):
        c = path_points[rng.integers(0, len(path_points))] + rng.normal(0.0, spread, 2)
        kind = i % 3
        if kind == 0:
            out.append(
                Rectangle(
                    (float(c[0]), float(c[1])), (float(rng.uniform(0.3, 2.0)), float(rng.uniform(0.2, 1.5))), float(rng.uniform(-3, 3))
                )
            )
        elif kind == 1:
            out.append(Polygon(tuple(map(tuple, random_convex(rng, c, float(rng.uniform(0.4, 2.0)))))))
        else:
            out.append(Obstacle((float(c[0]), float(c[1])), float(rng.uniform(0.2, 1.0))))
    return out


def _oracle_sd(shape, points):
    if isinstance(shape, Obstacle):
        return np.hypot(*(points - np.asarray(shape.center)).T) - shape.radius
    return point_polygon_sd(points, shape.vertices)


def _oracle_link(shape, a, b):
    if isinstance(shape, Obstacle):
        ab = b - a
        t = np.clip(((np.asarray(shape.center) - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0, 1)
        return np.hypot(*(a + t[:, None] * ab - np.asarray(shape.center)).T) - shape.radius - RADIUS
    return segment_polygon_sd(a, b, shape.vertices) - RADIUS


def _trajectory(rng, arm: bool, order: int, mode: str):
    if arm:
        radius, angle = rng.uniform(4.0, 10.0, 3), np.sort(rng.uniform(-1.2, 1.2, 3))
        points = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    else:
        points = rng.uniform(-6, 6, (3, 2))
    waypoints = tuple(Waypoint((float(x), float(y))) for x, y in points)
    scenario = Scenario(waypoints=waypoints, durations=tuple(float(d) for d in rng.uniform(0.8, 2.0, 2)), order=order, mode=mode)
    return given_trajectory(scenario)[0]


@pytest.mark.parametrize("arm", [False, True], ids=["point", "arm"])
def test_certified_bound_is_at_or_below_the_true_minimum(arm, fat_arm):
    rng = np.random.default_rng(17 if arm else 5)
    clear = collision = 0
    for trial in range(24):
        order, mode = (3, 5)[trial % 2], ("straight", "smooth")[(trial // 2) % 2]
        margin = (0.0, 0.2)[(trial // 4) % 2]
        trajectory = _trajectory(rng, arm, order, mode)
        t = dense_times(trajectory, 1e-4)
        tips = trajectory.position(t)
        elbow = 1
        if arm:
            reach = np.hypot(*tips.T)
            if np.any(reach > L1 + L2 - 1e-6) or np.any(reach < abs(L1 - L2) + 1e-6):
                continue
        obstacles = _scene(rng, tips, 3, ((3.0, 6.0) if arm else (1.5, 3.0))[trial % 2])
        engine = ClearanceEngine(obstacles, fat_arm if arm else None)
        result = certify(engine, trajectory, elbow if arm else None, margin)
        true = np.min([_oracle_sd(o, tips) for o in obstacles], axis=0)
        if arm:
            elbows, _ = oracle_ik(tips, L1, L2, elbow)
            base = np.zeros_like(tips)
            links = [np.minimum(_oracle_link(o, base, elbows), _oracle_link(o, elbows, tips)) for o in obstacles]
            true = np.minimum(true, np.min(links, axis=0))
        true_min = float(true.min())
        if result.status == "clear":
            clear += 1
            assert result.lower_bound <= true_min + 1e-9, (trial, result.lower_bound, true_min)
            assert true_min > margin
        elif result.status == "collision":
            collision += 1
            assert true_min <= margin + 1e-9, (trial, true_min)
    assert clear >= 3 and collision >= 3, (clear, collision)


def test_tip_polygon_minimum_is_sound_and_exact_at_the_minimum():
    """polygon_minima on random polynomials (orders 1, 3, 5) and random convex polygons, ten
    intervals each: every interval's bound is at or below the oracle's signed distance sampled
    on it, and where the bound is smallest it is within 1e-9 m of the distance at the time it
    names (an evaluated clearance): the minimum is exact."""
    from arm_plan.clearance.polygon_bounds import polygon_minima
    from arm_plan.trajectory.polynomial import Trajectory

    rng = np.random.default_rng(1)
    outside = 0
    for _ in range(40):
        order = int(rng.choice([1, 3, 5]))
        trajectory = Trajectory.from_coefficients(
            [float(rng.uniform(0.5, 3))], rng.normal(0, 3, (order + 1, 1)), rng.normal(0, 3, (order + 1, 1))
        )
        polygon = Polygon(tuple(map(tuple, random_convex(rng, rng.normal(0, 3, 2), float(rng.uniform(0.5, 5))))))
        edges = np.linspace(0.0, trajectory.duration, 11)
        lo, hi = edges[:-1], edges[1:]
        found = polygon_minima(trajectory, np.zeros(10, dtype=np.intp), lo, hi, polygon.ccw, polygon.depth)
        for i in range(10):
            true = float(point_polygon_sd(trajectory.position(np.linspace(lo[i], hi[i], 2001)), polygon.vertices).min())
            assert found.lower[i] <= true + 1e-12
            assert lo[i] <= found.time[i] <= hi[i]
        best = int(np.argmin(found.lower))
        at = float(point_polygon_sd(trajectory.position(np.array([found.time[best]])), polygon.vertices)[0])
        if at > 0:
            outside += 1
            assert at - found.lower[best] <= 1e-9, (at, found.lower[best])
    assert outside >= 25, outside
