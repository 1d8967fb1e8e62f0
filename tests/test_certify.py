"""Certified clearance: sound on every interval, never "clear" through a collision, and cheap."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arm_plan import Arm, ClearanceEngine, Obstacle, PlanOptions, Trajectory, load_scenario, plan
from arm_plan.certify import certify, speed_bounds

from conftest import oracle_arm_clearance, oracle_point_clearance


@pytest.fixture(scope="module")
def two_link():
    return Arm("two_link")


def _dense(result, trajectory, obstacles, arm, elbow, step=1e-5):
    """Dense analytic minimum of each final interval."""
    minima = []
    for lo, hi in zip(result.lo, result.hi):
        t = np.linspace(lo, hi, max(int(math.ceil((hi - lo) / step)) + 1, 3))
        p = trajectory.position(t)
        if arm is None:
            minima.append(oracle_point_clearance(p, obstacles).min())
        else:
            minima.append(oracle_arm_clearance(p, obstacles, *arm.link_lengths, elbow).min())
    return np.array(minima)


@st.composite
def trajectories(draw):
    arm = draw(st.booleans())
    order = draw(st.sampled_from([1, 3, 5]))
    m = draw(st.integers(2, 4))
    points = []
    for _ in range(m):
        r = draw(st.floats(3.0, 16.0))
        a = draw(st.floats(-math.pi, math.pi))
        points.append((r * math.cos(a), r * math.sin(a)))
    durations = [draw(st.floats(0.3, 3.0)) for _ in range(m - 1)]
    n = (order + 1) // 2
    derivatives = np.array([[[draw(st.floats(-3, 3)), draw(st.floats(-3, 3))] for _ in range(m)] for _ in range(n - 1)])
    if n > 1:
        derivatives[:, [0, -1]] = 0.0
    trajectory = Trajectory.through(points, durations, derivatives.reshape(n - 1, m, 2) if n > 1 else np.zeros((0, m, 2)))
    obstacles = []
    for _ in range(draw(st.integers(1, 3))):
        t = draw(st.floats(0.0, 1.0)) * trajectory.duration
        c = trajectory.position(t) + np.array([draw(st.floats(-2, 2)), draw(st.floats(-2, 2))])
        obstacles.append(Obstacle((float(c[0]), float(c[1])), draw(st.floats(0.05, 1.5))))
    return trajectory, obstacles, arm


def _reachable(trajectory, arm_model):
    t = np.linspace(0, trajectory.duration, 4001)
    r = np.hypot(*trajectory.position(t).T)
    return np.all((r > arm_model.min_reach + 0.05) & (r < arm_model.reach - 0.05))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(case=trajectories(), margin=st.sampled_from([-1e9, 0.0, 0.05]))
def test_bounds_are_sound_on_every_interval(case, margin, two_link):
    trajectory, obstacles, use_arm = case
    arm = two_link if use_arm and _reachable(trajectory, two_link) else None
    elbow = 1 if arm is not None else None
    engine = ClearanceEngine(obstacles, arm)
    result = certify(engine, trajectory, elbow, margin)
    dense = _dense(result, trajectory, obstacles, arm, elbow)
    assert np.all(result.bounds <= dense + 1e-9), float(np.max(result.bounds - dense))
    true_min = dense.min()
    if result.status == "clear":
        assert true_min > margin and result.lower_bound <= true_min + 1e-9
    if true_min <= margin:
        assert result.status != "clear"


def test_speed_bound_holds_on_random_polynomials():
    rng = np.random.default_rng(3)
    for _ in range(50):
        trajectory = Trajectory.through(rng.normal(size=(3, 2)) * 5, rng.uniform(0.2, 2, 2), rng.normal(size=(2, 3, 2)))
        knots = trajectory.knots
        lo = np.array([knots[0], knots[1]])
        hi = np.array([knots[1], knots[2]])
        bound = speed_bounds(trajectory, np.array([0, 1]), lo, hi)
        for k in range(2):
            t = np.linspace(lo[k], hi[k], 2001)
            speed = np.hypot(*trajectory.velocity(t).T)
            assert speed.max() <= bound[k] + 1e-12


def _grazing_point():
    # Rest-to-rest cubic along y = 0 from x = 0 to 10 in 1 s; peak speed 15 m/s.
    trajectory = Trajectory.through([[0.0, 0.0], [10.0, 0.0]], [1.0])
    t_star = 0.5004  # between the 1 ms samples 0.500 and 0.501
    x_star = float(trajectory.position(t_star)[0])
    radius, depth = 0.01, 1e-4
    return trajectory, [Obstacle((x_star, radius - depth), radius)]


def test_grazing_point_between_samples_is_never_certified():
    trajectory, obstacles = _grazing_point()
    samples = trajectory.sample_times(1e-3)
    assert oracle_point_clearance(trajectory.position(samples), obstacles).min() > 0  # 1 kHz sampling misses it
    dense = np.linspace(0, 1, 100001)
    assert oracle_point_clearance(trajectory.position(dense), obstacles).min() < 0  # it is a collision
    result = certify(ClearanceEngine(obstacles), trajectory)
    assert result.status in ("collision", "uncertain")
    assert result.sampled_min < 0  # certification split down to the dip and found it


def test_grazing_arm_between_samples_is_never_certified(two_link):
    """The arm's tip (the end of link 2) dips 0.1 mm into a small obstacle for about 0.1 ms."""
    trajectory = Trajectory.through([[12.0, -6.0], [8.0, 9.0]], [1.0])
    t_star = 0.5004
    times = np.array([t_star])
    tip = trajectory.position(times)[0]
    velocity = trajectory.velocity(times)[0]
    elbow_point, _ = two_link.positions(two_link.inverse_kinematics(tip, 1))
    normal = np.array([-velocity[1], velocity[0]]) / np.linalg.norm(velocity)
    if np.dot(normal, elbow_point[0] - tip) > 0:
        normal = -normal  # on the side away from link 2, so only the tip's end grazes it
    radius, depth = 0.01, 1e-4
    obstacles = [Obstacle(tuple(tip + normal * (radius - depth)), radius)]
    samples = trajectory.sample_times(1e-3)
    sampled = oracle_arm_clearance(trajectory.position(samples), obstacles, 9, 9, 1)
    dense = oracle_arm_clearance(trajectory.position(np.linspace(0, 1, 200001)), obstacles, 9, 9, 1)
    assert dense.min() < 0 and sampled.min() > 0  # a collision that 1 kHz sampling misses
    result = certify(ClearanceEngine(obstacles, two_link), trajectory, 1)
    assert result.status in ("collision", "uncertain")
    assert result.sampled_min < 0


