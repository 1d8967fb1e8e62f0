"""URDFs as real arms have them (tests/urdf_family.py): each loads, its clearances equal an
independent analytic planar distance of every geometry, and it plans a report-task3-like scenario
(or exits 3 for a stated reason); bad URDFs exit 2 with one line naming the element."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, Obstacle, load_scenario, plan
from arm_plan.errors import InfeasibleError
from urdf_family import family, oracle_clearances, oracle_levers, oracle_positions, write_family

from conftest import assert_one_line_error

MEMBERS = family()


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    return write_family(tmp_path_factory.mktemp("family"))


@pytest.fixture(scope="module")
def arms(paths):
    return {name: Arm(path) for name, path in paths.items()}


@pytest.mark.parametrize("name", sorted(MEMBERS))
def test_member_loads_with_its_bodies_and_kinematics(name, arms):
    member, arm = MEMBERS[name], arms[name]
    engine = ClearanceEngine([Obstacle((1.0, 1.0), 1.0)], arm)
    assert engine.bodies == member.bodies
    assert engine.body_joints == member.body_joints
    assert arm.link_lengths == pytest.approx(member.lengths, abs=1e-12)
    np.testing.assert_allclose(arm.base, member.base[:2], atol=1e-12)
    q = np.random.default_rng(3).uniform(-3, 3, (200, 2))
    _, _, elbow, tip = oracle_positions(member, q)
    got_elbow, got_tip = arm.positions(q)
    np.testing.assert_allclose(got_elbow, elbow, atol=1e-12)
    np.testing.assert_allclose(got_tip, tip, atol=1e-12)
    for qi, e, p in zip(q[:20], elbow, tip, strict=False):  # Pinocchio's URDF kinematics, projected, agree
        pe, pp = arm.forward_kinematics(qi)
        np.testing.assert_allclose(pe, e, atol=1e-12)
        np.testing.assert_allclose(pp, p, atol=1e-12)


@pytest.mark.parametrize("name", sorted(MEMBERS))
def test_member_clearances_match_the_analytic_shadows(name, arms):
    member, arm = MEMBERS[name], arms[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    obstacles = [
        Obstacle((float(x), float(y)), float(r))
        for x, y, r in zip(rng.uniform(-14, 14, 8), rng.uniform(-14, 14, 8), rng.uniform(0.2, 3.0, 8), strict=True)
    ]
    engine = ClearanceEngine(obstacles, arm)
    q = rng.uniform(-math.pi, math.pi, (4000, 2))
    got = engine.distances(q)
    expected = oracle_clearances(member, q, obstacles)
    assert got.shape == expected.shape
    moving = np.array(member.body_joints) > 0
    assert np.sum(expected[:, moving] < 0) > 200  # overlapping configurations are in the sample
    worst = float(np.max(np.abs(got - expected)))
    assert worst <= 1e-8, worst
    smallest = engine.minimum(q)  # the fast path gives the same minimum and names its pair
    flat = expected.reshape(len(q), -1)
    np.testing.assert_allclose(smallest.clearance, flat.min(axis=1), atol=1e-8)
    picked = expected[np.arange(len(q)), smallest.body, smallest.obstacle]
    np.testing.assert_allclose(picked, flat.min(axis=1), atol=1e-8)


@pytest.mark.parametrize("name", sorted(MEMBERS))
def test_levers_are_the_farthest_shadow_points(name, arms):
    """levers equal the oracle's, and bound the speed of every body's clearance: finite differences
    of the oracle's distance to a point obstacle (1-Lipschitz in the body's motion)."""
    member = MEMBERS[name]
    engine = ClearanceEngine([], arms[name])
    np.testing.assert_allclose(engine.levers, oracle_levers(member), atol=1e-12)
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(10):
        q, w = rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 2)  # joint speeds, rad/s
        w1, w2 = abs(member.signs[0] * w[0]), abs(member.signs[0] * w[0] + member.signs[1] * w[1])  # link speeds
        bound = engine.levers[:, 0] * w1 + engine.levers[:, 1] * w2
        points = [((float(x), float(y)), 0.0) for x, y in rng.uniform(-15, 15, (10, 2))]
        rate = np.abs(oracle_clearances(member, (q + h * w)[None], points) - oracle_clearances(member, (q - h * w)[None], points)) / (2 * h)
        assert np.all(rate[0] <= bound[:, None] + 1e-6), (rate[0].max(axis=1), bound)


@pytest.mark.parametrize("name", sorted(MEMBERS))
def test_member_plans_a_task3_like_scenario(name, paths):
    """Those expected to plan do, clear of every geometry by the oracle; the others fail with exit
    3 naming the body that blocks: the planner puts its via points on the obstacle's tangents, which
    leave a fat link, a gripper sphere or a tool sticking out past the tip inside the obstacle."""
    member = MEMBERS[name]
    scenario = load_scenario(paths[name].with_suffix(".toml"))
    blocking = {"gripper": "gripper is", "fat": "link2 is", "long_capsule": "link2 is"}
    try:
        planned = plan(scenario, Arm(paths[name]))
    except InfeasibleError as exc:
        assert name in blocking and exc.exit_code == 3, (name, str(exc))
        assert blocking[name] in str(exc) and "obstacle 0" in str(exc), str(exc)
        return
    times = np.linspace(0.0, planned.trajectory.duration, 20001)
    q = planned.arm.inverse_kinematics(planned.trajectory.position(times), planned.elbow, times)
    clearance = oracle_clearances(member, q, list(scenario.obstacles))
    assert clearance.min() > 0, clearance.min()
    assert planned.min_clearance == pytest.approx(clearance.min(), abs=1e-3)


def test_an_obstacle_on_a_base_body_is_infeasible_naming_it(paths, cli, tmp_path):
    """The base cylinder (radius 0.6 m at the origin) overlaps an obstacle at (0.9, 0) of radius
    0.5 m by 0.2 m; the waypoints and the first link's axis are clear of it."""
    text = (
        paths["base_cylinder"]
        .with_suffix(".toml")
        .read_text()
        .replace('robot = "base_cylinder.urdf"', f'robot = "{paths["base_cylinder"]}"')
    )
    scenario = tmp_path / "base.toml"
    scenario.write_text(text + "\n[[obstacles]]\ncenter = [0.9, 0.0]\nradius = 0.5\n")
    result = cli("plan", str(scenario))
    assert result.code == 3, (result.code, result.err)
    assert "base_link is -0.2 m from obstacle 1" in result.err and len(result.err.strip().splitlines()) == 1
    engine = ClearanceEngine(load_scenario(scenario).obstacles, Arm(paths["base_cylinder"]))
    d = engine.distances(np.random.default_rng(0).uniform(-3, 3, (50, 2)))
    np.testing.assert_allclose(d[:, engine.bodies.index("base_link"), 1], -0.2, atol=1e-12)


