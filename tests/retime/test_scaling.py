"""Retiming to the joint limits: the binding limit met exactly (dense sampling), clearance certified
again, segments never slower than uniform, infeasible gravity torque exit 3."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from arm_plan.clearance.certify import certify
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.dynamics import PlanarModel, joint_motion, torques
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import PlanOptions, plan
from arm_plan.retime.scaling import RetimeError, RetimeInputError, retime
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits
from arm_plan.trajectory.polynomial import Trajectory
from inertial_urdf import ArmSpec, write_urdf

from conftest import assert_one_line_error

VERTICAL = (0.0, -9.81, 0.0)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return Arm(write_urdf(tmp_path_factory.mktemp("retime") / "arm.urdf"))


def dense_peaks(arm: Arm, trajectory: Trajectory, elbow: int, gravity, dt: float = 1e-5, segment: int | None = None) -> np.ndarray:
    """(3, 2) largest |qdot|, |qddot|, |tau| every dt seconds (optionally within one segment only)."""
    planar = PlanarModel.from_arm(arm)
    if segment is None:
        times = np.append(np.arange(0.0, trajectory.duration, dt), trajectory.duration)
    else:
        a, b = trajectory.knots[segment], trajectory.knots[segment + 1]
        times = np.linspace(a, b, math.ceil((b - a) / dt) + 1)[:-1]  # global evaluation: a knot belongs to the next
    best = np.zeros((3, 2))
    for chunk in np.array_split(times, max(1, times.size // 100_000)):
        m = joint_motion(planar, elbow, trajectory.position(chunk), trajectory.velocity(chunk), trajectory.acceleration(chunk))
        tau = torques(planar, m.q, m.qdot, m.qddot, gravity)
        best = np.maximum(best, np.abs(np.stack([m.qdot, m.qddot, tau], axis=1)).max(axis=0))
    return best


def dense_ratio(arm, trajectory, elbow, gravity, limits: np.ndarray, segment: int | None = None) -> float:
    with np.errstate(invalid="ignore"):
        ratio = dense_peaks(arm, trajectory, elbow, gravity, segment=segment) / limits
    return float(np.nanmax(ratio))


def _limits_matrix(velocity, acceleration, effort) -> np.ndarray:
    return np.array([velocity, acceleration, effort], dtype=float)


@pytest.fixture(scope="module")
def vertical_smooth(arm):
    scenario = dataclasses.replace(
        load_scenario("report-task3"), gravity=VERTICAL, limits=Limits(acceleration=(1.0, 1.5), effort=(700.0, 250.0))
    )
    original = plan(scenario, arm)
    return original, retime(original, "uniform"), retime(original, "segments")


def _certified_clear(p) -> bool:
    engine = ClearanceEngine(p.scenario.obstacles, p.arm)
    return certify(engine, p.trajectory, p.elbow, p.margin).is_clear


def test_uniform_meets_the_binding_limit_exactly_and_keeps_the_path(arm, vertical_smooth):
    original, uniform, _ = vertical_smooth
    limits = _limits_matrix((2.0, 3.0), (1.0, 1.5), (700.0, 250.0))
    before = dense_ratio(arm, original.trajectory, original.elbow, VERTICAL, limits)
    after = dense_ratio(arm, uniform.plan.trajectory, uniform.plan.elbow, VERTICAL, limits)
    assert 0.999 <= after <= 1 + 1e-6, (before, after)
    k = uniform.scale
    assert uniform.plan.trajectory.duration == pytest.approx(k * original.trajectory.duration, rel=1e-12)
    assert uniform.joints is not None and uniform.joints.time_scale == pytest.approx(k, rel=1e-12)
    # smooth mode, no prescribed velocities: the retimed trajectory is p(t / k) exactly
    t = np.linspace(0.0, original.trajectory.duration, 997)
    assert np.allclose(uniform.plan.trajectory.position(k * t), original.trajectory.position(t), atol=1e-9)
    assert np.allclose(k * uniform.plan.trajectory.velocity(k * t), original.trajectory.velocity(t), atol=1e-9)
    assert _certified_clear(uniform.plan) and uniform.plan.is_clear
    assert uniform.joints.within_limits


def test_segments_never_slower_than_uniform_and_still_clear(arm, vertical_smooth):
    original, uniform, segments = vertical_smooth
    limits = _limits_matrix((2.0, 3.0), (1.0, 1.5), (700.0, 250.0))
    ratio = dense_ratio(arm, segments.plan.trajectory, segments.plan.elbow, VERTICAL, limits)
    assert 0.999 <= ratio <= 1 + 1e-6
    assert segments.plan.trajectory.duration <= uniform.plan.trajectory.duration * (1 + 1e-12)
    assert _certified_clear(segments.plan) and segments.plan.is_clear
    assert np.array_equal(segments.plan.knots, original.knots)  # same knots, new durations
    assert segments.joints is not None and segments.joints.within_limits


def test_straight_mode_segments_make_every_segment_binding(arm):
    """Rest at every knot: segments are independent, so each one's own peak meets a limit."""
    scenario = dataclasses.replace(
        load_scenario("report-task3"), mode="straight", gravity=VERTICAL, limits=Limits(acceleration=(1.0, 1.5), effort=(700.0, 250.0))
    )
    original = plan(scenario, arm)
    result = retime(original, "segments")
    uniform = retime(original, "uniform")
    limits = _limits_matrix((2.0, 3.0), (1.0, 1.5), (700.0, 250.0))
    trajectory = result.plan.trajectory
    for k in range(len(trajectory.durations)):
        assert 0.999 <= dense_ratio(arm, trajectory, original.elbow, VERTICAL, limits, segment=k) <= 1 + 1e-6, k
    assert trajectory.duration < uniform.plan.trajectory.duration
    # straight segments from rest to rest: the path is the same polyline, so the clearance too
    assert result.plan.min_clearance == pytest.approx(original.min_clearance, abs=1e-6)
    assert _certified_clear(result.plan)


