"""The broad phase (clearance/broad_phase.py, ClearanceEngine.at_points(exact_below=...) and the
segment boxes of tip_bounds) against the exact engine, and plans that far discs do not change.

Oracles: the engine without the broad phase (every pair through coal), which the urdf_family
tests compare to an analytic planar distance; a dense sampling of the tip's distance.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, Obstacle, load_scenario
from arm_plan.clearance.broad_phase import SAFETY, BodyBalls
from arm_plan.clearance.tip_bounds import point_minima
from arm_plan.io.plan_outputs import plan_to_dict
from arm_plan.planner import PlanOptions, given_trajectory, plan
from arm_plan.robot.shadows import equivalent_shape
from urdf_family import write_family

#: Task 3's arm never comes within 2.5 m of these (8 x 8 discs at x <= -3 m, many within reach).
FAR = tuple(Obstacle((-17.0 + 2 * i, -10.5 + 3 * j), 0.5) for i in range(8) for j in range(8))


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    paths = write_family(tmp_path_factory.mktemp("family"))
    return {name: Arm(path) for name, path in paths.items()} | {"two_link": Arm("two_link")}


def _obstacles(rng: np.random.Generator, count: int) -> list[Obstacle]:
    return [
        Obstacle((float(x), float(y)), float(r))
        for x, y, r in zip(*rng.uniform(-20, 20, (2, count)), rng.uniform(0.1, 3, count), strict=True)
    ]


def test_the_balls_bound_every_exact_distance_of_every_family_arm(arms):
    rng = np.random.default_rng(8)
    tight = 0
    for name in sorted(arms):
        arm = arms[name]
        obstacles = _obstacles(rng, 12)
        engine = ClearanceEngine(obstacles, arm)
        moving = [b for b, body in enumerate(arm.collision_bodies) if body.joint != 0]
        balls = BodyBalls(arm, [arm.collision_bodies[b] for b in moving], engine._centres, engine._radii)
        q = rng.uniform(-math.pi, math.pi, (400, 2))
        exact = engine.distances(q)[:, moving, :]
        bounds = balls.bounds(balls.centres(q * np.array(arm.axis_signs, dtype=float)))
        assert np.all(bounds.lower <= exact - SAFETY + 1e-12), name
        assert np.all(exact <= bounds.upper + 1e-9), name
        tight += int(np.sum(exact - bounds.lower < 0.5))
    assert tight > 100  # bounds within 0.5 m of the distance: the test sees the bound near its limit


def test_exact_below_keeps_every_near_entry_and_each_minimum_to_the_last_bit(arms):
    rng = np.random.default_rng(9)
    skipped = near_minima = bitwise = 0
    for name in sorted(arms):
        arm = arms[name]
        engine = ClearanceEngine(_obstacles(rng, 20), arm)
        r = rng.uniform(arm.min_reach + 0.1, 0.95 * arm.reach, 400)
        a = rng.uniform(-math.pi, math.pi, 400)
        points = np.asarray(arm.base)[:2] + np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        # Spheres and capsules against spheres are closed forms in coal: the same floats in any
        # model. Boxes and convex meshes go through GJK, whose warm start (the support hint kept
        # from the previous query) moves the last bits: the engine alone already differs by up
        # to ~4e-15 m between two orders of the same queries.
        analytic = all(type(equivalent_shape(b.shadow)[0]).__name__ in ("Sphere", "Capsule") for b in arm.collision_bodies)
        tol = 0.0 if analytic else 1e-12
        for exact_below in (0.0, 1.0, 4.0):
            for elbow in (1, -1):
                _, exact = engine.at_points(points, elbow)
                _, near = engine.at_points(points, elbow, exact_below=exact_below)
                computed = near <= exact_below
                assert np.max(np.abs(near[computed] - exact[computed]), initial=0.0) <= tol, name
                assert np.all(exact[computed] <= exact_below + tol)
                assert np.all(near[~computed] <= exact[~computed] + 1e-12), name  # lower bounds
                flat_exact, flat_near = exact.reshape(len(points), -1), near.reshape(len(points), -1)
                low = flat_exact.min(axis=1) <= exact_below - tol
                assert np.max(np.abs(flat_near.min(axis=1)[low] - flat_exact.min(axis=1)[low]), initial=0.0) <= tol
                ordered = np.sort(flat_exact, axis=1)
                distinct = low & (ordered[:, 1] - ordered[:, 0] > 2 * tol)
                assert np.array_equal(flat_near.argmin(axis=1)[distinct], flat_exact.argmin(axis=1)[distinct])  # the same nearest pair
                skipped += int(np.sum(~computed))
                near_minima += int(np.sum(distinct))
                bitwise += int(analytic)
    assert skipped > 10_000 and near_minima > 1_000 and bitwise >= 30, (skipped, near_minima, bitwise)


def test_the_segment_boxes_keep_the_tip_bounds_sound_and_leave_near_discs_alone():
    scenario = load_scenario("report-task3")
    trajectory = given_trajectory(scenario)[0]
    centres = np.array([(10.0, 7.0), (-3.0, 4.5), (2.0, -6.0), (30.0, 30.0)])
    radii = np.array([1.5, 0.5, 1.0, 2.0])
    knots = trajectory.knots
    lo = np.concatenate([np.linspace(a, b, 11)[:-1] for a, b in itertools.pairwise(knots)])
    hi = np.concatenate([np.linspace(a, b, 11)[1:] for a, b in itertools.pairwise(knots)])
    segment = np.repeat(np.arange(knots.size - 1), 10)
    enough = 0.5
    boxed = point_minima(trajectory, segment, lo, hi, centres, radii, enough=enough)
    alone = point_minima(trajectory, segment, lo, hi, centres[:1], radii[:1], enough=enough)
    assert np.array_equal(boxed.lower[:, 0], alone.lower[:, 0]) and np.array_equal(boxed.time[:, 0], alone.time[:, 0])
    t = np.linspace(0.0, trajectory.duration, 400_001)
    p = trajectory.position(t)
    for i in range(lo.size):
        inside = (t >= lo[i]) & (t <= hi[i])
        dense = np.hypot(p[inside, 0, None] - centres[:, 0], p[inside, 1, None] - centres[:, 1]).min(axis=0) - radii
        assert np.all(boxed.lower[i] <= dense + 1e-12)
        at = trajectory.position(boxed.time[i])
        np.testing.assert_allclose(boxed.value[i], np.hypot(*(at - centres).T) - radii, rtol=0, atol=1e-12)  # evaluated there
        assert np.all((boxed.time[i] >= lo[i]) & (boxed.time[i] <= hi[i]))
    assert np.all(boxed.lower[:, 1:] > enough)  # the far discs got only their boxes' bounds


def _comparable(data):
    out = {k: v for k, v in data.items() if k not in ("obstacles", "distance_queries")}
    out["scenario"] = {k: v for k, v in data["scenario"].items() if k != "obstacles"}
    return out


@pytest.mark.parametrize("options", [PlanOptions(), PlanOptions(mode="straight"), PlanOptions(objective="joint-motion")], ids=str)
def test_far_discs_change_no_number_of_the_plan(options):
    scenario = load_scenario("report-task3")
    arm = Arm("two_link")
    alone = plan(scenario, arm, options)
    crowded = plan(dataclasses.replace(scenario, obstacles=scenario.obstacles + FAR), arm, options)
    assert _comparable(plan_to_dict(crowded)) == _comparable(plan_to_dict(alone))
    assert crowded.worst == alone.worst and crowded.certified_min_clearance == alone.certified_min_clearance
    assert crowded.worst is not None and crowded.worst.obstacle == 0
    if options == PlanOptions():  # the default: the descent's model skips the far pairs
        assert crowded.queries < 8 * alone.queries  # every pair at every sample would be 65 times as many


def test_exact_below_with_no_point_no_obstacle_or_no_arm():
    arm = Arm("two_link")
    assert ClearanceEngine(FAR).at_points(np.empty((0, 2)), exact_below=1.0)[1].shape == (0, 1, 64)
    assert ClearanceEngine([], arm).at_points([[9.0, 9.0]], 1, exact_below=1.0)[1].shape == (1, 3, 0)
    point = ClearanceEngine([Obstacle((1.0, 0.0), 0.5), Obstacle((40.0, 0.0), 0.5)])
    values = point.at_points([[0.0, 0.0]], exact_below=1.0)[1]
    assert values[0, 0, 0] == 0.5 and 39.4 < values[0, 0, 1] <= 39.5  # near: exact; far: the box's bound