# -- bad URDFs: exit 2, one line naming the element ----------------------------------------------


def _variant(old: str, new: str, member: str = "gripper") -> str:
    text = MEMBERS[member].urdf
    assert old in text, old
    return text.replace(old, new, 1)


BAD = {
    "prismatic": (
        _variant('<joint name="joint2" type="revolute">', '<joint name="joint2" type="prismatic">'),
        ("joint 'joint2'", "prismatic"),
    ),
    "three revolute, tip on the second link": (
        _variant(
            '<joint name="gripper_joint" type="fixed"><parent link="link2"/><child link="gripper"/>',
            '<joint name="wrist" type="revolute"><parent link="link2"/><child link="gripper"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>',
        ),
        ("tip frame 'tip' must move with the last joint", "'wrist'"),
    ),
    "joint about x": (
        _variant('<origin xyz="9.0 0 0"/><axis xyz="0 0 1"/>', '<origin xyz="9.0 0 0"/><axis xyz="1 0 0"/>'),
        ("joint 'joint2'", "not about +z or -z"),
    ),
    "tilted chain": (
        _variant('<origin xyz="9.0 0 0"/><axis xyz="0 0 1"/>', '<origin xyz="9.0 0 0" rpy="0.2 0 0"/><axis xyz="0 0 1"/>'),
        ("joint 'joint2'", "leave the plane"),
    ),
    "mesh collision": (
        _variant('<geometry><sphere radius="0.4"/></geometry>', '<geometry><mesh filename="palm.stl"/></geometry>'),
        ("link 'gripper'", "collision 'palm'", "mesh"),
    ),
    "zero-length link": (
        _variant('<origin xyz="9.0 0 0"/><axis xyz="0 0 1"/>', '<origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>'),
        ("joint 'joint2'", "link 'link1'", "length 0 m"),
    ),
    "tip on the elbow": (
        _variant('<child link="tip"/><origin xyz="9.0 0 0"/>', '<child link="tip"/><origin xyz="0 0 0.5"/>'),
        ("tip frame 'tip'", "link 'link2'", "length 0 m"),
    ),
    "tilted cylinder": (
        _variant('<geometry><sphere radius="0.4"/></geometry>', '<geometry><cylinder radius="0.2" length="1"/></geometry>').replace(
            '<origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>\n      <geometry><cylinder',
            '<origin xyz="0 0 0" rpy="0.5 0 0"/>\n      <geometry><cylinder',
        ),
        ("link 'gripper'", "collision 'palm'", "tilted 28.6479 deg"),
    ),
    "negative sphere radius": (
        _variant('<geometry><sphere radius="0.4"/></geometry>', '<geometry><sphere radius="-0.4"/></geometry>'),
        ("link 'gripper'", "collision 'palm'", "radius -0.4"),
    ),
    "negative capsule radius": (
        _variant('<cylinder radius="0.05" length="9.0"/>', '<cylinder radius="-1.0" length="9.0"/>'),
        ("link 'link1'", "collision 'link1_capsule'", "radius -1"),
    ),
    "negative capsule length": (
        _variant('<cylinder radius="0.05" length="9.0"/>', '<cylinder radius="0.05" length="-9.0"/>'),
        ("link 'link1'", "collision 'link1_capsule'", "length -9"),
    ),
    "zero axis": (
        _variant('rpy="0 0 0.0"/><axis xyz="0 0 1"/>', 'rpy="0 0 0.0"/><axis xyz="0 0 0"/>'),
        ("joint 'joint1' <axis>", "xyz='0 0 0'", "non-zero"),
    ),
    "nan axis": (
        _variant('rpy="0 0 0.0"/><axis xyz="0 0 1"/>', 'rpy="0 0 0.0"/><axis xyz="0 0 nan"/>'),
        ("joint 'joint1' <axis>", "finite"),
    ),
    "axis of two numbers": (
        _variant('rpy="0 0 0.0"/><axis xyz="0 0 1"/>', 'rpy="0 0 0.0"/><axis xyz="0 1"/>'),
        ("joint 'joint1' <axis>", "3 number(s)"),
    ),
    "1e12 m link": (
        _variant('<origin xyz="9.0 0 0"/><axis xyz="0 0 1"/>', '<origin xyz="1e12 0 0"/><axis xyz="0 0 1"/>'),
        ("joint 'joint2' <origin>", "xyz='1e12 0 0'", "within 1e+06 m"),
    ),
    "negative mass": (
        _variant('<mass value="2.0"/>', '<mass value="-1"/>'),
        ("link 'link1' <mass>", "value='-1'", ">= 0 kg"),
    ),
    "nan mass": (
        _variant('<mass value="1.5"/>', '<mass value="nan"/>'),
        ("link 'link2' <mass>", "value='nan'", "finite"),
    ),
    "infinite mass": (
        _variant('<mass value="0.5"/>', '<mass value="inf"/>'),
        ("link 'gripper' <mass>", "finite"),
    ),
    "negative inertia": (
        _variant('<mass value="2.0"/><inertia ixx="0.1"', '<mass value="2.0"/><inertia ixx="-0.1"'),
        ("link 'link1' <inertia>", "ixx='-0.1' is negative", "positive semi-definite"),
    ),
    "indefinite inertia": (
        _variant('<mass value="2.0"/><inertia ixx="0.1" ixy="0"', '<mass value="2.0"/><inertia ixx="0.1" ixy="0.5"'),
        ("link 'link1' <inertia>", "smallest principal moment is -0.4", "positive semi-definite"),
    ),
    "infinite inertia": (
        _variant('<mass value="1.5"/><inertia ixx="0.1"', '<mass value="1.5"/><inertia ixx="inf"'),
        ("link 'link2' <inertia>", "ixx='inf'", "finite"),
    ),
    "inertia not a number": (
        _variant('<mass value="1.5"/><inertia ixx="0.1"', '<mass value="1.5"/><inertia ixx="heavy"'),
        ("link 'link2' <inertia>", "ixx='heavy'", "not 1 number"),
    ),
    # torques overflowed to inf/NaN and the limits check said "within limits" (joint1 torque 0):
    "1e307 kg mass": (
        _variant('<mass value="2.0"/>', '<mass value="1e307"/>'),
        ("link 'link1' <mass>", "value='1e307'", "at most 1e+30 kg"),
    ),
    "1e200 m inertial origin": (
        _variant('<inertial><origin xyz="0 0 0"/><mass value="2.0"/>', '<inertial><origin xyz="1e200 0 0"/><mass value="2.0"/>'),
        ("link 'link1' <inertial><origin>", "xyz='1e200 0 0'", "within 1e+06 m"),
    ),
    "1e300 inertia": (
        _variant('<mass value="1.5"/><inertia ixx="0.1"', '<mass value="1.5"/><inertia ixx="1e300"'),
        ("link 'link2' <inertia>", "ixx='1e300'", "at most 1e+42"),
    ),
    "negative box size": (
        _variant('<box size="1.0 0.8 0.5"/>', '<box size="1.0 -0.8 0.5"/>', member="moved_base"),
        ("link 'base_link'", "collision 'plate'", "size"),
    ),
}


