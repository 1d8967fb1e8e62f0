"""URDFs we write are good citizens: inertias (checked against the analytic rod and cylinder),
limits, and files that yourdfpy, Pinocchio and Drake's parser load."""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from arm_plan import Arm, make_two_link_urdf
from arm_plan.robot.arm import bundled_urdfs, resolve_urdf

from conftest import assert_one_line_error


def pinocchio_link(arm: Arm, joint: int) -> tuple[float, np.ndarray, np.ndarray]:
    inertia = arm.model.inertias[joint]
    return float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia)


def test_make_urdf_writes_rod_inertias_and_limits(tmp_path):
    path = make_two_link_urdf(tmp_path / "arm.urdf", 7.0, 5.0, 0.05, mass=2.5, velocity_limit=3.0, effort_limit=40.0)
    arm = Arm(path)
    for joint, length in ((1, 7.0), (2, 5.0)):
        mass, lever, inertia = pinocchio_link(arm, joint)
        assert mass == pytest.approx(2.5)
        np.testing.assert_allclose(lever, [length / 2, 0.0, 0.0], atol=1e-12)  # the centre of the link
        rod = 2.5 * length**2 / 12  # a uniform rod about its centre, across; 0 along it
        np.testing.assert_allclose(inertia, np.diag([0.0, rod, rod]), atol=1e-12)
    np.testing.assert_allclose(arm.velocity_limit, [3.0, 3.0])
    np.testing.assert_allclose(arm.effort_limit, [40.0, 40.0])


def test_make_urdf_density_gives_a_solid_cylinder(tmp_path):
    radius, density = 0.1, 2700.0
    arm = Arm(make_two_link_urdf(tmp_path / "alu.urdf", 7.0, 5.0, radius, density=density, inertia="cylinder"))
    for joint, length in ((1, 7.0), (2, 5.0)):
        mass, _, inertia = pinocchio_link(arm, joint)
        expected_mass = density * math.pi * radius**2 * length
        assert mass == pytest.approx(expected_mass, rel=1e-12)
        across = expected_mass * (3 * radius**2 + length**2) / 12
        np.testing.assert_allclose(inertia, np.diag([expected_mass * radius**2 / 2, across, across]), rtol=1e-12)


def test_default_mass_and_the_bundled_arms():
    """The bundled arms are uniform 1 kg rods of 9 m, limits 10 rad/s and 100 N m."""
    for name in ("two_link", "two_link_r005"):
        arm = Arm(name)
        for joint in (1, 2):
            mass, lever, inertia = pinocchio_link(arm, joint)
            assert mass == 1.0
            np.testing.assert_allclose(lever, [4.5, 0.0, 0.0])
            np.testing.assert_allclose(inertia, np.diag([0.0, 81.0 / 12, 81.0 / 12]), atol=1e-12)
        np.testing.assert_allclose(arm.velocity_limit, [10.0, 10.0])
        np.testing.assert_allclose(arm.effort_limit, [100.0, 100.0])
    assert Arm("two_link").link_radii == (0.0, 0.0) and Arm("two_link_r005").link_radii == (0.05, 0.05)
    text = resolve_urdf("two_link").read_text()
    assert "Drake" in text and "two_link_r005.urdf" in text  # the file says which tool cannot load it


def test_make_urdf_output_loads_in_yourdfpy(tmp_path):
    import yourdfpy

    path = make_two_link_urdf(tmp_path / "arm.urdf", 7.0, 5.0, 0.05, mass=2.0)
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    assert set(urdf.joint_map) == {"joint1", "joint2", "tip_joint"}
    link = urdf.link_map["link1"]
    assert link.inertial.mass == pytest.approx(2.0)
    np.testing.assert_allclose(link.inertial.inertia, np.diag([0.0, 2.0 * 49 / 12, 2.0 * 49 / 12]), atol=1e-12)
    assert urdf.joint_map["joint2"].limit.velocity == 10.0 and urdf.joint_map["joint2"].limit.effort == 100.0


