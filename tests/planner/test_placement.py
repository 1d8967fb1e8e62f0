"""``--shift optimal``: in-plane placement of the via points, the joint-motion objective, and the
fast model it searches on.

The oracles here are written from the design notes, not from the planner: a cubic Hermite
trajectory with the smooth-mode velocity rule and the time split by chord lengths, dense
sampling for lengths and clearances, the two-link arm's inverse kinematics by the law of cosines,
segment-to-disc distances (conftest) and point-to-polygon signed distances (polygon_oracle).
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arm_plan import Arm, Obstacle, Scenario, Waypoint, load_scenario
from arm_plan.errors import PlanningError, ScenarioError
from arm_plan.geometry.obstacles import Polygon, Rectangle
from arm_plan.planner import PlanOptions, plan
from arm_plan.planner.result import ViaPoint
from arm_plan.planner.surrogate import Model
from arm_plan.planner.timing import build_candidate
from polygon_oracle import point_polygon_sd

from conftest import assert_one_line_error, dense_times, max_examples, oracle_arm_clearance, oracle_point_clearance

L1 = L2 = 9.0  # the bundled two_link: radius-0 links, base at the origin


# ---------------------------------------------------------------- independent oracles


def hermite_smooth(points: np.ndarray, durations: np.ndarray, samples: int = 4000) -> np.ndarray:
    """Dense points of the cubic through ``points`` (m, 2): rest at both ends, every interior knot
    at the mean of the average velocities of its two segments (design.md 4.1, "smooth")."""
    average = np.diff(points, axis=0) / durations[:, None]
    velocity = np.zeros_like(points)
    velocity[1:-1] = (average[:-1] + average[1:]) / 2
    s = np.linspace(0.0, 1.0, samples)[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    out = [
        h00 * points[k] + h10 * durations[k] * velocity[k] + h01 * points[k + 1] + h11 * durations[k] * velocity[k + 1]
        for k in range(len(durations))
    ]
    return np.vstack(out)


def task2_curve(via: np.ndarray) -> np.ndarray:
    """Report Task 2 (A, B, C; 3 s and 5 s) with one via point in the second segment, smooth."""
    a, b, c = np.array([2.0, 5.0]), np.array([5.0, 8.0]), np.array([14.0, 7.0])
    split = np.array([np.hypot(*(via - b)), np.hypot(*(c - via))])
    durations = np.concatenate([[3.0], 5.0 * split / split.sum()])
    return hermite_smooth(np.array([a, b, via, c]), durations)


def polyline_length(points: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T)))


CENTRE, RADIUS = np.array([10.0, 7.0]), 1.5


def task2_clearance(via: np.ndarray) -> float:
    return float(np.min(np.hypot(*(task2_curve(via) - CENTRE).T)) - RADIUS)


def upper_corner() -> np.ndarray:
    """Where the tangents from B and from C above the Task 2 disc meet (Thales construction)."""

    def tangent_point(p: np.ndarray, sign: int) -> np.ndarray:
        d = p - CENTRE
        angle = math.atan2(d[1], d[0]) + sign * math.acos(RADIUS / math.hypot(*d))
        return CENTRE + RADIUS * np.array([math.cos(angle), math.sin(angle)])

    b, c = np.array([5.0, 8.0]), np.array([14.0, 7.0])
    tb = max((tangent_point(b, s) for s in (1, -1)), key=lambda t: t[1])
    tc = max((tangent_point(c, s) for s in (1, -1)), key=lambda t: t[1])
    # b + u (tb - b) = c + w (tc - c)
    u, _ = np.linalg.solve(np.column_stack([tb - b, -(tc - c)]), c - b)
    return b + u * (tb - b)


def best_on_ray(angle: float) -> float:
    """Shortest Task 2 smooth curve with the via point on the ray from the centre at ``angle``
    (radians), clear of the disc: bisection on the distance to the centre for the clearance
    boundary (the length grows with the distance: checked on a grid)."""
    direction = np.array([math.cos(angle), math.sin(angle)])
    lengths = [polyline_length(task2_curve(CENTRE + r * direction)) for r in np.linspace(1.6, 2.4, 9)]
    assert all(x < y for x, y in itertools.pairwise(lengths)), "the oracle expects longer paths further out"
    lo, hi = RADIUS, 3 * RADIUS
    assert task2_clearance(CENTRE + hi * direction) > 0
    for _ in range(50):
        mid = (lo + hi) / 2
        if task2_clearance(CENTRE + mid * direction) > 0:
            hi = mid
        else:
            lo = mid
    return polyline_length(task2_curve(CENTRE + hi * direction))


def joint_angles(points: np.ndarray, elbow: int) -> np.ndarray:
    """(n, 2) joint angles of the 9 m + 9 m arm at the origin, unwrapped along the points."""
    x, y = points[:, 0], points[:, 1]
    c2 = (x**2 + y**2 - L1**2 - L2**2) / (2 * L1 * L2)
    assert np.all(np.abs(c2) < 1)
    q2 = elbow * np.arccos(c2)
    q1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.unwrap(np.stack([q1, q2], axis=1), axis=0)


def total_joint_motion(result) -> float:
    t = dense_times(result.trajectory, 1e-4)
    return float(np.sum(np.abs(np.diff(joint_angles(result.trajectory.position(t), result.elbow), axis=0))))


def dense_point_clearance(result) -> float:
    t = dense_times(result.trajectory, 1e-4)
    return float(np.min(oracle_point_clearance(result.trajectory.position(t), result.scenario.obstacles)))


def dense_arm_clearance(result) -> float:
    t = dense_times(result.trajectory, 1e-4)
    return float(np.min(oracle_arm_clearance(result.trajectory.position(t), result.scenario.obstacles, L1, L2, result.elbow)))


# ---------------------------------------------------------------- (a) in-plane placement, smooth mode


@pytest.fixture(scope="module")
def task2_plans():
    s = load_scenario("report-task2")
    return {shift: plan(s, None, PlanOptions(mode="smooth", shift=shift)) for shift in ("optimal", "bisect", "seed")}


def test_oracle_reproduces_the_planners_smooth_curve(task2_plans):
    """The test's own Hermite curve through the plan's via point is the plan's path (so the
    oracle below measures what the planner builds)."""
    optimal = task2_plans["optimal"]
    (via,) = optimal.via_points
    assert polyline_length(task2_curve(np.array(via.position))) == pytest.approx(optimal.path_length, abs=2e-6)


def test_sliding_along_the_tangent_helps_and_optimal_finds_it(task2_plans):
    """Independent: the best clear via point on routing's ray (the corner of the tangents) is
    longer than the best on a ray turned a little towards C, i.e. sliding the via point along the
    disc's tangent and re-pulling it in pays. The optimal plan beats the ray-only optimum,
    bisect and seed, and is clear by a dense analytic check."""
    corner = upper_corner()
    angle = math.atan2(*(corner - CENTRE)[::-1])
    ray_only = best_on_ray(angle)
    turned = min(best_on_ray(angle + d) for d in (-0.06, -0.03, 0.03, 0.06))
    assert turned < ray_only - 2e-4, (turned, ray_only)  # 5e-4 m; the oracle is good to ~1e-8 m
    optimal = task2_plans["optimal"]
    assert optimal.path_length < ray_only - 2e-4
    assert optimal.path_length <= task2_plans["bisect"].path_length
    assert optimal.path_length <= task2_plans["seed"].path_length
    (via,) = optimal.via_points
    moved = np.array(via.position) - CENTRE
    assert abs(math.atan2(moved[1], moved[0]) - angle) > 1e-3  # it left routing's ray
    assert dense_point_clearance(optimal) > optimal.margin
    assert optimal.certified_min_clearance is not None and optimal.certified_min_clearance > optimal.margin


@st.composite
def smooth_clusters(draw):
    n = draw(st.integers(1, 4))
    obstacles = tuple(Obstacle((draw(st.floats(3.5, 8.5)), draw(st.floats(-2.0, 2.0))), draw(st.floats(0.5, 1.6))) for _ in range(n))
    a, b = (0.0, draw(st.floats(-1.0, 1.0))), (12.0, draw(st.floats(-1.0, 1.0)))
    margin = draw(st.sampled_from([0.0, 0.05]))
    return Scenario(
        waypoints=(Waypoint(a), Waypoint(b)), durations=(draw(st.floats(5.0, 10.0)),), obstacles=obstacles, mode="smooth", margin=margin
    )


def test_optimal_is_never_longer_than_bisect_in_smooth_mode():
    """Random discs, smooth mode: whenever bisect plans, optimal plans too, never longer, clear
    by the dense analytic check; most examples need a detour and most get strictly shorter."""
    stats = {"examples": 0, "compared": 0, "detour": 0, "shorter": 0}

    @settings(max_examples=max_examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(smooth_clusters())
    def run(scenario):
        stats["examples"] += 1
        try:
            bisect = plan(scenario, None, PlanOptions(shift="bisect"))
        except PlanningError:  # bisect's one-via-per-disc routes may find none: nothing to compare
            return
        optimal = plan(scenario, None, PlanOptions())
        stats["compared"] += 1
        stats["detour"] += bool(optimal.via_points)
        stats["shorter"] += optimal.path_length < bisect.path_length - 1e-6
        assert optimal.path_length <= bisect.path_length * (1 + 1e-12)
        assert dense_point_clearance(optimal) > scenario.margin

    run()
    assert stats["compared"] >= 0.7 * stats["examples"], stats
    assert stats["detour"] >= 0.6 * stats["compared"], stats
    assert stats["shorter"] >= 0.5 * stats["compared"], stats


@pytest.fixture(scope="module")
def task3_arm_plans():
    s, arm = load_scenario("report-task3"), Arm("two_link")
    return {
        key: plan(s, arm, PlanOptions(mode="smooth", **options))
        for key, options in (("bisect", {"shift": "bisect"}), ("path", {}), ("joint-motion", {"objective": "joint-motion"}))
    }


def test_arm_smooth_optimal_is_shorter_than_bisect_and_clear(task3_arm_plans):
    optimal, bisect = task3_arm_plans["path"], task3_arm_plans["bisect"]
    assert optimal.path_length < bisect.path_length
    assert dense_arm_clearance(optimal) > optimal.margin


@pytest.mark.parametrize("mode", ["straight", "smooth"])
def test_arm_pushed_out_via_points_slide_in_the_plane(mode):
    """Report case 3: link 2 forces the via point out (link-aware start, then a common shift);
    moving it in the plane afterwards gives a shorter clear plan than bisect's (independent
    dense check with the test's own inverse kinematics and segment-disc distances)."""
    s, arm = load_scenario("report-case3"), Arm("two_link")
    optimal = plan(s, arm, PlanOptions(mode=mode))
    bisect = plan(s, arm, PlanOptions(mode=mode, shift="bisect"))
    assert optimal.path_length < bisect.path_length * (1 - 1e-3)
    assert dense_arm_clearance(optimal) > optimal.margin


