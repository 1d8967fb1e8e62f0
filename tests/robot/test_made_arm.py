"""An arm's make-urdf parameters read back (:func:`made_arm`) and written again with other lengths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, RobotError
from arm_plan.robot.made_arm import MadeArm, made_arm
from arm_plan.robot.urdf_writer import make_two_link_urdf, serial_urdf_xml, two_link_urdf_xml


def test_made_arm_reads_a_two_link_arm_and_writes_it_again(tmp_path):
    path = make_two_link_urdf(tmp_path / "arm.urdf", 7.0, 5.0, 0.1, mass=2.5, inertia="cylinder", velocity_limit=0.7, effort_limit=40.0)
    made = made_arm(Arm(path))
    assert made == MadeArm(
        lengths=(7.0, 5.0),
        radius=0.1,
        masses=(2.5, 2.5),
        inertia="cylinder",
        joint_limits=(2 * math.pi, math.pi),
        velocity_limit=0.7,
        effort_limit=40.0,
    )
    assert (made.l1, made.l2) == (7.0, 5.0)
    expected = two_link_urdf_xml(7.0, 5.0, 0.1, mass=2.5, inertia="cylinder", velocity_limit=0.7, effort_limit=40.0)
    assert made.xml() == expected  # the file written again, byte for byte (named two_link)
    assert made.xml("arm") == path.read_bytes()


def test_other_lengths_keep_every_other_value():
    made = MadeArm((7.0, 6.0, 5.0), 0.05, (1.0, 2.0, 3.0), "rod", (2 * math.pi, math.pi, 1.0), 3.0, 50.0)
    again = made.with_lengths((4.0, 3.0, 2.0), 0.2)
    assert again == MadeArm((4.0, 3.0, 2.0), 0.2, (1.0, 2.0, 3.0), "rod", (2 * math.pi, math.pi, 1.0), 3.0, 50.0)
    assert made.with_values(1.0, 2.0, 0.3).lengths == (1.0, 2.0, 5.0)  # the first two links, the others kept
    assert made.with_lengths([4, 3, 2], 0.2) == again and hash(again) == hash(made.with_lengths((4.0, 3.0, 2.0), 0.2))
    assert again.xml() == serial_urdf_xml(
        (4.0, 3.0, 2.0), 0.2, joint_limits=(2 * math.pi, math.pi, 1.0), masses=(1.0, 2.0, 3.0), velocity_limit=3.0, effort_limit=50.0
    )
    assert b'<robot name="three_link">' in again.xml()
    with pytest.raises(RobotError, match="3 links, got 2 lengths"):
        made.with_lengths((1.0, 2.0), 0.1)


def test_made_arm_refuses_an_arm_make_urdf_cannot_write(tmp_path):
    path = make_two_link_urdf(tmp_path / "arm.urdf", 7.0, 5.0, 0.1)
    moved = tmp_path / "moved.urdf"
    text = path.read_text()
    assert text.count('<origin xyz="7.0 0.0 0.0" rpy="0.0 0.0 0.0"/>') == 1
    moved.write_text(text.replace('<origin xyz="7.0 0.0 0.0" rpy="0.0 0.0 0.0"/>', '<origin xyz="7.0 0.0 0.0" rpy="0.0 0.0 0.3"/>'))
    arm = Arm(moved)
    assert not np.isclose(arm.link_offsets[1], 0.0)
    reason = made_arm(arm)
    assert isinstance(reason, str) and "joint2" in reason and "placed otherwise" in reason