DRAKE_SCRIPT = textwrap.dedent("""
    import sys
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder
    for path in sys.argv[1:]:
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        Parser(plant).AddModels(path)
        plant.Finalize()
        link1 = plant.GetBodyByName("link1")
        print(plant.num_collision_geometries(), link1.default_mass(), plant.GetJointByName("joint2").velocity_upper_limits()[0])
""")


def test_make_urdf_output_loads_in_drake(tmp_path):
    """Drake's parser with a SceneGraph, in a separate process: a failed Drake check ends the
    process it runs in."""
    if importlib.util.find_spec("pydrake") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("pydrake must be installed in CI (the test extra brings it)")
        pytest.skip("pydrake is not installed here")
    written = make_two_link_urdf(tmp_path / "arm.urdf", 7.0, 5.0, 0.05, mass=3.0, velocity_limit=4.0)
    paths = [str(written), str(resolve_urdf("two_link_r005"))]
    result = subprocess.run([sys.executable, "-c", DRAKE_SCRIPT, *paths], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.split("\n")
    assert lines[0].split() == ["2", "3.0", "4.0"]  # both capsules registered, the mass and the limit read
    assert lines[1].split() == ["2", "1.0", "10.0"]


def test_make_urdf_cli_options(tmp_path, cli):
    out = tmp_path / "arm.urdf"
    result = cli(
        "make-urdf",
        "--l1",
        "7",
        "--l2",
        "5",
        "--radius",
        "0.05",
        "--mass",
        "2",
        "--inertia",
        "cylinder",
        "--velocity-limit",
        "3",
        "--effort-limit",
        "50",
        "--out",
        str(out),
    )
    assert result.code == 0, result.err
    assert "masses 2, 2 kg" in result.out
    arm = Arm(out)
    mass, _, inertia = pinocchio_link(arm, 1)
    assert mass == 2.0 and inertia[0, 0] == pytest.approx(2.0 * 0.05**2 / 2)
    np.testing.assert_allclose(arm.velocity_limit, [3.0, 3.0])
    np.testing.assert_allclose(arm.effort_limit, [50.0, 50.0])
    x = tmp_path / "x.urdf"
    assert_one_line_error(cli("make-urdf", "--l1", "7", "--l2", "5", "--mass", "1", "--density", "2", "--out", str(x)), "--density")
    assert_one_line_error(cli("make-urdf", "--l1", "7", "--l2", "5", "--density", "2700", "--out", str(x)), "--density", "--radius > 0")
    assert_one_line_error(cli("make-urdf", "--l1", "7", "--l2", "5", "--mass", "-1", "--out", str(x)), "--mass")
    assert_one_line_error(cli("make-urdf", "--l1", "7", "--l2", "5", "--velocity-limit", "0", "--out", str(x)), "--velocity-limit")
    assert not x.exists()


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (("--l1", "1e300", "--l2", "1"), ("--l1", "[1e-06, 1e+06] metres", "1e+300")),
        (("--l1", "1e-300", "--l2", "1"), ("--l1", "[1e-06, 1e+06] metres", "1e-300")),
        (("--l1", "1", "--l2", "1e154"), ("--l2", "1e+154")),
        (("--l1", "1", "--l2", "nan"), ("--l2", "nan")),
        (("--l1", "1", "--l2", "1", "--radius", "1e7"), ("--radius", "[0, 1e+06]")),
        (("--l1", "1", "--l2", "1", "--radius", "1", "--density", "1e308"), ("--density", "mass of inf kg")),
        (("--l1", "1e6", "--l2", "1", "--mass", "1e300"), ("--mass", "--l1", "infinite inertia")),
    ],
)
def test_make_urdf_refuses_values_that_overflow_or_vanish(tmp_path, cli, args, fragments):
    """Issue 23 item 4: lengths whose tip would lose the shorter link to rounding, and masses or
    inertias that overflow, are one line naming the option (never a traceback, never a temporary
    file's name), and nothing is written."""
    assert_one_line_error(cli("make-urdf", *args, "--out", str(tmp_path / "a.urdf")), *fragments)
    assert list(tmp_path.iterdir()) == []
    assert 1e6 * 1e300 / 12 * 1e6 == math.inf  # the oracle of the last case: m L^2 / 12 overflows


