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


# ---------------------------------------------------------------------------------------------
# Arms of 3 or more joints: robot.joints, a null elbow and joint_motion (design.md 7)


def _chain_plan(folder: Path, lengths: tuple[float, ...], law: bool = False):
    """A plan of a hand-made chain (chain_family): a point plan's tip trajectory (around an
    obstacle), the chain's arm, elbow -1 and free directions through their own knots; with
    ``law`` a time law whose speed varies (path time is not executed time)."""
    from arm_plan.robot.motion import FreeDirections
    from arm_plan.scenario import Obstacle
    from arm_plan.trajectory.time_law import TimeLaw
    from chain_family import Chain

    chain = Chain(lengths, radius=0.05, base=(1.0, -2.0, 0.0), yaw=0.4, signs=(1, -1) + (1,) * (len(lengths) - 2))
    arm = Arm(chain.write(folder))
    scenario = Scenario(
        (Waypoint((8.0, 3.0)), Waypoint((10.0, 6.0)), Waypoint((9.0, 8.0), (), 0.4)),
        (2.0, 3.0),
        obstacles=(Obstacle((2.0, 10.0), 1.0), Obstacle((12.0, 2.0), 0.5)),
        robot=str(arm.urdf_path),
    )
    point = plan(dataclasses.replace(scenario, waypoints=(*scenario.waypoints[:2], Waypoint((9.0, 8.0)))), None)
    values = np.array([[0.3, -0.5, 0.2], [0.1, -0.2, 0.6], [-0.2, 0.4, 0.4]])[:, : len(lengths) - 2]
    values[-1, -1] = 0.4  # the last link at the last waypoint's orientation
    free = FreeDirections.through([0.0, 1.5, 5.0], values, np.array([[[0.0] * 3, [0.1, -0.3, 0.05], [0.0] * 3]])[..., : len(lengths) - 2])
    time_law = None
    if law:
        s = np.unique(np.concatenate([point.trajectory.knots, np.linspace(0.0, 5.0, 11)]))
        time_law = TimeLaw.from_grid(s, 1.0 + 0.5 * np.sin(s))
    result = dataclasses.replace(point, scenario=scenario, arm=arm, elbow=-1, free=free, time_law=time_law)
    return chain, result


@pytest.fixture
def no_joint_profile_for_chains(monkeypatch):
    """The plan JSON's ``joints`` (peaks and limits, io/joint_outputs.py) need the N-joint
    dynamics, which are not on this branch yet: null for a chain until they are (then the real
    ``joints`` take part in the byte-for-byte round trip)."""
    import arm_plan.io.plan_outputs as outputs

    real = outputs.joints_to_dict

    def joints(result):
        if result.arm is not None and result.arm.dof >= 3:
            try:
                result.joint_profile  # noqa: B018
            except Exception:  # the two-joint closed forms refuse a chain today
                return None
        return real(result)

    monkeypatch.setattr(outputs, "joints_to_dict", joints)


