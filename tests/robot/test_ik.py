"""Inverse kinematics of arms of 3..8 joints: round trips, orientation, and refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan.errors import RobotError, UnreachableError
from arm_plan.robot.arm import Arm
from chain_family import Chain, oracle_joint_positions


@pytest.mark.parametrize("dof", range(3, 9))
def test_ik_round_trip_holds_the_tip_the_free_directions_and_the_elbow(tmp_path, dof):
    rng = np.random.default_rng(100 + dof)
    chain = Chain(
        lengths=tuple(float(v) for v in rng.uniform(0.5, 3.0, dof)),
        base=(1.0, -2.0, 0.2),
        yaw=0.7,
        signs=tuple(int(s) for s in rng.choice([-1, 1], dof)),
    )
    arm = Arm(chain.write(tmp_path))
    q = rng.uniform(-math.pi, math.pi, (60, dof))
    sign = arm.elbow_sign_of(q)
    keep = np.abs(np.sin(arm.link_angles(q)[:, 1] - arm.link_angles(q)[:, 0])) > 1e-3  # away from the singularity
    q, sign = q[keep], sign[keep]
    assert q.shape[0] >= 50
    tips = oracle_joint_positions(chain, q)[:, -1]
    free = arm.free_directions(q)
    for elbow in (1, -1):
        rows = sign == elbow
        solved = arm.inverse_kinematics(tips[rows], elbow, free=free[rows])
        np.testing.assert_allclose(np.angle(np.exp(1j * (solved - q[rows]))), 0.0, rtol=0, atol=1e-9)
        np.testing.assert_allclose(oracle_joint_positions(chain, solved)[:, -1], tips[rows], rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.angle(np.exp(1j * (arm.free_directions(solved) - free[rows]))), 0.0, rtol=0, atol=1e-12)


def test_free_directions_are_required_for_three_joints_and_refused_for_two(tmp_path):
    three = Arm(Chain(lengths=(7.0, 6.0, 5.0)).write(tmp_path))
    with pytest.raises(RobotError, match=r"needs the free directions of link 3 "):
        three.inverse_kinematics([[10.0, 3.0]], 1)
    with pytest.raises(RobotError, match="need 1 x 1 values"):
        three.inverse_kinematics([[10.0, 3.0]], 1, free=[[0.1, 0.2]])
    two = Arm("two_link")
    with pytest.raises(RobotError, match="for arms of 3 or more joints"):
        two.inverse_kinematics([[10.0, 3.0]], 1, free=[[0.1]])


def test_an_unreachable_wrist_names_the_point_and_the_reach_of_links_1_and_2(tmp_path):
    arm = Arm(Chain(lengths=(7.0, 6.0, 5.0)).write(tmp_path))
    # the tip 17 m out, the last link pointing back to the base: the wrist is 22 m out, links 1-2 reach 13 m
    with pytest.raises(UnreachableError, match=r"tip point \(17, 0\) m at t = 0.5 s is out of reach: its wrist .* 22 m .* 1 to 13 m"):
        arm.inverse_kinematics([[17.0, 0.0]], 1, times=[0.5], free=[[math.pi]])
    assert arm.reach == 18.0 and arm.min_reach == 0.0
