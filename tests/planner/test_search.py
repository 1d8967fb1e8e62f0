"""The planner: tangent candidates, Tasks 2 and 3, the extra cases, properties and bad input."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arm_plan import Arm, Obstacle, PlanningError, Scenario, UnreachableError, Waypoint, load_scenario, plan
from arm_plan.geometry.tangents import tangent_points, via_candidates
from arm_plan.planner import SEED_FRACTION, Plan, PlanOptions
from arm_plan.planner.strategies import make_context
from arm_plan.planner.timing import Candidate

from conftest import assert_one_line_error, dense_times, oracle_arm_clearance, oracle_point_clearance

# design.md section 3, computed independently of this package.
TASK2_UPPER = (10.218088, 8.529859)
TASK2_LOWER = (9.907536, 5.344517)
B, C, O, R = np.array([5.0, 8.0]), np.array([14.0, 7.0]), np.array([10.0, 7.0]), 1.5  # noqa: E741 (the report's names)


@pytest.fixture(scope="module")
def two_link():
    return Arm("two_link")


def test_task2_exact_tangent_candidates():
    candidates = via_candidates(B, C, O, R)
    np.testing.assert_allclose(candidates[1], TASK2_UPPER, atol=1e-6)
    np.testing.assert_allclose(candidates[-1], TASK2_LOWER, atol=1e-6)
    for d, total in ((candidates[1], 9.324544), (candidates[-1], 9.994541)):
        assert np.linalg.norm(d - B) + np.linalg.norm(d - C) == pytest.approx(total, abs=1e-6)


def test_tangent_points_are_tangent():
    rng = np.random.default_rng(0)
    for _ in range(200):
        o, r = rng.normal(size=2), rng.uniform(0.1, 2)
        p = o + (r + rng.uniform(0.01, 5)) * np.array([math.cos(a := rng.uniform(0, 7)), math.sin(a)])
        for t in tangent_points(p, o, r):
            assert np.hypot(*(t - o)) == pytest.approx(r, rel=1e-12)
            assert np.dot(t - o, t - p) == pytest.approx(0.0, abs=1e-9)


def _arm_clear_dense(result, dt=1e-4):
    t = dense_times(result.trajectory, dt)
    points = result.trajectory.position(t)
    l1, l2 = result.arm.link_lengths
    return oracle_arm_clearance(points, result.scenario.obstacles, l1, l2, result.elbow, result.arm.link_radii[0])


def test_task2_straight_bisect():
    result = plan(load_scenario("report-task2"), None, PlanOptions(mode="straight", shift="bisect"))
    assert len(result.via_points) == 1
    d = np.array(result.via_points[0].position)
    assert d[1] > O[1]  # above the obstacle
    t_b = result.trajectory.knots[1]
    assert result.trajectory.arc_length(t_b) <= 9.3246 + 1e-4
    t = dense_times(result.trajectory, 1e-5)
    dense = oracle_point_clearance(result.trajectory.position(t), result.scenario.obstacles)
    assert dense.min() > 0  # strictly clear
    assert result.min_clearance > 0 and 0 < result.shift <= SEED_FRACTION * R
    # B's velocity is free and straight mode sets it to zero: B -> D -> C are straight lines.
    np.testing.assert_allclose(result.velocities, 0.0)


def test_task2_seed_shift_is_a_multiple_of_r_over_50():
    result = plan(load_scenario("report-task2"), None, PlanOptions(mode="straight", shift="seed"))
    steps = result.shift / (R * SEED_FRACTION)
    assert steps >= 1 and abs(steps - round(steps)) < 1e-9
    d, tangent = np.array(result.via_points[0].position), np.array(result.via_points[0].tangent)
    assert np.hypot(*(d - O)) - np.hypot(*(tangent - O)) == pytest.approx(result.shift, abs=1e-12)


@pytest.mark.parametrize("mode", ["straight", "smooth"])
@pytest.mark.parametrize("shift", ["optimal", "bisect"])
def test_task3_both_modes(mode, shift, two_link):
    result = plan(load_scenario("report-task3"), two_link, PlanOptions(mode=mode, shift=shift))
    assert result.elbow == 1
    assert len(result.via_points) >= 1 and all(v.position[1] < O[1] for v in result.via_points)  # below the obstacle
    assert shift == "optimal" or len(result.via_points) == 1
    assert result.profile.times[1] - result.profile.times[0] == pytest.approx(1e-3)
    assert result.profile.min_clearance > 0  # coal, every 1 ms
    assert _arm_clear_dense(result).min() > 0  # analytic, no coal, every 0.1 ms
    assert np.all(result.profile.q[:, 1] > 0)


def test_task3_smooth_velocities_use_each_segments_own_duration(two_link):
    result = plan(load_scenario("report-task3"), two_link, PlanOptions(mode="smooth"))
    k, t = result.knots, result.trajectory.durations
    for i in (1, 2):
        expected = ((k[i] - k[i - 1]) / t[i - 1] + (k[i + 1] - k[i]) / t[i]) / 2
        np.testing.assert_allclose(result.velocities[i], expected, atol=1e-12)
    np.testing.assert_allclose(result.velocities[[0, -1]], 0.0)


@pytest.mark.parametrize("name", ["report-case2", "report-case3"])
def test_extra_cases_plan_and_are_clear(name, two_link):
    result = plan(load_scenario(name), two_link)
    assert result.is_clear and _arm_clear_dense(result).min() > 0


def test_case3_candidates_are_mirror_images():
    s = load_scenario("report-case3")
    candidates = via_candidates(s.positions[1], s.positions[2], s.obstacles[0].center, s.obstacles[0].radius)
    left, right = candidates[1], candidates[-1]
    assert left[0] - 6.0 == pytest.approx(-(right[0] - 6.0), abs=1e-12) and left[1] == pytest.approx(right[1], abs=1e-12)


def test_plan_json_contract(cli, tmp_path):
    out, csv = tmp_path / "plan.json", tmp_path / "c.csv"
    result = cli("plan", "--out", str(out), "--csv", str(csv))
    assert result.code == 0, result.err
    data = json.loads(out.read_text())
    for key in (
        "order",
        "mode",
        "margin",
        "waypoints",
        "via_points",
        "velocities",
        "durations",
        "coefficients",
        "robot",
        "elbow",
        "min_clearance",
        "min_clearance_time",
        "shift_iterations",
    ):
        assert key in data
    vias = len(data["via_points"])
    assert vias >= 1 and len(data["waypoints"]) == 3 + vias and data["elbow"] == 1
    assert data["robot"]["link_lengths"] == [9.0, 9.0] and data["robot"]["urdf"] == "urdf/two_link.urdf"
    assert len(data["coefficients"]["x"]) == 2 + vias and len(data["coefficients"]["x"][0]) == 4
    assert sum(data["durations"]) == pytest.approx(8.0)
    # The coefficients reproduce the knots.
    for k, (cx, cy) in enumerate(zip(data["coefficients"]["x"], data["coefficients"]["y"], strict=True)):
        assert cx[0] == pytest.approx(data["waypoints"][k][0]) and cy[0] == pytest.approx(data["waypoints"][k][1])
    assert csv.read_text().count("\n") == 8002


def test_plan_point_with_robot_none(cli, tmp_path):
    out = tmp_path / "p.json"
    assert cli("plan", "report-task3", "--robot", "none", "--out", str(out)).code == 0
    data = json.loads(out.read_text())
    assert data["robot"] is None and data["elbow"] is None


def test_traj_json_shape(cli, tmp_path):
    out = tmp_path / "t.json"
    result = cli("traj", "report-task1", "--out", str(out))
    assert result.code == 0
    assert "0.0260" in result.out and "-0.0260" not in result.out
    data = json.loads(out.read_text())
    assert data["via_points"] == [] and data["robot"] is None and data["min_clearance"] is None
    np.testing.assert_allclose(np.array(data["coefficients"]["y"])[1], [8.0, 0.25, -0.22, 0.026], atol=5e-5)


# ----- bad input --------------------------------------------------------------------------------


def _scenario_file(tmp_path, waypoints, obstacles, robot=None, durations=None):
    lines = []
    if robot:
        lines.append(f'robot = "{robot}"')
    lines.append(f"durations = {durations or [3.0] * (len(waypoints) - 1)}")
    for p in waypoints:
        lines.append(f"[[waypoints]]\nposition = [{p[0]}, {p[1]}]")
    for c, r in obstacles:
        lines.append(f"[[obstacles]]\ncenter = [{c[0]}, {c[1]}]\nradius = {r}")
    path = tmp_path / "s.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_waypoint_inside_an_obstacle(cli, tmp_path):
    path = _scenario_file(tmp_path, [(2, 5), (5, 8), (10.5, 7)], [((10, 7), 1.5)])
    assert_one_line_error(cli("plan", path, "--robot", "none"), "waypoint C", "inside or on obstacle 0", code=3)


def test_waypoint_out_of_reach(cli, tmp_path):
    path = _scenario_file(tmp_path, [(2, 5), (19, 1)], [], robot="two_link")
    assert_one_line_error(cli("plan", path), "waypoint B", "out of reach", "(19, 1)", code=3)


def test_obstacle_covering_the_base(cli, tmp_path):
    path = _scenario_file(tmp_path, [(2, 5), (5, 8)], [((0.5, 0.0), 1.0)], robot="two_link")
    assert_one_line_error(cli("plan", path), "covers link1 (turning about the base joint", "link1 is", "from obstacle 0", code=3)


def test_no_elbow_clear_at_a_waypoint(cli, tmp_path):
    # Obstacles on both possible elbow positions of the tip at (9, 9): (9, 0) and (0, 9).
    path = _scenario_file(tmp_path, [(2, 5), (9, 9)], [((9, 0), 1.0), ((0, 9), 1.0)], robot="two_link")
    assert_one_line_error(cli("plan", path), "no elbow is clear at waypoint B", code=3)


def test_a_wall_with_free_ends_is_walked_around(tmp_path):
    # A wall of overlapping circles across the path: a cluster with free ends, not a wall without gap.
    wall = [((5.0, y), 1.2) for y in np.arange(-12.0, 12.1, 2.0)]
    obstacles = tuple(Obstacle(c, r) for c, r in wall)
    scenario = Scenario(waypoints=(Waypoint((0.0, 0.0)), Waypoint((10.0, 0.0))), durations=(5.0,), obstacles=obstacles)
    for mode in ("straight", "smooth"):
        result = plan(scenario, None, PlanOptions(mode=mode))
        assert result.is_clear and result.certified_min_clearance > 0
        t = dense_times(result.trajectory, 1e-4)
        assert oracle_point_clearance(result.trajectory.position(t), obstacles).min() > 0
        # Around an end of the wall: at |y| >= 12 + 1.2 somewhere.
        assert np.abs(result.trajectory.position(t)[:, 1]).max() > 13.2
    # The shortest way: tangent from (0, 0) to the end disc's circle, its arc, tangent to (10, 0).
    straight = plan(scenario, None, PlanOptions(mode="straight"))
    c, r = np.array([5.0, 12.0]), 1.2
    d = np.hypot(*c)
    tangent = math.sqrt(d * d - r * r)
    arc = r * 2 * (math.atan2(c[1], c[0]) + math.asin(r / d))  # over the top, between the two tangent points
    geodesic = 2 * tangent + arc
    # Via points stand in for the arc (corners outside it): a little longer, never shorter.
    assert geodesic <= straight.path_length <= 1.005 * geodesic


def test_a_goal_walled_in_by_overlapping_discs_exits_3(cli, tmp_path):
    ring = [((10 + 3 * math.cos(a), 3 * math.sin(a)), 1.2) for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    path = _scenario_file(tmp_path, [(0, 0), (10, 0)], ring)
    assert_one_line_error(cli("plan", path, "--robot", "none"), "no gap", "segment AB", code=3)


def test_plan_rejects_bad_options(cli):
    assert_one_line_error(cli("plan", "--mode", "wiggly"), "--mode")
    assert_one_line_error(cli("plan", "--margin", "-1"), "margin")
    assert_one_line_error(cli("plan", "--dt", "0"), "--dt")
    assert_one_line_error(cli("plan", "--shift", "sideways"), "--shift")


# ----- properties -------------------------------------------------------------------------------


@st.composite
def scenarios(draw):
    arm = draw(st.booleans())
    n_obstacles = draw(st.integers(1, 3))
    mode = draw(st.sampled_from(["straight", "smooth"]))

    def point():
        r = draw(st.floats(4.0, 16.0))
        a = draw(st.floats(-1.2, 2.6))
        return (round(r * math.cos(a), 3), round(r * math.sin(a), 3))

    waypoints = [point() for _ in range(draw(st.integers(2, 4)))]
    obstacles = []
    for _ in range(n_obstacles):
        k = draw(st.integers(0, len(waypoints) - 2))
        s = draw(st.floats(0.2, 0.8))
        a, b = np.array(waypoints[k]), np.array(waypoints[k + 1])
        c = a + s * (b - a) + np.array([draw(st.floats(-1, 1)), draw(st.floats(-1, 1))])
        obstacles.append(Obstacle((float(c[0]), float(c[1])), draw(st.floats(0.3, 1.5))))
    velocities = [None] * len(waypoints)
    if len(waypoints) > 2 and draw(st.booleans()):
        velocities[1] = (draw(st.floats(-1, 1)), draw(st.floats(-1, 1)))
    return Scenario(
        waypoints=tuple(Waypoint(p, () if v is None else (v,)) for p, v in zip(waypoints, velocities, strict=True)),
        durations=tuple(draw(st.floats(1.0, 6.0)) for _ in range(len(waypoints) - 1)),
        obstacles=tuple(obstacles),
        mode=mode,
        robot="two_link" if arm else None,
        order=draw(st.sampled_from([3, 3, 5])),
    )


def test_every_returned_plan_is_clear_and_meets_its_constraints(two_link):
    # A proof that no plan exists ("no plan can exist": a waypoint in an obstacle, no elbow clear)
    # is not the search's failure; the meaningful examples are those it planned or failed to plan.
    outcomes = {"planned": 0, "proven": 0, "not found": 0}

    @settings(max_examples=25, derandomize=True, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(scenario=scenarios())
    def run(scenario):
        try:
            _check_returned_plan(scenario, two_link)
            outcomes["planned"] += 1
        except (PlanningError, UnreachableError) as exc:
            assert str(exc) and "\n" not in str(exc)
            assert str(exc).startswith(("no plan can exist", "no plan found with --shift optimal")), exc
            outcomes["proven" if str(exc).startswith("no plan can exist") else "not found"] += 1

    run()
    meaningful = outcomes["planned"] + outcomes["not found"]
    assert sum(outcomes.values()) == 25 and meaningful >= 12, outcomes
    assert outcomes["planned"] >= 0.8 * meaningful, outcomes


def _check_returned_plan(scenario, two_link):
    arm = two_link if scenario.robot else None
    result = plan(scenario, arm, PlanOptions(dt=2e-3))
    trajectory = result.trajectory
    t = dense_times(trajectory, 2e-4)
    points = trajectory.position(t)
    if arm is None:
        assert oracle_point_clearance(points, scenario.obstacles).min() > 0
    else:
        assert _arm_clear_dense(result, 2e-4).min() > 0
    np.testing.assert_allclose(trajectory.position(trajectory.knots), result.knots, atol=1e-9)
    np.testing.assert_allclose(trajectory.velocity(trajectory.knots), result.velocities, atol=1e-9)
    if scenario.order >= 5:  # accelerations default to zero at every knot, via points included
        np.testing.assert_allclose(trajectory.acceleration(trajectory.knots), 0.0, atol=1e-9)
    for i, w in zip(np.flatnonzero(~result.knot_is_via), scenario.waypoints, strict=True):
        np.testing.assert_allclose(result.knots[i], w.position, atol=0)
        if w.velocity is not None:
            np.testing.assert_allclose(result.velocities[i], w.velocity, atol=1e-12)
    # Time split: each scenario segment keeps its duration, split in proportion to straight lengths.
    originals = np.flatnonzero(~result.knot_is_via)
    for k, (i, j) in enumerate(itertools.pairwise(originals)):
        pieces = trajectory.durations[i:j]
        assert pieces.sum() == pytest.approx(scenario.durations[k], rel=1e-12)
        lengths = np.hypot(*np.diff(result.knots[i : j + 1], axis=0).T)
        np.testing.assert_allclose(pieces, scenario.durations[k] * lengths / lengths.sum(), rtol=1e-12)


def test_margin_is_respected_with_two_obstacles():
    scenario = load_scenario("two-obstacles-point")
    result = plan(scenario)
    assert scenario.margin == 0.1 and len(result.via_points) >= 1
    t = dense_times(result.trajectory, 1e-4)
    assert oracle_point_clearance(result.trajectory.position(t), scenario.obstacles).min() > 0.1
    assert result.certified_min_clearance > 0.1


def test_quintic_plan_matches_accelerations(two_link):
    result = plan(load_scenario("quintic-task3"), two_link)
    assert result.trajectory.order == 5 and result.is_clear
    np.testing.assert_allclose(result.trajectory.acceleration(result.trajectory.knots), 0.0, atol=1e-9)
    assert _arm_clear_dense(result).min() > 0


# ----- placement and the arm --------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, robot, mode",
    [
        ("report-task2", False, "straight"),
        ("report-task2", False, "smooth"),
        ("report-task3", True, "straight"),
        ("report-task3", True, "smooth"),
        ("two-obstacles-point", False, "straight"),
        ("report-case3", True, "straight"),
    ],
)
def test_optimal_is_never_longer_than_bisect(name, robot, mode, two_link):
    scenario = load_scenario(name)
    arm = two_link if robot else None
    optimal = plan(scenario, arm, PlanOptions(mode=mode, shift="optimal"))
    bisect = plan(scenario, arm, PlanOptions(mode=mode, shift="bisect"))
    assert optimal.is_clear and optimal.certified_min_clearance > scenario.margin
    assert optimal.path_length <= bisect.path_length
    t = dense_times(optimal.trajectory, 1e-4)
    if arm is None:
        assert oracle_point_clearance(optimal.trajectory.position(t), scenario.obstacles).min() > scenario.margin
    else:
        assert _arm_clear_dense(optimal).min() > scenario.margin


def test_task2_straight_optimal_is_the_tangent_polyline():
    # Straight mode, a point: the shortest clear path of its class hugs the circle. Via points on
    # tangents of the circle grown by at most a micrometre: the path is within 1e-5 m of the polyline
    # tangent to the circle itself, computed here from the tangent lengths and the arc.
    result = plan(load_scenario("report-task2"), None, PlanOptions(mode="straight"))
    b_to_c = result.trajectory.arc_length(result.trajectory.knots[1])
    d_b, d_c = np.hypot(*(B - O)), np.hypot(*(C - O))
    tangent = math.sqrt(d_b**2 - R**2) + math.sqrt(d_c**2 - R**2)
    between = math.acos(np.dot(B - O, C - O) / (d_b * d_c))
    arc = R * (between - math.acos(R / d_b) - math.acos(R / d_c))
    geodesic = tangent + arc
    assert geodesic < b_to_c < 9.324544  # shorter than the one-via-point plan (design.md 3.2)
    m = len(result.via_points)
    assert b_to_c == pytest.approx(tangent + 2 * m * R * math.tan(arc / R / (2 * m)), abs=1e-5)


def test_no_feasible_plan_names_the_body_obstacle_and_time(cli, tmp_path):
    # The tip's straight path from (12, -6) to (12, 6) is clear, but link 1 must sweep through
    # angle -40 deg (elbow +1) or +40 deg (elbow -1) at 5 m from the base: a small disc sits at each.
    obstacles = [((5 * math.cos(a), 5 * math.sin(a)), 0.5) for a in (math.radians(-40), math.radians(40))]
    path = _scenario_file(tmp_path, [(12, -6), (12, 6)], obstacles, robot="two_link")
    # No motion of link 1 passes either disc: the joint-space search proves it (issue 20), then
    # the tip-space attempts name the body, obstacle and time that blocked each.
    result = cli("plan", path)
    proof = "no plan can exist: no clear motion exists from waypoint A to B with elbow +1 or -1"
    assert_one_line_error(result, proof, "elbow +1 blocked by link1 against obstacle", "link1", "obstacle", "t = ", code=3)
    scenario = load_scenario(path)
    with pytest.raises(PlanningError, match=r"tip-space attempts: .* link1 .* obstacle [01] at t = "):
        plan(scenario, Arm("two_link"))
    with pytest.raises(PlanningError, match=r"^no plan found with --shift seed: the best attempt .* blocked by link1"):
        plan(scenario, Arm("two_link"), PlanOptions(shift="seed"))  # seed reproduces the report: no joint-space search


def test_plan_from_trajectory_rebuilds_the_same_plan(two_link):
    # The documented constructor for saved plans: same trajectory, profile and bounds recomputed.
    result = plan(load_scenario("report-task3"), two_link)
    candidate = Candidate(
        result.knots, result.knot_is_via, result.trajectory.durations, result.derivatives, result.trajectory, result.via_points
    )
    context = make_context(result.scenario, two_link, PlanOptions(mode=result.mode, margin=result.margin))
    rebuilt = Plan.from_trajectory(context, candidate, result.elbow, shift=result.shift)
    assert rebuilt.evaluations == 0 and rebuilt.queries == context.engine.queries > 0
    assert rebuilt.shift == result.shift and rebuilt.via_points == result.via_points
    np.testing.assert_array_equal(rebuilt.profile.clearances, result.profile.clearances)
    assert rebuilt.min_clearance == pytest.approx(result.min_clearance, abs=1e-9)
    assert rebuilt.certified_min_clearance == pytest.approx(result.certified_min_clearance, abs=1e-12)
    assert rebuilt.min_clearance_body == result.min_clearance_body and rebuilt.is_clear
    # Its minimum is where an independent dense check finds it.
    t = dense_times(result.trajectory, 1e-4)
    dense = _arm_clear_dense(result, 1e-4)
    assert rebuilt.min_clearance == pytest.approx(dense.min(), abs=1e-6)
    assert rebuilt.min_clearance_time == pytest.approx(t[np.argmin(dense)], abs=1e-3)


def test_smooth_curve_bulging_into_an_obstacle_gets_a_via_point():
    # Segment AB's straight line clears obstacle 1 by 0.098 m, but the smooth curve from A (at rest)
    # to B (moving towards C) bulges into it: a via point on AB pins the curve (found by a stress run).
    scenario = Scenario(
        waypoints=(Waypoint((7.3629322, 10.8867935)), Waypoint((2.0555860, 12.8555754)), Waypoint((-4.3490002, 3.7221870))),
        durations=(4.3193051, 3.1885724),
        obstacles=(Obstacle((0.9881354, 11.1039429), 0.7114993), Obstacle((6.8898421, 11.7854216), 0.5802530)),
        mode="smooth",
        margin=0.05,
    )
    result = plan(scenario)
    t = dense_times(result.trajectory, 1e-4)
    assert oracle_point_clearance(result.trajectory.position(t), scenario.obstacles).min() > 0.05
    assert any(v.segment == 0 for v in result.via_points)
