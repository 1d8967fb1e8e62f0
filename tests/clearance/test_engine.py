"""coal clearances against an analytic planar oracle; profiles, CSV and the clearance command."""

from __future__ import annotations

import csv
import io
import math
import re

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, Obstacle, assert_clear, load_scenario, make_two_link_urdf
from arm_plan.planner import given_trajectory
from urdf_family import family, oracle_clearances, oracle_positions, planar_description, write_family

from conftest import assert_one_line_error, oracle_point_segment


@pytest.fixture(scope="module")
def fat_arm(tmp_path_factory):
    return Arm(make_two_link_urdf(tmp_path_factory.mktemp("fat") / "fat.urdf", 7.0, 5.0, radius=0.3))


@pytest.mark.parametrize("which", ["two_link", "fat"])
def test_coal_matches_the_analytic_distance(which, fat_arm):
    arm = Arm("two_link") if which == "two_link" else fat_arm
    l1, l2 = arm.link_lengths
    radius = arm.link_radii[0]
    rng = np.random.default_rng(42)
    obstacles = [
        Obstacle((float(x), float(y)), float(r))
        for x, y, r in zip(rng.uniform(-10, 10, 4), rng.uniform(-10, 10, 4), rng.uniform(0.5, 3, 4), strict=True)
    ]
    engine = ClearanceEngine(obstacles, arm)
    q = rng.uniform(-np.pi, np.pi, size=(10000, 2))  # 10,000 configurations per arm
    got = engine.distances(q)  # (n, bodies, obstacles)
    elbow = np.stack([l1 * np.cos(q[:, 0]), l1 * np.sin(q[:, 0])], axis=1)
    tip = elbow + np.stack([l2 * np.cos(q[:, 0] + q[:, 1]), l2 * np.sin(q[:, 0] + q[:, 1])], axis=1)
    base = np.zeros_like(tip)
    worst = 0.0
    penetrating = 0
    for k, o in enumerate(obstacles):
        c = np.broadcast_to(np.array(o.center), tip.shape)
        expected = np.stack(
            [
                oracle_point_segment(c, base, elbow) - o.radius - radius,
                oracle_point_segment(c, elbow, tip) - o.radius - radius,
                np.hypot(*(tip - c).T) - o.radius,
            ],
            axis=1,
        )
        worst = max(worst, float(np.max(np.abs(got[:, :, k] - expected))))
        penetrating += int(np.sum(expected < 0))
    assert penetrating > 1000  # the sample really includes overlapping configurations
    assert worst <= 1e-8, worst


def test_point_end_effector_goes_through_the_same_engine():
    rng = np.random.default_rng(5)
    obstacles = [Obstacle((1.0, 2.0), 1.5), Obstacle((-3.0, 0.5), 0.7)]
    engine = ClearanceEngine(obstacles)
    assert engine.bodies == ("tip",)
    points = rng.uniform(-6, 6, size=(2000, 2))
    got = engine.distances(points)[:, 0, :]
    for k, o in enumerate(obstacles):
        np.testing.assert_allclose(got[:, k], np.hypot(*(points - o.center).T) - o.radius, atol=1e-12)


@pytest.fixture(scope="module")
def shapes_arm(tmp_path_factory):
    paths = write_family(tmp_path_factory.mktemp("shapes"))
    return Arm(paths["shapes"])


def test_every_shape_matches_its_planar_distance_with_the_obstacle_centre_inside(shapes_arm):
    """Disc (sphere, vertical cylinder), stadium (tilted capsule), rectangle (box, horizontal
    cylinder) and hexagon (box in a general orientation) against obstacles centred inside or on
    each shadow: penetration depths equal the analytic planar ones (the oracle of urdf_family)."""
    member = family()["shapes"]
    rng = np.random.default_rng(21)
    q = rng.uniform(-math.pi, math.pi, (300, 2))
    inside = 0
    for b in range(len(member.bodies) - 1):
        for qi in q[:20]:
            points = shadow_points(member, b, qi)  # convex combinations: inside the shadow (or on its axis)
            centres = rng.dirichlet(np.ones(len(points)), 12) @ points + rng.normal(0.0, 0.02, (12, 2))
            obstacles = [Obstacle((float(x), float(y)), float(r)) for (x, y), r in zip(centres, rng.uniform(0.05, 1.5, 12), strict=True)]
            got = ClearanceEngine(obstacles, shapes_arm).distances(qi)[0]
            expected = oracle_clearances(member, qi, obstacles)[0]
            worst = float(np.max(np.abs(got - expected)))
            assert worst <= 1e-8, (member.bodies[b], worst)
            radii = np.array([o.radius for o in obstacles])
            inside += int(np.sum(expected[b] + radii < 0))  # the centre itself is inside the shadow
    assert inside > 400, inside


