"""Planning for arms of 3 or more joints, checked by the test's own kinematics and distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from chain_oracle import check_plan

from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, load_scenario, plan
from chain_family import Chain, oracle_joint_positions
from chain_problems import random_problem


@pytest.mark.parametrize(("name", "lengths"), [("three_link", (7.0, 6.0, 5.0)), ("four_link", (5.0, 5.0, 4.0, 4.0))])
def test_report_task3_plans_with_the_bundled_arms(name, lengths):
    scenario = load_scenario("report-task3")
    result = plan(scenario, Arm(name))
    assert result.arm is not None and result.arm.dof == len(lengths) and result.free is not None
    check_plan(result, Chain(lengths=lengths, radius=0.05), [((10.0, 7.0), 1.5)])


def test_an_orientation_is_met_at_its_waypoint(tmp_path):
    chain = Chain(lengths=(7.0, 6.0, 5.0), radius=0.05, base=(0.5, -0.5, 0.2), yaw=0.3, signs=(1, -1, 1))
    arm = Arm(chain.write(tmp_path))
    scenario = Scenario(
        waypoints=(Waypoint((2.0, 5.0)), Waypoint((5.0, 8.0), orientation=1.2), Waypoint((12.0, 4.0), orientation=-0.4)),
        durations=(3.0, 5.0),
        obstacles=(Obstacle((9.0, 8.0), 1.0),),
    )
    result = plan(scenario, arm)
    check_plan(result, chain, [((9.0, 8.0), 1.0)])


def _blocked_elbows_scenario() -> tuple[Scenario, list]:
    """A waypoint whose both two-link elbow positions (9 m + 9 m arm) are inside small discs."""
    target = np.array([12.0, 6.0])
    r = float(np.hypot(*target))
    half = math.acos(r / 18.0)  # the elbow's angle off the base-target line
    base_angle = math.atan2(target[1], target[0])
    elbows = [9.0 * np.array([math.cos(base_angle + s * half), math.sin(base_angle + s * half)]) for s in (1, -1)]
    discs = [((float(e[0]), float(e[1])), 0.6) for e in elbows]
    scenario = Scenario(
        waypoints=(Waypoint((14.0, -2.0)), Waypoint(tuple(target))),
        durations=(4.0,),
        obstacles=tuple(Obstacle(c, r) for c, r in discs),
    )
    return scenario, discs


def test_a_waypoint_no_two_joint_arm_of_the_same_reach_can_take_is_planned_by_three_link():
    scenario, discs = _blocked_elbows_scenario()
    with pytest.raises(PlanningError, match="no plan can exist"):
        plan(scenario, Arm("two_link"))
    result = plan(scenario, Arm("three_link"))
    check_plan(result, Chain(lengths=(7.0, 6.0, 5.0), radius=0.05), discs)


def test_random_arms_and_discs_plan_soundly(tmp_path):
    """3-, 4- and 6-joint arms (base moved and turned, axes mixed, radii 0.02 to 0.15 m), three
    waypoints in a sector of the workspace, a disc beside the middle of a segment."""
    rng = np.random.default_rng(19)
    planned = 0
    for k in range(9):
        chain, arm, scenario = random_problem(rng, (3, 4, 6)[k % 3], str(tmp_path), f"random{k}")
        disc = (scenario.obstacles[0].center, scenario.obstacles[0].radius)
        try:
            result = plan(scenario, arm)
        except PlanningError:
            continue
        check_plan(result, chain, [disc])
        planned += 1
    assert planned == 9, planned  # of 9 (measured: 7 on the arc grid alone, 9 with the roadmap of free_roadmap.py)


def test_a_scenario_without_obstacles_plans_every_arm():
    scenario = load_scenario("report-task1")
    for name, lengths in (("three_link", (7.0, 6.0, 5.0)), ("four_link", (5.0, 5.0, 4.0, 4.0))):
        result = plan(scenario, Arm(name))
        assert result.min_clearance == math.inf and result.free is not None
        t = np.linspace(0.0, result.duration, 2001)
        q = result.joint_motion.configurations(t)
        np.testing.assert_allclose(
            oracle_joint_positions(Chain(lengths=lengths), q)[:, -1], result.trajectory.position(t), rtol=0, atol=1e-9
        )


def test_a_scenario_without_obstacles_plans_with_the_sampled_check():
    """Review 19: ``check="sampled"`` without obstacles has no worst clearance (it asserted one)."""
    from arm_plan import PlanOptions

    scenario = load_scenario("report-task1")
    result = plan(scenario, Arm("three_link"), PlanOptions(check="sampled"))
    assert result.check == "sampled" and result.worst is None and result.min_clearance == math.inf
    t = np.linspace(0.0, result.duration, 2001)
    q = result.joint_motion.configurations(t)
    np.testing.assert_allclose(
        oracle_joint_positions(Chain(lengths=(7.0, 6.0, 5.0)), q)[:, -1], result.trajectory.position(t), rtol=0, atol=1e-9
    )


def test_the_free_directions_never_step_across_a_joint_limit():
    """Review 19: consecutive layers on either side of joint 3's +-pi limit made every density fail."""
    scenario = Scenario(
        waypoints=(Waypoint((-4.0, 4.0), orientation=math.pi - 0.01), Waypoint((2.0, 9.0)), Waypoint((-9.0, 3.0), orientation=3.0)),
        durations=(3.0, 3.0),
        obstacles=(Obstacle((3.0, 3.0), 0.8),),
        order=5,
        mode="smooth",
    )
    result = plan(scenario, Arm("three_link"))
    check_plan(result, Chain(lengths=(7.0, 6.0, 5.0), radius=0.05), [((3.0, 3.0), 0.8)])
