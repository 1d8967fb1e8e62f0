"""arm_plan.clearance.profile: a clearance profile's worst pairs, on hand-made arrays."""

from __future__ import annotations

import numpy as np
import pytest

from arm_plan.clearance.profile import ClearanceProfile, Worst, assert_clear


def _profile(obstacles: int = 2) -> ClearanceProfile:
    times = np.array([0.0, 0.5, 1.0])
    points = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    clearances = np.arange(3 * 3 * obstacles, dtype=float).reshape(3, 3, obstacles) + 1.0
    if obstacles:
        clearances[1, 1, obstacles - 1] = -0.25  # link2 vs the last obstacle at 0.5 s
        clearances[2, 2, 0] = 0.5  # the tip's own worst, at 1 s
    return ClearanceProfile(times, points, None, ("link1", "link2", "tip"), clearances)


def test_the_worst_pair_and_each_bodys_worst():
    profile = _profile()
    assert profile.worst == Worst(0.5, "link2", 1, -0.25, (2.0, 3.0))
    assert profile.min_clearance == -0.25
    np.testing.assert_array_equal(profile.by_time, [1.0, -0.25, 0.5])
    per_body = profile.worst_per_body()
    assert per_body["link1"] == Worst(0.0, "link1", 0, 1.0, (0.0, 1.0))
    assert per_body["link2"] == profile.worst
    assert per_body["tip"] == Worst(1.0, "tip", 0, 0.5, (4.0, 5.0))
    assert not profile.is_clear() and not profile.is_clear(-0.25) and profile.is_clear(-0.3)


def test_assert_clear_names_the_worst_pair_and_passes_above_the_margin():
    profile = _profile()
    with pytest.raises(AssertionError, match=r"body 'link2' vs obstacle 1 at t = 0\.5 s \(tip at \(2, 3\) m\)"):
        assert_clear(profile)
    assert_clear(profile, margin=-0.3)


def test_without_obstacles_everything_is_clear():
    profile = _profile(obstacles=0)
    assert profile.worst is None and profile.min_clearance == np.inf
    assert profile.worst_per_body() == {"link1": None, "link2": None, "tip": None}
    assert profile.is_clear(1e9)
    assert_clear(profile, margin=1e9)
