"""The arm: URDF loading checks, Pinocchio Jacobian and FK, analytic IK, make-urdf."""

from __future__ import annotations

import math

import coal
import numpy as np
import pytest

from arm_plan import Arm, RobotError, UnreachableError, make_two_link_urdf
from arm_plan.robot.arm import bundled_urdfs
from urdf_family import write_family

from conftest import assert_one_line_error, run_process


def two_link_text() -> str:
    from arm_plan.robot.arm import resolve_urdf

    return resolve_urdf("two_link").read_text()


def without_element(text: str, opening: str, tag: str) -> str:
    """``text`` with the element starting at ``opening`` (up to its closing ``</tag>``) cut out."""
    start = text.index(opening)
    end = text.index(f"</{tag}>", start) + len(f"</{tag}>")
    return text[:start] + text[end:]


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    folder = tmp_path_factory.mktemp("arms")
    return {(l1, l2): Arm(make_two_link_urdf(folder / f"arm_{l1}_{l2}.urdf", l1, l2)) for l1, l2 in ((9.0, 9.0), (7.0, 5.0), (12.0, 4.0))}


@pytest.fixture(scope="module")
def family_arms(tmp_path_factory):
    """Arms whose base is moved and turned, or whose joint1 turns about -z (tests/urdf_family.py)."""
    paths = write_family(tmp_path_factory.mktemp("family"))
    return {name: Arm(paths[name]) for name in ("moved_base", "shapes", "short")}


def test_bundled_two_link_loads_with_capsules():
    assert "two_link" in bundled_urdfs()
    arm = Arm("two_link")
    assert arm.link_lengths == (9.0, 9.0)
    assert arm.link_radii == (0.0, 0.0)
    assert arm.reach == 18.0 and arm.min_reach == 0.0
    np.testing.assert_allclose(arm.base, [0.0, 0.0])
    geometries = [g for g in arm.collision_model.geometryObjects]
    assert len(geometries) == 2
    for g in geometries:
        assert isinstance(g.geometry, coal.Capsule), type(g.geometry)  # not a flat-ended Cylinder
        assert 2 * g.geometry.halfLength == pytest.approx(9.0)
    assert len(arm.visual_model.geometryObjects) >= 2  # something for meshcat to show


def test_wrong_capsule_name_is_caught(tmp_path, cli):
    """A <collision_checking> capsule naming no collision would load the cylinder flat-ended."""
    bad = tmp_path / "flat.urdf"
    bad.write_text(two_link_text().replace('capsule name="link1_capsule"', 'capsule name="link1_typo"'))
    with pytest.raises(RobotError, match="names no <collision> of the link"):
        Arm(bad)
    assert_one_line_error(cli("plan", "--robot", str(bad)), "link 'link1'", "link1_typo")


def test_missing_collision_is_caught(tmp_path):
    bad = tmp_path / "none.urdf"
    text = without_element(two_link_text(), '<collision name="link2_capsule">', "collision")
    bad.write_text(text.replace('<capsule name="link2_capsule"/>', ""))
    with pytest.raises(RobotError, match="joint 'joint2' moves no collision geometry"):
        Arm(bad)


def test_bare_capsule_tag_is_caught(tmp_path, cli):
    text = two_link_text()
    text = text.replace('<cylinder radius="0.0" length="9.0"/>', '<capsule radius="0.0" length="9.0"/>', 1)
    bad = tmp_path / "bare.urdf"
    bad.write_text(text)
    with pytest.raises(RobotError, match="<capsule> inside <geometry>"):
        Arm(bad)
    assert_one_line_error(cli("plan", "--robot", str(bad)), "<capsule>")


def test_missing_and_not_xml(tmp_path, cli):
    with pytest.raises(RobotError, match="not found"):
        Arm(tmp_path / "missing.urdf")
    assert_one_line_error(cli("plan", "--robot", str(tmp_path / "missing.urdf")), "not found", "two_link")
    junk = tmp_path / "junk.urdf"
    junk.write_text("this is not <xml")
    with pytest.raises(RobotError, match="not XML"):
        Arm(junk)
    assert_one_line_error(cli("plan", "--robot", str(junk)), "not XML")