@pytest.mark.parametrize("label", sorted(BAD))
def test_bad_urdf_exits_2_with_one_line_naming_the_element(label, tmp_path, cli):
    text, fragments = BAD[label]
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    assert_one_line_error(cli("clearance", "report-task3", "--robot", str(path)), *fragments)
    assert_one_line_error(cli("plan", "report-task3", "--robot", str(path), "--out", str(tmp_path / "p.json")), *fragments)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.urdf"]  # nothing written


def test_body_names_reach_the_csv_and_the_json(paths, cli, tmp_path):
    csv_path, json_path = tmp_path / "c.csv", tmp_path / "p.json"
    scenario = str(paths["shapes"].with_suffix(".toml"))
    assert cli("clearance", scenario, "--dt", "0.01", "--csv", str(csv_path)).code == 3  # not clear as given; the CSV is written
    header = csv_path.read_text().splitlines()[0].split(",")
    assert header[5:-1] == [f"clearance_{body}_0" for body in MEMBERS["shapes"].bodies]
    result = cli("plan", scenario, "--out", str(json_path))
    assert result.code == 0, result.err
    assert json.loads(json_path.read_text())["min_clearance_body"] in MEMBERS["shapes"].bodies


def test_random_boxes_capsules_and_spheres_anywhere_are_exact(tmp_path):
    """Twenty arms, each with a box in a random orientation, a capsule at a random tilt and a sphere
    at a random height, placed anywhere on link 2 (the base moved and turned at random too):
    clearances equal the oracle's planar ones, penetrations included."""
    from urdf_family import Geometry, Member

    rng = np.random.default_rng(2024)
    worst, overlapping = 0.0, 0
    for k in range(20):
        geometries = (
            Geometry("link1", "link1", "link1_capsule", "capsule", (4.5, 0, 0), (0, math.pi / 2, 0), 0.05, 9.0),
            Geometry(
                "link2:block",
                "link2",
                "block",
                "box",
                tuple(rng.uniform(-2, 10, 3)),
                tuple(rng.uniform(-math.pi, math.pi, 3)),
                size=tuple(rng.uniform(0.05, 2.0, 3)),
            ),
            Geometry(
                "link2:pin",
                "link2",
                "pin",
                "capsule",
                tuple(rng.uniform(-2, 10, 3)),
                tuple(rng.uniform(-math.pi, math.pi, 3)),
                float(rng.uniform(0.0, 0.5)),
                float(rng.uniform(0.0, 4.0)),
            ),
            Geometry("link2:ball", "link2", "ball", "sphere", tuple(rng.uniform(-2, 10, 3)), radius=float(rng.uniform(0.0, 1.0))),
        )
        member = Member(
            f"random_{k}",
            geometries,
            base=(*rng.uniform(-3, 3, 2), float(rng.uniform(-1, 1))),
            yaw=float(rng.uniform(-math.pi, math.pi)),
            signs=(int(rng.choice([-1, 1])), int(rng.choice([-1, 1]))),
        )
        path = tmp_path / f"{member.name}.urdf"
        path.write_text(member.urdf)
        arm = Arm(path)
        obstacles = [
            Obstacle((float(x), float(y)), float(r))
            for x, y, r in zip(rng.uniform(-15, 15, 6), rng.uniform(-15, 15, 6), rng.uniform(0.1, 3.0, 6), strict=True)
        ]
        engine = ClearanceEngine(obstacles, arm)
        assert engine.bodies == member.bodies
        q = rng.uniform(-math.pi, math.pi, (500, 2))
        expected = oracle_clearances(member, q, obstacles)
        worst = max(worst, float(np.max(np.abs(engine.distances(q) - expected))))
        overlapping += int(np.sum(expected[:, 1:4] < 0))
    assert overlapping > 1000
    assert worst <= 1e-8, worst
