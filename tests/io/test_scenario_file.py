"""Scenario files: the TOML contract, bundled scenarios and one-line errors naming the field."""

from __future__ import annotations

import dataclasses
import math
import textwrap

import pytest

from arm_plan import Scenario, ScenarioError, Waypoint, load_scenario
from arm_plan.io.scenario_file import bundled_scenarios
from arm_plan.trajectory.polynomial import MAX_ORDER

from conftest import assert_one_line_error

GOOD = """
order = 3
durations = [3.0, 5.0]

[[waypoints]]
position = [2.0, 5.0]

[[waypoints]]
position = [5.0, 8.0]

[[waypoints]]
position = [14.0, 7.0]

[[obstacles]]
center = [10.0, 7.0]
radius = 1.5
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def test_bundled_scenarios_are_there_and_valid():
    scenarios = bundled_scenarios()
    for name in ("report-task1", "report-task2", "report-task3", "report-case2", "report-case3"):
        assert name in scenarios
        assert scenarios[name].description
    assert any(s.order == 5 for s in scenarios.values())
    assert any(len(s.obstacles) >= 2 for s in scenarios.values())
    # Tasks 2 and 3 leave B's velocity free (adjustable).
    assert load_scenario("report-task2").waypoints[1].velocity is None
    assert load_scenario("report-task3").waypoints[1].velocity is None
    assert load_scenario("report-task1").waypoints[1].velocity == (0.25, 0.25)


def test_default_is_task3_and_dataclasses_are_frozen():
    scenario = load_scenario()
    assert scenario.name == "Report Task 3" and scenario.robot == "two_link"
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.order = 5  # type: ignore[misc]


def test_defaults(tmp_path):
    scenario = load_scenario(write(tmp_path, GOOD))
    assert scenario.mode == "straight" and scenario.margin == 0.0 and scenario.robot is None
    assert scenario.obstacles[0].radius == 1.5


def test_relative_robot_path_resolves_against_the_file(tmp_path):
    (tmp_path / "arm.urdf").write_text("<robot/>")
    scenario = load_scenario(write(tmp_path, 'robot = "arm.urdf"\n' + GOOD))
    assert scenario.robot == str(tmp_path / "arm.urdf")


BAD = [
    ("order = 4\n" + GOOD.replace("order = 3\n", ""), "order must be an odd integer"),
    ("order = 11\n" + GOOD.replace("order = 3\n", ""), "order = 11 is above the limit 9"),
    ("order = 101\n" + GOOD.replace("order = 3\n", ""), "order = 101 is above the limit 9"),
    (GOOD.replace("durations = [3.0, 5.0]", "durations = [3.0, 0.0]"), "durations[1]"),
    (GOOD.replace("durations = [3.0, 5.0]", "durations = [3.0, -1.0]"), "durations[1]"),
    (GOOD.replace("durations = [3.0, 5.0]", "durations = [3.0, nan]"), "durations[1]"),
    (GOOD.replace("durations = [3.0, 5.0]", "durations = [inf, 5.0]"), "durations[0]"),
    (GOOD.replace("durations = [3.0, 5.0]", "durations = [3.0]"), "durations: 3 waypoints make 2 segments"),
    (GOOD.replace("position = [5.0, 8.0]", "position = [nan, 8.0]"), "waypoints[1].position[0]"),
    (GOOD.replace("radius = 1.5", "radius = 0.0"), "obstacles[0].radius"),
    (GOOD.replace("radius = 1.5", "radius = -1.0"), "obstacles[0].radius"),
    (GOOD.replace("order = 3", "ordr = 3"), "did you mean 'order'"),
    (GOOD.replace("radius = 1.5", "radius = 1.5\nradious = 2"), "did you mean 'radius'"),
    (GOOD.replace("position = [5.0, 8.0]", "position = [5.0, 8.0]\nvelocty = [0, 0]"), "did you mean 'velocity'"),
    (GOOD.replace("position = [5.0, 8.0]", "position = [5.0, 8.0]\nacceleration = [0, 0]"), "acceleration is only used when order >= 5"),
    ('mode = "curvy"\n' + GOOD, "mode must be one of"),
    ("durations = [1.0]\n[[waypoints]]\nposition = [0.0, 0.0]\n", "need at least 2"),
    (GOOD.replace("durations = [3.0, 5.0]", ""), "missing required key 'durations'"),
]


@pytest.mark.parametrize("text, fragment", BAD)
def test_bad_scenarios_raise_scenario_error(tmp_path, text, fragment):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    assert fragment in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("text, fragment", BAD)
def test_bad_scenarios_exit_2_with_one_line(tmp_path, cli, text, fragment):
    assert_one_line_error(cli("traj", write(tmp_path, text)), fragment)


def test_toml_syntax_error_names_the_line(tmp_path, cli):
    path = write(tmp_path, GOOD.replace("radius = 1.5", "radius = = 1.5"))
    with pytest.raises(ScenarioError, match=r"line 16"):
        load_scenario(path)
    assert_one_line_error(cli("plan", path), "TOML syntax error", "line 16")


def test_missing_scenario_lists_the_bundled_ones(tmp_path, cli):
    with pytest.raises(ScenarioError, match="report-task3"):
        load_scenario(str(tmp_path / "nope.toml"))
    assert_one_line_error(cli("plan", str(tmp_path / "nope.toml")), "not found", "report-task2")


def test_scenarios_command_lists_every_bundled_scenario(cli):
    result = cli("scenarios")
    assert result.code == 0
    for name, scenario in bundled_scenarios().items():
        line = next(line for line in result.out.splitlines() if line.startswith(name + " "))
        assert scenario.description in line


@pytest.mark.parametrize("order", [MAX_ORDER + 2, 21, 51])
def test_orders_above_the_limit_are_refused(order):
    waypoints = (Waypoint((0.0, 0.0)), Waypoint((1.0, 1.0)))
    with pytest.raises(ScenarioError) as info:
        Scenario(waypoints=waypoints, durations=(1.0,), order=order)
    message = str(info.value)
    assert "\n" not in message and f"order = {order}" in message and f"limit {MAX_ORDER}" in message


def test_the_largest_order_is_accepted(tmp_path, cli):
    assert MAX_ORDER == 9
    scenario = load_scenario(write(tmp_path, GOOD.replace("order = 3", f"order = {MAX_ORDER}")))
    assert scenario.order == MAX_ORDER and scenario.matched_derivatives == 5
    assert cli("traj", write(tmp_path, GOOD.replace("order = 3", f"order = {MAX_ORDER}"), "t.toml")).code == 0


def test_a_scenario_that_never_ends_is_refused_at_the_input_limit(cli, tmp_path):
    """``plan /dev/zero`` read until the memory ran out; now exit 2 at MAX_INPUT_BYTES, one line;
    a file just at the limit is read (and refused for what it holds, not for its size)."""
    from arm_plan.io.scenario_file import MAX_INPUT_BYTES, read_input_text

    assert_one_line_error(cli("plan", "/dev/zero"), "cannot read scenario /dev/zero", f"more than {MAX_INPUT_BYTES:,} bytes")
    at_limit = tmp_path / "big.toml"
    at_limit.write_text("#" * 9 + "\n" + " " * 10)
    assert read_input_text(at_limit, limit=20) == "#" * 9 + "\n" + " " * 10
    with pytest.raises(OSError, match="more than 19 bytes"):
        read_input_text(at_limit, limit=19)


ORIENTED = GOOD.replace("position = [5.0, 8.0]", "position = [5.0, 8.0]\norientation = -0.75")


def test_orientation_is_parsed_and_written_back(tmp_path):
    from arm_plan.io.plan_outputs import scenario_to_dict
    from arm_plan.io.scenario_file import parse_scenario

    scenario = load_scenario(write(tmp_path, ORIENTED))
    assert [w.orientation for w in scenario.waypoints] == [None, -0.75, None]
    assert scenario.oriented == (1,)
    table = scenario_to_dict(scenario)
    assert table["waypoints"][1]["orientation"] == -0.75 and "orientation" not in table["waypoints"][0]
    assert dataclasses.replace(parse_scenario(table), source=scenario.source) == scenario
    assert "orientation" not in scenario_to_dict(load_scenario(write(tmp_path, GOOD, "g.toml")))["waypoints"][1]


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        ("nan", "waypoints[1].orientation must be finite, got nan"),
        ("inf", "waypoints[1].orientation must be finite"),
        ('"north"', "waypoints[1].orientation must be a number, got 'north'"),
        ("true", "waypoints[1].orientation must be a number"),
    ],
)
def test_bad_orientations_exit_2(tmp_path, cli, value, fragment):
    text = ORIENTED.replace("-0.75", value)
    for command in ("traj", "plan"):
        assert_one_line_error(cli(command, write(tmp_path, text)), fragment)
    with pytest.raises(ScenarioError, match=r"waypoints\[1\]\.orientation must be a finite number"):
        Scenario((Waypoint((0.0, 0.0)), Waypoint((1.0, 0.0), (), math.nan)), (1.0,))


@pytest.mark.parametrize("command", ["traj", "plan", "clearance"])
def test_orientation_refused_for_a_point_and_two_joints(tmp_path, cli, command):
    point = write(tmp_path, ORIENTED, "point.toml")
    assert_one_line_error(
        cli(command, point), "waypoints[1].orientation = -0.75 rad", "point end-effector (robot none)", "3 or more joints"
    )
    two = write(tmp_path, 'robot = "two_link"\n' + ORIENTED, "two.toml")
    assert_one_line_error(cli(command, two), "waypoints[1].orientation = -0.75 rad", "robot two_link.urdf has 2 joints", "3 or more")
    if command != "traj":  # traj takes no --robot
        assert_one_line_error(cli(command, point, "--robot", "two_link"), "waypoints[1].orientation", "robot two_link.urdf has 2 joints")