def test_a_urdf_make_urdf_cannot_load_is_named_by_its_target(tmp_path, monkeypatch):
    """The temporary neighbour the URDF is verified in never reaches a message."""
    from arm_plan.errors import RobotError
    from arm_plan.robot import urdf_writer

    monkeypatch.setattr(urdf_writer, "two_link_urdf_xml", lambda *a, **k: b"<robot name='x'/>")
    target = tmp_path / "arm.urdf"
    with pytest.raises(RobotError) as caught:
        urdf_writer.make_two_link_urdf(target, 1.0, 1.0)
    assert str(target) in str(caught.value) and ".tmp" not in str(caught.value) and "arm.urdf." not in str(caught.value)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# Serial arms of 2 to 8 links (issue 19)

#: sha256 of ``two_link_urdf_xml`` before the writer learnt N links (recorded from that code).
TWO_LINK_BEFORE = [
    (
        (7.0, 5.0, 0.05),
        {"mass": 2.5, "velocity_limit": 3.0, "effort_limit": 40.0},
        "bfe999be456da6e0b7820d8f0c8d0984c8031c4376f3eb61a38cda447d55ee85",
    ),
    ((7.0, 5.0, 0.1), {"density": 2700.0, "inertia": "cylinder"}, "f08236ae77eacea55b733bf597ea50832df9cff300c151ce93db175831506170"),
    (
        (0.9, 0.7, 0.5),
        {"name": "small", "joint_limits": (1.0, 2.0), "masses": (1.5, 0.25), "inertia": "cylinder"},
        "789368a9df867c03b0d91bd9d0faad63c5be27a641daaa5a7fbd5485cea7a916",
    ),
]

#: Every bundled URDF and the writer call that makes it (its leading comment aside).
BUNDLED = {
    "two_link": ((9.0, 9.0), 0.0),
    "two_link_r005": ((9, 9), 0.05),
    "three_link": ((7.0, 6.0, 5.0), 0.05),
    "four_link": ((5.0, 5.0, 4.0, 4.0), 0.05),
}


def _without_leading_comment(document: bytes) -> bytes:
    head, rest = document.split(b"\n", 1)
    assert rest.startswith(b"<!--"), "every bundled URDF says what it is in a comment"
    return head + b"\n" + rest.split(b"-->\n", 1)[1]


@pytest.mark.parametrize(("values", "options", "digest"), TWO_LINK_BEFORE)
def test_two_links_are_written_as_before(values, options, digest):
    """For two links the serial writer gives the two-link writer's bytes, and those are the bytes
    the two-link writer gave before (a digest recorded from that code)."""
    import hashlib

    from arm_plan.robot.urdf_writer import serial_urdf_xml, two_link_urdf_xml

    l1, l2, radius = values
    before = two_link_urdf_xml(l1, l2, radius, **options)
    assert hashlib.sha256(before).hexdigest() == digest
    name = options.pop("name", "two_link")
    assert serial_urdf_xml((l1, l2), radius, name, **options) == before
    if name == "two_link":
        assert serial_urdf_xml([l1, l2], radius, **options) == before  # the default name by the count


def test_every_bundled_urdf_is_the_writers_output():
    """Regenerated, every bundled URDF is byte for byte what the writer makes (comment aside), and
    the folder holds no other arm."""
    from arm_plan.robot.urdf_writer import serial_urdf_xml

    assert set(bundled_urdfs()) == set(BUNDLED)
    for name, (lengths, radius) in BUNDLED.items():
        path = resolve_urdf(name)
        assert _without_leading_comment(path.read_bytes()) == serial_urdf_xml(lengths, radius, name=name), name
        if len(lengths) > 2:
            assert f"serial_urdf_xml({tuple(lengths)!r}, {radius!r}, name={name!r})" in path.read_text()
    linked = Path(__file__).resolve().parents[2] / "urdf"  # the repository's urdf/ shows the bundled files
    assert sorted(p.name for p in linked.iterdir()) == sorted(f"{name}.urdf" for name in BUNDLED)