def test_velocity_only_limits_scale_as_one_over_k(arm):
    """No gravity torque and only speed limits: k is the dense peak over the limit, exactly."""
    scenario = dataclasses.replace(load_scenario("report-task3"), limits=Limits(velocity=(0.05, 0.08), effort=(1e9, 1e9)))
    original = plan(scenario, arm)
    expected = dense_ratio(
        arm, original.trajectory, original.elbow, (0.0, 0.0, -9.81), _limits_matrix((0.05, 0.08), (math.nan, math.nan), (1e9, 1e9))
    )
    result = retime(original, "uniform")
    assert result.scale == pytest.approx(expected, rel=1e-6)
    assert result.scale > 1  # slower: the limits are tight


def _static_torque(arm: Arm, point, elbow: int, gravity) -> np.ndarray:
    q = arm.inverse_kinematics(np.asarray(point), elbow)
    return torques(PlanarModel.from_arm(arm), q, np.zeros_like(q), np.zeros_like(q), gravity)[0]


def test_gravity_alone_beyond_the_effort_limit_is_infeasible(arm, tmp_path, cli):
    spec_torque = 9.81 * 2.0 * 5.5  # link 2 held level needs about m2 g x_c2 (108 N m): 50 N m cannot
    scenario = dataclasses.replace(load_scenario("report-task3"), gravity=VERTICAL, limits=Limits(effort=(1e6, 50.0)))
    original = plan(scenario, arm)
    with pytest.raises(RetimeError) as caught:
        retime(original, "uniform")
    message = str(caught.value)
    assert "joint2" in message and "gravity alone" in message
    match = re.search(r"needs ([0-9.e+-]+) N m at t = ([0-9.e+-]+) s", message)
    assert match is not None, message
    torque, time = float(match.group(1)), float(match.group(2))
    # the named torque is the static torque at the named time, and the largest along the path
    at = _static_torque(arm, original.trajectory.position(time), original.elbow, VERTICAL)[1]
    assert abs(at) == pytest.approx(torque, rel=1e-5)
    t = np.linspace(0, original.trajectory.duration, 20001)
    q = arm.inverse_kinematics(original.trajectory.position(t), original.elbow)
    static = torques(PlanarModel.from_arm(arm), q, np.zeros_like(q), np.zeros_like(q), VERTICAL)
    assert torque >= np.abs(static[:, 1]).max() * (1 - 1e-6)
    assert torque > 50.0 and torque <= spec_torque * 1.01

    path = tmp_path / "heavy.toml"
    path.write_text(f"""
robot = "{arm.urdf_path}"
mode = "smooth"
gravity = [0.0, -9.81, 0.0]
durations = [3.0, 5.0]
[limits]
effort = [1e6, 50.0]
[[waypoints]]
position = [2.0, 5.0]
[[waypoints]]
position = [5.0, 8.0]
[[waypoints]]
position = [14.0, 7.0]
[[obstacles]]
center = [10.0, 7.0]
radius = 1.5
""")
    for method in ("uniform", "segments"):
        result = cli("plan", str(path), "--retime", method)
        assert result.code == 3, (result.code, result.err)
        lines = result.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and "joint2" in lines[0] and "N m" in lines[0]
    # without retiming the same plan is only reported beyond its limits, exit 0
    result = cli("plan", str(path))
    assert result.code == 0 and "BEYOND limits" in result.out


