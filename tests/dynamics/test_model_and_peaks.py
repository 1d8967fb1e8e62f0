"""Joint motion, torques, continuous peaks and the limits reporting, against independent oracles.

Oracles written here: finite differences of the arm's IK (q̇, q̈), a Newton-Euler derivation of the
planar two-link arm from the test URDF's own numbers (torques), dense sampling every 1e-5 s (peaks).
"""

from __future__ import annotations

import itertools
import json
import math
import warnings

import numpy as np
import pytest

from arm_plan.dynamics import PlanarModel, joint_motion, joint_motion_pinocchio, joint_profile, torques, torques_rnea
from arm_plan.errors import ScenarioError, UnreachableError
from arm_plan.io.scenario_file import load_scenario, parse_scenario
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits
from arm_plan.trajectory.polynomial import Trajectory
from inertial_urdf import ArmSpec, rpy_matrix, write_urdf

from conftest import assert_one_line_error

ROTATED = ArmSpec(base_xyz=(1.0, -2.0, 0.0), base_yaw=0.3, elbow_yaw=-0.4)
HORIZONTAL, VERTICAL = (0.0, 0.0, -9.81), (0.0, -9.81, 0.0)


@pytest.fixture(scope="module")
def urdfs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("inertial")
    return {"plain": write_urdf(folder / "plain.urdf"), "rotated": write_urdf(folder / "rotated.urdf", ROTATED)}


# ---------------------------------------------------------------------------------------------
# Newton-Euler oracle, from the ArmSpec numbers (not from Pinocchio, not from arm_plan)


def _rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _cross(r: np.ndarray, f: np.ndarray) -> float:
    return float(r[0] * f[1] - r[1] * f[0])


def newton_euler(spec: ArmSpec, q, qd, qdd, gravity) -> np.ndarray:
    """Joint torques of one configuration: Newton's and Euler's laws, link 2 first, then link 1."""
    g = np.asarray(gravity[:2], dtype=float)
    b = np.asarray(spec.base_xyz[:2], dtype=float)
    theta1 = spec.base_yaw + q[0]  # link frames' angles about z
    theta2 = theta1 + spec.elbow_yaw + q[1]
    w1, w2 = qd[0], qd[0] + qd[1]
    a1, a2 = qdd[0], qdd[0] + qdd[1]
    perp = np.array([[0.0, -1.0], [1.0, 0.0]])

    def accel(r: np.ndarray, w: float, a: float) -> np.ndarray:  # of a point at r from a pivot at rest-acceleration
        return a * perp @ r - w**2 * r

    r_e = _rot(theta1) @ np.array([spec.l1, 0.0])
    r_c1 = _rot(theta1) @ np.array(spec.links[0].com[:2])
    r_c2 = _rot(theta2) @ np.array(spec.links[1].com[:2])
    e = b + r_e
    c1, c2 = b + r_c1, e + r_c2
    acc_e = accel(r_e, w1, a1)
    acc_c1 = accel(r_c1, w1, a1)
    acc_c2 = acc_e + accel(r_c2, w2, a2)
    m1, m2 = spec.links[0].mass, spec.links[1].mass
    i1, i2 = (link.tensor()[2, 2] for link in spec.links)  # about the vertical axis through the COM
    f2 = m2 * (acc_c2 - g)  # force of link 1 on link 2 at the elbow
    tau2 = i2 * a2 + _cross(c2 - e, f2)
    f1 = f2 + m1 * (acc_c1 - g)  # force of the base on link 1
    tau1 = i1 * a1 + tau2 + _cross(c1 - b, f1) + _cross(e - c1, f2)
    return np.array([tau1, tau2])


def test_oracle_inertia_tensor_rotation_is_a_rotation():
    link = ArmSpec().links[0]
    assert np.allclose(rpy_matrix(*link.rpy) @ rpy_matrix(*link.rpy).T, np.eye(3))
    assert np.isclose(np.trace(link.tensor()), link.inertia[0] + link.inertia[3] + link.inertia[5])