def test_one_revolute_joint_is_rejected(tmp_path, cli):
    text = without_element(two_link_text(), '<joint name="joint2"', "joint")
    text = text.replace('<parent link="link2"/>', '<parent link="link1"/>')  # the tip hangs off link1
    bad = tmp_path / "one.urdf"
    bad.write_text(without_element(text, '<link name="link2">', "link"))
    with pytest.raises(RobotError, match="a chain of 2 to 8 revolute joints"):
        Arm(bad)
    assert_one_line_error(cli("plan", "--robot", str(bad)), "2 to 8 revolute joints")


def test_missing_tip_frame_lists_the_frames():
    with pytest.raises(RobotError, match=r"the frames are .*link2"):
        Arm("two_link", tip_frame="hand")


def test_jacobian_matches_finite_differences_of_pinocchio_fk(arms, family_arms):
    rng = np.random.default_rng(0)
    h = 1e-6
    for arm in (*arms.values(), *family_arms.values()):
        for q in rng.uniform(-3, 3, size=(50, 2)):
            jacobian = arm.jacobian(q)
            fd = np.column_stack(
                [(arm.forward_kinematics(q + h * e)[1] - arm.forward_kinematics(q - h * e)[1]) / (2 * h) for e in np.eye(2)]
            )
            np.testing.assert_allclose(jacobian, fd, atol=1e-6)
            np.testing.assert_allclose(arm.jacobians(q), jacobian, atol=1e-12)


@pytest.mark.parametrize("elbow", [1, -1])
def test_ik_then_pinocchio_fk_residual(arms, elbow):
    rng = np.random.default_rng(1 if elbow > 0 else 2)
    for (l1, l2), arm in arms.items():
        r = rng.uniform(abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3, 500)
        angle = rng.uniform(-math.pi, math.pi, 500)
        points = np.stack([r * np.cos(angle), r * np.sin(angle)], axis=1)
        q = np.vstack([arm.inverse_kinematics(p, elbow) for p in points])
        residual = max(np.linalg.norm(arm.forward_kinematics(qi)[1] - p) for qi, p in zip(q, points, strict=True))
        assert residual <= 1e-9
        assert np.all(np.sign(q[:, 1]) == elbow)
        np.testing.assert_allclose(arm.positions(q)[1], points, atol=1e-9)


def test_joint_velocities_follow_the_trajectory():
    from arm_plan.trajectory.polynomial import Trajectory

    arm = Arm("two_link")
    trajectory = Trajectory.through([[2, 5], [5, 8], [14, 7]], [3, 5])
    t = np.linspace(0.1, 7.9, 200)
    q = arm.inverse_kinematics(trajectory.position(t), 1, t)
    qdot = arm.joint_velocities(q, trajectory.velocity(t))
    h = 1e-6
    fd = (arm.inverse_kinematics(trajectory.position(t + h), 1) - arm.inverse_kinematics(trajectory.position(t - h), 1)) / (2 * h)
    np.testing.assert_allclose(qdot, fd, atol=1e-6)


def test_unreachable_names_time_and_point():
    arm = Arm("two_link")
    with pytest.raises(UnreachableError) as info:
        arm.inverse_kinematics(np.array([[1.0, 1.0], [20.0, 0.0]]), 1, times=np.array([0.0, 0.5]))
    assert "t = 0.5 s" in str(info.value) and "(20, 0)" in str(info.value)
    assert info.value.time == 0.5 and info.value.point == (20.0, 0.0)
    with pytest.raises(UnreachableError, match="singular"):
        arm.inverse_kinematics(np.array([18.0, 0.0]), 1)
    with pytest.raises(UnreachableError, match="singular"):
        arm.inverse_kinematics(np.array([0.0, 0.0]), 1)


def test_joint_limits_are_honoured(tmp_path):
    from arm_plan.robot.urdf_writer import two_link_urdf_xml

    path = tmp_path / "tight.urdf"
    path.write_bytes(two_link_urdf_xml(9, 9, joint_limits=(1.0, math.pi)))
    arm = Arm(path)
    assert arm.upper[0] == pytest.approx(1.0)
    with pytest.raises(UnreachableError, match="outside its limits"):
        arm.inverse_kinematics(np.array([-5.0, 1.0]), 1)