@pytest.mark.parametrize(("lengths", "law"), [((7.0, 6.0, 5.0), False), ((5.0, 5.0, 4.0, 4.0), False), ((7.0, 6.0, 5.0), True)])
def test_chain_plan_round_trip_is_byte_identical(tmp_path, no_joint_profile_for_chains, lengths, law):
    from chain_family import oracle_joint_positions

    chain, result = _chain_plan(tmp_path, lengths, law)
    text = to_json(plan_to_dict(result))
    path = tmp_path / "chain.json"
    path.write_text(text)
    data = json.loads(text)
    _validate(data)
    n = len(lengths)
    assert data["elbow"] is None and data["robot"]["joints"] == [f"joint{k + 1}" for k in range(n)]
    motion = data["joint_motion"]
    assert motion["representation"] == "tip-and-free-directions" and motion["elbow"] == -1
    assert len(motion["free"]["coefficients"]) == n - 2 and motion["free"]["durations"] == [1.5, 3.5]
    assert data["scenario"]["waypoints"][2]["orientation"] == 0.4
    loaded = load_plan(path)
    assert to_json(plan_to_dict(loaded)) == text  # write -> load -> write: the same bytes
    assert loaded.elbow == -1 and loaded.arm is not None and loaded.arm.dof == n
    for mine, theirs in zip(loaded.free.links, result.free.links, strict=True):
        assert mine.coefficients.tobytes() == theirs.coefficients.tobytes()
        assert mine.durations.tobytes() == theirs.durations.tobytes()
    # The file alone gives q(t): the free directions by Horner on the raw JSON, the joints of the
    # loaded plan put the hand-made chain's tip on the tip path and its links along them.
    times = np.linspace(0.0, loaded.duration, 97)
    state = loaded.joint_motion
    q = state.configurations(times)
    np.testing.assert_array_equal(q, result.joint_motion.configurations(times))
    joints = oracle_joint_positions(chain, q)
    np.testing.assert_allclose(joints[:, -1], loaded.motion.position(times), atol=1e-9, rtol=0)
    s = times if loaded.time_law is None else loaded.time_law.at(times).s
    knots = np.concatenate([[0.0], np.cumsum(motion["free"]["durations"])])
    segment = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, 1)
    for i in range(n - 2):
        rows = motion["free"]["coefficients"][i]
        expected = np.array([_horner(rows[k], np.array([t - knots[k]]))[0] for t, k in zip(s, segment, strict=True)])
        link = joints[:, i + 3] - joints[:, i + 2]
        np.testing.assert_allclose(np.angle(np.exp(1j * (np.arctan2(link[:, 1], link[:, 0]) - expected))), 0.0, atol=1e-9)
    np.testing.assert_array_equal(loaded.profile.clearances, result.profile.clearances)


def test_two_joint_and_point_files_keep_their_keys(saved, tmp_path):
    """No ``joint_motion`` and no ``robot.joints`` for two joints (their files are unchanged), an
    elbow of +-1; a point: robot and elbow null."""
    _, data = saved
    assert "joint_motion" not in data and set(data["robot"]) == {"urdf", "link_lengths", "link_radius", "link_radii", "base"}
    assert data["elbow"] in (1, -1) and data["joints"]["names"] == ["joint1", "joint2"]
    point = plan_to_dict(plan(load_scenario("report-task1"), None))
    assert "joint_motion" not in point and point["robot"] is None and point["elbow"] is None


def _chain_file(folder: Path, lengths: tuple[float, ...]) -> dict:
    _, result = _chain_plan(folder, lengths)
    return json.loads(to_json(plan_to_dict(result)))