@pytest.mark.parametrize("which", ["plain", "rotated"])
@pytest.mark.parametrize("gravity", [HORIZONTAL, VERTICAL, (2.0, -9.0, 3.0)])
def test_torques_match_newton_euler(urdfs, which, gravity):
    spec = ROTATED if which == "rotated" else ArmSpec()
    arm = Arm(urdfs[which])
    planar = PlanarModel.from_arm(arm)
    rng = np.random.default_rng(7)
    q = rng.uniform(-3, 3, (40, 2))
    qd = rng.normal(0, 2, (40, 2))
    qdd = rng.normal(0, 3, (40, 2))
    expected = np.array([newton_euler(spec, *row, gravity) for row in zip(q, qd, qdd, strict=True)])
    scale = np.abs(expected).max(axis=0)
    for got in (torques(planar, q, qd, qdd, gravity), torques_rnea(arm, q, qd, qdd, gravity)):
        assert np.max(np.abs(got - expected) / scale) < 1e-9
    # each configuration on its own too (relative to its own size): the test is not hiding small ones
    rel = np.abs(torques(planar, q, qd, qdd, gravity) - expected) / np.maximum(np.abs(expected), 1e-3)
    assert np.max(rel) < 1e-9


def test_horizontal_arm_at_rest_feels_no_gravity_torque_but_vertical_does(urdfs):
    arm = Arm(urdfs["plain"])
    planar = PlanarModel.from_arm(arm)
    q = np.array([[0.0, 0.0], [0.7, -0.3]])
    zero = np.zeros_like(q)
    assert np.allclose(torques(planar, q, zero, zero, HORIZONTAL), 0.0, atol=1e-12)
    vertical = torques(planar, q, zero, zero, VERTICAL)
    spec = ArmSpec()
    # arm straight along +x: joint 2 holds m2 g x_c2, joint 1 adds m1 g x_c1 + m2 g (l1 + x_c2) (y-offsets: no lever)
    m1, m2 = spec.links[0].mass, spec.links[1].mass
    x1, x2 = spec.links[0].com[0], spec.links[1].com[0]
    assert vertical[0, 1] == pytest.approx(9.81 * m2 * x2, rel=1e-12)
    assert vertical[0, 0] == pytest.approx(9.81 * (m1 * x1 + m2 * (spec.l1 + x2)), rel=1e-12)
    # the model's gravity is left as it was
    assert np.allclose(arm.model.gravity.linear, [0, 0, -9.81])
    torques_rnea(arm, q, zero, zero, VERTICAL)
    assert np.allclose(arm.model.gravity.linear, [0, 0, -9.81])


def _wavy_trajectory(base: np.ndarray) -> Trajectory:
    knots = base + np.array([[10.0, 3.0], [6.0, 9.0], [-4.0, 11.0], [-9.0, 2.0]])
    velocities = np.array([[0.0, 0.0], [-1.5, 1.0], [-2.0, -0.5], [0.0, 0.0]])
    accelerations = np.array([[0.0, 0.0], [0.3, -0.4], [0.5, 0.2], [0.0, 0.0]])
    return Trajectory.through(knots, [2.0, 2.5, 1.5], np.stack([velocities, accelerations]))


