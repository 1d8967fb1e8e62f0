"""Plan files: lossless round trip, the shipped JSON Schema, load_plan's checks and `--plan`."""

from __future__ import annotations

import dataclasses
import itertools
import json
from importlib import resources
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from PIL import Image

from arm_plan import Arm, load_scenario, plan
from arm_plan.io.plan_file import PlanFileError, load_plan
from arm_plan.io.plan_outputs import plan_summary, plan_to_dict, to_json, trajectory_to_dict
from arm_plan.planner import PlanOptions
from arm_plan.robot.urdf_writer import make_two_link_urdf
from arm_plan.scenario import Scenario, Waypoint

from conftest import assert_one_line_error

SCHEMA = json.loads((resources.files("arm_plan") / "data" / "schema" / "plan.schema.json").read_text(encoding="utf-8"))


def _validate(data: dict) -> None:
    jsonschema.Draft202012Validator(SCHEMA).validate(data)


def _horner(coefficients: list[float], local: np.ndarray) -> np.ndarray:
    """Ascending coefficients evaluated at local times (independent of arm_plan)."""
    value = np.zeros_like(local)
    for c in reversed(coefficients):
        value = value * local + c
    return value


def _from_json(data: dict, times: np.ndarray) -> np.ndarray:
    """Positions from the raw JSON: segment k's coefficients in local time t - knot_times[k]."""
    durations = np.array(data["durations"])
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    segment = np.clip(np.searchsorted(knots, times, side="right") - 1, 0, len(durations) - 1)
    out = np.empty((times.size, 2))
    for axis, name in enumerate("xy"):
        for k in range(len(durations)):
            mask = segment == k
            out[mask, axis] = _horner(data["coefficients"][name][k], times[mask] - knots[k])
    return out


def _samples(knots: np.ndarray, per_segment: int = 60) -> np.ndarray:
    return np.unique(np.concatenate([np.linspace(a, b, per_segment) for a, b in itertools.pairwise(knots)]))


ORDERS = (1, 3, 5, 7, 9)
#: Segments from 1 ms to 1000 s in one trajectory.
DURATIONS = (0.001, 1000.0, 0.05, 30.0, 50.0, 2.0)


@pytest.mark.parametrize("order", ORDERS)
def test_round_trip_is_exact_for_every_order_and_duration(order, tmp_path):
    # Positions away from 0 so that "relative" means something at every sample.
    positions = [(12.0, 7.0), (14.0, 9.5), (-8.123456789123, 21.987654321987), (16.0, 11.0), (9.0, 18.0), (20.0, 5.0), (14.0, 7.0)]
    scenario = Scenario(waypoints=tuple(Waypoint(p) for p in positions), durations=DURATIONS, order=order, mode="smooth")
    result = plan(scenario, None, PlanOptions(dt=5.0))
    path = tmp_path / "plan.json"
    path.write_text(to_json(plan_to_dict(result)))
    data = json.loads(path.read_text())
    _validate(data)
    assert data["schema_version"] == 3
    times = _samples(result.trajectory.knots)
    expected = result.trajectory.position(times)
    # The JSON's own numbers, evaluated without arm_plan, reproduce the plan...
    np.testing.assert_allclose(_from_json(data, times), expected, rtol=1e-12, atol=0)
    # ... and so does the loaded plan, every derivative the order has included.
    loaded = load_plan(path)
    for derivative in range(order + 1):
        scale = np.abs(result.trajectory.evaluate(times, derivative)).max()
        np.testing.assert_allclose(
            loaded.trajectory.evaluate(times, derivative), result.trajectory.evaluate(times, derivative), rtol=1e-12, atol=1e-12 * scale
        )
    np.testing.assert_allclose(loaded.trajectory.position(result.trajectory.knots), np.array(positions), rtol=1e-12, atol=0)
    assert dataclasses.replace(loaded.scenario, source=None) == dataclasses.replace(scenario, source=None)


def test_arm_plan_round_trip_keeps_everything(tmp_path):
    result = plan(load_scenario("report-task3"), Arm("two_link"))
    path = tmp_path / "plan.json"
    path.write_text(to_json(plan_to_dict(result)))
    _validate(json.loads(path.read_text()))
    loaded = load_plan(path)
    assert loaded.elbow == result.elbow and loaded.arm is not None
    assert loaded.arm.link_lengths == result.arm.link_lengths
    assert loaded.via_points == result.via_points
    np.testing.assert_array_equal(loaded.knots, result.knots)
    np.testing.assert_array_equal(loaded.knot_is_via, result.knot_is_via)
    np.testing.assert_array_equal(loaded.derivatives, result.derivatives)
    np.testing.assert_array_equal(loaded.profile.times, result.profile.times)
    np.testing.assert_array_equal(loaded.profile.clearances, result.profile.clearances)
    assert (loaded.min_clearance, loaded.certified_min_clearance) == (result.min_clearance, result.certified_min_clearance)
    assert plan_summary(loaded) == plan_summary(result)