def shadow_points(member, b, q):
    """Points of body b's shadow (its oracle description's points moved to q), world frame."""
    rank = {"base_link": 0, "link1": 1, "link2": 2, "gripper": 2}
    g = sorted(member.geometries, key=lambda g: rank[g.link])[b]
    _kind, points, _ = planar_description(member, g)
    a1, a2, elbow, _ = oracle_positions(member, q)
    if rank[g.link] == 0:
        return points
    angle, origin = (a1[0], np.asarray(member.base[:2])) if rank[g.link] == 1 else (a2[0], elbow[0])
    c, s = math.cos(angle), math.sin(angle)
    world = origin + points @ np.array([[c, s], [-s, c]])
    return np.asarray(world)


def test_a_cylinder_a_rounding_off_horizontal_is_enclosed(tmp_path):
    """rpy 1.5707963 (pi/2 to 7 decimals) tilts a flat cylinder 2.7e-8 rad: it loads, measured by the
    rectangle enclosing its shadow, within 1e-8 m of the horizontal one's planar distance."""
    text = family()["shapes"].urdf.replace(
        'rpy="0.0 1.5707963267948966 0.0"/>\n      <geometry><cylinder radius="0.1"',
        'rpy="0.0 1.5707963 0.0"/>\n      <geometry><cylinder radius="0.1"',
    )
    assert "1.5707963 0.0" in text
    path = tmp_path / "rounded.urdf"
    path.write_text(text)
    arm = Arm(path)
    rng = np.random.default_rng(2)
    obstacles = [Obstacle((float(x), float(y)), 0.5) for x, y in rng.uniform(-12, 12, (6, 2))]
    q = rng.uniform(-3, 3, (2000, 2))
    got = ClearanceEngine(obstacles, arm).distances(q)
    expected = oracle_clearances(family()["shapes"], q, obstacles)
    rod = family()["shapes"].bodies.index("link2:rod")
    assert np.all(got[:, rod] <= expected[:, rod] + 1e-12)  # enclosing: never more clearance
    assert float(np.max(np.abs(got - expected))) <= 1e-8


@pytest.fixture(scope="module")
def task3_profiles():
    scenario = load_scenario("report-task3")
    trajectory, _ = given_trajectory(scenario)
    engine = ClearanceEngine(scenario.obstacles, Arm("two_link"))
    return {e: engine.profile(trajectory, 1e-3, e) for e in (1, -1)}


def test_profile_and_assert_clear(task3_profiles):
    profile = task3_profiles[1]
    assert profile.times.size == 8001 and profile.bodies == ("link1", "link2", "tip")
    worst = profile.worst
    assert worst.clearance == profile.min_clearance < 0
    at = np.searchsorted(profile.times, worst.time)
    assert profile.clearances[at, profile.bodies.index(worst.body), worst.obstacle] == worst.clearance
    per_body = profile.worst_per_body()
    assert min(w.clearance for w in per_body.values()) == worst.clearance
    with pytest.raises(AssertionError) as info:
        assert_clear(profile, margin=0.05)
    message = str(info.value)
    assert worst.body in message and f"t = {worst.time:.6g} s" in message and "obstacle 0" in message
    assert not profile.is_clear()


def test_clearance_command_reports_collisions_for_both_elbows(cli, tmp_path):
    out = tmp_path / "c.csv"
    result = cli("clearance", "report-task3", "--csv", str(out))
    assert_one_line_error(
        result, "not clear at margin 0 m", "elbow +1 NOT clear", "elbow -1 NOT clear", code=3
    )  # the CSV is still the report
    assert "elbow +1" in result.out and "elbow -1" in result.out
    assert result.out.count("NOT clear") == 4  # each elbow: sampled and certified
    rows = list(csv.reader(io.StringIO(out.read_text())))
    assert rows[0] == ["t", "x", "y", "q1", "q2", "clearance_link1_0", "clearance_link2_0", "clearance_tip_0", "min_clearance"]
    assert len(rows) == 8002
    values = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(values[:, -1], values[:, 5:8].min(axis=1))
    assert values[:, -1].min() < 0