def test_make_urdf_cli(tmp_path, cli):
    out = tmp_path / "arm_7_5.urdf"
    result = cli("make-urdf", "--l1", "7", "--l2", "5", "--radius", "0.05", "--out", str(out))
    assert result.code == 0, result.err
    arm = Arm(out)
    assert arm.link_lengths == pytest.approx((7.0, 5.0)) and arm.link_radii == pytest.approx((0.05, 0.05))
    assert_one_line_error(cli("make-urdf", "--l1", "-1", "--l2", "5", "--out", str(tmp_path / "x.urdf")), "--l1")
    assert not (tmp_path / "x.urdf").exists()
    assert_one_line_error(cli("make-urdf", "--l1", "7", "--l2", "5", "--out", str(tmp_path / "no" / "x.urdf")), "does not exist")


def random_reachable(arm, count, rng):
    """Tip points at random distances strictly inside the arm's annulus, all around its base."""
    r = rng.uniform(arm.min_reach + 1e-3, arm.reach - 1e-3, count)
    angle = rng.uniform(-math.pi, math.pi, count)
    return arm.base + np.stack([r * np.cos(angle), r * np.sin(angle)], axis=1)


@pytest.mark.parametrize("elbow", [1, -1])
def test_batch_ik_solves_unordered_points_each_on_its_own(arms, family_arms, elbow):
    """1,000 unordered reachable points in one call: every one solved, within the limits, with the
    requested elbow, and Pinocchio's forward kinematics puts the tip back within 1e-9 m."""
    rng = np.random.default_rng(7 if elbow > 0 else 8)
    for arm in (arms[(9.0, 9.0)], arms[(7.0, 5.0)], *family_arms.values()):
        points = random_reachable(arm, 1000, rng)
        q = arm.inverse_kinematics(points, elbow)
        assert q.shape == (1000, 2)
        assert np.all((q >= arm.lower) & (q <= arm.upper))
        assert np.all(arm.elbow_sign_of(q) == elbow)
        residual = max(float(np.linalg.norm(arm.forward_kinematics(qi)[1] - p)) for qi, p in zip(q, points, strict=True))
        assert residual <= 1e-9, residual
        for i in range(0, 1000, 97):  # the same answer as the point alone
            np.testing.assert_allclose(arm.inverse_kinematics(points[i], elbow)[0], q[i], atol=1e-12)


def test_sixty_random_points_in_one_call(arms):
    """The issue's case: 60 random reachable points, one call, each point checked by FK."""
    arm = arms[(9.0, 9.0)]
    for seed in range(60):
        points = random_reachable(arm, 60, np.random.default_rng(100 + seed))
        q = arm.inverse_kinematics(points, 1)
        np.testing.assert_allclose(arm.positions(q)[1], points, atol=1e-9)


def test_time_series_ik_is_a_continuous_joint_path(arms):
    """A tip path around the base through the -x axis (where atan2 jumps by 2 pi): with times the
    joint path is continuous and still in the limits; the times may come in any order."""
    arm = arms[(9.0, 9.0)]
    t = np.linspace(0.0, 1.0, 401)
    angle = 2.0 + 2.5 * t  # from 2 rad to 4.5 rad: crosses pi
    points = 12.0 * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    q = arm.inverse_kinematics(points, 1, t)
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.05
    np.testing.assert_allclose(arm.positions(q)[1], points, atol=1e-9)
    shuffled = np.random.default_rng(0).permutation(t.size)
    np.testing.assert_allclose(arm.inverse_kinematics(points[shuffled], 1, t[shuffled]), q[shuffled], atol=1e-12)
    np.testing.assert_allclose(arm.inverse_kinematics(points, 1, continuous=True), q, atol=1e-12)
    each = arm.inverse_kinematics(points, 1)  # unordered: each in [-pi, pi), so the path jumps
    assert np.max(np.abs(np.diff(each[:, 0]))) > 6.0
    np.testing.assert_allclose(arm.positions(each)[1], points, atol=1e-9)


def test_axis_signs_and_base_pose(family_arms):
    """joint1 about -z turns the arm clockwise; a moved base moves and turns it (oracle: planar FK)."""
    shapes, moved = family_arms["shapes"], family_arms["moved_base"]
    assert shapes.axis_signs == (-1, 1) and moved.axis_signs == (1, 1)
    q = np.array([0.3, 0.4])
    np.testing.assert_allclose(shapes.positions(q)[0], 9.0 * np.array([math.cos(-0.3), math.sin(-0.3)]), atol=1e-12)
    np.testing.assert_allclose(
        moved.positions(q)[1],
        np.array([2.0, -1.0]) + 9.0 * np.array([math.cos(1.0), math.sin(1.0)]) + 9.0 * np.array([math.cos(1.4), math.sin(1.4)]),
        atol=1e-12,
    )


