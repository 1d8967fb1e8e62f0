"""The executed joint trajectory of an arm: exact derivatives, knots kept, the tip followed."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BPoly

from arm_plan.errors import TrajectoryError
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from chain_family import Chain, oracle_joint_positions


def test_free_directions_pass_their_knots_with_their_derivatives_as_scipys_bpoly_does():
    rng = np.random.default_rng(3)
    times = np.array([0.0, 0.7, 1.5, 2.0])
    values = rng.uniform(-1, 1, (4, 2))
    derivatives = rng.uniform(-1, 1, (2, 4, 2))  # velocity, acceleration: quintic
    free = FreeDirections.through(times, values, derivatives)
    assert free.order == 5 and free.count == 2
    t = np.linspace(0, 2, 301)
    for k in range(2):
        oracle = BPoly.from_derivatives(times, [[values[i, k], derivatives[0, i, k], derivatives[1, i, k]] for i in range(4)])
        for d in range(3):
            np.testing.assert_allclose(free.at(t, d)[:, k], oracle(t, d), rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(free.at(times[:-1]), values[:-1])


@pytest.mark.parametrize("dof", [3, 4])
def test_arm_motion_follows_the_tip_and_its_rates_are_the_derivatives_of_its_angles(tmp_path, dof):
    chain = Chain(lengths=(4.0, 3.5, *[1.0] * (dof - 2)), base=(0.5, -0.5, 0.0), yaw=0.3, signs=(1, -1, *[1] * (dof - 2)))
    arm = Arm(chain.write(tmp_path))
    tip = Trajectory.through(
        [[4.0, 2.0], [3.0, 3.5], [1.5, 4.0]], [1.0, 1.2], np.array([[[0, 0], [-0.8, 0.9], [0, 0]], [[0, 0], [0.1, 0.2], [0, 0]]])
    )
    knots = np.array([0.0, 0.6, 1.4, 2.2])
    values = np.stack([np.linspace(0.3, 1.2, 4) + 0.2 * k for k in range(dof - 2)], axis=-1)
    free = FreeDirections.through(knots, values, np.zeros((2, 4, dof - 2)))
    motion = ArmMotion(arm, tip, 1, free)
    t = np.linspace(0.0, 2.2, 45)
    state = motion.state(t)
    np.testing.assert_allclose(oracle_joint_positions(chain, state.q)[:, -1], tip.position(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.link_angles(state.q)[:, 2:], free.at(t), rtol=0, atol=1e-12)
    h = 1e-5
    inner = t[1:-1]
    q_plus, q_minus = motion.configurations(inner + h), motion.configurations(inner - h)
    np.testing.assert_allclose(state.dq[1:-1], (q_plus - q_minus) / (2 * h), rtol=0, atol=1e-7)
    np.testing.assert_allclose(state.ddq[1:-1], (q_plus - 2 * motion.configurations(inner) + q_minus) / h**2, rtol=0, atol=1e-3)
    np.testing.assert_allclose(state.dq[[0, -1]], 0.0, atol=1e-12)  # both at rest at the ends
    with pytest.raises(TrajectoryError, match=r"needs \d free directions, got 0"):
        ArmMotion(arm, tip, 1, None)