def test_clearance_csv_for_a_point_has_empty_joint_columns(cli, tmp_path):
    out = tmp_path / "p.csv"
    assert cli("clearance", "report-task2", "--csv", str(out)).code == 3  # not clear; the CSV is written all the same
    rows = list(csv.reader(io.StringIO(out.read_text())))
    assert rows[0] == ["t", "x", "y", "q1", "q2", "clearance_tip_0", "min_clearance"]
    assert rows[1][3] == "nan" and rows[1][4] == "nan"  # np.loadtxt reads nan, not empty cells


def test_clearance_out_of_reach_and_bad_obstacle(cli, tmp_path):
    small = make_two_link_urdf(tmp_path / "small.urdf", 4.0, 3.0)
    result = cli("clearance", "report-task3", "--robot", str(small))
    assert result.code == 3 and len(result.err.strip().splitlines()) == 1 and "out of reach" in result.err, result.err
    match = re.search(r"tip point \(([-0-9.e]+), ([-0-9.e]+)\) m at t = ([0-9.e]+) s", result.err)
    x, y, t = (float(v) for v in match.groups())
    trajectory, _ = given_trajectory(load_scenario("report-task3"))
    np.testing.assert_allclose(trajectory.position(t), [x, y], atol=1e-4)  # the named point is at the named time
    assert np.hypot(x, y) > 7.0 and np.hypot(*trajectory.position(t - 1e-3)) <= 7.0  # the first sample out of reach
    scenario = tmp_path / "bad.toml"
    scenario.write_text(
        "durations = [1.0]\n[[waypoints]]\nposition = [1.0, 1.0]\n[[waypoints]]\nposition = [2.0, 1.0]\n"
        "[[obstacles]]\ncenter = [5.0, 5.0]\nradius = -0.5\n"
    )
    assert_one_line_error(cli("clearance", str(scenario)), "obstacles[0].radius")


def test_shapes_without_an_exact_shadow_are_refused():
    """Shapes the URDF family cannot express but coal can: refused, never approximated."""
    import coal

    from arm_plan.robot.shadows import ShapeError, shadow_of

    for shape in (coal.Ellipsoid(1.0, 2.0, 3.0), coal.Cone(1.0, 2.0)):
        with pytest.raises(ShapeError, match=type(shape).__name__):
            shadow_of(shape, np.eye(3), np.zeros(3))
    tilt = 0.5
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(tilt), -math.sin(tilt)], [0.0, math.sin(tilt), math.cos(tilt)]])
    with pytest.raises(ShapeError, match=r"tilted 28\.6479 deg"):
        shadow_of(coal.Cylinder(0.2, 1.0), rotation, np.zeros(3))
    segment = shadow_of(coal.Cylinder(0.0, 2.0), rotation, np.zeros(3))  # radius 0: its shadow is the projected axis
    assert segment.kind == "stadium" and segment.radius == 0.0
    np.testing.assert_allclose(np.abs(segment.points[:, 1]), math.sin(tilt), atol=1e-15)


@pytest.mark.parametrize("dof", [3, 4, 6])
def test_arms_of_n_joints_distances_and_broad_phase_match_the_oracle(tmp_path, dof):
    from chain_family import Chain, oracle_clearances

    rng = np.random.default_rng(200 + dof)
    chain = Chain(
        lengths=tuple(float(v) for v in rng.uniform(1.0, 3.0, dof)),
        radius=float(rng.uniform(0.02, 0.3)),
        base=(1.0, 2.0, 0.4),
        yaw=-0.6,
        signs=tuple(int(s) for s in rng.choice([-1, 1], dof)),
    )
    discs = [
        ((float(x), float(y)), float(r))
        for x, y, r in zip(rng.uniform(-6, 8, 5), rng.uniform(-5, 9, 5), rng.uniform(0.2, 1.5, 5), strict=True)
    ]
    engine = ClearanceEngine([Obstacle(c, r) for c, r in discs], Arm(chain.write(tmp_path)))
    q = rng.uniform(-np.pi, np.pi, (64, dof))
    oracle = oracle_clearances(chain, q, discs)
    exact = engine.distances(q)
    np.testing.assert_allclose(exact, oracle, rtol=0, atol=1e-9)
    assert engine.body_joints == (*range(1, dof + 1), dof) and engine.levers.shape == (dof + 1, dof)
    minimum = engine.minimum(q)
    np.testing.assert_array_equal(minimum.clearance, exact.reshape(64, -1).min(axis=1))
    below = 1.0
    broad = engine._distances(q, engine.arm.positions(q)[1], exact_below=below)
    near = exact <= below
    assert near.sum() >= 20 and (~near).sum() >= 20  # both kinds met
    np.testing.assert_array_equal(broad[near], exact[near])
    assert np.all(broad[~near] > below) and np.all(broad <= exact + 1e-12)


