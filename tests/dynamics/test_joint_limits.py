"""The joint limits in force (the URDF's, completed or overridden by the scenario) and the joint
profile's verdict against them, against values written here."""

from __future__ import annotations

import numpy as np
import pytest

from arm_plan.dynamics import joint_profile, resolve_limits
from arm_plan.io.scenario_file import load_scenario
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits
from inertial_urdf import ArmSpec, write_urdf

HORIZONTAL = (0.0, 0.0, -9.81)


@pytest.fixture(scope="module")
def urdfs(tmp_path_factory):
    return {"plain": write_urdf(tmp_path_factory.mktemp("inertial") / "plain.urdf")}


def test_limits_from_urdf_completed_by_the_scenario(urdfs, tmp_path):
    arm = Arm(urdfs["plain"])
    urdf = resolve_limits(arm)
    assert np.array_equal(urdf.velocity, [2.0, 3.0]) and np.array_equal(urdf.effort, [500.0, 200.0])
    assert np.all(np.isnan(urdf.acceleration))
    mixed = resolve_limits(arm, Limits(acceleration=(5.0, 6.0), effort=(100.0, 80.0)))
    assert np.array_equal(mixed.velocity, [2.0, 3.0])
    assert np.array_equal(mixed.acceleration, [5.0, 6.0]) and np.array_equal(mixed.effort, [100.0, 80.0])
    none = resolve_limits(Arm(write_urdf(tmp_path / "none.urdf", ArmSpec(velocity=None, effort=None))))
    assert not none.any


def test_a_peak_that_is_not_a_number_is_not_within_its_limit(urdfs):
    """A NaN peak (a torque that overflowed) under a limit is not 'within limits'."""
    import dataclasses

    from arm_plan.planner import plan

    arm = Arm(urdfs["plain"])
    result = plan(load_scenario("report-task3"), arm)
    limits = resolve_limits(arm, Limits(effort=(1e9, 1e9)))
    profile = joint_profile(arm, result.trajectory, result.elbow, HORIZONTAL, limits)
    assert profile.within_limits
    peaks = profile.peaks.copy()
    peaks[2, 0] = np.nan  # joint1's torque
    assert not dataclasses.replace(profile, peaks=peaks).within_limits