def test_trajectory_file_loads_as_a_point_plan(tmp_path):
    from arm_plan.planner import given_trajectory

    scenario = load_scenario("report-task2")
    trajectory, derivatives = given_trajectory(scenario)
    data = trajectory_to_dict(scenario, trajectory, derivatives, scenario.mode)
    _validate(data)
    path = tmp_path / "traj.json"
    path.write_text(to_json(data))
    loaded = load_plan(path)
    times = _samples(trajectory.knots)
    np.testing.assert_array_equal(loaded.trajectory.position(times), trajectory.position(times))
    # A traj file has no clearance of its own: the loaded plan's is the recomputed profile's.
    centre, radius = scenario.obstacles[0].center, scenario.obstacles[0].radius
    tip = trajectory.position(loaded.profile.times)
    assert loaded.min_clearance == pytest.approx(np.min(np.hypot(*(tip - np.array(centre)).T)) - radius, abs=1e-9)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("saved")
    result = plan(load_scenario("report-task3"), Arm("two_link"))
    data = plan_to_dict(result)
    return folder, data


def _write(folder: Path, data: dict, name: str = "p.json") -> Path:
    path = folder / name
    path.write_text(json.dumps(data))
    return path


def _edit(data: dict, **changes) -> dict:
    out = json.loads(json.dumps(data))
    out.update(changes)
    return out


@pytest.mark.parametrize(
    ("change", "fragment", "schema_catches"),
    [
        ({"schema_version": None}, "version 1", True),
        ({"schema_version": 4}, "schema_version is 4", True),
        ({"order": "three"}, "order", True),
        ({"durations": [3.0, -1.0, 2.0]}, "durations[1]", True),
        ({"elbow": 2}, "elbow", True),
        # Consistency rules a JSON Schema cannot express: load_plan checks them itself.
        ({"coefficients": {"x": [[1.0, 2.0]], "y": [[1.0, 2.0]]}}, "coefficients.x", False),
        ({"waypoints": [[0.0, 0.0], [1.0, 1.0]]}, "waypoints", False),
        ({"sample_dt": 1e-320}, "sample_dt", False),  # would size the recomputed profile beyond MAX_SAMPLES
    ],
)
def test_invalid_plan_files_are_one_line_errors_naming_the_field(saved, change, fragment, schema_catches):
    folder, data = saved
    edited = _edit(data, **change)
    if change.get("schema_version", 0) is None:
        del edited["schema_version"]
    path = _write(folder, edited)
    with pytest.raises(PlanFileError) as info:
        load_plan(path)
    message = str(info.value)
    assert fragment in message and "\n" not in message, message
    if schema_catches:  # the shipped schema agrees that the file is bad
        with pytest.raises(jsonschema.ValidationError):
            _validate(edited)
    else:
        _validate(edited)


def test_not_json_and_missing_file(tmp_path, cli):
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    assert_one_line_error(cli("plot", "--plan", str(bad), "--out-dir", str(tmp_path / "f")), "not JSON", "line 1")
    assert_one_line_error(cli("clearance", "--plan", str(tmp_path / "none.json")), "cannot read plan file")
    assert not (tmp_path / "f").exists()


def test_robot_path_relative_to_the_plan_file_and_checked(saved, tmp_path):
    _, data = saved
    make_two_link_urdf(tmp_path / "arm.urdf", 9.0, 9.0)
    edited = _edit(data)
    edited["robot"]["urdf"] = "arm.urdf"  # relative: next to the plan file, wherever the reader runs
    loaded = load_plan(_write(tmp_path, edited))
    assert loaded.arm is not None and loaded.arm.urdf_path.resolve() == (tmp_path / "arm.urdf").resolve()
    make_two_link_urdf(tmp_path / "other.urdf", 8.0, 10.0)
    edited["robot"]["urdf"] = "other.urdf"
    with pytest.raises(PlanFileError, match="link lengths"):
        load_plan(_write(tmp_path, edited))