def _planar_chain(lengths: Sequence[float], q: np.ndarray) -> np.ndarray:
    """The test's own forward kinematics: joint axes and tip of a planar chain along +x at q = 0,
    every joint about +z: point k+1 = point k + L_k (cos theta_k, sin theta_k), theta_k = q1 + ... + qk."""
    points = [np.zeros(2)]
    theta = 0.0
    for length, angle in zip(lengths, q, strict=True):
        theta += angle
        points.append(points[-1] + length * np.array([math.cos(theta), math.sin(theta)]))
    return np.array(points)


def _rod_or_cylinder(length: float, radius: float, mass: float, kind: str) -> np.ndarray:
    """Inertia about the centre of a uniform rod along x (I = m L^2 / 12 across) or of a solid
    cylinder along x (m r^2 / 2 along, m (3 r^2 + L^2) / 12 across), kg m^2."""
    if kind == "rod":
        return np.diag([0.0, mass * length**2 / 12, mass * length**2 / 12])
    across = mass * (3 * radius**2 + length**2) / 12
    return np.diag([mass * radius**2 / 2, across, across])


class Made(NamedTuple):
    path: Path
    lengths: tuple[float, ...]
    radius: float
    masses: tuple[float, ...]
    inertia: str


RADII = (0.01, 0.05, 0.2, 0.5)


@pytest.fixture(scope="module")
def made_arms(tmp_path_factory) -> list[Made]:
    """Arms of 2..8 links, every radius of :data:`RADII`, rod and cylinder inertias, masses by
    ``mass`` or by ``density``, random lengths in [0.3, 8] m (seeded)."""
    from arm_plan.robot.urdf_writer import make_serial_urdf

    folder = tmp_path_factory.mktemp("serial")
    rng = np.random.default_rng(19)
    arms = []
    for count in range(2, 9):
        for radius in RADII:
            for kind in ("rod", "cylinder"):
                lengths = tuple(float(v) for v in np.round(rng.uniform(0.3, 8.0, count), 3))
                by_density = bool(rng.integers(2))
                if by_density:
                    masses = tuple(2700.0 * math.pi * radius**2 * length for length in lengths)
                    options = {"density": 2700.0}
                else:
                    mass = float(np.round(rng.uniform(0.5, 5.0), 2))
                    masses, options = (mass,) * count, {"mass": mass}
                path = folder / f"arm_{count}_{radius}_{kind}.urdf"
                make_serial_urdf(path, lengths, radius, inertia=kind, velocity_limit=4.0, effort_limit=60.0, **options)
                arms.append(Made(path, lengths, radius, masses, kind))
    assert len(arms) == 7 * len(RADII) * 2
    return arms