@pytest.mark.parametrize("elbow", [1, -1])
def test_joint_rates_match_finite_differences_of_ik(urdfs, elbow):
    arm = Arm(urdfs["rotated"])
    planar = PlanarModel.from_arm(arm)
    trajectory = _wavy_trajectory(arm.base)
    knots = trajectory.knots
    times = np.concatenate([np.linspace(a + 0.01, b - 0.01, 15) for a, b in itertools.pairwise(knots)])
    motion = joint_motion(planar, elbow, trajectory.position(times), trajectory.velocity(times), trajectory.acceleration(times))
    # q itself: the closed form reproduces the arm's IK (modulo whole turns)
    q_ik = arm.inverse_kinematics(trajectory.position(times), elbow, times)
    assert np.allclose(np.angle(np.exp(1j * (motion.q - q_ik))), 0.0, atol=1e-12)
    for h, what, tolerance in ((1e-5, "qdot", 1e-8), (1e-4, "qddot", 1e-6)):
        stacked = np.stack([times - h, times, times + h])
        q = arm.inverse_kinematics(trajectory.position(stacked.T.reshape(-1)), elbow).reshape(-1, 3, 2)
        q = np.unwrap(q, axis=1)
        if what == "qdot":
            fd = (q[:, 2] - q[:, 0]) / (2 * h)
            got = motion.qdot
        else:
            fd = (q[:, 2] - 2 * q[:, 1] + q[:, 0]) / h**2
            got = motion.qddot
        assert np.max(np.abs(got - fd)) < tolerance * max(1.0, float(np.abs(fd).max())), what


def test_closed_form_matches_pinocchio_jacobian_and_its_time_variation(urdfs):
    arm = Arm(urdfs["rotated"])
    planar = PlanarModel.from_arm(arm)
    rng = np.random.default_rng(3)
    angle = rng.uniform(-np.pi, np.pi, 200)
    radius = rng.uniform(1.0, 17.5, 200)
    points = arm.base + np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    v, a = rng.normal(size=(200, 2)), rng.normal(size=(200, 2))
    for elbow in (1, -1):
        motion = joint_motion(planar, elbow, points, v, a)
        qdot, qddot = joint_motion_pinocchio(arm, motion.q, v, a)
        assert np.allclose(motion.qdot, qdot, rtol=1e-9, atol=1e-11)
        assert np.allclose(motion.qddot, qddot, rtol=1e-9, atol=1e-11)


# ---------------------------------------------------------------------------------------------
# Peaks over the continuous trajectory against dense sampling


