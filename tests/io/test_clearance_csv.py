"""The clearance CSV: full precision (numpy's loadtxt reads back the very floats), empty cells never
written, extra columns checked."""

from __future__ import annotations

import io

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, load_scenario, plan
from arm_plan.io.clearance_csv import profile_csv
from arm_plan.planner import given_trajectory


@pytest.fixture(scope="module")
def task3():
    return plan(load_scenario("report-task3"), Arm("two_link"))


def test_csv_is_lossless_and_loadtxt_reads_it(task3):
    text = profile_csv(task3.profile)
    header = text.splitlines()[0].split(",")
    assert header[:5] == ["t", "x", "y", "q1", "q2"] and header[-1] == "min_clearance"
    table = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    profile = task3.profile
    np.testing.assert_array_equal(table[:, 0], profile.times)  # bit for bit: repr round-trips
    np.testing.assert_array_equal(table[:, 1:3], profile.points)
    np.testing.assert_array_equal(table[:, 3:5], profile.q)
    np.testing.assert_array_equal(table[:, 5:-1], profile.clearances.reshape(profile.times.size, -1))
    np.testing.assert_array_equal(table[:, -1], profile.clearances.min(axis=(1, 2)))


def test_csv_for_a_point_without_obstacles_and_with_extra_columns():
    scenario = load_scenario("report-task1")  # no obstacle, point end-effector
    trajectory, _ = given_trajectory(scenario)
    profile = ClearanceEngine(scenario.obstacles, None).profile(trajectory, 0.5)
    speed = np.hypot(*trajectory.velocity(profile.times).T)
    text = profile_csv(profile, extra={"speed": speed})
    assert text.splitlines()[0] == "t,x,y,q1,q2,min_clearance,speed"
    table = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)  # the empty cells used to break this
    assert np.all(np.isnan(table[:, 3:5])) and np.all(np.isposinf(table[:, 5]))
    np.testing.assert_array_equal(table[:, 6], speed)
    with pytest.raises(ValueError, match="speed"):
        profile_csv(profile, extra={"speed": speed[:-1]})