def test_every_written_arm_loads_in_pinocchio(made_arms):
    """njoints, the joint axes and tip by FK at q = 0 and at random q against the test's planar FK,
    the capsules, masses, centres of mass and inertias against the formulas, the limits."""
    import pinocchio as pin

    rng = np.random.default_rng(7)
    checked = 0
    for arm in made_arms:
        count = len(arm.lengths)
        model, collision, _ = pin.buildModelsFromUrdf(str(arm.path))
        data, geometry_data = model.createData(), collision.createData()
        assert model.njoints == count + 1 and model.nq == count
        assert list(model.names)[1:] == [f"joint{k}" for k in range(1, count + 1)]
        limits = np.array([2 * math.pi] + [math.pi] * (count - 1))
        np.testing.assert_array_equal(model.upperPositionLimit, limits)
        np.testing.assert_array_equal(model.lowerPositionLimit, -limits)
        np.testing.assert_array_equal(model.velocityLimit, [4.0] * count)
        np.testing.assert_array_equal(model.effortLimit, [60.0] * count)
        tip = model.getFrameId("tip")
        for q in [np.zeros(count), *rng.uniform(-limits, limits, (5, count))]:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.updateGeometryPlacements(model, data, collision, geometry_data)
            points = _planar_chain(arm.lengths, q)
            scale = sum(arm.lengths)
            joints = np.array([data.oMi[j].translation for j in range(1, count + 1)])
            np.testing.assert_allclose(joints[:, :2], points[:-1], rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(joints[:, 2], 0.0, atol=1e-12 * scale)
            np.testing.assert_allclose(data.oMf[tip].translation, [*points[-1], 0.0], rtol=0, atol=1e-12 * scale)
            for k, g in enumerate(collision.geometryObjects):
                assert g.parentJoint == k + 1 and type(g.geometry).__name__ == "Capsule"
                assert g.geometry.radius == arm.radius and g.geometry.halfLength == pytest.approx(arm.lengths[k] / 2, rel=1e-15)
                placement = geometry_data.oMg[k]
                np.testing.assert_allclose(placement.translation[:2], (points[k] + points[k + 1]) / 2, atol=1e-12 * scale)
                axis = (points[k + 1] - points[k]) / arm.lengths[k]  # the capsule's z axis is along its link
                np.testing.assert_allclose(placement.rotation[:2, 2], axis, atol=1e-12)
        assert len(collision.geometryObjects) == count
        for k in range(count):
            inertia = model.inertias[k + 1]
            assert inertia.mass == pytest.approx(arm.masses[k], rel=1e-15)
            np.testing.assert_allclose(inertia.lever, [arm.lengths[k] / 2, 0.0, 0.0], rtol=1e-15, atol=0)
            expected = _rod_or_cylinder(arm.lengths[k], arm.radius, arm.masses[k], arm.inertia)
            np.testing.assert_allclose(inertia.inertia, expected, rtol=1e-12, atol=1e-15 * expected.max())
        checked += 1
    assert checked == 56


def test_every_written_arm_loads_in_yourdfpy(made_arms):
    import yourdfpy

    rng = np.random.default_rng(8)
    for arm in made_arms:
        count = len(arm.lengths)
        urdf = yourdfpy.URDF.load(str(arm.path), build_scene_graph=True, load_meshes=False)
        assert urdf.actuated_joint_names == [f"joint{k}" for k in range(1, count + 1)]
        assert set(urdf.link_map) == {"base_link", "tip", *(f"link{k}" for k in range(1, count + 1))}
        q = rng.uniform(-math.pi, math.pi, count)
        urdf.update_cfg(q)
        tip = urdf.get_transform("tip", "base_link")[:3, 3]
        np.testing.assert_allclose(tip, [*_planar_chain(arm.lengths, q)[-1], 0.0], atol=1e-12 * sum(arm.lengths))
        for k in range(count):
            link = urdf.link_map[f"link{k + 1}"]
            assert link.inertial.mass == pytest.approx(arm.masses[k], rel=1e-15)
            expected = _rod_or_cylinder(arm.lengths[k], arm.radius, arm.masses[k], arm.inertia)
            np.testing.assert_allclose(link.inertial.inertia, expected, rtol=1e-12, atol=1e-15 * expected.max())
            assert link.collisions[0].geometry.cylinder.radius == arm.radius


DRAKE_CHAIN_SCRIPT = textwrap.dedent("""
    import json
    import sys
    import numpy as np
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder
    for item in json.loads(sys.stdin.read()):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        Parser(plant).AddModels(item["path"])
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link"))
        plant.Finalize()
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, np.array(item["q"]))
        tip = plant.GetFrameByName("tip").CalcPoseInWorld(context).translation()
        count = len(item["q"])
        masses = [plant.GetBodyByName(f"link{k}").default_mass() for k in range(1, count + 1)]
        print(json.dumps({"geometries": plant.num_collision_geometries(), "positions": plant.num_positions(),
                          "tip": list(tip), "masses": masses}))
""")


def test_every_written_arm_loads_in_drake(made_arms):
    """Drake's parser with a SceneGraph, in a separate process (a failed Drake check ends the
    process it runs in): N capsules, N positions, the tip at random q, the masses."""
    import json

    rng = np.random.default_rng(9)
    items = [{"path": str(arm.path), "q": rng.uniform(-math.pi, math.pi, len(arm.lengths)).tolist()} for arm in made_arms]
    result = subprocess.run(
        [sys.executable, "-c", DRAKE_CHAIN_SCRIPT], input=json.dumps(items), capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().split("\n")
    assert len(lines) == len(made_arms) == 56
    for arm, item, line in zip(made_arms, items, lines, strict=True):
        drake = json.loads(line)
        count = len(arm.lengths)
        assert drake["geometries"] == count and drake["positions"] == count
        np.testing.assert_allclose(drake["tip"], [*_planar_chain(arm.lengths, np.array(item["q"]))[-1], 0.0], atol=1e-12 * sum(arm.lengths))
        np.testing.assert_allclose(drake["masses"], arm.masses, rtol=1e-15)


def test_written_arm_reads_the_chain_and_refuses_what_is_not_one(tmp_path):
    from arm_plan.errors import RobotError
    from arm_plan.robot.urdf_writer import make_serial_urdf, written_arm

    path = make_serial_urdf(tmp_path / "arm.urdf", (3.0, 2.0, 1.5), 0.1, mass=2.0)
    assert written_arm(path) == ((3.0, 2.0, 1.5), (0.1, 0.1, 0.1), (2.0, 2.0, 2.0))
    assert b'<robot name="arm">' in path.read_bytes()  # the robot is named after the file
    moved = tmp_path / "moved.urdf"
    moved.write_text(
        path.read_text().replace('<origin xyz="2.0 0.0 0.0" rpy="0.0 0.0 0.0"/>', '<origin xyz="2.0 0.5 0.0" rpy="0.0 0.0 0.0"/>')
    )
    assert moved.read_text() != path.read_text()
    with pytest.raises(RobotError, match="not on the x axis"):
        written_arm(moved)
    with pytest.raises(RobotError, match="tip frame"):
        written_arm(_without_tip(path, tmp_path))


def _without_tip(path: Path, folder: Path) -> Path:
    """The arm of ``path`` with its ``tip`` frame renamed ``end``."""
    out = folder / "tipless.urdf"
    out.write_text(path.read_text().replace('"tip"', '"end"'))
    return out


@pytest.mark.parametrize(
    ("lengths", "options", "fragments"),
    [
        ((1.0,), {}, ("--lengths gives 1 link length:", "2 to 8 links")),
        ((1.0,) * 9, {}, ("--lengths gives 9 link lengths", "2 to 8 links")),
        ((1.0, 0.0, 1.0), {}, ("--lengths value 2 (link2)", "[1e-06, 1e+06] metres", "got 0.0")),
        ((1.0, 1.0, math.nan), {}, ("--lengths value 3 (link3)", "nan")),
        ((1.0, 1.0, 2e6), {}, ("--lengths value 3 (link3)", "2000000.0")),
        ((1e6, 1.0, 1.0), {"mass": 1e300}, ("--mass and --lengths give link1 an infinite inertia",)),
        ((1.0, 1.0, 1.0), {"joint_limits": (1.0, 1.0)}, ("joint limits must be 3",)),
        ((1.0, 1.0, 1.0), {"masses": (1.0, 1.0)}, ("link masses must be 3",)),
    ],
)
def test_serial_writer_refuses_bad_values(lengths, options, fragments):
    from arm_plan.errors import RobotError
    from arm_plan.robot.urdf_writer import serial_urdf_xml

    with pytest.raises(RobotError) as caught:
        serial_urdf_xml(lengths, **options)
    for fragment in fragments:
        assert fragment in str(caught.value)