# ---------------------------------------------------------------- (b) joint-motion objective


def test_joint_motion_objective_moves_the_joints_less_and_is_clear(task3_arm_plans):
    by_path, by_motion = task3_arm_plans["path"], task3_arm_plans["joint-motion"]
    assert by_motion.objective == "joint-motion" and by_path.objective == "path"
    assert total_joint_motion(by_motion) <= total_joint_motion(by_path)
    assert total_joint_motion(by_motion) < total_joint_motion(by_path) - 1e-4
    assert dense_arm_clearance(by_motion) > by_motion.margin
    assert by_motion.certified_min_clearance is not None and by_motion.certified_min_clearance > by_motion.margin


def test_joint_motion_objective_needs_an_arm():
    with pytest.raises(ScenarioError, match="needs an arm"):
        plan(load_scenario("report-task2"), None, PlanOptions(objective="joint-motion"))


@pytest.mark.parametrize("value", ["", "Path", "joint_motion", "length", None])
def test_plan_options_refuse_unknown_objectives(value):
    with pytest.raises(ScenarioError, match="objective"):
        PlanOptions(objective=value)  # type: ignore[arg-type]


# ---------------------------------------------------------------- (c) the command line and the plan file


@pytest.mark.parametrize("value", ["length", "joint_motion", "", "PATH"])
def test_cli_refuses_bad_objectives(cli, value):
    assert_one_line_error(cli("plan", "report-task3", f"--objective={value}"), "--objective")


