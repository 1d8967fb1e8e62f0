"""Waypoint orientations: refused for a point or two joints (exit 2), reachability for 3 and 4
joints against a least-squares inverse kinematics written here on the hand-made chains' own
forward kinematics (chain_family)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from arm_plan.errors import ScenarioError
from arm_plan.planner import PlanOptions, make_context
from arm_plan.planner.orientation import check_orientations, require_orientable
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Scenario, Waypoint
from chain_family import Chain, oracle_joint_positions


def _scenario(points, orientations, robot=None) -> Scenario:
    waypoints = tuple(Waypoint(tuple(p), (), o) for p, o in zip(points, orientations, strict=True))
    return Scenario(waypoints, (1.0,) * (len(waypoints) - 1), robot=robot)


def _oracle_reachable(chain: Chain, point, orientation: float, seed: int) -> bool:
    """Whether some q puts the chain's tip at ``point`` with its last link along ``orientation``:
    the best of 12 Levenberg-Marquardt solves from random starts (the chain's joints are unlimited)."""
    rng = np.random.default_rng(seed)

    def residual(q):
        joints = oracle_joint_positions(chain, q[np.newaxis])[0]
        tip, last = joints[-1], joints[-1] - joints[-2]
        direction = math.atan2(last[1], last[0]) - orientation
        return np.array([*(tip - point), 10 * math.sin(direction / 2), *[0.0] * (chain.dof - 3)])  # lm: as many rows as q

    for _ in range(12):
        fit = least_squares(residual, rng.uniform(-math.pi, math.pi, chain.dof), method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12)
        if float(np.max(np.abs(fit.fun))) < 1e-7:
            return True
    return False


@pytest.mark.parametrize("lengths", [(7.0, 6.0, 5.0), (5.0, 5.0, 4.0, 4.0)])
def test_reachability_matches_a_least_squares_oracle(tmp_path, lengths):
    chain = Chain(lengths, base=(1.0, -2.0, 0.0), yaw=0.4, signs=(1, -1) + (1,) * (len(lengths) - 2))
    arm = Arm(chain.write(tmp_path))
    rng = np.random.default_rng(len(lengths))
    reach = sum(lengths)
    counts = {True: 0, False: 0}
    for case in range(40):
        point = np.array(chain.base[:2]) + rng.uniform(-reach, reach, 2)
        orientation = float(rng.uniform(-math.pi, math.pi))
        scenario = _scenario([point, point], [orientation, None])
        # skip the few within 1 mm of a reach boundary: the oracle's tolerance cannot decide them
        c = point - lengths[-1] * np.array([math.cos(orientation), math.sin(orientation)])
        d = float(np.hypot(*(c - chain.base[:2])))
        inner_lengths = lengths[:2] if len(lengths) == 3 else lengths[:-1]
        bounds = (max(0.0, 2 * max(inner_lengths) - sum(inner_lengths)), sum(inner_lengths))
        if min(abs(d - b) for b in bounds) < 1e-3:
            continue
        reason = check_orientations(arm, scenario)
        expected = _oracle_reachable(chain, point, orientation, case)
        assert (reason is None) == expected, (point, orientation, reason)
        if reason is not None:
            assert reason.startswith("waypoints[0] at (") and f"joint {len(lengths)}'s axis" in reason
        counts[expected] += 1
    assert counts[True] >= 10 and counts[False] >= 10, counts


def test_three_joints_limits_decide_with_either_elbow(tmp_path):
    chain = Chain((7.0, 6.0, 5.0), limit=1.0)
    arm = Arm(chain.write(tmp_path))
    for q, ok in (((0.3, 0.8, 0.2), True), ((0.3, 1.5, 0.2), False), ((0.3, -0.8, -0.4), True)):
        joints = oracle_joint_positions(chain, np.array([q]))[0]
        orientation = sum(q)
        reason = check_orientations(arm, _scenario([joints[-1], joints[0] + 10.0], [orientation, None]))
        assert (reason is None) == ok, reason
        if not ok:
            assert "waypoints[0]" in reason and "joint limits" in reason


def test_second_waypoint_named_and_free_waypoints_ignored(tmp_path):
    arm = Arm(Chain((7.0, 6.0, 5.0)).write(tmp_path))
    scenario = _scenario([(10.0, 0.0), (17.9, 0.0), (30.0, 0.0)], [None, math.pi, None])
    reason = check_orientations(arm, scenario)
    assert reason is not None and reason.startswith("waypoints[1] at (17.9, 0) m with orientation 3.14159")
    assert "22.9 m from joint 1's axis: beyond the reach 13 m of links 1-2" in reason
    assert check_orientations(arm, _scenario([(10.0, 0.0), (30.0, 0.0)], [None, None])) is None
    assert check_orientations(None, scenario) is None


def test_point_and_two_joints_refused_by_the_context(tmp_path):
    scenario = _scenario([(5.0, 5.0), (6.0, 5.0), (7.0, 5.0)], [None, 0.25, None])
    with pytest.raises(ScenarioError, match=r"^waypoints\[1\]\.orientation = 0\.25 rad: .*point end-effector \(robot none\)"):
        make_context(scenario, None, PlanOptions())
    two = Arm(Chain((7.0, 6.0)).write(tmp_path))
    with pytest.raises(ScenarioError, match=r"^waypoints\[1\]\.orientation = 0\.25 rad: robot chain_2\.urdf has 2 joints"):
        make_context(scenario, two, PlanOptions())
    three = Arm(Chain((7.0, 6.0, 5.0)).write(tmp_path))
    require_orientable(scenario, three)  # accepted
    make_context(scenario, three, PlanOptions())


@pytest.mark.parametrize("given", [7.0, -4.0, 1e9, -3e12, 1e17])
def test_an_orientation_beyond_a_turn_is_its_direction(given):
    """The fuzzing found 1e17 rad planned with the last link 1.24 rad off (1e9: 1.6e-8 rad): used
    as given, the free directions' floats had no digits left below the turns. An orientation is a
    direction: the plan equals the plan of atan2(sin o, cos o) (the C library reduces exactly), and
    the last link points along (cos o, sin o) to 1e-9 rad."""
    from arm_plan import plan

    reduced = math.atan2(math.sin(given), math.cos(given))
    assert -math.pi <= reduced <= math.pi and reduced != given
    arm = Arm("three_link")
    plans = [plan(_scenario([(6.0, 2.0), (3.0, 6.0)], [o, None]), arm) for o in (given, reduced)]
    times = np.linspace(0.0, plans[0].duration, 201)
    q = [p.joint_motion.configurations(times) for p in plans]
    np.testing.assert_allclose(q[0], q[1], rtol=0, atol=1e-12)
    last = arm.link_angles(q[0][:1])[0, -1]
    off = math.atan2(
        math.sin(last) * math.cos(given) - math.cos(last) * math.sin(given),
        math.cos(last) * math.cos(given) + math.sin(last) * math.sin(given),
    )
    assert abs(off) <= 1e-9, off


def test_same_direction_is_the_unit_vectors_agreeing():
    """Review (a hold's end spelled a turn apart): the oracle is the angle between (cos a, sin a)
    and (cos b, sin b), which the C library computes exactly for any size of a and b."""
    from arm_plan.planner.orientation import same_direction

    def apart(a: float, b: float) -> float:
        return abs(math.atan2(math.sin(a) * math.cos(b) - math.cos(a) * math.sin(b), math.cos(a) * math.cos(b) + math.sin(a) * math.sin(b)))

    huge = (1e17, math.atan2(math.sin(1e17), math.cos(1e17)))
    pairs = [(math.pi / 2, math.pi / 2 + 2 * math.pi), (math.pi, -math.pi), (0.3, 0.3 - 4 * math.pi), huge]
    pairs += [(0.3, 0.3 + 1e-12), (math.pi / 2, math.pi / 2 + 2 * math.pi * 1e6), (0.0, math.pi), (1.0, -1.0)]
    same = [same_direction(a, b) for a, b in pairs]
    assert same == [apart(a, b) <= 8 * math.ulp(math.pi) for a, b in pairs] == [True] * 4 + [False] * 4
    assert same_direction(None, None) and not same_direction(None, 0.0) and not same_direction(0.0, None)
