"""Holds: a repeated waypoint is a pause for that segment's duration (issue 10, item 3)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from arm_plan import Arm, Obstacle, Scenario, Waypoint, plan
from arm_plan.planner import PlanOptions, given_trajectory, knot_derivatives

from conftest import dense_times, oracle_arm_clearance, oracle_point_clearance

B = (5.0, 8.0)


def _hold_scenario(order: int = 3) -> Scenario:
    # A -> B, wait at B for 2 s, B -> C around the report's obstacle.
    return Scenario(
        waypoints=(Waypoint((2.0, 5.0)), Waypoint(B), Waypoint(B), Waypoint((14.0, 7.0))),
        durations=(3.0, 2.0, 5.0),
        obstacles=(Obstacle((10.0, 7.0), 1.5),),
        order=order,
    )


@pytest.fixture(scope="module")
def two_link():
    return Arm("two_link")


@pytest.mark.parametrize("mode", ["straight", "smooth"])
@pytest.mark.parametrize("robot", [False, True])
@pytest.mark.parametrize("order", [3, 5])
def test_a_hold_is_a_pause(mode, robot, order, two_link):
    scenario = _hold_scenario(order)
    arm = two_link if robot else None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning (0/0 in the time split) or any other
        result = plan(scenario, arm, PlanOptions(mode=mode))
    trajectory = result.trajectory
    originals = np.flatnonzero(~result.knot_is_via)
    t1, t2 = trajectory.knots[originals[1]], trajectory.knots[originals[2]]
    assert t2 - t1 == pytest.approx(2.0, rel=1e-12)  # the hold keeps its whole duration
    hold = np.linspace(t1, t2, 2001)
    np.testing.assert_allclose(trajectory.position(hold), np.broadcast_to(B, (hold.size, 2)), atol=1e-12, rtol=0)
    for t in (t1, t2):
        np.testing.assert_allclose(trajectory.velocity(t), 0.0, atol=1e-12)
    # Finite differences of the position agree: at rest on both sides of each knot of the hold.
    h = 1e-6
    for t in (t1, t2):
        np.testing.assert_allclose((trajectory.position(t + h) - trajectory.position(t - h)) / (2 * h), 0.0, atol=1e-6)
    t = dense_times(trajectory, 1e-4)
    points = trajectory.position(t)
    if arm is None:
        assert oracle_point_clearance(points, scenario.obstacles).min() > 0
    else:
        l1, l2 = arm.link_lengths
        assert oracle_arm_clearance(points, scenario.obstacles, l1, l2, result.elbow, arm.link_radii[0]).min() > 0


def test_smooth_velocities_next_to_a_hold_are_zero():
    positions = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [3.0, 1.0], [4.0, 1.0]])
    durations = np.array([1.0, 2.0, 1.0, 2.0])
    d = knot_derivatives(positions, durations, [()] * 5, 2, "smooth")
    np.testing.assert_allclose(d[0, 1], 0.0)
    np.testing.assert_allclose(d[0, 2], 0.0)
    # Knot 3 is not next to the hold: the mean of its neighbours' average velocities.
    # ((3, 1) - (1, 0)) / 1 s = (2, 1) and ((4, 1) - (3, 1)) / 2 s = (0.5, 0): mean (1.25, 0.5).
    np.testing.assert_allclose(d[0, 3], [1.25, 0.5])


def test_given_trajectory_with_a_hold_stays_put():
    trajectory, _ = given_trajectory(_hold_scenario(), "smooth")
    t = np.linspace(3.0, 5.0, 101)
    np.testing.assert_allclose(trajectory.position(t), np.broadcast_to(B, (t.size, 2)), atol=1e-12)


def test_plan_cli_with_a_hold(cli, tmp_path):
    path = tmp_path / "hold.toml"
    path.write_text(
        'mode = "smooth"\ndurations = [3.0, 2.0, 5.0]\n'
        "[[waypoints]]\nposition = [2.0, 5.0]\n[[waypoints]]\nposition = [5.0, 8.0]\n"
        "[[waypoints]]\nposition = [5.0, 8.0]\n[[waypoints]]\nposition = [14.0, 7.0]\n"
        "[[obstacles]]\ncenter = [10.0, 7.0]\nradius = 1.5\n"
    )
    result = cli("plan", str(path), "--robot", "none")
    assert result.code == 0 and result.err == "", result.err
