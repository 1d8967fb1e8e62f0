"""Sweep keys of arms of any number of joints: ``robot.lengths[i]``, ``robot.l1``/``l2`` as
``robot.lengths[0]``/``[1]``, ``robot.radius``; parsed, refused and turned into arm values.

Oracles: the values written by hand; the error lines' words.
"""

from __future__ import annotations

import pytest

from arm_plan.io.scenario_file import load_scenario
from arm_plan.sweeps.grid import Axis, Grid, SweepError, arm_values, base_values, check_grid, is_arm_key, parse_vary

from conftest import assert_one_line_error

TASK3 = load_scenario("report-task3")


def test_link_length_keys_parse_for_any_link():
    for i in range(8):
        axis = parse_vary(f"robot.lengths[{i}]=4:5:3")
        assert axis.key == f"robot.lengths[{i}]" and axis.values == (4.0, 4.5, 5.0)
        assert is_arm_key(axis.key)
    assert all(is_arm_key(k) for k in ("robot.l1", "robot.l2", "robot.radius"))
    assert not any(is_arm_key(k) for k in ("margin", "durations[0]", "obstacles[0].radius", "robot.lengths"))
    bad_keys = ("robot.lengths=1:2:2", "robot.lengths[-1]=1:2:2", "robot.lengths[a]=1:2:2", "robot.l3=1:2:2", "robot.length[0]=1:2:2")
    # an index with a leading zero names its column otherwise than the CSV would (the fuzzing found
    # robot.lengths[00] taken as link 1)
    leading_zeros = ("robot.lengths[00]=1:2:2", "robot.lengths[01]=1:2:2", "obstacles[00].radius=1:2:2", "durations[010]=1:2:2")
    for bad in (*bad_keys, *leading_zeros, "waypoints[01].position.x=1:2:2"):
        with pytest.raises(SweepError, match="unknown key"):
            parse_vary(bad)


@pytest.mark.parametrize(("first", "second"), [("robot.l1", "robot.lengths[0]"), ("robot.lengths[1]", "robot.l2")])
def test_one_length_under_two_names_is_refused(first, second):
    with pytest.raises(SweepError) as error:
        Grid((parse_vary(f"{first}=1:2:2"), parse_vary(f"{second}=1:2:2")))
    message = str(error.value)
    assert message.startswith(f"--vary {second}:") and first in message and "given twice" in message
    Grid((parse_vary("robot.l1=1:2:2"), parse_vary("robot.lengths[1]=1:2:2"), parse_vary("robot.lengths[2]=1:2:2")))  # three numbers


@pytest.mark.parametrize("joints", [2, 3, 4, 8])
def test_a_link_the_arm_does_not_have_is_refused_naming_the_joint_count(joints):
    last = Grid((parse_vary(f"robot.lengths[{joints - 1}]=1:2:2"), parse_vary("robot.radius=0:0.1:2")))
    check_grid(last, TASK3, has_arm=True, joints=joints)  # the last link is there
    for index in (joints, joints + 3):
        with pytest.raises(SweepError) as error:
            check_grid(Grid((parse_vary(f"robot.lengths[{index}]=1:2:2"),)), TASK3, has_arm=True, joints=joints)
        message = str(error.value)
        assert message.startswith(f"--vary robot.lengths[{index}]:")
        assert f"the arm has {joints} joints" in message and f"robot.lengths[{joints - 1}]" in message
    with pytest.raises(SweepError, match="point"):
        check_grid(Grid((parse_vary("robot.lengths[0]=1:2:2"),)), TASK3, has_arm=False)


def test_arm_values_put_each_key_on_its_link():
    base = (7.0, 6.0, 5.0, 0.05)  # three links, then the radius
    keys = ("margin", "robot.lengths[2]", "robot.l1", "robot.radius")
    assert arm_values(keys, (0.1, 4.5, 7.5, 0.2), base) == (7.5, 6.0, 4.5, 0.2)
    assert arm_values(("robot.l2",), (6.5,), base) == (7.0, 6.5, 5.0, 0.05)
    assert arm_values(("margin",), (0.1,), base) is None
    grid = Grid(tuple(parse_vary(f"{k}=1:2:2") for k in keys))
    assert base_values(grid, TASK3, base) == (TASK3.margin, 5.0, 7.0, 0.05)
    assert base_values(Grid((parse_vary("robot.l1=1:2:2"), parse_vary("robot.l2=1:2:2"))), TASK3, (9.0, 8.0, 0.0)) == (9.0, 8.0)


def test_the_command_refuses_a_link_the_arm_does_not_have(cli, tmp_path):
    out = tmp_path / "s.csv"
    for robot, joints in (("three_link", 3), ("four_link", 4), ("two_link", 2)):
        result = cli("sweep", "--robot", robot, "--vary", f"robot.lengths[{joints}]=1:2:2", "--out", str(out))
        assert_one_line_error(result, f"--vary robot.lengths[{joints}]", f"the arm has {joints} joints", f"robot.lengths[{joints - 1}]")
    result = cli("sweep", "--vary", "robot.l1=8:9:2", "--vary", "robot.lengths[0]=8:9:2", "--out", str(out))
    assert_one_line_error(result, "--vary robot.lengths[0]", "robot.l1", "given twice")
    assert list(tmp_path.iterdir()) == []


def test_a_key_is_ascii_digits_and_ends_at_its_end():
    """Review: the index regex's ``\\d`` took other scripts' digits, which ``int()`` reads
    (``durations[1\\u0660]`` varied durations[10] under another name: both keys passed, the same
    number varied twice), and ``$`` took a key ending in a newline (a CSV header cut in two)."""
    for key in ("durations[1\u0660]", "obstacles[1\uff10].radius", "waypoints[\u0663].position.x", "robot.lengths[1\u0660]", "margin\n"):
        with pytest.raises(SweepError, match="unknown key"):
            Axis(key, (1.0,))
        assert not is_arm_key(key)
    with pytest.raises(SweepError, match="unknown key"):
        parse_vary("obstacles[1\u0660].radius=1:2:2")
    # the ASCII spellings still parse (the oracle: the index written by hand)
    assert parse_vary("durations[10]=1:2:2").key == "durations[10]" and is_arm_key("robot.lengths[10]")