def _chain_edits(three: dict, four: dict) -> list[tuple[str, dict, str]]:
    """(name, edited file, fragment of the one-line error)."""

    def edit(base: dict, change) -> dict:
        out = json.loads(json.dumps(base))
        change(out)
        return out

    def put(keys: tuple, value):
        def change(d):
            for key in keys[:-1]:
                d = d[key]
            d[keys[-1]] = value

        return change

    def as_two_joints(d):
        d["robot"] = {"urdf": "urdf/two_link.urdf", "link_lengths": [9.0, 9.0]}
        d.update(elbow=1, joint_motion=None)

    def as_three_joints(d):  # a consistent file of 3 joints naming a URDF of 4
        d["robot"]["link_lengths"].pop()
        d["robot"].pop("joints")
        d["joint_motion"]["free"]["coefficients"].pop()

    free = ("joint_motion", "free")
    return [
        ("elbow", edit(three, put(("elbow",), 1)), "elbow must be null for an arm of 3 joints"),
        ("no joint_motion", edit(three, lambda d: d.pop("joint_motion")), "joint_motion is required for an arm of 3 joints"),
        ("null joint_motion", edit(three, put(("joint_motion",), None)), "joint_motion is required"),
        ("links", edit(four, lambda d: d["joint_motion"]["free"]["coefficients"].pop()), "coefficients has 1 links; an arm of 4"),
        ("segments", edit(three, lambda d: d["joint_motion"]["free"]["coefficients"][0].pop()), "free.coefficients[0] has 1 segments"),
        ("row", edit(four, lambda d: d["joint_motion"]["free"]["coefficients"][1][1].pop()), "coefficients[1][1] has 3 coefficients"),
        ("sum", edit(three, put((*free, "durations"), [1.5, 3.25])), "joint_motion.free.durations sum to 4.75 s, but the tip's"),
        (
            "nan",
            edit(three, lambda d: d["joint_motion"]["free"]["coefficients"][0][1].__setitem__(2, float("nan"))),
            "joint_motion.free.coefficients[0][1][2] is nan",
        ),
        ("infinite duration", edit(three, put((*free, "durations"), [1.5, float("inf")])), "joint_motion.free.durations[1] is inf"),
        ("inner elbow", edit(three, put(("joint_motion", "elbow"), 0)), "joint_motion"),
        ("representation", edit(three, put(("joint_motion", "representation"), "angles")), "joint_motion"),
        (
            "names",
            edit(three, put(("robot", "joints"), [f"joint{k}" for k in range(1, 5)])),
            "robot.joints has 4 names, but robot.link_lengths gives 3",
        ),
        ("renamed", edit(three, put(("robot", "joints"), ["a", "b", "c"])), "robot.joints is ['a', 'b', 'c'], but robot.urdf"),
        ("lengths", edit(four, as_three_joints), "has 4 joints, but the plan was made for 3 (robot.link_lengths)"),
        ("orientation for two", edit(three, as_two_joints), "waypoints[2].orientation = 0.4 rad: robot two_link.urdf has 2 joints"),
    ]


def test_chain_plan_files_refuse_each_corrupted_field(tmp_path, cli, no_joint_profile_for_chains):
    three, four = _chain_file(tmp_path, (7.0, 6.0, 5.0)), _chain_file(tmp_path, (5.0, 5.0, 4.0, 4.0))
    for name, edited, fragment in _chain_edits(three, four):
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(edited))
        with pytest.raises(PlanFileError) as info:
            load_plan(path)
        message = str(info.value)
        assert fragment in message and "\n" not in message and message.startswith(str(path)), (name, message)
    assert_one_line_error(cli("clearance", "--plan", str(tmp_path / "sum.json")), "joint_motion.free.durations sum to")
    assert_one_line_error(cli("plot", "--plan", str(tmp_path / "links.json"), "--out", str(tmp_path / "x.png")), "an arm of 4 joints")


def test_joint_motion_on_a_two_joint_or_point_file_is_refused(saved, tmp_path):
    folder, data = saved
    motion = {"representation": "tip-and-free-directions", "elbow": 1, "free": {"durations": [8.0], "coefficients": [[[0.0, 0.0]]]}}
    with pytest.raises(PlanFileError, match="joint_motion is for arms of 3 or more joints"):
        load_plan(_write(folder, _edit(data, joint_motion=motion)))
    point = plan_to_dict(plan(load_scenario("report-task1"), None))
    with pytest.raises(PlanFileError, match="joint_motion must be null without a robot"):
        load_plan(_write(folder, _edit(point, joint_motion=motion)))
    assert load_plan(_write(folder, _edit(data, joint_motion=None))).free is None  # null reads as absent