@pytest.mark.parametrize("command", ["plan", "sweep"])
def test_objective_is_described_and_checked_by_plan_and_sweep(cli, command):
    help_text = cli(command, "--help")
    assert help_text.code == 0 and "--objective" in help_text.out and "joint-motion" in help_text.out
    extra = ["--vary", "margin=0:0.1:2"] if command == "sweep" else []
    assert_one_line_error(cli(command, *extra, "--objective", "shortest"), "--objective", "shortest")


def test_cli_joint_motion_without_an_arm_is_one_line_exit_2(cli):
    assert_one_line_error(cli("plan", "report-task2", "--objective", "joint-motion"), "joint-motion", "arm")
    assert_one_line_error(cli("plan", "report-task3", "--robot", "none", "--objective", "joint-motion"), "arm")


@pytest.mark.parametrize("args", [("report-task2",), ("report-task3", "--robot", "none")])
def test_sweep_joint_motion_without_an_arm_is_one_line_exit_2_and_writes_nothing(cli, tmp_path, args):
    out = tmp_path / "sweep.csv"
    result = cli("sweep", *args, "--vary", "margin=0:0.1:2", "--objective", "joint-motion", "--out", str(out))
    assert_one_line_error(result, "joint-motion", "arm")
    assert not out.exists() and not list(tmp_path.iterdir())


