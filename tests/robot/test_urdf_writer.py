"""URDFs we write are good citizens: inertias (checked against the analytic rod and cylinder),
limits, and files that yourdfpy, Pinocchio and Drake's parser load."""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from arm_plan import Arm, make_two_link_urdf
from arm_plan.robot.arm import resolve_urdf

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
