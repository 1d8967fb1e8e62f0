"""Planning among polygons, rectangles and circles: routes against an independent visibility graph.

The oracle (written here, no arm_plan code): the visibility graph of the two end points and every
polygon corner not inside another polygon, an edge wherever the straight segment does not cross a
polygon's interior (Cyrus-Beck clipping), and Dijkstra. For margin 0 its length is the shortest
path; a plan (straight mode) must be no shorter, within 1.02 of it in the median and 1.10 at worst,
and exist exactly when the oracle finds a path. Every plan is checked clear every 1e-4 s by the
oracle's own signed distance, its certified bound at or below that minimum.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from arm_plan import PlanOptions, plan
from arm_plan.errors import PlanningError
from arm_plan.geometry.obstacles import Obstacle, Polygon, Rectangle
from arm_plan.scenario import Scenario, Waypoint
from polygon_oracle import ccw_order, point_polygon_sd, random_convex

from conftest import dense_times


def _crosses_interior(p: np.ndarray, q: np.ndarray, vertices: np.ndarray) -> bool:
    v = ccw_order(vertices)
    lo, hi = 0.0, 1.0
    d = q - p
    for i in range(len(v)):
        e = v[(i + 1) % len(v)] - v[i]
        n = np.array([e[1], -e[0]])
        num, den = float(n @ (p - v[i])), float(n @ d)
        if abs(den) < 1e-15:
            if num >= 0:
                return False
            continue
        t = -num / den
        if den > 0:
            hi = min(hi, t)
        else:
            lo = max(lo, t)
    if hi - lo <= 1e-9:
        return False
    mid = p + (lo + hi) / 2 * d
    return bool(point_polygon_sd(mid[None], v)[0] < -1e-9)


def oracle_shortest(a, b, polygons) -> float:
    """Length of the shortest path from a to b outside the polygons' interiors (inf: none)."""
    nodes = [np.asarray(a, float), np.asarray(b, float)]
    for k, poly in enumerate(polygons):
        for corner in poly:
            if all(point_polygon_sd(corner[None], other)[0] >= -1e-9 for j, other in enumerate(polygons) if j != k):
                nodes.append(np.asarray(corner, float))
    count = len(nodes)
    best = [math.inf] * count
    best[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        cost, u = heapq.heappop(heap)
        if cost > best[u]:
            continue
        if u == 1:
            return cost
        for w in range(count):
            if w == u:
                continue
            if any(_crosses_interior(nodes[u], nodes[w], poly) for poly in polygons):
                continue
            c = cost + float(np.hypot(*(nodes[w] - nodes[u])))
            if c < best[w] - 1e-12:
                best[w] = c
                heapq.heappush(heap, (c, w))
    return math.inf


def _random_polygons(rng, count):
    out = []
    for i in range(count):
        c = rng.uniform(-6, 6, 2)
        if i % 2:
            out.append(
                Rectangle((float(c[0]), float(c[1])), (float(rng.uniform(0.3, 4)), float(rng.uniform(0.3, 2))), float(rng.uniform(-3, 3)))
            )
        else:
            out.append(Polygon(tuple(map(tuple, random_convex(rng, c, float(rng.uniform(0.8, 4)))))))
    return out


def _ends(rng, obstacles):
    while True:
        a, b = rng.uniform(-8, 8, (2, 2))
        if np.hypot(*(a - b)) > 6 and all(float(o.signed_distance(p)) > 0.1 for o in obstacles for p in (a, b)):
            return a, b


def _clearance(trajectory, obstacles):
    tips = trajectory.position(dense_times(trajectory, 1e-4))
    values = [
        np.hypot(*(tips - np.asarray(o.center)).T) - o.radius if isinstance(o, Obstacle) else point_polygon_sd(tips, o.vertices)
        for o in obstacles
    ]
    return float(np.min(values))


def test_point_plans_match_the_visibility_graph():
    rng = np.random.default_rng(2024)
    ratios, blocked, planned = [], 0, 0
    for trial in range(36):
        obstacles = _random_polygons(rng, 1 + trial % 6)
        a, b = _ends(rng, obstacles)
        if trial % 9 == 8:  # a closed box about a: no path exists
            obstacles += [Rectangle((float(a[0]), float(a[1]) + dy), (3.0, 0.4), 0.0) for dy in (-1.2, 1.2)]
            obstacles += [Rectangle((float(a[0]) + dx, float(a[1])), (0.4, 3.0), 0.0) for dx in (-1.2, 1.2)]
        scenario = Scenario(waypoints=(Waypoint(tuple(a)), Waypoint(tuple(b))), durations=(10.0,), obstacles=tuple(obstacles))
        expected = oracle_shortest(a, b, [np.asarray(o.ccw) for o in obstacles])
        if not math.isfinite(expected):
            with pytest.raises(PlanningError):
                plan(scenario)
            blocked += 1
            continue
        result = plan(scenario)
        planned += 1
        length = result.trajectory.arc_length()
        assert length >= expected * (1 - 1e-6) - 1e-6, (trial, length, expected)
        ratios.append(length / expected)
        minimum = _clearance(result.trajectory, obstacles)
        assert minimum > 0, (trial, minimum)
        assert result.certified_min_clearance is not None and result.certified_min_clearance <= minimum + 1e-9
    assert blocked >= 3 and planned >= 25, (blocked, planned)
    assert float(np.median(ratios)) <= 1.02 and max(ratios) <= 1.10, (np.median(ratios), max(ratios))


@pytest.mark.parametrize("mode", ["straight", "smooth"])
def test_mixed_scenes_with_a_margin_are_clear(mode):
    """Rectangles, polygons and circles, margin 0.2 m: every plan keeps the margin by the oracle."""
    rng = np.random.default_rng(7 if mode == "smooth" else 8)
    planned = 0
    for trial in range(10):
        circle = Obstacle(tuple(map(float, rng.uniform(-6, 6, 2))), float(rng.uniform(0.3, 1.5)))
        obstacles = [*_random_polygons(rng, 2 + trial % 3), circle]
        a, b = _ends(rng, obstacles)
        if any(float(o.signed_distance(p)) <= 0.3 for o in obstacles for p in (a, b)):
            continue
        scenario = Scenario(
            waypoints=(Waypoint(tuple(a)), Waypoint(tuple(b))), durations=(10.0,), obstacles=tuple(obstacles), margin=0.2, mode=mode
        )
        try:
            result = plan(scenario, options=PlanOptions())
        except PlanningError:
            continue
        planned += 1
        minimum = _clearance(result.trajectory, obstacles)
        assert minimum > 0.2, (trial, minimum)
        assert result.certified_min_clearance is not None and 0.2 < result.certified_min_clearance <= minimum + 1e-9
    assert planned >= 5, planned


@pytest.mark.parametrize("name", ["wall-door-point", "table-edge-arm", "boxes-and-circles-arm"])
@pytest.mark.parametrize("mode", ["straight", "smooth"])
def test_bundled_polygon_scenarios_plan_clear(name, mode):
    """Each bundled polygon scene plans in both modes; tip and links (the 9 m + 9 m arm's links are
    segments) keep the margin by the oracle every 1e-4 s; the certified bound is at or below it."""
    from arm_plan import Arm, load_scenario
    from polygon_oracle import segment_polygon_sd

    from conftest import oracle_ik

    scenario = load_scenario(name)
    arm = None if scenario.robot is None else Arm(scenario.robot)
    result = plan(scenario, arm, PlanOptions(mode=mode))
    assert result.via_points  # every scene needs a detour
    tips = result.trajectory.position(dense_times(result.trajectory, 1e-4))
    values = [_clearance(result.trajectory, scenario.obstacles)]
    if arm is not None:
        elbows, _ = oracle_ik(tips, 9.0, 9.0, result.elbow)
        for start, end in ((np.zeros_like(tips), elbows), (elbows, tips)):
            for o in scenario.obstacles:
                if isinstance(o, Obstacle):
                    ab = end - start
                    t = np.clip(((np.asarray(o.center) - start) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0, 1)
                    values.append(float(np.min(np.hypot(*(start + t[:, None] * ab - np.asarray(o.center)).T) - o.radius)))
                else:
                    values.append(float(np.min(segment_polygon_sd(start, end, o.vertices))))
    minimum = min(values)
    assert minimum > scenario.margin, minimum
    assert result.certified_min_clearance is not None and scenario.margin < result.certified_min_clearance <= minimum + 1e-9
