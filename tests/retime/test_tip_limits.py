"""Tip limits (``tip_speed``, ``tip_acceleration``; design.md 9) under every retime: each limit, the
joints' and the tip's, holds within 1e-6 relative when the retimed motion is sampled every 1e-4 s
(and one-sided at both ends of every piece: segments, or the law's grid intervals), by an
independent computation (the tip from the motion's own evaluation, the joints by Pinocchio);
``optimal`` is within 1.02x of toppra's duration on the same path with the same constraints (the
same inscribed 16-gon for the tip acceleration; toppra's canonical ``LinearConstraint``, 2000 even
grid intervals plus the knots); a point end-effector retimes to its tip limits; bad values exit 2."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from arm_plan.dynamics import joint_motion_pinocchio, resolve_limits, torques_rnea
from arm_plan.io.plan_file import load_plan
from arm_plan.io.plan_outputs import plan_summary, plan_to_dict, to_json
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import Plan, plan
from arm_plan.retime.optimal import TIP_POLYGON_SIDES, tip_polygon
from arm_plan.retime.scaling import RetimeError, describe, retime
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits, Scenario, Waypoint
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath
from inertial_urdf import ArmSpec, write_urdf
from toppra_reference import toppra_duration

from conftest import assert_one_line_error

VERTICAL = (0.0, -9.81, 0.0)
TIP = Limits(tip_speed=2.0, tip_acceleration=3.0)


@pytest.fixture(scope="module")
def heavy_arm(tmp_path_factory):
    return Arm(write_urdf(tmp_path_factory.mktemp("tip") / "arm.urdf", ArmSpec(velocity=None, effort=None)))


def _samples(motion: Trajectory | TimedPath, dt: float = 1e-4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tip position, velocity, acceleration every ``dt`` s and one-sided at both ends of every piece."""
    if isinstance(motion, TimedPath):
        law = motion.law
        times = np.append(np.arange(0.0, law.duration, dt), law.duration)
        ends = np.arange(law.s.size - 1)
        times_all = np.concatenate([times, law.times[:-1], law.times[1:]])
        interval = np.concatenate([law.interval_of(times), ends, ends])
        p, v, a = motion.tip(interval, times_all)
        return p, v, a
    times = np.append(np.arange(0.0, motion.duration, dt), motion.duration)
    k = np.arange(len(motion.durations))
    segment = np.concatenate([motion.x.segment_index(times), k, k])
    times_all = np.concatenate([times, motion.knots[:-1], motion.knots[1:]])
    p, v, a = (np.stack([axis.in_segment(segment, times_all, d) for axis in (motion.x, motion.y)], axis=-1) for d in range(3))
    return p, v, a


def executed_ratio(new: Plan) -> tuple[float, float]:
    """The largest sampled value over its limit, joints' and tip's: (joints, tip); NaN where none."""
    p, v, a = _samples(new.motion)
    limits = new.scenario.limits or Limits()
    tip = [-math.inf]
    if limits.tip_speed is not None:
        tip.append(float(np.linalg.norm(v, axis=1).max()) / limits.tip_speed)
    if limits.tip_acceleration is not None:
        tip.append(float(np.linalg.norm(a, axis=1).max()) / limits.tip_acceleration)
    joints = math.nan
    if new.arm is not None and new.elbow is not None:
        matrix = resolve_limits(new.arm, new.scenario.limits).matrix()
        if np.any(np.isfinite(matrix)):
            q = new.arm.inverse_kinematics(p, new.elbow, continuous=False).reshape(-1, 2)
            qdot, qddot = joint_motion_pinocchio(new.arm, q, v, a)
            tau = torques_rnea(new.arm, q, qdot, qddot, new.scenario.gravity)
            peaks = np.abs(np.stack([qdot, qddot, tau], axis=1)).max(axis=0)
            with np.errstate(invalid="ignore"):
                joints = float(np.nanmax(peaks / matrix))
    return joints, max(tip) if len(tip) > 1 else math.nan


def check(original: Plan, method: str, reference: bool = True, grid: int = 2000) -> tuple[Plan, float]:
    """Retime; every limit within 1e-6 at 1e-4 s, some limit binding (>= 0.999); for ``optimal``
    within 1.02x of toppra where it parametrises (required when ``reference``). Returns the plan
    and toppra's duration (NaN when not computed or none found)."""
    retimed = retime(original, method)
    new = retimed.plan
    joints, tip = executed_ratio(new)
    worst = float(np.nanmax([joints, tip]))
    assert worst <= 1 + 1e-6, (joints, tip)
    assert worst >= 0.999, (joints, tip)  # a limit binds: not merely slow
    if retimed.tip is not None:
        assert retimed.tip.within_limits and retimed.tip.worst_ratio <= 1.0 + 1e-9
        # the exact peaks are never below a sample, and the samples come close to them
        assert tip * (1 - 1e-12) <= retimed.tip.worst_ratio <= tip * (1 + 1e-5)
    duration = math.nan
    if method == "optimal":
        assert new.trajectory is original.trajectory
        duration = toppra_duration(original, grid).duration
        if reference or math.isfinite(duration):
            assert new.duration <= 1.02 * duration, (new.duration, duration)
            assert new.duration >= 0.95 * duration  # not faster than the optimum can be (grid slack)
    return new, duration