def test_a_bundled_urdf_can_be_named_with_its_suffix(cli):
    assert Arm("two_link.urdf").urdf_path == Arm("two_link").urdf_path
    result = cli("clearance", "report-task3", "--robot", "two_link.urdf", "--elbow", "1", "--dt", "0.01")
    assert result.code == 3 and "elbow +1" in result.out, result.err  # loaded; the waypoints as given are not clear
    assert_one_line_error(cli("clearance", "report-task3", "--robot", "no_such_arm.urdf"), "not found", "two_link")


def test_a_bad_urdf_prints_one_line_on_stderr(tmp_path):
    """urdfdom writes its own messages to the C-level stderr: they must not reach the terminal (a
    separate process, so that file descriptor 2 is the real one)."""
    bad = tmp_path / "broken.urdf"
    bad.write_text(two_link_text().replace('<child link="link2"/>', '<child link="no_such_link"/>'))
    result = run_process("clearance", "report-task3", "--robot", str(bad))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and "no_such_link" in lines[0], lines[0]


def test_limits_are_read_from_the_urdf(tmp_path, family_arms):
    arm = Arm("two_link")
    np.testing.assert_allclose(arm.velocity_limit, [10.0, 10.0])
    np.testing.assert_allclose(arm.effort_limit, [100.0, 100.0])
    np.testing.assert_allclose(arm.lower, [-2 * math.pi, -math.pi])
    path = tmp_path / "nolimits.urdf"
    path.write_text(two_link_text().replace('effort="100.0" velocity="10.0"', 'effort="0" velocity="0"'))
    assert np.all(np.isnan(Arm(path).velocity_limit)) and np.all(np.isnan(Arm(path).effort_limit))


def test_a_missing_visual_mesh_does_not_stop_planning(tmp_path):
    """Real URDFs draw links with package:// meshes: collisions and kinematics need none of them."""
    path = tmp_path / "visual.urdf"
    path.write_text(
        two_link_text().replace(
            '<link name="link1">', '<link name="link1"><visual><geometry><mesh filename="package://no_such/link1.stl"/></geometry></visual>'
        )
    )
    arm = Arm(path)
    assert [b.name for b in arm.collision_bodies] == ["link1", "link2"]
    assert len(arm.visual_model.geometryObjects) == 2  # the viewers draw the collision shapes instead


def test_arms_of_n_joints_refuse_what_the_planar_chain_cannot_be(tmp_path, cli):
    from chain_family import Chain, chain_urdf

    nine = Chain(lengths=(1.0,) * 9).write(tmp_path)
    with pytest.raises(RobotError, match=r"need a chain of 2 to 8 revolute joints about z; found 9"):
        Arm(nine)
    assert_one_line_error(cli("plan", "--robot", str(nine)), "2 to 8 revolute joints", "found 9")
    text = chain_urdf(Chain(lengths=(3.0, 2.0, 1.0)))
    tree = tmp_path / "tree.urdf"
    tree.write_text(
        text.replace(
            '<joint name="joint3" type="revolute"><parent link="link2"/>', '<joint name="joint3" type="revolute"><parent link="link1"/>'
        )
    )
    with pytest.raises(RobotError, match=r"joint 'joint3' must be a child of joint 'joint2': the arm must be one serial chain, not a tree"):
        Arm(tree)
    for kind, fragment in (("prismatic", "a prismatic joint"), ("continuous", "a continuous joint")):
        bad = tmp_path / f"{kind}.urdf"
        bad.write_text(text.replace('<joint name="joint3" type="revolute">', f'<joint name="joint3" type="{kind}">'))
        with pytest.raises(RobotError, match=fragment):
            Arm(bad)
    tilted = tmp_path / "tilted.urdf"
    last = text.rindex('<axis xyz="0 0 1"/>')  # joint3's axis
    tilted.write_text(text[:last] + '<axis xyz="0 1 0"/>' + text[last + len('<axis xyz="0 0 1"/>') :])
    with pytest.raises(RobotError, match=r"joint 'joint3' turns about .* not about \+z or -z"):
        Arm(tilted)