def test_plan_option_excludes_scenario_mode_and_robot(saved, cli):
    folder, data = saved
    path = _write(folder, data)
    assert_one_line_error(cli("plot", "report-task2", "--plan", str(path)), "--plan", "SCENARIO")
    assert_one_line_error(cli("animate", "--plan", str(path), "--mode", "smooth"), "--mode")
    assert_one_line_error(cli("clearance", "--plan", str(path), "--robot", "none"), "--robot")


def test_plot_from_a_saved_plan_makes_the_same_figures(cli, tmp_path):
    assert cli("plot", "--out-dir", str(tmp_path / "planned")).code == 0
    assert cli("plan", "--out", str(tmp_path / "plan.json")).code == 0
    result = cli("plot", "--plan", str(tmp_path / "plan.json"), "--out-dir", str(tmp_path / "loaded"))
    assert result.code == 0, result.err
    names = sorted(p.name for p in (tmp_path / "planned").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "loaded").iterdir()) and "path.png" in names
    for name in names:
        a = np.asarray(Image.open(tmp_path / "planned" / name).convert("RGB"))
        b = np.asarray(Image.open(tmp_path / "loaded" / name).convert("RGB"))
        assert a.shape == b.shape and np.array_equal(a, b), name


def test_clearance_of_a_saved_plan_uses_its_trajectory(cli, tmp_path):
    assert cli("plan", "--out", str(tmp_path / "plan.json")).code == 0
    result = cli("clearance", "--plan", str(tmp_path / "plan.json"))
    assert result.code == 0, result.err
    assert "elbow +1" in result.out and "elbow -1" not in result.out  # the plan's elbow only
    assert "certified  clear" in result.out  # the planned trajectory is certified clear
    given = cli("clearance")
    assert given.code == 3 and "certified  NOT clear" in given.out  # the waypoints as given hit the obstacle


def _scenario_file(folder: Path, extra: str) -> Path:
    """Report Task 3 with extra TOML lines (gravity, [limits])."""
    text = (resources.files("arm_plan") / "data" / "scenarios" / "report-task3.toml").read_text(encoding="utf-8")
    path = folder / "s.toml"
    path.write_text(text.replace('robot = "two_link"\n', f'robot = "two_link"\n{extra}', 1))
    return path


@pytest.mark.parametrize("case", ["point-without-obstacles", "retimed-with-limits"])
def test_a_saved_file_reproduces_itself_through_load_plan(cli, tmp_path, case):
    """Saved -> load_plan -> saved again gives the same file: nothing is lost, not the nulls of
    non-finite clearances, not the scenario's gravity and [limits], not the joints (recomputed
    from the loaded trajectory and arm, not copied)."""
    if case == "point-without-obstacles":
        args = ["report-task1"]
    else:
        scenario = _scenario_file(tmp_path, "gravity = [0.0, -9.81, 0.0]\n")
        with scenario.open("a") as stream:
            stream.write("\n[limits]\nvelocity = [0.5, 0.5]\nacceleration = [0.3, 0.4]\neffort = [500.0, 300.0]\n")
        args = [str(scenario), "--retime", "uniform"]
    path = tmp_path / "plan.json"
    result = cli("plan", *args, "--out", str(path))
    assert result.code == 0, result.err
    saved = json.loads(path.read_text())
    loaded = load_plan(path)
    if case == "point-without-obstacles":
        assert saved["min_clearance"] is None and saved["joints"] is None
        assert loaded.min_clearance == float("inf") and loaded.certified_min_clearance is None
    else:
        assert saved["scenario"]["gravity"] == [0.0, -9.81, 0.0] and saved["scenario"]["limits"]["effort"] == [500.0, 300.0]
        assert saved["joints"]["time_scale"] != 1.0 and saved["joints"]["gravity"] == [0.0, -9.81, 0.0]
        assert loaded.scenario.gravity == (0.0, -9.81, 0.0) and loaded.scenario.limits is not None
    assert json.loads(to_json(plan_to_dict(loaded))) == saved


