"""What arm_plan prints and writes: the CSV at full precision, small numbers, honest labels."""

from __future__ import annotations

import dataclasses
import io
import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, load_scenario, plan
from arm_plan.io.plan_outputs import metres, plan_summary, plan_to_dict, profile_csv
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


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (0.157595433, "0.157595433"),
        (1.3e-13, "1.3e-13"),
        (-2.5e-9, "-2.5e-09"),
        (0.0, "0.000000000"),
        (12.5, "12.500000000"),
    ],
)
def test_small_lengths_print_in_scientific_notation(value, text):
    assert metres(value) == text
    assert math.isclose(float(metres(value)), value, rel_tol=0.05, abs_tol=1e-12)  # never rounds a bound to 0


def test_a_tiny_certified_bound_is_not_printed_as_zero(task3):
    tiny = dataclasses.replace(task3, certified_min_clearance=1.3e-13)
    summary = plan_summary(tiny)
    assert "clearance >= 1.3e-13 m" in summary and "0.000000000 m over" not in summary


def test_plan_dict_takes_extra_keys_and_full_precision(task3):
    data = plan_to_dict(task3, extra={"joints": None})
    assert "joints" in data and data["schema_version"] == 3
    x, _ = task3.trajectory.coefficient_matrices()
    assert data["coefficients"]["x"] == x.T.tolist()  # exactly the in-memory floats
    assert data["certified_min_clearance"] == task3.certified_min_clearance