def test_plan_file_records_the_objective_and_old_files_read_as_path(cli, tmp_path):
    from arm_plan.io.plan_file import load_plan

    out = tmp_path / "plan.json"
    result = cli("plan", "report-task3", "--mode", "straight", "--objective", "joint-motion", "--out", str(out))
    assert result.code == 0, result.err
    data = json.loads(out.read_text())
    assert data["objective"] == "joint-motion"
    assert load_plan(out).objective == "joint-motion"
    del data["objective"]  # a file written before the key existed
    old = tmp_path / "old.json"
    old.write_text(json.dumps(data))
    assert load_plan(old).objective == "path"
    data["objective"] = "fastest"
    old.write_text(json.dumps(data))
    assert_one_line_error(cli("clearance", "--plan", str(old)), "objective")


# ---------------------------------------------------------------- the fast model


def _placements(scenario: Scenario, vias: list[ViaPoint], count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = np.array([v.position for v in vias], dtype=float)
    return z[None] + rng.normal(scale=0.2, size=(count, *z.shape))


@pytest.mark.parametrize("order", [1, 3, 5])
@pytest.mark.parametrize("mode", ["smooth", "straight"])
def test_model_matches_the_built_trajectory(order, mode):
    """Knots, time split, velocities (a hold and a prescribed velocity included) and
    coefficients of the fast model equal the exact builder's; its length equals arc_length."""
    waypoints = (
        Waypoint((0.0, 0.0)),
        Waypoint((4.0, 1.0), ((1.0, 0.2),) if order > 1 else ()),
        Waypoint((9.0, -1.0)),
        Waypoint((9.0, -1.0)),
        Waypoint((12.0, 2.0)),
    )
    scenario = Scenario(
        waypoints=waypoints, durations=(3.0, 4.0, 1.0, 2.5), order=order, obstacles=(Obstacle((6.5, 0.3), 0.8), Obstacle((10.0, 0.5), 0.6))
    )
    vias = [
        ViaPoint((5.5, 1.6), (5.5, 1.6), 0, 1, 1),
        ViaPoint((7.5, 1.0), (7.5, 1.0), 0, 1, 1),
        ViaPoint((10.8, 0.0), (10.8, 0.0), 1, 3, -1),
    ]
    model = Model(scenario, vias, mode)
    batch = _placements(scenario, vias, 4, order)
    b, durations = model.coefficients(batch)
    evaluation = model.evaluate(batch)
    for k, z in enumerate(batch):
        moved = [ViaPoint((float(p[0]), float(p[1])), v.tangent, v.obstacle, v.segment, v.side) for p, v in zip(z, vias, strict=True)]
        candidate = build_candidate(scenario, moved, mode)
        np.testing.assert_allclose(durations[k], candidate.durations, rtol=1e-13)
        scale = candidate.durations[:, None] ** np.arange(order + 1)[None, :]
        np.testing.assert_allclose(b[k, ..., 0] / scale, candidate.trajectory.x.coefficients, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(b[k, ..., 1] / scale, candidate.trajectory.y.coefficients, rtol=1e-9, atol=1e-9)
        assert evaluation.length[k] == pytest.approx(candidate.trajectory.arc_length(), rel=1e-10)
        # the per-pair minima: their smallest is the dense analytic minimum
        t = dense_times(candidate.trajectory, 2e-5)
        dense = float(np.min(oracle_point_clearance(candidate.trajectory.position(t), scenario.obstacles)))
        assert float(np.min(evaluation.minima[k])) == pytest.approx(dense, abs=1e-8)


def test_model_joint_motion_matches_the_test_ik():
    s, arm = load_scenario("report-task3"), Arm("two_link")
    result = plan(s, arm, PlanOptions(mode="smooth", shift="bisect"))
    from arm_plan.clearance.engine import ClearanceEngine

    model = Model(s, list(result.via_points), "smooth", ClearanceEngine(s.obstacles, arm), result.elbow, motion=True)
    evaluation = model.evaluate(np.array([v.position for v in result.via_points]))
    assert evaluation.motion is not None
    assert float(evaluation.motion[0]) == pytest.approx(total_joint_motion(result), rel=1e-6)
    assert float(np.min(evaluation.minima)) == pytest.approx(dense_arm_clearance(result), abs=1e-4)


def test_the_descents_early_stop_ends_the_solver_and_still_plans(monkeypatch):
    """The descent's stall rule (a clear iterate improving by less than STALL_RELATIVE) stops the
    solver through its callback, and plan() still returns a clear plan."""
    from arm_plan.planner import descent, sqp

    statuses = []

    def spy(*args, **kwargs):
        result = sqp.minimize(*args, **kwargs)
        statuses.append(result.status)
        return result

    monkeypatch.setattr(descent, "minimize", spy)
    scenario = load_scenario("report-case3")
    result = plan(scenario, Arm("two_link"), PlanOptions(mode="straight"))
    assert "stopped" in statuses  # the early stop did happen
    assert result.is_clear and result.certified_min_clearance > scenario.margin


def _polygon_scene(order: int | None) -> tuple[Scenario, list[ViaPoint]]:
    """wall-door-point as planned (None), or a curve of ``order`` between a rotated box and a slab
    above it, past a pentagon, a triangle and a flat box, with three via points near corners."""
    if order is None:
        scenario = load_scenario("wall-door-point")
        return scenario, list(plan(scenario, None, PlanOptions(mode="smooth")).via_points)
    obstacles = (
        Rectangle((4.0, 1.5), (2.0, 1.0), 0.4),
        Polygon(((7.0, -2.5), (9.0, -2.0), (9.2, -0.6), (8.0, 0.1), (6.8, -0.9))),
        Polygon(((11.5, 1.5), (13.5, 2.0), (12.0, 3.5))),
        Rectangle((4.2, 3.6), (5.0, 0.6)),
        Rectangle((11.0, -0.6), (3.0, 0.4)),
    )
    waypoints = (Waypoint((0.0, 0.0)), Waypoint((10.0, 0.5)), Waypoint((15.0, 5.0)))
    scenario = Scenario(waypoints=waypoints, durations=(5.0, 4.0), order=order, obstacles=obstacles)
    vias = [
        ViaPoint((4.2, 2.6), (4.2, 2.6), 0, 0, 1),
        ViaPoint((8.6, 0.6), (8.6, 0.6), 1, 0, 1),
        ViaPoint((13.2, 2.9), (13.2, 2.9), 2, 1, 1),
    ]
    return scenario, vias


def _dense_segment_minimum(trajectory, start: float, stop: float, vertices) -> tuple[float, np.ndarray, bool]:
    """The smallest signed distance (the test oracle's) of the trajectory between two times to a
    polygon: 20001 samples, then 20001 more between the neighbours of the smallest (1e-8 of the
    segment apart); with the tip there and whether it is at an end of the segment."""
    lo, hi = 0.0, 1.0
    for _ in range(2):
        fractions = np.linspace(lo, hi, 20_001)
        tips = trajectory.position(start + fractions * (stop - start))
        distances = point_polygon_sd(tips, vertices)
        at = int(np.argmin(distances))
        step = (hi - lo) / 20_000
        lo, hi = max(0.0, fractions[at] - step), min(1.0, fractions[at] + step)
    return float(distances[at]), tips[at], bool(fractions[at] in (0.0, 1.0))


@pytest.mark.parametrize("order", [None, 3, 5])
def test_model_polygon_minima_are_the_dense_minima(order):
    """A point's smallest clearance per segment and polygon (not only the smallest of all) is the
    dense minimum of the built trajectory (the test oracle's signed distance, sampled to 1e-8 of
    each segment), to 1e-8 where the segment stays outside, and never below it: the corner and edge
    Newton refinement, not the samples (off by up to 1 cm between them, and jumping when the
    smallest sample moves: what starved the descent on wall-door-point)."""
    scenario, vias = _polygon_scene(order)
    polygons = [(k, o) for k, o in enumerate(scenario.obstacles) if isinstance(o, Polygon)]
    model = Model(scenario, vias, "smooth")
    batch = _placements(scenario, vias, 12, order or 0)
    evaluation = model.evaluate(batch)
    count = len(scenario.obstacles)
    kinds = {"end": 0, "corner": 0, "edge": 0}
    for k, z in enumerate(batch):
        moved = [ViaPoint((float(p[0]), float(p[1])), v.tangent, v.obstacle, v.segment, v.side) for p, v in zip(z, vias, strict=True)]
        trajectory = build_candidate(scenario, moved, "smooth").trajectory
        knots = trajectory.knots
        for s in range(knots.size - 1):
            for j, polygon in polygons:
                dense, tip, end = _dense_segment_minimum(trajectory, knots[s], knots[s + 1], polygon.vertices)
                modelled = float(evaluation.minima[k, s * count + j])
                assert modelled >= dense - 1e-12
                if dense > 0.0:
                    assert modelled == pytest.approx(dense, abs=1e-8), (k, s, j)
                    corner = float(np.min(np.hypot(*(np.asarray(polygon.vertices) - tip).T)))
                    kind = "end" if end else "corner" if corner - dense < 1e-9 else "edge"
                    kinds[kind] += dense < 1.0
    # near the polygon, minima at a segment's end, at a corner and (not in wall-door-point) along an edge
    assert kinds["end"] >= 10 and kinds["corner"] >= 10 and (order is None or kinds["edge"] >= 10), kinds