def test_many_obstacles_skip_the_batched_model_and_keep_every_float():
    from arm_plan.clearance.engine import BATCH, BATCH_OBSTACLES

    arm = Arm("two_link")
    rng = np.random.default_rng(11)
    obstacles = [
        Obstacle((float(x), float(y)), float(r)) for x, y, r in zip(*rng.uniform(-15, 15, (2, 12)), rng.uniform(0.3, 2, 12), strict=True)
    ]
    assert len(obstacles) > BATCH_OBSTACLES
    q = rng.uniform(-np.pi, np.pi, (3 * BATCH + 5, 2))  # full batches and a remainder
    many = ClearanceEngine(obstacles, arm)
    got = many.distances(q)
    assert many._batch is None  # the 16-copy model of all 12 obstacles was never built
    for k, o in enumerate(obstacles):
        alone = ClearanceEngine([o], arm)
        assert np.array_equal(got[:, :, k], alone.distances(q)[:, :, 0])  # through its batched model: the same floats
        assert alone._batch is not None
    l1, l2 = arm.link_lengths
    elbow = np.stack([l1 * np.cos(q[:, 0]), l1 * np.sin(q[:, 0])], axis=1)
    tip = elbow + np.stack([l2 * np.cos(q[:, 0] + q[:, 1]), l2 * np.sin(q[:, 0] + q[:, 1])], axis=1)
    radius = arm.link_radii[0]
    for k, o in enumerate(obstacles):  # and the analytic planar distances
        c = np.broadcast_to(np.array(o.center), tip.shape)
        np.testing.assert_allclose(got[:, 0, k], oracle_point_segment(c, np.zeros_like(tip), elbow) - o.radius - radius, rtol=0, atol=1e-8)
        np.testing.assert_allclose(got[:, 1, k], oracle_point_segment(c, elbow, tip) - o.radius - radius, rtol=0, atol=1e-8)
        np.testing.assert_allclose(got[:, 2, k], np.hypot(*(tip - c).T) - o.radius, rtol=0, atol=1e-12)


@pytest.mark.parametrize("which", ["two_link", "gripper"])
def test_minimum_is_the_argmin_of_distances_pair_and_all_on_both_paths(tmp_path, which):
    """Both ways of :meth:`minimum` (every pair through the batched model; one call per
    configuration reading the closest pair, for more than BATCH_OBSTACLES obstacles or fewer than
    BATCH configurations) give distances()' argmin: value, body and obstacle, ties included (the
    bundled arm's links have radius 0, so link2 and the tip tie whenever link2's closest point is
    the tip; the gripper arm has a fixed base body)."""
    from arm_plan.clearance.engine import BATCH, BATCH_OBSTACLES

    arm = Arm("two_link") if which == "two_link" else Arm(write_family(tmp_path)["gripper"])
    rng = np.random.default_rng(31)
    centres, radii = rng.uniform(-12, 12, (BATCH_OBSTACLES + 4, 2)), rng.uniform(0.3, 2.0, BATCH_OBSTACLES + 4)
    obstacles = [Obstacle((float(x), float(y)), float(r)) for (x, y), r in zip(centres, radii, strict=True)]
    ties = paths = fixed = 0
    for count in (3, BATCH_OBSTACLES + 4):  # the batched model, then one call per configuration
        engine = ClearanceEngine(obstacles[:count], arm)
        for n in (40 * BATCH + 5, BATCH - 1):
            q = rng.uniform(-np.pi, np.pi, (n, 2))
            flat = engine.distances(q).reshape(n, -1)
            pair = np.argmin(flat, axis=1)  # the first of the smallest, body-major, the tip last
            got = engine.minimum(q)
            assert got.clearance.tolist() == flat[np.arange(n), pair].tolist()
            assert got.body.tolist() == (pair // count).tolist() and got.obstacle.tolist() == (pair % count).tolist()
            ties += int(np.sum(np.sum(flat == flat[np.arange(n), pair][:, None], axis=1) > 1))
            fixed += int(np.sum(np.isin(got.body, engine._fixed)))
            paths += 1
    assert paths == 4 and ties >= (30 if which == "two_link" else 5), ties
    assert fixed >= 100 if which == "gripper" else fixed == 0, fixed  # the fixed base body is often the closest