def test_task3_certified_with_a_tenth_of_the_queries(two_link):
    result = plan(load_scenario("report-task3"), two_link)
    engine = ClearanceEngine(result.scenario.obstacles, two_link)
    certified = certify(engine, result.trajectory, result.elbow, 0.0)
    sampled_queries = result.trajectory.sample_times(1e-3).size * engine.pair_count
    assert certified.is_clear
    assert certified.queries * 10 <= sampled_queries
    assert 0 < certified.lower_bound <= result.profile.min_clearance
    assert result.check == "certified" and result.certified_min_clearance <= result.min_clearance
    assert result.certified_min_clearance > result.min_clearance - 2e-4  # the reported bound is tight


def test_plan_json_reports_the_certified_bound(cli, tmp_path):
    import json

    out = tmp_path / "p.json"
    assert cli("plan", "--out", str(out)).code == 0
    data = json.loads(out.read_text())
    assert data["check"] == "certified" and 0 < data["certified_min_clearance"] <= data["min_clearance"]
    assert data["distance_queries"] > 0
    assert cli("plan", "--check", "sampled", "--out", str(out)).code == 0
    data = json.loads(out.read_text())
    assert data["check"] == "sampled" and data["certified_min_clearance"] is None


def test_sampled_and_certified_checks_agree_on_the_task3_via_point(two_link):
    certified = plan(load_scenario("report-task3"), two_link, PlanOptions(mode="straight", check="certified"))
    sampled = plan(load_scenario("report-task3"), two_link, PlanOptions(mode="straight", check="sampled"))
    np.testing.assert_allclose(certified.via_points[0].position, sampled.via_points[0].position, atol=2e-6)