def _task3(limits: Limits, arm: Arm | None) -> Plan:
    return plan(dataclasses.replace(load_scenario("report-task3"), limits=limits), arm)


def test_polygon_is_inscribed_and_loses_at_most_cos_pi_over_16():
    normals, factor = tip_polygon()
    assert normals.shape == (TIP_POLYGON_SIDES, 2) and factor == pytest.approx(0.98078528, abs=1e-8)
    angles = np.linspace(0.0, 2 * math.pi, 100_001)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    reach = factor / (directions @ normals.T).max(axis=1)  # the polygon's radius in each direction
    assert reach.max() <= 1.0 + 1e-12  # inside the unit disc: the limit is kept
    assert reach.min() == pytest.approx(math.cos(math.pi / TIP_POLYGON_SIDES), rel=1e-9)


@pytest.mark.parametrize("method", ["uniform", "optimal", "segments"])
def test_point_task3_retimes_to_its_tip_limits(method):
    """New: a point end-effector with tip limits retimes (it used to need an arm)."""
    original = _task3(TIP, None)
    new, _ = check(original, method)
    assert new.arm is None and new.joint_profile is None


def test_point_optimal_beats_uniform_with_each_tip_limit_alone():
    for limits in (Limits(tip_speed=2.0), Limits(tip_acceleration=3.0)):
        original = _task3(limits, None)
        optimal, _ = check(original, "optimal")
        uniform, _ = check(original, "uniform")
        assert optimal.duration < uniform.duration


@pytest.mark.parametrize("method", ["uniform", "optimal"])
def test_arm_task3_tip_limits_alone_and_with_joint_limits(heavy_arm, method):
    both = Limits(velocity=(0.35, 0.5), acceleration=(0.3, 0.3), tip_speed=2.0, tip_acceleration=3.0)
    for limits in (TIP, both):
        new, _ = check(_task3(limits, heavy_arm), method)
        joints, tip = executed_ratio(new)
        if limits is both:  # the joint limits bind somewhere on this path, the tip's elsewhere
            assert math.isfinite(joints) and math.isfinite(tip)


def _random_scenario(rng: np.random.Generator, order: int, mode: str, limits: Limits) -> Scenario:
    angles = rng.uniform(0.4, 2.6, size=3)
    radii = rng.uniform(6.0, 15.0, size=3)
    points = [(float(r * math.cos(a)), float(r * math.sin(a))) for r, a in zip(radii, angles, strict=True)]
    return Scenario(
        waypoints=tuple(Waypoint(p) for p in points),
        durations=tuple(float(d) for d in rng.uniform(2.0, 6.0, size=2)),
        order=order,
        mode=mode,  # type: ignore[arg-type]
        gravity=VERTICAL,
        limits=limits,
    )


LIMIT_SETS = (
    Limits(tip_speed=3.0, tip_acceleration=2.0),
    Limits(velocity=(0.4, 0.6), acceleration=(0.5, 0.5), effort=(1500.0, 700.0), tip_speed=3.0, tip_acceleration=2.0),
    Limits(acceleration=(1.0, 1.5), tip_speed=2.5),
)
RANDOM_CASES = ((3, "smooth", 0, True), (5, "straight", 1, True), (7, "smooth", 2, True), (9, "straight", 0, False), (9, "smooth", 1, True))


def test_random_plans_orders_3_to_9_keep_every_limit(heavy_arm):
    """Arm and point, both modes, tip limits alone and with joint limits; toppra compared where it
    parametrises (it fails on paths resting with vanishing derivatives, as for joint limits)."""
    compared = 0
    for order, mode, limits, with_arm in RANDOM_CASES:
        rng = np.random.default_rng(2000 + order * 10 + limits)
        original = plan(_random_scenario(rng, order, mode, LIMIT_SETS[limits]), heavy_arm if with_arm else None)
        check(original, "uniform")
        _, reference = check(original, "optimal", reference=False, grid=1000)
        compared += math.isfinite(reference)
    assert compared >= 3, compared


