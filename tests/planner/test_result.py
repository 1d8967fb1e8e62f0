"""The plan's profile: its joint angles with the whole turns of the plan's own joint motion."""

from __future__ import annotations

import numpy as np

from arm_plan import Obstacle
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.planner.result import with_motion_turns
from turns_oracle import DENSE, circling, oracle_q


def test_a_sparse_profile_gets_the_motions_whole_turns_and_a_dense_one_is_kept_as_it_is(tmp_path):
    chain, arm, motion = circling(tmp_path, 3, turns=2, limit=5 * np.pi)  # joint 1 turns twice round
    engine = ClearanceEngine((Obstacle((20.0, 20.0), 1.0),), arm)
    sparse = motion.tip.sample_times(1.16)  # from 0 s: joint 1 turns 3.6 rad between samples
    t = np.union1d(np.linspace(0.0, motion.duration, DENSE), sparse)
    oracle = oracle_q(chain, motion.tip.position(t), motion.free_at(t), 1)[np.searchsorted(t, sparse)]
    profile = engine.profile_at(sparse, motion.tip.position(sparse), 1, motion.free_at(sparse))
    assert profile.q is not None and np.abs(profile.q - oracle).max() > 1.0  # the samples' own IK: other turns
    turned = with_motion_turns(profile, motion)
    assert turned.q is not None and not turned.q.flags.writeable
    np.testing.assert_allclose(turned.q, oracle, rtol=0, atol=1e-12)
    assert turned.times is profile.times and turned.points is profile.points and turned.clearances is profile.clearances
    grid = motion.tip.sample_times(1e-3)
    dense = engine.profile_at(grid, motion.tip.position(grid), 1, motion.free_at(grid))
    assert with_motion_turns(dense, motion) is dense  # dense from 0 s: the same angles, bit for bit
