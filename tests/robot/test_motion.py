"""The executed joint trajectory of an arm: exact derivatives, knots kept, the tip followed."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BPoly

import arm_plan.robot.motion as motion_module
from arm_plan.errors import TrajectoryError, UnreachableError
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath, TimeLaw
from chain_family import Chain, oracle_joint_positions
from turns_oracle import DENSE, circling, oracle_q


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


# -- whole turns: q(t) does not depend on which times are asked ----------------------------------


def _dense(chain: Chain, motion: ArmMotion) -> tuple[np.ndarray, np.ndarray]:
    """The oracle's times (``DENSE`` from 0 to the end) and its joint path there."""
    t = np.linspace(0.0, motion.duration, DENSE)
    free = motion.free_at(t)
    return t, oracle_q(chain, motion.tip.position(t), free, motion.elbow)


def _naive(motion: ArmMotion, t: np.ndarray) -> np.ndarray:
    """The IK of a time series on its own (what ArmMotion returned before its anchors)."""
    return motion.arm.inverse_kinematics(motion.tip.position(t), motion.elbow, t, True, motion.free_at(t))


def _check_turns(motion: ArmMotion, t: np.ndarray, oracle: np.ndarray, singles: np.ndarray, sparse: np.ndarray) -> int:
    """Asked at each of ``singles`` alone (indices into the oracle's ``t``), at ``sparse`` together
    and at every ``t``, ``motion`` gives the oracle's angles to 1e-12 rad, and bit for bit what the
    IK of the dense series on its own gives; returns at how many single times the IK of that time
    alone was a whole turn off."""
    wrong = 0
    for i in singles:
        np.testing.assert_allclose(motion.configurations(t[i])[0], oracle[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(motion.state([t[i]]).q[0], oracle[i], rtol=0, atol=1e-12)
        wrong += bool(np.abs(_naive(motion, t[i : i + 1])[0] - oracle[i]).max() > 1.0)
    np.testing.assert_allclose(motion.configurations(t[sparse]), oracle[sparse], rtol=0, atol=1e-12)
    np.testing.assert_allclose(motion.state(t[sparse]).q, oracle[sparse], rtol=0, atol=1e-12)
    dense = motion.configurations(t)
    np.testing.assert_allclose(dense, oracle, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(dense, _naive(motion, t))  # a dense series: bit for bit what it gave on its own
    return wrong


@pytest.mark.parametrize("dof", [2, 3, 4])
def test_a_joint_turning_twice_round_has_the_dense_paths_turns_at_single_sparse_unsorted_and_dense_times(tmp_path, dof):
    chain, _, motion = circling(tmp_path, dof, turns=2, limit=5 * np.pi)
    t, oracle = _dense(chain, motion)
    assert oracle[:, 0].max() - oracle[:, 0].min() > 4 * np.pi - 0.5  # joint 1 really turns twice round
    singles = np.linspace(0, DENSE - 1, 13).astype(int)  # every 1/3 s, the ends included
    sparse = np.random.default_rng(dof).permutation(np.arange(777, DENSE, 29_000))  # unsorted, 1.16 s apart: 3.6 rad of joint 1
    assert np.abs(_naive(motion, t[sparse]) - oracle[sparse]).max() > 1.0  # unwrapping these alone goes wrong
    assert _check_turns(motion, t, oracle, singles, sparse) >= 8  # asked alone, most of these times had other turns before
    grid = motion.tip.sample_times(1e-3)  # the anchors' own grid (the planner's samples)
    np.testing.assert_array_equal(motion.state(grid).q, _naive(motion, grid))
    np.testing.assert_array_equal(motion.configurations(grid[::-1]), _naive(motion, grid)[::-1])


def test_a_retimed_motion_has_the_dense_paths_turns_in_executed_time(tmp_path):
    chain, arm, planned = circling(tmp_path, 3, turns=2, limit=5 * np.pi)
    s = np.linspace(0.0, planned.duration, 81)
    law = TimeLaw.from_grid(s, 0.3 + 1.2 * np.sin(np.pi * s / planned.duration) ** 2)  # slow at the ends
    motion = ArmMotion(arm, TimedPath.of(planned.tip, law), 1, planned.free)  # the free directions stay in path time
    assert abs(motion.duration - planned.duration) > 0.5
    t = np.linspace(0.0, motion.duration, DENSE)
    path_time = motion.tip.path_parameter(t)
    oracle = oracle_q(chain, planned.tip.position(path_time), planned.free.at(path_time), 1)
    singles = np.linspace(0, DENSE - 1, 13).astype(int)
    sparse = np.random.default_rng(5).permutation(np.arange(1234, DENSE, 24_000))
    assert np.abs(_naive(motion, t[sparse]) - oracle[sparse]).max() > 1.0
    assert _check_turns(motion, t, oracle, singles, sparse) >= 7


def test_where_a_joint_turns_more_than_pi_within_one_millisecond_the_anchors_are_halved(tmp_path, monkeypatch):
    # the tip stands still; link 3 swings 4.1 rad within 1.2 ms (a cubic from 0.5 s): more than pi
    # between two anchors of the even 1 ms grid, where unwrapping alone takes the wrong turn
    chain = Chain(lengths=(4.0, 3.0, 1.0), base=(0.5, -0.5, 0.0), yaw=0.3)
    arm = Arm(chain.write(tmp_path))
    tip = Trajectory.through([[5.5, -0.5], [5.5, -0.5]], [1.0])
    free = FreeDirections.through([0.0, 0.5, 0.5012, 1.0], [[0.2], [0.2], [4.3], [4.3]])
    motion = ArmMotion(arm, tip, 1, free)
    grid = tip.sample_times(1e-3)
    t = np.union1d(np.linspace(0.0, 1.0, DENSE), grid)  # the oracle's samples, the grid's among them
    oracle = oracle_q(chain, tip.position(t), free.at(t), 1)
    on_grid = np.searchsorted(t, grid)
    after = grid > 0.5012
    naive = _naive(motion, grid)
    np.testing.assert_allclose(np.abs(naive[after] - oracle[on_grid][after]).max(axis=0), [0, 0, 2 * np.pi], rtol=0, atol=1e-9)
    np.testing.assert_allclose(motion.configurations(grid), oracle[on_grid], rtol=0, atol=1e-12)
    singles = np.searchsorted(t, [0.25, 0.5006, 0.501, 0.7, 1.0])
    sparse = np.searchsorted(t, [0.9, 0.1, 0.5003, 0.6])
    assert _check_turns(motion, t, oracle, singles, sparse) == 2  # after the swing
    monkeypatch.setattr(motion_module, "ANCHOR_STEP", 2 * np.pi)  # no halving: the anchors take the wrong turn
    unhalved = ArmMotion(arm, tip, 1, free)
    np.testing.assert_allclose(unhalved.configurations([0.7, 1.0])[:, 2] - oracle[singles[-2:], 2], -2 * np.pi, rtol=0, atol=1e-9)
    monkeypatch.setattr(motion_module, "ANCHOR_STEP", np.pi / 4)
    monkeypatch.setattr(motion_module, "ANCHOR_HALVINGS", 1)  # 0.5 ms is still too coarse for the swing: refused
    with pytest.raises(UnreachableError, match=r"joint 'joint3' turns \S+ rad between t = 0\.5 and 0\.5005 s: the arm cannot follow"):
        ArmMotion(arm, tip, 1, free).configurations([0.1])
    assert ArmMotion(arm, tip, 1, free).configurations([]).shape == (0, 3)


def test_asked_alone_a_joint_past_its_limit_is_refused_where_the_ik_of_that_time_alone_shifted_it_inside(tmp_path):
    # joint 1 turns once round (from about -1.1 to 5.2 rad), its limits are +-3.5 rad: the motion leaves them
    chain, _, motion = circling(tmp_path, 3, turns=1, limit=3.5)
    t, oracle = _dense(chain, motion)
    past = int(np.argmax(oracle[:, 0] > 4.0))  # the first sample where joint 1 is past 4 rad
    assert past > 0 and abs(oracle[past, 0] - 4.0) < 1e-3
    alone = _naive(motion, t[past : past + 1])  # the IK of that time alone: a turn less, inside the limits
    np.testing.assert_allclose(alone[0], oracle[past] - [2 * np.pi, 0, 0], rtol=0, atol=1e-12)
    message = r"at t = \S+ s needs joint 'joint1' at 4(\.\d+)? rad with elbow \+1, outside its limits \[-3\.5, 3\.5\] rad"
    for ask in (motion.configurations, motion.state):
        with pytest.raises(UnreachableError, match=message):
            ask(t[past : past + 1])
    within = int(np.argmax(oracle[:, 0] > 3.3))  # joint 1 past pi but inside its limits: given as it is
    assert abs(_naive(motion, t[within : within + 1])[0, 0] - oracle[within, 0]) > 6.0
    np.testing.assert_allclose(motion.configurations(t[within])[0], oracle[within], rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_time_that_is_not_a_number_is_refused_as_such(tmp_path, bad):
    """Review: a NaN time was refused as a joint 'outside its limits' at nan rad."""
    _, _, motion = circling(tmp_path, 3, turns=1, limit=5 * np.pi)
    for ask in (motion.configurations, motion.state, motion.free_at):
        with pytest.raises(TrajectoryError, match="finite numbers of seconds"):
            ask([0.5, bad])
    assert motion.configurations([0.5]).shape == (1, 3)  # a finite time still answers


def test_a_time_outside_the_motion_is_refused_and_rounding_at_its_ends_is_not(tmp_path):
    """The motion exists on [0, duration]: a time further out than TIME_TOLERANCE is refused as
    such (it used to extrapolate the polynomials and usually end as 'out of reach'); the ends
    themselves, and a rounding error past them, still answer."""
    from arm_plan.robot.motion import TIME_TOLERANCE

    _, _, motion = circling(tmp_path, 3, turns=1, limit=5 * np.pi)
    T = motion.duration
    slack = TIME_TOLERANCE * max(1.0, T)
    for bad in (-1e-3, -2 * slack, T + 2 * slack, T + 1.0):
        for ask in (motion.configurations, motion.state, motion.free_at):
            with pytest.raises(TrajectoryError, match=r"must lie in \[0, .*\] s, got"):
                ask([0.5, bad])
    inside = motion.configurations([0.0, T])
    edges = motion.configurations([-slack / 2, T + slack / 2])
    np.testing.assert_allclose(edges, inside, rtol=0, atol=1e-6)
