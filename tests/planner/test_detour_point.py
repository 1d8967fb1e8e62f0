"""arm_plan.planner.detour_point: the samples of a detour's pieces and the clearances at tip
points, against the law of cosines and segment distances written in the tests (conftest)."""

from __future__ import annotations

import numpy as np

from arm_plan import Arm, ClearanceEngine, Obstacle, make_two_link_urdf
from arm_plan.planner.detour_point import PIECE_SAMPLES, clearances_at, piece_samples

from conftest import oracle_arm_clearance, oracle_point_segment


def test_piece_samples_lie_on_the_polyline_without_its_ends():
    points = [np.array([0.0, 0.0]), np.array([3.0, 4.0]), np.array([3.0, -1.0])]
    samples = piece_samples(points)
    assert samples.shape == (2 * PIECE_SAMPLES - 2, 2)
    on_first = oracle_point_segment(samples, np.broadcast_to(points[0], samples.shape), np.broadcast_to(points[1], samples.shape))
    on_second = oracle_point_segment(samples, np.broadcast_to(points[1], samples.shape), np.broadcast_to(points[2], samples.shape))
    assert np.all(np.minimum(on_first, on_second) <= 1e-12)
    assert not any(np.array_equal(s, points[0]) or np.array_equal(s, points[2]) for s in samples)
    assert sum(np.array_equal(s, points[1]) for s in samples) == 2  # the inner knot ends one piece and starts the next


def test_clearances_at_tip_points_and_minus_infinity_out_of_reach(tmp_path):
    arm = Arm(make_two_link_urdf(tmp_path / "arm.urdf", 7.0, 5.0))
    obstacles = [Obstacle((6.0, 6.0), 1.0), Obstacle((-4.0, 3.0), 0.5)]
    engine = ClearanceEngine(obstacles, arm)
    points = np.array([[10.0, 2.0], [13.0, 0.0], [3.0, 8.0], [0.5, 0.2]])  # 13 m and 0.54 m: out of the annulus 2..12 m
    for elbow in (1, -1):
        d = clearances_at(engine, points, elbow)
        assert d.shape == (4, len(engine.bodies), 2)
        assert np.all(d[[1, 3]] == -np.inf)
        reachable = points[[0, 2]]
        np.testing.assert_allclose(
            d[[0, 2]].min(axis=(1, 2)), oracle_arm_clearance(reachable, obstacles, 7.0, 5.0, elbow), rtol=0, atol=1e-9
        )