def test_cli_retime_writes_the_time_scale(arm, tmp_path, cli):
    out = tmp_path / "plan.json"
    result = cli("plan", "report-task3", "--robot", str(arm.urdf_path), "--retime", "uniform", "--out", str(out))
    assert result.code == 0, result.err
    data = json.loads(out.read_text())
    assert data["joints"]["within_limits"] is True
    assert data["joints"]["time_scale"] == pytest.approx(sum(data["durations"]) / 8.0, rel=1e-12)
    assert any(line.strip().startswith("retime") for line in result.out.splitlines())


def test_retime_needs_an_arm_and_limits(tmp_path, cli, arm):
    assert_one_line_error(cli("plan", "report-task3", "--robot", "none", "--retime", "uniform"), "point end-effector")
    bare = write_urdf(tmp_path / "bare.urdf", ArmSpec(velocity=None, effort=None))
    assert_one_line_error(cli("plan", "report-task3", "--robot", str(bare), "--retime", "segments"), "no joint limits")
    assert_one_line_error(cli("plan", "report-task3", "--retime", "fast"), "--retime")
    with pytest.raises(RetimeInputError):
        retime(plan(load_scenario("report-task3"), arm), "sideways")


def test_retime_none_changes_nothing(arm):
    original = plan(load_scenario("report-task3"), arm, PlanOptions())
    result = retime(original, "none")
    assert result.plan is original and result.joints is not None and result.joints.time_scale == 1.0


def test_segments_back_off_when_the_new_path_is_not_clear(arm):
    """Shrinking segments in smooth mode moves the path toward the obstacle: with a margin just
    below the planned clearance the durations must back off toward uniform (which keeps the path)."""
    scenario = dataclasses.replace(
        load_scenario("report-task3"), margin=0.5, gravity=VERTICAL, limits=Limits(acceleration=(1.0, 1.5), effort=(700.0, 250.0))
    )
    planned = plan(scenario, arm, PlanOptions(shift="bisect"))  # its closest approach is not at a knot
    free = retime(planned, "segments")  # the same durations problem without a tight margin
    assert free.backoff == 1.0 and free.plan.min_clearance < planned.min_clearance - 1e-3  # the path moved closer
    tight = dataclasses.replace(planned, margin=(planned.min_clearance + free.plan.min_clearance) / 2)
    result = retime(tight, "segments")
    uniform = retime(tight, "uniform")
    assert 0.0 < result.backoff < 1.0
    assert _certified_clear(result.plan) and result.plan.certified_min_clearance > tight.margin
    assert free.plan.trajectory.duration < result.plan.trajectory.duration <= uniform.plan.trajectory.duration
    limits = _limits_matrix((2.0, 3.0), (1.0, 1.5), (700.0, 250.0))
    assert dense_ratio(arm, result.plan.trajectory, result.plan.elbow, VERTICAL, limits) <= 1 + 1e-6


