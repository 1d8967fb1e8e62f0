"""Planar kinematics of arms of 2..8 joints against Pinocchio and a hand-written oracle."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from arm_plan.robot.arm import Arm
from chain_family import Chain, oracle_joint_positions


def _random_chain(rng: np.random.Generator, dof: int) -> Chain:
    return Chain(
        lengths=tuple(float(v) for v in rng.uniform(0.3, 4.0, dof)),
        radius=float(rng.uniform(0.01, 0.2)),
        base=(float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), float(rng.uniform(-1, 1))),
        yaw=float(rng.uniform(-math.pi, math.pi)),
        signs=tuple(int(s) for s in rng.choice([-1, 1], dof)),
    )


@pytest.mark.parametrize("dof", range(2, 9))
def test_joint_positions_and_jacobians_match_pinocchio_and_the_oracle(tmp_path, dof):
    rng = np.random.default_rng(dof)
    chain = _random_chain(rng, dof)
    arm = Arm(chain.write(tmp_path))
    assert arm.dof == dof and arm.joint_names == tuple(f"joint{k + 1}" for k in range(dof))
    np.testing.assert_allclose(arm.link_lengths, chain.lengths, rtol=0, atol=1e-12)
    q = rng.uniform(-math.pi, math.pi, (25, dof))
    points = arm.joint_positions(q)
    np.testing.assert_allclose(points, oracle_joint_positions(chain, q), rtol=0, atol=1e-12)
    jacobians = arm.jacobians(q)
    compared = 0
    for i in range(q.shape[0]):
        pin.framesForwardKinematics(arm.model, arm.data, q[i])
        for k in range(dof):
            np.testing.assert_allclose(points[i, k], arm.data.oMi[k + 1].translation[:2], rtol=0, atol=1e-12)
        np.testing.assert_allclose(points[i, -1], arm.data.oMf[arm.tip_frame_id].translation[:2], rtol=0, atol=1e-12)
        np.testing.assert_allclose(jacobians[i], arm.jacobian(q[i]), rtol=0, atol=1e-12)
        compared += 1
    assert compared == 25
    elbow, tip = arm.positions(q)
    np.testing.assert_array_equal(elbow, points[:, 1])
    np.testing.assert_array_equal(tip, points[:, -1])


@pytest.mark.parametrize("dof", [3, 4, 6])
def test_joint_motion_matches_finite_differences_of_the_ik(tmp_path, dof):
    rng = np.random.default_rng(10 + dof)
    chain = Chain(
        lengths=(4.0, 3.5, *[float(v) for v in rng.uniform(0.5, 1.5, dof - 2)]), signs=tuple(int(s) for s in rng.choice([-1, 1], dof))
    )
    arm = Arm(chain.write(tmp_path))

    def tip(t):
        return np.stack([3.0 + 1.5 * np.sin(t), 2.0 + np.cos(1.3 * t)], axis=-1)

    def free(t):
        return np.stack([0.4 + 0.3 * k + 0.5 * np.sin((k + 1) * t) for k in range(dof - 2)], axis=-1)

    t = np.linspace(0.0, 2.0, 21)
    h = 1e-4

    def q(times):
        return arm.inverse_kinematics(tip(times), 1, times, True, free(times))

    velocity = (tip(t + h) - tip(t - h)) / (2 * h)
    acceleration = (tip(t + h) - 2 * tip(t) + tip(t - h)) / h**2
    rate = (free(t + h) - free(t - h)) / (2 * h)
    free_acceleration = (free(t + h) - 2 * free(t) + free(t - h)) / h**2
    dq, ddq = arm.joint_motion(q(t), velocity, acceleration, rate, free_acceleration)
    np.testing.assert_allclose(dq, (q(t + h) - q(t - h)) / (2 * h), rtol=0, atol=1e-6)
    np.testing.assert_allclose(ddq, (q(t + h) - 2 * q(t) + q(t - h)) / h**2, rtol=0, atol=2e-5)
    # and the tip's velocity through the Jacobian
    np.testing.assert_allclose(np.einsum("nij,nj->ni", arm.jacobians(q(t)), dq), velocity, rtol=0, atol=1e-6)


def test_wrap_is_the_direction_the_short_way_round():
    """Against atan2(sin, cos) (the C library's exact reduction), away from the +-pi cut."""
    from arm_plan.robot.planar import wrap

    rng = np.random.default_rng(11)
    angles = rng.uniform(-40.0, 40.0, 10_000)
    got = wrap(angles)
    assert np.all((got >= -np.pi) & (got < np.pi))
    np.testing.assert_allclose(got, np.arctan2(np.sin(angles), np.cos(angles)), rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.cos(got), np.cos(angles), rtol=0, atol=1e-13)
    assert wrap(np.array([np.pi]))[0] == -np.pi  # the cut: [-pi, pi)