def test_order_1_with_a_tip_acceleration_limit_is_refused_and_tip_speed_alone_is_kept(cli, tmp_path):
    scenario = dataclasses.replace(load_scenario("report-task3"), order=1, limits=Limits(tip_acceleration=3.0))
    with pytest.raises(RetimeError, match="tip velocity jumps at t = 0"):
        retime(plan(scenario, None), "optimal")
    path = tmp_path / "order1.toml"
    path.write_text(_toml(order=1, limits="tip_acceleration = 3.0"), encoding="utf-8")
    assert_one_line_error(cli("plan", str(path), "--robot", "none", "--retime", "uniform"), "tip velocity jumps", code=3)
    speed_only = plan(dataclasses.replace(scenario, limits=Limits(tip_speed=2.0)), None)
    for method in ("uniform", "optimal"):
        new = retime(speed_only, method).plan
        _, tip = executed_ratio(new)
        assert 0.999 <= tip <= 1 + 1e-6


def _toml(order: int = 3, limits: str = "tip_speed = 2.0") -> str:
    return (
        f'name = "tip"\norder = {order}\ndurations = [3.0, 3.0]\n[limits]\n{limits}\n'
        "[[waypoints]]\nposition = [10.0, 0.0]\n[[waypoints]]\nposition = [8.0, 6.5]\n[[waypoints]]\nposition = [0.0, 10.0]\n"
    )


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        ("tip_speed = 0.0", "limits.tip_speed must be a finite number > 0 m/s"),
        ("tip_speed = -1", "limits.tip_speed must be a finite number > 0 m/s"),
        ("tip_acceleration = inf", "limits.tip_acceleration must be finite"),
        ("tip_acceleration = nan", "limits.tip_acceleration must be finite"),
        ('tip_speed = "fast"', "limits.tip_speed must be a number"),
        ("tip_speed = true", "limits.tip_speed must be a number"),
        ("tip_speed = [1.0, 2.0]", "limits.tip_speed must be one number in m/s"),
        ("tip_sped = 1.0", "did you mean 'tip_speed'"),
    ],
)
def test_bad_tip_limits_exit_2_with_one_line(cli, tmp_path, value, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(_toml(limits=value), encoding="utf-8")
    out = tmp_path / "plan.json"
    assert_one_line_error(cli("plan", str(path), "--robot", "none", "--retime", "optimal", "--out", str(out)), fragment)
    assert not out.exists()


def test_a_point_without_tip_limits_cannot_retime(cli):
    assert_one_line_error(cli("plan", "report-task3", "--robot", "none", "--retime", "optimal"), "point end-effector", "tip_speed")


def test_outputs_report_the_tip_limits(cli, tmp_path):
    path = tmp_path / "tip.toml"
    path.write_text(_toml(limits="tip_speed = 2.0\ntip_acceleration = 3.0"), encoding="utf-8")
    out = tmp_path / "plan.json"
    result = cli("plan", str(path), "--robot", "none", "--retime", "optimal", "--out", str(out))
    assert result.code == 0, result.err
    line = next(line for line in result.out.splitlines() if line.strip().startswith("limits"))
    assert "tip peak/limit speed 1, acceleration" in line and line.endswith("within limits")
    data = json.loads(out.read_text())
    tip = data["tip"]
    assert tip["speed_limit"] == 2.0 and tip["acceleration_limit"] == 3.0 and tip["within_limits"] is True
    assert tip["peak_speed"] == pytest.approx(2.0, rel=1e-9) and tip["peak_acceleration"] <= 3.0 * (1 + 1e-9)
    assert data["scenario"]["limits"] == {"tip_speed": 2.0, "tip_acceleration": 3.0}
    from importlib import resources

    import jsonschema

    schema = json.loads((resources.files("arm_plan") / "data" / "schema" / "plan.schema.json").read_text(encoding="utf-8"))
    jsonschema.validate(data, schema)
    loaded = load_plan(out)  # the tip limits come back with the scenario, the plan bit for bit
    assert loaded.scenario.limits == Limits(tip_speed=2.0, tip_acceleration=3.0)
    assert to_json(plan_to_dict(loaded)) == out.read_text()
    none = cli("plan", str(path), "--robot", "none", "--out", str(tmp_path / "none.json"))
    assert "BEYOND limits" in none.out  # the planned timing is too fast for them
    assert json.loads((tmp_path / "none.json").read_text())["tip"]["within_limits"] is False
    plain = plan(load_scenario("report-task3"), None)
    assert plan_to_dict(plain)["tip"] is None and "limits" not in plan_summary(plain)


def test_the_final_slow_down_is_reported_above_1_001():
    retimed = retime(_task3(Limits(tip_speed=2.0), None), "optimal")
    assert 1.0 <= retimed.slowdown <= 1.001  # measured: the repair leaves next to nothing
    for slowdown, shown in ((1.0, False), (1.0009, False), (1.0011, True), (1.5, True)):
        line = describe(dataclasses.replace(retimed, slowdown=slowdown))[0]
        assert ("slowed x" in line) is shown, line
        if shown:
            assert f"slowed x{slowdown:.6f} to keep the continuous peaks" in line