def _edited_files(data: dict) -> dict[str, tuple[str, tuple[str, ...]]]:
    """Plan files edited by hand (issue 23's warnings, items 11-14): text and the message's fragments."""
    out: dict[str, tuple[str, tuple[str, ...]]] = {}
    plus_one = _edit(data)
    plus_one["coefficients"]["x"][1][0] += 1.0
    expected = float(_horner(plus_one["coefficients"]["x"][1], np.array([0.0]))[0])  # the oracle: the edited polynomial at its start
    out["coefficient + 1"] = (json.dumps(plus_one), ("waypoints[1] x is 5.0", f"coefficients give {expected!r}"))
    moved = _edit(data)
    moved["waypoints"][2] = [moved["waypoints"][2][0] + 0.5, moved["waypoints"][2][1]]
    out["waypoint moved"] = (json.dumps(moved), ("via_points[0]", "waypoints[2]"))
    via = _edit(data)
    via["via_points"][1] = [via["via_points"][1][0], via["via_points"][1][1] - 0.25]
    out["via point moved"] = (json.dumps(via), ("via_points[1]", "waypoints[3]"))
    both = _edit(data)
    both["waypoints"][2] = both["via_points"][0] = [both["waypoints"][2][0] + 0.5, both["waypoints"][2][1]]
    out["via point and its knot moved"] = (json.dumps(both), ("waypoints[2] x", "coefficients give"))
    velocity = _edit(data)
    velocity["velocities"][2][1] += 1e-3
    out["velocity"] = (json.dumps(velocity), ("velocities[2] y",))
    times = _edit(data)
    times["knot_times"][3] += 0.01
    out["knot time"] = (json.dumps(times), ("knot_times[3]", "durations sum to"))
    nan = _edit(data)
    nan["waypoints"][0][0] = float("nan")
    out["NaN waypoint"] = (json.dumps(nan), ("waypoints[0][0] is nan", "finite numbers only"))
    infinite = _edit(data)
    infinite["coefficients"]["y"][0][2] = float("inf")
    out["infinite coefficient"] = (json.dumps(infinite), ("coefficients.y[0][2] is inf",))
    huge = json.dumps(_edit(data)).replace('"margin": 0.0', '"margin": 1e400')
    assert huge != json.dumps(_edit(data))
    out["1e400"] = (huge, ("margin is inf",))
    out["nested 100,000 deep"] = ("[" * 100_000, ("not a plan file", "nested too deep"))
    out["100,000 digits"] = (
        json.dumps(_edit(data)).replace(f'"schema_version": {data["schema_version"]}', '"schema_version": ' + "9" * 100_000),
        ("not a plan file",),
    )
    return out


def test_edited_plan_files_are_refused_naming_what_disagrees(saved, cli, tmp_path):
    """A plan file whose numbers disagree with each other or are not finite, or a text no plan
    file can be: exit 2, one line, from every command that reads plan files, nothing written."""
    _, data = saved
    cases = _edited_files(data)
    assert len(cases) == 11
    for label, (text, fragments) in cases.items():
        path = tmp_path / "edited.json"
        path.write_text(text)
        assert_one_line_error(cli("clearance", "--plan", str(path)), *fragments), label
        assert_one_line_error(cli("plot", "--plan", str(path), "--out-dir", str(tmp_path / "figures")), *fragments)
        assert_one_line_error(cli("animate", "--plan", str(path), "--out", str(tmp_path / "a.gif")), *fragments)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["edited.json"], label
    path.write_text(json.dumps(data))  # the unedited file loads
    assert cli("clearance", "--plan", str(path)).code == 0


def test_an_edit_to_one_copy_of_the_obstacles_is_refused(saved, cli, tmp_path):
    """The file holds the obstacles twice (top level and the scenario table, which is what loads):
    an edit to the top-level copy alone was silently ignored (exit 0, 'clear'); now exit 2."""
    _, data = saved
    for copy in ("top", "scenario"):
        edited = json.loads(json.dumps(data))
        obstacles = edited["obstacles"] if copy == "top" else edited["scenario"]["obstacles"]
        obstacles[0]["radius"] = 3.0
        path = _write(tmp_path, edited, "edited.json")
        assert_one_line_error(cli("clearance", "--plan", str(path)), "edited.json", "obstacles[0]", "scenario.obstacles[0]")
        edited["obstacles"] = edited["obstacles"][:0]
        path = _write(tmp_path, edited, "edited.json")
        assert_one_line_error(cli("clearance", "--plan", str(path)), "0 and 1 obstacles")
        assert sorted(p.name for p in tmp_path.iterdir()) == ["edited.json"]


def test_a_plan_file_that_never_ends_is_refused_at_the_input_limit(cli, tmp_path):
    """``--plan /dev/zero`` read until the memory ran out (MemoryError traceback, or the machine's
    memory); now at most MAX_INPUT_BYTES are read: exit 2, one line naming the limit."""
    from arm_plan.io.scenario_file import MAX_INPUT_BYTES

    for command in (("clearance",), ("plot", "--out-dir", str(tmp_path / "figures"))):
        result = cli(*command, "--plan", "/dev/zero")
        assert_one_line_error(result, "/dev/zero", f"more than {MAX_INPUT_BYTES:,} bytes")
    assert list(tmp_path.iterdir()) == []
