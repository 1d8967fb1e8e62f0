"""arm_plan.planner.joint_travel: the joint motion against the law of cosines written in the test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, Scenario, Waypoint, make_two_link_urdf
from arm_plan.errors import UnreachableError
from arm_plan.planner import given_trajectory
from arm_plan.planner.joint_travel import MOTION_SAMPLES, joint_motion, motion_or_inf

from conftest import oracle_ik


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return Arm(make_two_link_urdf(tmp_path_factory.mktemp("travel") / "arm.urdf", 7.0, 5.0))


def _oracle(trajectory, elbow: int) -> float:
    """Total variation of (q1, q2) at MOTION_SAMPLES + 1 times per segment, each step wrapped."""
    knots = trajectory.knots
    f = np.linspace(0.0, 1.0, MOTION_SAMPLES + 1)
    times = (knots[:-1, None] + f[None, :] * np.diff(knots)[:, None]).ravel()
    points = trajectory.position(times)
    elbow_point, tip = oracle_ik(points, 7.0, 5.0, elbow)
    q1 = np.arctan2(elbow_point[:, 1], elbow_point[:, 0])
    a2 = np.arctan2(tip[:, 1] - elbow_point[:, 1], tip[:, 0] - elbow_point[:, 0])
    q = np.stack([q1, a2 - q1], axis=1)
    dq = (np.diff(q, axis=0) + math.pi) % (2 * math.pi) - math.pi
    return float(np.abs(dq).sum())


def test_joint_motion_is_the_total_variation_of_the_joint_path(arm):
    scenario = Scenario(
        waypoints=(Waypoint((10.0, 2.0)), Waypoint((3.0, 8.0)), Waypoint((-6.0, 4.0)), Waypoint((10.0, 2.0))),
        durations=(2.0, 3.0, 4.0),
    )
    trajectory, _ = given_trajectory(scenario)
    ours = [joint_motion(arm, trajectory, e) for e in (1, -1)]
    theirs = [_oracle(trajectory, e) for e in (1, -1)]  # elbow +1: q2 > 0, as the package's
    np.testing.assert_allclose(ours, theirs, rtol=1e-12)
    assert abs(theirs[1] - theirs[0]) > 0.1  # the elbows differ: a swapped sign would fail


def test_out_of_reach_counts_as_infinite_motion(arm):
    scenario = Scenario(waypoints=(Waypoint((10.0, 2.0)), Waypoint((13.0, 0.0))), durations=(2.0,))
    trajectory, _ = given_trajectory(scenario)
    assert motion_or_inf(arm, trajectory, 1) == math.inf
    with pytest.raises(UnreachableError):
        joint_motion(arm, trajectory, 1)
    near, _ = given_trajectory(Scenario(waypoints=(Waypoint((10.0, 2.0)), Waypoint((9.0, 3.0))), durations=(2.0,)))
    value = motion_or_inf(arm, near, 1)
    assert math.isfinite(value) and value == joint_motion(arm, near, 1) > 0.0