def _dense(arm: Arm, trajectory: Trajectory, elbow: int, gravity, dt: float = 1e-5) -> np.ndarray:
    """(n, 3, 2) |qdot|, |qddot|, |tau| every dt seconds (global-time evaluation), in chunks."""
    planar = PlanarModel.from_arm(arm)
    times = np.arange(0.0, trajectory.duration, dt)
    times = np.append(times, trajectory.duration)
    best = np.zeros((3, 2))
    for chunk in np.array_split(times, max(1, times.size // 100_000)):
        m = joint_motion(planar, elbow, trajectory.position(chunk), trajectory.velocity(chunk), trajectory.acceleration(chunk))
        tau = torques(planar, m.q, m.qdot, m.qddot, gravity)
        values = np.abs(np.stack([m.qdot, m.qddot, tau], axis=1))
        best = np.maximum(best, values.max(axis=0))
    # Accelerations jump at knots: both one-sided limits at every knot count (segment k - 1 and
    # segment k at knot k); the samples above only come within dt of a knot.
    knots = trajectory.knots[1:-1]
    if knots.size:
        k = np.arange(knots.size)
        for segment in (k, k + 1):
            side = [np.stack([axis.in_segment(segment, knots, d) for axis in (trajectory.x, trajectory.y)], axis=-1) for d in (0, 1, 2)]
            m = joint_motion(planar, elbow, *side)
            tau = torques(planar, m.q, m.qdot, m.qddot, gravity)
            best = np.maximum(best, np.abs(np.stack([m.qdot, m.qddot, tau], axis=1)).max(axis=0))
    return best


@pytest.mark.parametrize("scenario", ["report-task3", "quintic-task3"])
def test_peaks_are_the_continuous_maxima(urdfs, scenario):
    from arm_plan.planner import plan

    arm = Arm(urdfs["plain"])
    result = plan(load_scenario(scenario), arm)
    for gravity in (HORIZONTAL, VERTICAL):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            profile = joint_profile(arm, result.trajectory, result.elbow, gravity)
        dense = _dense(arm, result.trajectory, result.elbow, gravity)
        assert np.all(profile.peaks >= dense * (1 - 1e-12)), (profile.peaks, dense)
        assert np.all(profile.peaks <= dense * (1 + 1e-6)), (profile.peaks, dense)
        # the reported time is where the peak is
        planar = PlanarModel.from_arm(arm)
        t = profile.peak_times
        for c in range(3):
            for j in range(2):
                m = joint_motion(planar, result.elbow, *(result.trajectory.evaluate(t[c, j], d)[np.newaxis] for d in range(3)))
                value = [m.qdot, m.qddot, torques(planar, m.q, m.qdot, m.qddot, gravity)][c][0, j]
                if c == 0 or not np.any(np.isclose(t[c, j], result.trajectory.knots[1:-1])):  # jumps at knots
                    assert abs(value) == pytest.approx(profile.peaks[c, j], rel=1e-9)


def test_coarse_sampling_still_finds_the_peak_between_samples(urdfs):
    """With 8 samples per segment the refinement (not the samples) must find the maxima."""
    from arm_plan.planner import plan

    arm = Arm(urdfs["plain"])
    result = plan(load_scenario("report-task3"), arm)
    coarse = joint_profile(arm, result.trajectory, result.elbow, VERTICAL, samples=8)
    dense = _dense(arm, result.trajectory, result.elbow, VERTICAL)
    assert np.allclose(coarse.peaks[0], dense[0], rtol=1e-6)  # speeds peak inside segments


def test_singularity_is_reported_with_its_time_not_divided_by(urdfs):
    arm = Arm(urdfs["plain"])  # base at the origin, reach 18 m
    # out to full stretch, stop there at t = 1 s, and back: the elbow angle has a corner there
    radial = Trajectory.through(np.array([[10.0, 0.0], [18.0, 0.0], [10.0, 0.0]]), [1.0, 1.0])
    # a line tangent to the reach circle is out of reach except at its middle
    tangent = Trajectory.through(np.array([[18.0, -1.0], [18.0, 1.0]]), [2.0])
    for trajectory, when in ((radial, 1.0), (tangent, None)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            profile = joint_profile(arm, trajectory, 1, VERTICAL)
        assert profile.singular_time is not None
        if when is not None:
            assert profile.singular_time == pytest.approx(when, abs=1e-9)
        assert not profile.within_limits
        assert math.isinf(profile.peaks[1].max())
    # a calm path: no flag, finite peaks
    calm = Trajectory.through(np.array([[12.0, -1.0], [12.0, 1.0]]), [2.0])
    profile = joint_profile(arm, calm, 1, VERTICAL)
    assert profile.singular_time is None and np.all(np.isfinite(profile.peaks))


# ---------------------------------------------------------------------------------------------
# Limits: URDF, scenario overrides, bad input


def _scenario_text(robot: str, extra: str = "") -> str:
    return f"""
robot = "{robot}"
durations = [3.0, 5.0]
{extra}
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


def test_scenario_reads_gravity_and_limits():
    s = parse_scenario(
        {
            "waypoints": [{"position": [0, 1]}, {"position": [1, 1]}],
            "durations": [1.0],
            "gravity": [0, -9.81, 0],
            "limits": {"velocity": [2, 3.5], "effort": [10, 20]},
        }
    )
    assert s.gravity == (0.0, -9.81, 0.0)
    assert s.limits == Limits(velocity=(2.0, 3.5), effort=(10.0, 20.0))
    default = parse_scenario({"waypoints": [{"position": [0, 1]}, {"position": [1, 1]}], "durations": [1.0]})
    assert default.gravity == (0.0, 0.0, -9.81) and default.limits is None


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        ("[limits]\nvelocity = [2.0, -1.0]", ("limits.velocity[1]", "> 0")),
        ("[limits]\neffort = [0.0, 10.0]", ("limits.effort[0]", "> 0")),
        ("[limits]\nacceleration = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]", ("limits.acceleration", "2 to 8 numbers", "got 9")),
        ("[limits]\nacceleration = [1.0]", ("limits.acceleration", "2 to 8 numbers", "got 1")),
        ("[limits]\nvelocty = [1.0, 2.0]", ("velocty", "did you mean 'velocity'")),
        ('[limits]\neffort = ["a", 1.0]', ("limits.effort[0]", "number")),
        ("gravity = [0.0, -9.81]", ("gravity", "3 numbers")),
        ('gravity = "down"', ("gravity", "3 numbers")),
        ("limits = 3", ("limits", "table")),
        ("gravty = [0.0, 0.0, -9.81]", ("gravty", "did you mean 'gravity'")),
    ],
)
def test_bad_limits_and_gravity_exit_2_with_one_line(cli, tmp_path, urdfs, extra, fragments):
    path = tmp_path / "bad.toml"
    text = _scenario_text(str(urdfs["plain"]), "" if extra.startswith("[limits]") else extra)
    if extra.startswith("[limits]"):
        text = text.replace("\n[[waypoints]]", f"\n{extra}\n\n[[waypoints]]", 1)
    path.write_text(text)
    with pytest.raises(ScenarioError):
        load_scenario(path)
    assert_one_line_error(cli("plan", str(path)), *fragments)


def test_limits_dataclass_validates_directly():
    with pytest.raises(ScenarioError, match=r"limits\.velocity"):
        Limits(velocity=(1.0,))  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="gravity"):
        parse_scenario({"waypoints": [{"position": [0, 1]}, {"position": [1, 1]}], "durations": [1.0], "gravity": [0, 0, math.inf]})


# ---------------------------------------------------------------------------------------------
# Plan outputs: limits line, JSON joints, CSV columns


def test_plan_outputs_joints(cli, tmp_path, urdfs):
    scenario = tmp_path / "vertical.toml"
    # joint 2's effort limit is the tight one by far
    scenario.write_text(
        _scenario_text(str(urdfs["plain"]), "gravity = [0.0, -9.81, 0.0]\n").replace(
            "\n[[waypoints]]", "\n[limits]\neffort = [1e6, 80.0]\n\n[[waypoints]]", 1
        )
    )
    out, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    result = cli("plan", str(scenario), "--out", str(out), "--csv", str(csv))
    assert result.code == 0, result.err
    line = next(x for x in result.out.splitlines() if x.strip().startswith("limits"))
    assert "worst joint2 torque" in line and "BEYOND limits" in line
    joints = json.loads(out.read_text())["joints"]
    for key in (
        "names",
        "peak_velocity",
        "peak_velocity_time",
        "peak_acceleration",
        "peak_effort",
        "velocity_limit",
        "acceleration_limit",
        "effort_limit",
        "within_limits",
        "time_scale",
    ):
        assert key in joints
    assert joints["names"] == ["joint1", "joint2"]
    assert joints["acceleration_limit"] == [None, None] and joints["effort_limit"] == [1e6, 80.0]
    assert joints["velocity_limit"] == [2.0, 3.0] and joints["within_limits"] is False and joints["time_scale"] == 1.0
    assert joints["peak_effort"][1] > 80.0
    rows = csv.read_text().splitlines()
    header = rows[0].split(",")
    at = header.index("min_clearance")
    assert header[at + 1 : at + 7] == ["dq1", "dq2", "ddq1", "ddq2", "tau1", "tau2"]
    table = np.array([[float(v) for v in row.split(",")] for row in rows[1:]])
    t, q, dq = table[:, 0], table[:, 3:5], table[:, at + 1 : at + 3]
    # the CSV's speeds are the derivative of its own angles (central differences, 1 ms), away from
    # the knots where the accelerations jump
    knots = np.cumsum(json.loads(out.read_text())["durations"])
    smooth = np.min(np.abs(t[1:-1, None] - knots[None, :]), axis=1) > 2e-3
    fd = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    assert np.max(np.abs(fd - dq[1:-1])[smooth]) < 1e-4 * max(1.0, float(np.abs(dq).max()))
    assert np.max(np.abs(table[:, at + 5 : at + 7]).max(axis=0) - joints["peak_effort"]) <= 1e-3 * max(joints["peak_effort"])


def test_point_end_effector_has_null_joints(cli, tmp_path):
    out, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    result = cli("plan", "report-task2", "--out", str(out), "--csv", str(csv))
    assert result.code == 0, result.err
    assert json.loads(out.read_text())["joints"] is None
    assert not any(x.strip().startswith("limits") for x in result.out.splitlines())
    header, first = csv.read_text().splitlines()[:2]
    assert header.split(",")[-6:] == ["dq1", "dq2", "ddq1", "ddq2", "tau1", "tau2"]
    assert first.split(",")[-6:] == ["nan"] * 6  # like q1, q2 of a point: np.loadtxt reads nan


def test_massless_urdf_is_said_so(cli, tmp_path):
    massless = write_urdf(tmp_path / "massless.urdf", ArmSpec(inertial=False))
    result = cli("plan", "report-task3", "--robot", str(massless))
    assert result.code == 0, result.err
    line = next(x for x in result.out.splitlines() if x.strip().startswith("limits"))
    assert "no <inertial>" in line


def test_joint_limit_figure_and_animation_readout(urdfs, tmp_path):
    from PIL import Image

    from arm_plan.io.joint_outputs import limit_ratio_readout
    from arm_plan.planner import plan
    from arm_plan.viz.joint_plots import plot_joint_limits

    result = plan(load_scenario("report-task3"), Arm(urdfs["plain"]))
    (path,) = plot_joint_limits(result, tmp_path)
    with Image.open(path) as image:
        assert image.size == (700, 600) and len(np.unique(np.asarray(image.convert("L")))) > 10
    profile = result.joint_profile
    assert profile is not None
    # the readout names the largest instantaneous value over its limit (oracle: global-time evaluation)
    times = np.concatenate([np.linspace(0.1, 7.9, 7), profile.peak_times[0]])
    planar = PlanarModel.from_arm(result.arm)
    m = joint_motion(planar, result.elbow, *(result.trajectory.evaluate(times, d) for d in range(3)))
    tau = torques(planar, m.q, m.qdot, m.qddot, HORIZONTAL)
    ratios = np.abs(np.concatenate([m.qdot, tau], axis=1)) / np.array([2.0, 3.0, 500.0, 200.0])  # the URDF's limits
    names = ["joint1 speed", "joint2 speed", "joint1 torque", "joint2 torque"]
    expected = [f"\nlimit {row.max():.2f} {names[int(np.argmax(row))]}" for row in ratios]
    assert limit_ratio_readout(result, times) == expected
    # a point end-effector: no figure, empty readouts
    point = plan(load_scenario("report-task3"), None)
    assert plot_joint_limits(point, tmp_path / "none") == [] and limit_ratio_readout(point, np.array([0.0, 1.0])) == ["", ""]


def test_peaks_on_random_quintic_trajectories(urdfs):
    """Random knots, velocities and accelerations (seeded): the refined peaks bound dense samples."""
    arm = Arm(urdfs["rotated"])
    rng = np.random.default_rng(2026)
    meaningful = 0
    for _ in range(8):
        angle = np.cumsum(rng.uniform(-0.8, 0.8, 4))
        radius = rng.uniform(7.0, 13.0, 4)
        knots = arm.base + np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
        derivatives = np.stack([rng.normal(0, 1, (4, 2)), rng.normal(0, 1, (4, 2))])
        trajectory = Trajectory.through(knots, rng.uniform(0.6, 1.2, 3), derivatives)
        try:
            arm.inverse_kinematics(trajectory.position(np.linspace(0, trajectory.duration, 4001)), 1)
        except UnreachableError:  # out of reach or past a joint limit somewhere: not meaningful
            continue
        profile = joint_profile(arm, trajectory, 1, VERTICAL)
        if profile.singular_time is not None or profile.min_sin_elbow < 1e-2:
            continue
        dense = _dense(arm, trajectory, 1, VERTICAL)
        assert np.all(profile.peaks >= dense * (1 - 1e-12))
        assert np.all(profile.peaks <= dense * (1 + 1e-6))
        meaningful += 1
    assert meaningful >= 5


def test_csv_columns_for_writers_with_extra_columns(urdfs):
    from arm_plan.io.joint_outputs import JOINT_COLUMNS, joint_columns, plan_csv_columns
    from arm_plan.planner import plan

    result = plan(load_scenario("report-task3"), Arm(urdfs["plain"]))
    columns = plan_csv_columns(result)
    assert list(columns) == list(JOINT_COLUMNS)
    direct = joint_columns(result, result.profile.times)
    assert direct is not None and np.array_equal(np.stack(list(columns.values()), axis=1), direct)
    point = plan(load_scenario("report-task3"), None)
    assert all(np.isnan(v).all() and v.size == point.profile.times.size for v in plan_csv_columns(point).values())


def test_peak_velocity_ratio_for_sweeps(urdfs, tmp_path):
    from arm_plan.io.joint_outputs import peak_velocity_ratio
    from arm_plan.planner import plan

    arm = Arm(urdfs["plain"])
    result = plan(load_scenario("report-task3"), arm)
    dense = _dense(arm, result.trajectory, result.elbow, HORIZONTAL)[0]
    assert peak_velocity_ratio(result) == pytest.approx(max(dense / np.array([2.0, 3.0])), rel=1e-6)
    assert peak_velocity_ratio(plan(load_scenario("report-task3"), None)) is None
    unlimited = Arm(write_urdf(tmp_path / "free.urdf", ArmSpec(velocity=None)))
    assert peak_velocity_ratio(plan(load_scenario("report-task3"), unlimited)) is None


def test_a_peak_at_a_knot_is_the_one_sided_value_of_the_segment_ending_there(urdfs):
    """The tip arrives at the middle knot fast and accelerating hard, then the next segment starts gently:
    q̈ and τ jump down at the knot. The supremum over the motion is the left-hand limit (the motor must
    deliver values arbitrarily close to it), so that is the peak, reported at the knot's time."""
    arm = Arm(urdfs["plain"])
    knots = np.array([[12.0, 0.0], [10.0, 6.0], [6.0, 9.0]])
    velocities = np.array([[0.0, 0.0], [-6.0, 18.0], [0.0, 0.0]])  # 3 (p1 - p0) / T: no acceleration at the start
    trajectory = Trajectory.through(knots, [1.0, 3.0], velocities[np.newaxis])
    planar = PlanarModel.from_arm(arm)

    def at(t: float) -> np.ndarray:  # global-time evaluation: at a knot, the segment starting there
        m = joint_motion(planar, 1, *(trajectory.evaluate(np.array([t]), d) for d in range(3)))
        return np.abs(np.stack([m.qdot, m.qddot, torques(planar, m.q, m.qdot, m.qddot, VERTICAL)], axis=1))[0]

    h = 1e-7
    left = 2 * at(1.0 - h) - at(1.0 - 2 * h)  # linear extrapolation to the left-hand limit, error O(h^2)
    right = at(1.0)
    assert np.all(right[1:] < 0.8 * left[1:])  # a real jump, in both joints
    profile = joint_profile(arm, trajectory, 1, VERTICAL)
    assert profile.singular_time is None
    assert np.allclose(profile.peaks[1:], left[1:], rtol=1e-9)
    assert np.all(profile.peak_times[1:] == 1.0)
    dense = _dense(arm, trajectory, 1, VERTICAL)  # approaches the left-hand limit, never above it
    assert np.all(dense[1:] <= profile.peaks[1:] * (1 + 1e-12)) and np.all(dense[1:] >= profile.peaks[1:] * (1 - 1e-3))


def test_an_order_1_motion_leaving_rest_slowly_jumps_at_every_knot(urdfs):
    """Review: a velocity jump was judged against the whole motion's peak joint speed (1e-9 of it),
    so the tip leaving rest at 1e-10 m/s and turning at t = 1 s before a fast last piece had its
    jumps at 0 s and 1 s missed (first jump and the infinite acceleration reported at 2 s). Oracle:
    the tip's velocity changes at every knot by a vector written by hand, and the closed-form
    inverse of the two-link Jacobian turns it into joint velocities that differ on each side."""
    arm = Arm(urdfs["plain"])
    (l1, l2), base = arm.link_lengths, np.asarray(arm.base[:2], dtype=float)
    p0 = base + np.array([8.0, 4.0])
    steps = np.array([[1e-10, 0.0], [0.0, 1e-10], [1.0, 0.5]])  # m per 1 s piece: slow, slow, fast
    knots = np.vstack([p0, p0 + np.cumsum(steps, axis=0)])
    trajectory = Trajectory.through(knots, [1.0, 1.0, 1.0], np.zeros((0, 4, 2)))
    assert trajectory.order == 1  # the premise: piecewise constant tip velocity

    def rates(p: np.ndarray, v: np.ndarray) -> np.ndarray:  # elbow +1: q2 = +acos (its sign checked below)
        x, y = p - base
        q2 = math.acos((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2))
        q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)
        jacobian = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
        return np.linalg.solve(jacobian, v)

    velocity = np.vstack([np.zeros(2), steps, np.zeros(2)])  # before knot 0, pieces 0..2, after knot 3
    profile = joint_profile(arm, trajectory, 1, VERTICAL)
    assert [jump.time for jump in profile.jumps] == [0.0, 1.0, 2.0, 3.0]
    for k, jump in enumerate(profile.jumps):
        for side, v in ((jump.before, velocity[k]), (jump.after, velocity[k + 1])):
            expected = rates(knots[k], v)
            np.testing.assert_allclose(side, expected, rtol=1e-6, atol=1e-6 * float(np.abs(expected).max()) + 1e-300)
    assert np.all(np.isinf(profile.peaks[1:])) and np.all(profile.peak_times[1:] == 0.0)  # from the start


def test_a_joint_continuous_to_rounding_at_another_joints_jump_keeps_a_finite_acceleration():
    """Review 2: at a knot where joint 1 jumps, joint 2's sides differing by an ulp made its
    acceleration infinite; it moves only by more than 1e-9 of the jump's largest speed."""
    from arm_plan.dynamics.joint_limits import VelocityJump
    from arm_plan.dynamics.peaks import _apply_jumps

    v = 0.5
    jumps = (
        VelocityJump(1.0, (0.0, v), (2.0, math.nextafter(v, 1.0)), (True, False)),  # joint 2: one ulp
        VelocityJump(2.0, (2.0, v), (2.0, v + 1e-6), (False, True)),  # joint 2: a real jump (5e-7 of 2 rad/s)
    )
    peaks = np.array([[1.0, 1.0], [3.0, 4.0], [5.0, 6.0]])
    times = np.zeros((3, 2))
    _apply_jumps(jumps, peaks, times, has_inertia=True)
    assert peaks[1, 0] == math.inf and times[1, 0] == 1.0  # joint 1 jumps at 1 s
    assert peaks[1, 1] == math.inf and times[1, 1] == 2.0  # joint 2 first moves at 2 s, not at its ulp at 1 s
    assert peaks[2, 0] == math.inf and peaks[2, 1] == math.inf and times[2, 1] == 2.0  # loaded as flagged
    untouched = np.array([[1.0, 1.0], [3.0, 4.0], [5.0, 6.0]])
    _apply_jumps(jumps[:1], untouched, np.zeros((3, 2)), has_inertia=False)
    assert untouched[1, 1] == 4.0 and untouched[2, 1] == 6.0  # the ulp alone: finite, as before the jump