def test_clearance_of_a_saved_chain_plan_at_its_free_directions(tmp_path, cli, no_joint_profile_for_chains):
    """``clearance --plan`` samples the saved chain's motion (its free directions): every body's
    clearance in the CSV is the hand-made chain's own capsules' distance to the discs."""
    from chain_family import oracle_clearances

    chain, result = _chain_plan(tmp_path, (5.0, 5.0, 4.0, 4.0))
    path = tmp_path / "chain.json"
    path.write_text(to_json(plan_to_dict(result)))
    out = cli("clearance", "--plan", str(path), "--dt", "0.01", "--csv", str(tmp_path / "c.csv"))
    assert "link4    min" in out.out and "unreachable" not in out.out, out.out + out.err
    # Read from the row's ends: the q columns are becoming q1..qN (io/joint_outputs.py, not here).
    header = (tmp_path / "c.csv").read_text().splitlines()[0].split(",")
    rows = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)
    names = header[header.index("clearance_link1_0") :]
    table = {"t": rows[:, 0], **{name: rows[:, rows.shape[1] - len(names) + i] for i, name in enumerate(names)}}
    times = table["t"]
    np.testing.assert_array_equal(times, result.trajectory.sample_times(0.01))
    q = result.joint_motion.configurations(times)
    discs = [(o.center, o.radius) for o in result.scenario.obstacles]
    expected = oracle_clearances(chain, q, discs)
    for k, body in enumerate(["link1", "link2", "link3", "link4", "tip"]):
        for o in range(len(discs)):
            np.testing.assert_allclose(table[f"clearance_{body}_{o}"], expected[:, k, o], atol=1e-9, rtol=0)
    np.testing.assert_allclose(table["min_clearance"], expected.min(axis=(1, 2)), atol=1e-9, rtol=0)


def test_summary_of_a_chain_plan_names_every_link(tmp_path, no_joint_profile_for_chains, monkeypatch):
    import arm_plan.io.summaries as outputs

    monkeypatch.setattr(outputs, "limits_lines", lambda result: [])  # the N-joint dynamics: not on this branch
    _, result = _chain_plan(tmp_path, (5.0, 5.0, 4.0, 4.0))
    path = tmp_path / "chain.json"
    path.write_text(to_json(plan_to_dict(result)))
    summary = plan_summary(load_plan(path))
    assert "robot      chain_4.urdf (L1 = 5 m, L2 = 5 m, L3 = 4 m, L4 = 4 m), elbow -1 of links 1-2, links 3..4" in summary
    assert summary.splitlines()[1:] == plan_summary(result).splitlines()[1:]  # the first names the source
    two = plan_summary(load_plan(_write(tmp_path, plan_to_dict(plan(load_scenario("report-task1"), Arm("two_link"))))))
    assert "robot      two_link.urdf (L1 = 9 m, L2 = 9 m), elbow " in two and "links 1-2" not in two


def test_a_planned_chain_plan_loads_back(tmp_path):
    """Review 19: the planner's free directions end at the tip's last knot, but their durations
    (differences of the layer times) may sum to it only to rounding; load_plan refused such a
    file ("durations sum to 7.999999999999999 s, but the tip's durations to 8.0 s") that
    ``plan --out`` had just written, so no --plan command could read it."""
    from arm_plan.scenario import Obstacle
    from chain_family import Chain

    chain = Chain((7.0, 6.0, 5.0), radius=0.05, base=(1.0, -2.0, 0.3), yaw=0.4, signs=(1, -1, 1))
    scenario = Scenario(
        (Waypoint((3.0, 3.0), (), 0.5), Waypoint((6.0, 6.0)), Waypoint((15.0, 5.0), (), 0.3)),
        (3.0, 5.0),
        obstacles=(Obstacle((11.0, 6.0), 1.5),),
        order=5,
        mode="smooth",
    )
    result = plan(scenario, Arm(chain.write(tmp_path)))
    assert result.free is not None
    assert float(np.sum(result.free.links[0].durations)) != float(np.sum(result.trajectory.durations))  # the case
    path = tmp_path / "chain.json"
    text = to_json(plan_to_dict(result))
    path.write_text(text)
    loaded = load_plan(path)
    assert loaded.free is not None
    assert to_json(plan_to_dict(loaded)) == text  # write -> load -> write: the same bytes
    for mine, theirs in zip(loaded.free.links, result.free.links, strict=True):
        assert mine.coefficients.tobytes() == theirs.coefficients.tobytes()
        assert mine.durations.tobytes() == theirs.durations.tobytes()
    times = np.linspace(0.0, result.duration, 101)
    np.testing.assert_array_equal(loaded.joint_motion.configurations(times), result.joint_motion.configurations(times))