def test_quintic_speed_limits_of_a_massless_arm(cli, tmp_path):
    """No inertia, 10 rad/s speed limits: uniform retiming meets one of them exactly."""
    urdf = write_urdf(tmp_path / "massless.urdf", ArmSpec(inertial=False, velocity=(10.0, 10.0)))
    out = tmp_path / "quintic.json"
    result = cli("plan", "quintic-task3", "--robot", str(urdf), "--retime", "uniform", "--out", str(out))
    assert result.code == 0, result.err
    joints = json.loads(out.read_text())["joints"]
    assert joints["within_limits"] is True and joints["has_inertia"] is False
    assert max(joints["peak_velocity"]) == pytest.approx(10.0, rel=1e-9)
    arm = Arm(urdf)
    data = json.loads(out.read_text())
    trajectory = Trajectory.from_coefficients(
        data["durations"], np.array(data["coefficients"]["x"]).T, np.array(data["coefficients"]["y"]).T
    )
    ratio = dense_ratio(
        arm, trajectory, data["elbow"], (0.0, 0.0, -9.81), _limits_matrix((10.0, 10.0), (math.nan, math.nan), (math.nan, math.nan))
    )
    assert 0.999 <= ratio <= 1 + 1e-6


def test_uniform_keeps_prescribed_waypoint_velocities(arm):
    """A waypoint's given velocity is a requirement: retiming keeps it (so the path changes) and
    certifies the new path."""
    base = load_scenario("report-task3")
    given = dataclasses.replace(base.waypoints[1], derivatives=((1.0, -0.5),))
    scenario = dataclasses.replace(
        base,
        waypoints=(base.waypoints[0], given, base.waypoints[2]),
        gravity=VERTICAL,
        limits=Limits(acceleration=(1.0, 1.5), effort=(700.0, 250.0)),
    )
    original = plan(scenario, arm)
    result = retime(original, "uniform")
    knot = int(np.flatnonzero(np.all(np.isclose(result.plan.knots, given.position), axis=1))[0])
    t_knot = result.plan.trajectory.knots[knot]
    assert np.allclose(result.plan.trajectory.velocity(t_knot), [1.0, -0.5], atol=1e-9)
    k = result.scale
    t = np.linspace(0.0, original.trajectory.duration, 101)
    assert not np.allclose(result.plan.trajectory.position(k * t), original.trajectory.position(t), atol=1e-6)
    assert _certified_clear(result.plan)
    limits = _limits_matrix((2.0, 3.0), (1.0, 1.5), (700.0, 250.0))
    assert 0.999 <= dense_ratio(arm, result.plan.trajectory, result.plan.elbow, VERTICAL, limits) <= 1 + 1e-6


def test_segments_that_cannot_back_off_at_all_fall_back_to_uniform(arm, monkeypatch):
    """When no fraction of the way from the uniform durations is clear, the result is the uniform plan."""
    import arm_plan.retime.segments as retime_module

    scenario = dataclasses.replace(
        load_scenario("report-task3"), margin=0.5, gravity=VERTICAL, limits=Limits(acceleration=(1.0, 1.5), effort=(700.0, 250.0))
    )
    planned = plan(scenario, arm, PlanOptions(shift="bisect"))
    free = retime(planned, "segments")
    tight = dataclasses.replace(planned, margin=(planned.min_clearance + free.plan.min_clearance) / 2)
    monkeypatch.setattr(retime_module, "_clear", lambda problem, durations: False)  # no back-off step is clear
    result = retime(tight, "segments")
    uniform = retime(tight, "uniform")
    assert result.backoff == 0.0
    assert np.allclose(result.plan.trajectory.durations, uniform.plan.trajectory.durations, rtol=1e-12)
    assert _certified_clear(result.plan) and result.joints is not None and result.joints.within_limits
