"""Clusters of touching and overlapping discs: a plan whenever a route exists, close to the shortest.

The oracle is a visibility-graph router written here, not the planner's: every inflated disc is
replaced by a circumscribed regular polygon of ``M`` vertices (its edges touch the circle), vertices
inside any disc are dropped, two vertices (or end points) are joined when the straight segment
between them clears every disc, and scipy's Dijkstra finds the shortest path. That path is clear,
so it is at least the geodesic G (the shortest clear path); around a convex obstacle it is at most
G tan(pi/M)/(pi/M), i.e. within 4e-4 relative for M = 96.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from arm_plan import Obstacle, PlanningError, Scenario, Waypoint, plan
from arm_plan.planner import PlanOptions
from arm_plan.planner.routing import routes

from conftest import dense_times, oracle_point_clearance

POLYGON = 96


def oracle_geodesic(a, b, obstacles, margin, m=POLYGON) -> float:
    """Length of the shortest clear path from a to b among the discs inflated by ``margin`` (inf: none)."""
    centres = np.array([o.center for o in obstacles], dtype=float)
    radii = np.array([o.radius for o in obstacles], dtype=float) + margin
    angles = 2 * np.pi * np.arange(m) / m
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    vertices = [np.asarray(a, float)[None], np.asarray(b, float)[None]]
    for c, r in zip(centres, radii, strict=True):
        vertices.append(c + (r / math.cos(math.pi / m)) * (1 + 1e-9) * ring)
    v = np.vstack(vertices)
    inside = np.any(np.hypot(*(v[:, None, :] - centres[None]).transpose(2, 0, 1)) <= radii[None], axis=1)
    inside[:2] = False
    v = v[~inside]
    # Distance from every centre to every segment v[i] -> v[j].
    p, q = v[:, None, :], v[None, :, :]
    d = q - p  # (N, N, 2)
    length2 = np.einsum("ijk,ijk->ij", d, d)
    edges = np.ones(length2.shape, dtype=bool)
    for c, r in zip(centres, radii, strict=True):
        t = np.einsum("ijk,ijk->ij", c - p, d) / np.where(length2 > 0, length2, 1.0)
        t = np.clip(t, 0.0, 1.0)
        closest = p + t[..., None] * d
        edges &= np.hypot(closest[..., 0] - c[0], closest[..., 1] - c[1]) >= r * (1 - 1e-12)
    weights = np.where(edges, np.sqrt(length2), 0.0)
    np.fill_diagonal(weights, 0.0)
    return float(dijkstra(csr_matrix(weights), indices=0)[1])


@st.composite
def clusters(draw):
    count = draw(st.integers(2, 6))
    obstacles = []
    for _ in range(count):
        c = (draw(st.floats(3.0, 9.0)), draw(st.floats(-2.5, 2.5)))
        obstacles.append(Obstacle((round(c[0], 3), round(c[1], 3)), round(draw(st.floats(0.5, 2.0)), 3)))
    a = (0.0, round(draw(st.floats(-1.5, 1.5)), 3))
    b = (12.0, round(draw(st.floats(-1.5, 1.5)), 3))
    margin = draw(st.sampled_from([0.0, 0.05]))
    return Scenario(
        waypoints=(Waypoint(a), Waypoint(b)), durations=(round(draw(st.floats(4.0, 12.0)), 3),), obstacles=tuple(obstacles), margin=margin
    )


def _blocked(scenario) -> bool:
    (ax, ay), (bx, by) = scenario.positions
    s = np.linspace(0.0, 1.0, 2001)
    line = np.stack([ax + s * (bx - ax), ay + s * (by - ay)], axis=1)
    return bool(oracle_point_clearance(line, scenario.obstacles).min() <= scenario.margin)


def test_oracle_geodesic_around_one_disc():
    # Two tangents and the arc between their tangent points (own derivation).
    a, b, r = np.array([0.0, 0.0]), np.array([10.0, 0.0]), 2.0  # disc centred at (5, 0)
    tangent = math.sqrt(25 - r * r)
    arc = r * (math.pi - 2 * math.acos(r / 5))
    geodesic = 2 * tangent + arc
    estimate = oracle_geodesic(a, b, [Obstacle((5.0, 0.0), r)], 0.0)
    assert geodesic <= estimate <= geodesic * (1 + 5e-4)
    ring = [Obstacle((10 + 3 * math.cos(t), 3 * math.sin(t)), 1.2) for t in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    assert math.isinf(oracle_geodesic(a, b, ring, 0.0))


def test_plans_in_clusters_are_clear_and_close_to_the_geodesic():
    stats = {"examples": 0, "routable": 0, "blocked": 0, "planned": 0}
    ratios: dict[str, list[float]] = {"straight": [], "smooth": []}
    failures: list[str] = []

    @settings(max_examples=24, derandomize=True, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(scenario=clusters())
    def run(scenario):
        stats["examples"] += 1
        a, b = scenario.positions
        geodesic = oracle_geodesic(a, b, scenario.obstacles, scenario.margin)
        if not math.isfinite(geodesic):
            return
        stats["routable"] += 1
        stats["blocked"] += _blocked(scenario)
        for mode in ("straight", "smooth"):
            try:
                result = plan(scenario, None, PlanOptions(mode=mode))
            except PlanningError as exc:
                failures.append(f"{mode} {scenario}: {exc}")
                continue
            stats["planned"] += 1
            t = dense_times(result.trajectory, 2e-4)
            dense = oracle_point_clearance(result.trajectory.position(t), scenario.obstacles)
            assert dense.min() > scenario.margin, (mode, scenario, dense.min())
            ratios[mode].append(result.path_length / geodesic)

    run()
    assert not failures, failures
    assert stats["routable"] >= 0.95 * stats["examples"], stats
    assert stats["blocked"] >= 0.6 * stats["examples"], stats  # most examples need a detour
    assert stats["planned"] == 2 * stats["routable"], stats
    for mode, values in ratios.items():
        assert len(values) >= 10, (mode, len(values))
        assert np.median(values) <= 1.02, (mode, np.median(values), sorted(values))
        assert max(values) <= 1.10, (mode, max(values))
        assert min(values) >= 1 - 1e-3  # never shorter than the shortest clear path (the oracle is within 4e-4)


def test_routes_over_many_segments_are_the_best_combinations_in_order():
    # Eight segments with five discs each: the best route is the sum of each segment's geodesic
    # (oracle above, per segment), and the alternatives come in order of total length.
    rng = np.random.default_rng(7)
    waypoints = [(12.0 * k, 0.0 if k % 2 == 0 else 3.0) for k in range(9)]
    obstacles = []
    for (ax, ay), (bx, by) in itertools.pairwise(waypoints):
        for _ in range(5):
            s = rng.uniform(0.3, 0.7)
            obstacles.append(
                Obstacle(
                    (ax + s * (bx - ax) + rng.uniform(-1, 1), ay + s * (by - ay) + rng.uniform(-1.5, 1.5)), float(rng.uniform(0.5, 1.2))
                )
            )
    scenario = Scenario(waypoints=tuple(Waypoint(p) for p in waypoints), durations=(5.0,) * 8, obstacles=tuple(obstacles))
    found = routes(scenario, [0.0] * len(obstacles), 8, math.radians(30))
    assert len(found) == 8
    lengths = [r.polyline for r in found]
    assert lengths == sorted(lengths)

    def near(a, b):  # the discs within 4 m of segment a-b (fewer discs: the oracle's length can only drop)
        s = np.linspace(0, 1, 200)[:, None]
        line = np.asarray(a) + s * (np.asarray(b) - np.asarray(a))
        return [o for o in obstacles if oracle_point_clearance(line, [o]).min() < 4.0]

    geodesic = sum(oracle_geodesic(a, b, near(a, b), 0.0) for a, b in itertools.pairwise(waypoints))
    assert geodesic * (1 - 1e-3) <= found[0].geodesic <= found[0].polyline <= geodesic * 1.01
    assert len({tuple(v.position for v in r.vias) for r in found}) == 8  # distinct routes
    for r in found:  # every route's polyline clears every disc (analytic, independent of the router)
        points = [waypoints[0]]
        for k in range(8):
            points += [v.position for v in r.vias if v.segment == k] + [waypoints[k + 1]]
        s = np.linspace(0, 1, 400)[:, None]
        for p, q in itertools.pairwise(np.asarray(points)):
            assert oracle_point_clearance(p + s * (q - p), obstacles).min() >= -1e-9
