"""Dynamics and joint outputs of arms of 3 and 4 joints, against oracles written here.

Oracles: a planar recursive Newton-Euler computation of the hand-written chain's uniform rods
(``tests/chain_family.py``: 1 kg, centre of mass mid-link, inertia L^2/12 about it), derived
here, not Pinocchio's; finite differences of ``ArmMotion.configurations``; dense sampling every
1e-4 s of ``ArmMotion.state`` with the oracle's torques (peaks).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan.dynamics.chain import ChainMotion, chain_pieces
from arm_plan.dynamics.model import torques_rnea
from arm_plan.dynamics.peaks import joint_profile, resolve_limits
from arm_plan.errors import RobotError, ScenarioError
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.scenario import Limits
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath, TimeLaw
from chain_family import Chain

from conftest import assert_one_line_error

THREE = Chain(lengths=(7.0, 6.0, 5.0), base=(1.0, -2.0, 0.3), yaw=0.4, signs=(1, -1, 1), name="three")
FOUR = Chain(lengths=(5.0, 5.0, 4.0, 4.0), base=(-0.5, 1.5, 0.0), yaw=-0.7, signs=(-1, 1, 1, -1), name="four")
DOWN, IN_PLANE = (0.0, 0.0, -9.81), (2.5, -9.0, 1.5)


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    folder = tmp_path_factory.mktemp("chains")
    return {chain.name: Arm(chain.write(folder)) for chain in (THREE, FOUR)}


# ---------------------------------------------------------------------------------------------
# Planar recursive Newton-Euler oracle (links are uniform 1 kg rods of the Chain spec)


def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def _cross(r: np.ndarray, f: np.ndarray) -> float:
    return float(r[0] * f[1] - r[1] * f[0])


def oracle_torques(chain: Chain, q, dq, ddq, gravity) -> np.ndarray:
    """Joint torques (N m) of one state.

    Forward: link k's world angle theta_k = yaw + sum_{i<=k} s_i q_i, rate w_k = sum s_i dq_i,
    angular acceleration al_k = sum s_i ddq_i; joint k+1's acceleration a_{k+1} = a_k +
    L_k (al_k J u_k - w_k^2 u_k), the centre of mass's with L_k / 2. Backward, with F_k the force
    and n_k the z moment link k-1 exerts on link k at joint k (F, n = 0 past the tip):
    F_k = m (a_c - g) + F_{k+1};  n_k = I al_k + n_{k+1} - (j_k - c) x F_k + (j_{k+1} - c) x F_{k+1};
    the joint's torque about its own axis s_k z is s_k n_k.
    """
    g = np.asarray(gravity[:2], dtype=float)
    perp = np.array([[0.0, -1.0], [1.0, 0.0]])
    theta, w, al = chain.yaw, 0.0, 0.0
    joint, acc = np.asarray(chain.base[:2], dtype=float), np.zeros(2)
    frames = []
    for k, length in enumerate(chain.lengths):
        s = chain.axis_signs[k]
        theta, w, al = theta + s * q[k], w + s * dq[k], al + s * ddq[k]
        u = _unit(theta)
        step = al * perp @ u - w**2 * u
        frames.append((joint, joint + length / 2 * u, joint + length * u, acc + length / 2 * step, al, length))
        joint, acc = joint + length * u, acc + length * step
    force, moment = np.zeros(2), 0.0
    tau = np.zeros(chain.dof)
    for k in range(chain.dof - 1, -1, -1):
        j_k, c, j_next, a_c, al_k, length = frames[k]
        inertia = length**2 / 12.0
        new_force = 1.0 * (a_c - g) + force
        moment = inertia * al_k + moment - _cross(j_k - c, new_force) + _cross(j_next - c, force)
        force = new_force
        tau[k] = chain.axis_signs[k] * moment
    return tau


def _random_states(rng, dof: int, n: int):
    return rng.uniform(-math.pi, math.pi, (n, dof)), rng.normal(0, 1.5, (n, dof)), rng.normal(0, 3.0, (n, dof))


@pytest.mark.parametrize("chain", [THREE, FOUR], ids=lambda c: c.name)
@pytest.mark.parametrize("gravity", [DOWN, IN_PLANE], ids=["down", "in-plane"])
def test_rnea_torques_match_planar_newton_euler(arms, chain, gravity):
    arm = arms[chain.name]
    q, dq, ddq = _random_states(np.random.default_rng(7 + chain.dof), chain.dof, 40)
    got = torques_rnea(arm, q, dq, ddq, gravity)
    want = np.array([oracle_torques(chain, *row, gravity) for row in zip(q, dq, ddq, strict=True)])
    scale = np.abs(want).max()
    assert scale > 10.0  # the states load the joints
    assert np.max(np.abs(got - want)) <= 1e-9 * scale
    if gravity == DOWN:  # held still in a horizontal plane, no joint carries anything
        assert np.max(np.abs(torques_rnea(arm, q, 0 * dq, 0 * ddq, gravity))) < 1e-12
    else:
        assert np.max(np.abs(torques_rnea(arm, q, 0 * dq, 0 * ddq, gravity))) > 10.0


# ---------------------------------------------------------------------------------------------
# Motions of 3 and 4 joints: a quintic tip, free directions with their own knots


def _motion(arm: Arm, chain: Chain, law: bool = False, free_order: int = 3) -> ArmMotion:
    base = np.asarray(chain.base[:2])
    reach = sum(chain.lengths)
    knots = base + reach * np.array([[0.55, 0.35], [0.45, 0.5], [0.2, 0.6]])
    velocities = np.array([[0.0, 0.0], [-1.2, 0.8], [0.0, 0.0]])
    accelerations = np.array([[0.0, 0.0], [0.5, -0.4], [0.0, 0.0]])
    tip = Trajectory.through(knots, [1.5, 1.7], np.stack([velocities, accelerations]))
    count = chain.dof - 2
    times = np.array([0.0, 1.1, 2.4, 3.2])  # not the tip's knots
    values = np.stack([0.3 + 0.4 * np.sin(times + k) for k in range(count)], axis=-1) + np.arange(count) * 0.6
    rates = np.stack([0.4 * np.cos(times + k) for k in range(count)], axis=-1)
    rates[[0, -1]] = 0.0
    free = FreeDirections.through(times, values, rates[np.newaxis] if free_order == 3 else np.zeros((0, *values.shape)))
    if not law:
        return ArmMotion(arm, tip, 1, free)
    s = np.unique(np.concatenate([np.linspace(0.0, 3.2, 9), tip.knots]))
    sdot = 0.7 + 0.5 * np.sin(s)
    return ArmMotion(arm, TimedPath.of(tip, TimeLaw.from_grid(s, sdot)), 1, free)


def _edges(motion: ArmMotion) -> np.ndarray:
    """Executed times where the acceleration may jump: the tip's knots (or its law's grid) and
    the free directions' knots."""
    assert motion.free is not None
    if isinstance(motion.tip, TimedPath):
        law = motion.tip.law
        return np.concatenate([law.times, law.time_of(motion.free.knots)])
    return np.concatenate([motion.tip.knots, motion.free.knots])


def _dense(motion: ArmMotion, chain: Chain, gravity, dt: float = 1e-4):
    """Samples every ``dt`` and 1e-9 s either side of every edge (the one-sided values), with
    the state's absolute speeds, accelerations and the oracle's torques."""
    edges = _edges(motion)
    times = np.linspace(0.0, motion.duration, round(motion.duration / dt) + 1)
    times = np.unique(np.clip(np.concatenate([times, edges - 1e-9, edges + 1e-9]), 0.0, motion.duration))
    state = motion.state(times)
    tau = np.array([oracle_torques(chain, *row, gravity) for row in zip(state.q, state.dq, state.ddq, strict=True)])
    return times, np.abs(np.stack([state.dq, state.ddq, tau], axis=1))  # (n, 3, N)


@pytest.mark.parametrize("chain", [THREE, FOUR], ids=lambda c: c.name)
def test_joint_rates_match_finite_differences_of_configurations(arms, chain):
    motion = _motion(arms[chain.name], chain)
    times = np.array([0.2, 0.7, 1.3, 1.9, 2.8, 3.0])  # off the knots
    state = motion.state(times)
    h = 1e-4
    plus, minus, mid = (motion.configurations(times + d) for d in (h, -h, 0.0))
    assert np.array_equal(mid, state.q)
    fd_speed = (plus - minus) / (2 * h)
    fd_accel = (plus - 2 * mid + minus) / h**2
    assert np.max(np.abs(state.dq)) > 0.1 and np.max(np.abs(state.ddq)) > 0.1
    assert np.max(np.abs(fd_speed - state.dq)) < 1e-6
    assert np.max(np.abs(fd_accel - state.ddq)) < 1e-5
    # the peak search's one-sided evaluation is the same motion
    pieces = chain_pieces(motion)
    kernel = ChainMotion(motion, pieces, IN_PLANE)
    piece = np.searchsorted(pieces.starts, times, side="right") - 1
    q, dq, ddq, _ = kernel.state(piece, times)
    assert np.max(np.abs(np.angle(np.exp(1j * (q - state.q))))) < 1e-12
    assert np.max(np.abs(dq - state.dq)) < 1e-11 and np.max(np.abs(ddq - state.ddq)) < 1e-10


def test_pieces_cut_the_tip_segments_at_the_free_knots(arms):
    motion = _motion(arms["three"], THREE)
    pieces = chain_pieces(motion)
    edges = np.concatenate([pieces.starts, [pieces.starts[-1] + pieces.spans[-1]]])
    assert np.allclose(edges, [0.0, 1.1, 1.5, 2.4, 3.2], rtol=0, atol=1e-15)
    assert pieces.segment.tolist() == [0, 0, 1, 1] and pieces.free_segment.tolist() == [0, 1, 1, 2]
    assert pieces.segments == 2


@pytest.mark.parametrize(
    ("chain", "gravity", "law"),
    [(THREE, IN_PLANE, False), (FOUR, IN_PLANE, False), (FOUR, DOWN, False), (THREE, IN_PLANE, True)],
    ids=["three", "four", "four-down", "three-time-law"],
)
def test_peaks_bound_every_dense_sample_and_meet_the_dense_maximum(arms, chain, gravity, law):
    arm = arms[chain.name]
    motion = _motion(arm, chain, law=law)
    profile = joint_profile(arm, motion, None, gravity)
    assert profile.names == tuple(f"joint{k + 1}" for k in range(chain.dof))
    assert profile.peaks.shape == (3, chain.dof) and profile.singular_time is None and profile.min_sin_elbow > 0.05
    assert profile.jumps == ()
    times, dense = _dense(motion, chain, gravity)
    top = dense.max(axis=0)
    assert np.all(profile.peaks >= top * (1 - 1e-9))  # never below a sample
    assert np.all(profile.peaks <= top * (1 + 1e-6) + 1e-9)  # and within 1e-6 of the dense maximum
    # each peak's time holds its value (the continuous motion, one-sided at a knot: within a sample)
    for c in range(3):
        for j in range(chain.dof):
            near = np.abs(times - profile.peak_times[c, j]) <= 1.5e-4
            assert dense[near, c, j].max() == pytest.approx(profile.peaks[c, j], rel=1e-3, abs=1e-6)


def test_free_directions_of_order_1_jump_and_their_peaks_are_infinite(arms):
    motion = _motion(arms["three"], THREE, free_order=1)
    profile = joint_profile(arms["three"], motion, None, IN_PLANE)
    assert [round(j.time, 12) for j in profile.jumps] == [0.0, 1.1, 2.4, 3.2]
    assert all(len(j.before) == 3 and len(j.loaded) == 3 for j in profile.jumps)
    assert np.all(np.isinf(profile.peaks[1:])) and np.all(np.isfinite(profile.peaks[0]))
    # before/after are the one-sided joint speeds (the oracle: ArmMotion.state just either side)
    jump = profile.jumps[1]
    either = motion.state([1.1 - 1e-7, 1.1 + 1e-7]).dq
    assert np.allclose(jump.before, either[0], atol=1e-5) and np.allclose(jump.after, either[1], atol=1e-5)


def test_two_joint_arm_motion_gives_the_closed_form_profile_exactly():
    arm = Arm("two_link")
    tip = Trajectory.through([[6.0, 6.0], [4.0, 9.0], [0.5, 10.0]], [2.0, 2.0], np.zeros((2, 3, 2)))
    a = joint_profile(arm, tip, 1, IN_PLANE)
    b = joint_profile(arm, ArmMotion(arm, tip, 1), None, IN_PLANE)
    assert np.array_equal(a.peaks, b.peaks) and np.array_equal(a.peak_times, b.peak_times)
    with pytest.raises(RobotError, match="elbow"):
        joint_profile(arm, tip, None)


def test_an_arm_of_three_joints_needs_its_arm_motion(arms):
    motion = _motion(arms["three"], THREE)
    with pytest.raises(RobotError, match="3 joints needs its ArmMotion"):
        joint_profile(arms["three"], motion.tip, 1)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Limits for N joints


def test_limits_have_one_entry_per_joint(arms):
    arm = arms["four"]
    urdf = resolve_limits(arm)
    assert np.array_equal(urdf.velocity, [10.0] * 4) and np.array_equal(urdf.effort, [100.0] * 4)
    assert urdf.acceleration.shape == (4,) and np.all(np.isnan(urdf.acceleration))
    given = resolve_limits(arm, Limits(acceleration=(1.0, 2.0, 3.0, 4.0), effort=(5.0, 6.0, 7.0, 8.0)))
    assert np.array_equal(given.acceleration, [1, 2, 3, 4]) and np.array_equal(given.effort, [5, 6, 7, 8])
    assert given.matrix().shape == (3, 4)
    with pytest.raises(ScenarioError, match=r"limits\.velocity gives 3 numbers but the arm has 4 joints"):
        resolve_limits(arm, Limits(velocity=(1.0, 2.0, 3.0)))


def test_plan_with_limits_for_the_wrong_joint_count_exits_2_before_planning(cli, tmp_path, arms):
    out = tmp_path / "plan.json"
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        f'robot = "{arms["three"].urdf_path}"\ndurations = [3.0]\n[limits]\neffort = [10.0, 20.0]\n'
        "[[waypoints]]\nposition = [9.0, 6.0]\n[[waypoints]]\nposition = [8.0, 7.0]\n"
    )
    result = cli("plan", str(scenario), "--out", str(out))
    assert_one_line_error(result, "limits.effort", "gives 2 numbers", "3 joints")
    assert not out.exists()
    two = tmp_path / "two.toml"
    two.write_text(
        'robot = "two_link"\ndurations = [3.0]\n[limits]\nacceleration = [1.0, 2.0, 3.0]\n'
        "[[waypoints]]\nposition = [6.0, 6.0]\n[[waypoints]]\nposition = [5.0, 7.0]\n"
    )
    assert_one_line_error(cli("plan", str(two), "--out", str(out)), "limits.acceleration", "gives 3 numbers", "2 joints")
    assert not out.exists()


# ---------------------------------------------------------------------------------------------
# Joint outputs for N joints: the CSV columns, a plan's joints, limits line and retime


OBSTACLES = ((np.array([3.0, 9.0]), 1.0), (np.array([12.0, -1.0]), 0.5))


def _csv_of(arm: Arm, motion: ArmMotion, gravity, dt: float = 0.05) -> tuple[np.ndarray, str]:
    from arm_plan.clearance.engine import ClearanceEngine
    from arm_plan.io.joint_outputs import csv_columns
    from arm_plan.io.plan_outputs import profile_csv
    from arm_plan.scenario import Obstacle

    times = motion.tip.sample_times(dt)
    engine = ClearanceEngine(tuple(Obstacle((float(c[0]), float(c[1])), r) for c, r in OBSTACLES), arm)
    profile = engine.profile_at(times, motion.tip.position(times), motion.elbow, motion.free_at(times))
    tip = motion.tip
    return times, profile_csv(profile, extra=csv_columns(arm, tip, motion.elbow, gravity, times, motion.free))


def test_csv_of_three_joints_parses_back_to_the_motion_at_full_precision(arms):
    arm = arms["three"]
    motion = _motion(arm, THREE)
    times, text = _csv_of(arm, motion, IN_PLANE)
    lines = text.rstrip("\n").split("\n")
    header = lines[0].split(",")
    bodies = [*(f"link{k}" for k in (1, 2, 3)), "tip"]
    clearances = [f"clearance_{body}_{k}" for body in bodies for k in range(2)]
    joints = [f"{p}{j}" for p in ("dq", "ddq", "tau") for j in (1, 2, 3)]
    assert header == ["t", "x", "y", "q1", "q2", "q3", *clearances, "min_clearance", *joints]
    table = np.array([[float(cell) for cell in line.split(",")] for line in lines[1:]])
    assert table.shape == (times.size, len(header))
    column = {name: table[:, k] for k, name in enumerate(header)}
    state = motion.state(times)
    assert np.array_equal(column["t"], times)
    assert np.array_equal(np.column_stack([column["x"], column["y"]]), motion.tip.position(times))
    assert np.array_equal(np.column_stack([column[f"q{j}"] for j in (1, 2, 3)]), state.q)
    assert np.array_equal(np.column_stack([column[f"dq{j}"] for j in (1, 2, 3)]), state.dq)
    assert np.array_equal(np.column_stack([column[f"ddq{j}"] for j in (1, 2, 3)]), state.ddq)
    tau = np.column_stack([column[f"tau{j}"] for j in (1, 2, 3)])
    want = np.array([oracle_torques(THREE, *row, IN_PLANE) for row in zip(state.q, state.dq, state.ddq, strict=True)])
    assert np.max(np.abs(tau - want)) <= 1e-9 * np.abs(want).max()
    # the clearances: the chain family's own oracle
    from chain_family import oracle_clearances

    expected = oracle_clearances(THREE, state.q, [((float(c[0]), float(c[1])), r) for c, r in OBSTACLES])
    got = np.stack([np.column_stack([column[f"clearance_{b}_{k}"] for k in range(2)]) for b in bodies], axis=1)
    assert np.max(np.abs(got - expected)) < 1e-9
    assert np.array_equal(column["min_clearance"], got.reshape(times.size, -1).min(axis=1))


def test_insert_joint_columns_names_n_joints():
    from arm_plan.io.joint_outputs import JOINT_COLUMNS, insert_joint_columns, joint_column_names

    assert joint_column_names(2) == JOINT_COLUMNS
    assert joint_column_names(4)[:5] == ("dq1", "dq2", "dq3", "dq4", "ddq1") and joint_column_names(4)[-1] == "tau4"
    text = insert_joint_columns("t,min_clearance,x\n0.5,1.0,2.0\n", np.arange(9.0).reshape(1, 9))
    assert text.split("\n")[0] == "t,min_clearance,dq1,dq2,dq3,ddq1,ddq2,ddq3,tau1,tau2,tau3,x"
    assert text.split("\n")[1] == "0.5,1.0,0,1,2,3,4,5,6,7,8,2.0"


def _hand_plan(arm: Arm, motion: ArmMotion, gravity, limits: Limits | None):
    from arm_plan.planner import Plan
    from arm_plan.scenario import Scenario, Waypoint

    tip = motion.tip
    assert isinstance(tip, Trajectory)
    knots = tip.position(tip.knots)
    scenario = Scenario(
        waypoints=tuple(Waypoint((float(x), float(y))) for x, y in knots),
        durations=tuple(float(d) for d in tip.durations),
        order=5,
        robot=str(arm.urdf_path),
        gravity=gravity,
        limits=limits,
    )
    derivatives = np.stack([tip.evaluate(tip.knots, d) for d in (1, 2, 3, 4)])
    return Plan(
        scenario=scenario,
        mode="straight",
        margin=0.0,
        shift_strategy="step",
        knots=knots,
        knot_is_via=np.zeros(knots.shape[0], dtype=bool),
        derivatives=derivatives,
        trajectory=tip,
        via_points=(),
        arm=arm,
        elbow=motion.elbow,
        worst=None,
        check="sampled",
        certified_min_clearance=None,
        shift=0.0,
        shift_iterations=0,
        evaluations=1,
        queries=0,
        profile_dt=0.01,
        free=motion.free,
    )


def test_a_plan_of_three_joints_reports_its_joints(arms):
    from arm_plan.io.joint_outputs import joints_to_dict, limit_ratio_readout, limits_lines, plan_csv_columns
    from arm_plan.io.plan_outputs import plan_summary, plan_to_dict, to_json
    from arm_plan.retime.scaling import RetimeInputError, retime

    arm = arms["three"]
    motion = _motion(arm, THREE)
    plan = _hand_plan(arm, motion, IN_PLANE, Limits(velocity=(0.5, 2.0, 3.0), effort=(500.0, 400.0, 300.0)))
    profile = plan.joint_profile
    assert profile is not None
    direct = joint_profile(arm, motion, None, IN_PLANE, resolve_limits(arm, plan.scenario.limits))
    assert np.array_equal(profile.peaks, direct.peaks) and np.array_equal(profile.peak_times, direct.peak_times)
    assert not profile.within_limits and profile.worst is not None and profile.worst[:2] == ("velocity", 0)
    joints = joints_to_dict(plan)
    assert joints is not None and joints["names"] == ["joint1", "joint2", "joint3"]
    assert joints["peak_velocity"] == profile.peaks[0].tolist() and joints["velocity_limit"] == [0.5, 2.0, 3.0]
    assert joints["acceleration_limit"] == [None, None, None] and joints["worst"]["joint"] == "joint1"
    (line,) = limits_lines(plan)
    ratio = profile.peaks[0, 0] / 0.5
    assert f"joint1 speed {ratio:.4g}" in line and "joint3 speed" in line and "BEYOND limits" in line
    # the readout: the largest instantaneous value over its limit (oracle: the state, Newton-Euler)
    times = np.array([0.05, 0.7, 1.9, 3.1])
    state = motion.state(times)
    tau = np.array([oracle_torques(THREE, *row, IN_PLANE) for row in zip(state.q, state.dq, state.ddq, strict=True)])
    ratios = np.abs(np.concatenate([state.dq, tau], axis=1)) / np.array([0.5, 2.0, 3.0, 500.0, 400.0, 300.0])
    names = [f"joint{j} {kind}" for kind in ("speed", "torque") for j in (1, 2, 3)]
    assert limit_ratio_readout(plan, times) == [f"\nlimit {row.max():.2f} {names[int(np.argmax(row))]}" for row in ratios]
    columns = plan_csv_columns(plan)
    assert list(columns)[-1] == "tau3" and len(columns) == 9
    assert np.array_equal(columns["dq2"], motion.state(plan.profile.times).dq[:, 1])
    data = plan_to_dict(plan)
    assert '"names": [\n      "joint1",\n      "joint2",\n      "joint3"\n    ]' in to_json(data)
    assert "L1 = 7 m, L2 = 6 m, L3 = 5 m" in plan_summary(plan)
    assert retime(plan, "none").joints is profile
    # uniform and optimal retime arms of N joints (tests/retime/test_chain_retime.py); segments does not
    with pytest.raises(RetimeInputError, match="--retime segments is for arms of two joints; this arm has 3"):
        retime(plan, "segments")


def test_joint_limit_figure_of_three_joints(arms, tmp_path):
    from PIL import Image

    from arm_plan.viz.joint_plots import plot_joint_limits

    arm = arms["three"]
    plan = _hand_plan(arm, _motion(arm, THREE), IN_PLANE, None)
    (path,) = plot_joint_limits(plan, tmp_path)
    with Image.open(path) as image:
        assert image.size == (700, 600) and len(np.unique(np.asarray(image.convert("L")))) > 10


def test_plan_of_three_link_writes_n_joint_csv_and_joints(cli, tmp_path):
    """End to end: ``arm-plan plan --robot three_link``; the CSV's joint columns are the planned
    motion's state (the same plan through the API, deterministic) and its torques the oracle's."""
    import json

    from arm_plan.io.scenario_file import load_scenario
    from arm_plan.planner import plan

    out, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    result = cli("plan", "report-task3", "--robot", "three_link", "--out", str(out), "--csv", str(csv))
    assert result.code == 0, result.err
    assert "joint3 speed" in result.out or "joint3 speed" in result.err
    lines = csv.read_text().rstrip("\n").split("\n")
    header = lines[0].split(",")
    joints = [f"{p}{j}" for p in ("dq", "ddq", "tau") for j in (1, 2, 3)]
    assert header[:6] == ["t", "x", "y", "q1", "q2", "q3"] and header[-9:] == joints
    assert header[-10] == "min_clearance"
    table = np.array([[float(cell) for cell in line.split(",")] for line in lines[1:]])
    reference = plan(load_scenario("report-task3"), Arm("three_link"))
    assert reference.joint_motion is not None
    state = reference.joint_motion.state(table[:, 0])
    assert np.array_equal(table[:, 3:6], state.q)
    assert np.array_equal(table[:, -9:-6], state.dq) and np.array_equal(table[:, -6:-3], state.ddq)
    chain = Chain(lengths=(7.0, 6.0, 5.0))  # the bundled three_link: 1 kg rods from the origin along x
    rows = np.linspace(0, table.shape[0] - 1, 40).astype(int)
    want = np.array([oracle_torques(chain, state.q[i], state.dq[i], state.ddq[i], DOWN) for i in rows])
    assert np.max(np.abs(table[rows, -3:] - want)) <= 1e-9 * np.abs(want).max()
    data = json.loads(out.read_text())["joints"]
    assert data["names"] == ["joint1", "joint2", "joint3"] and len(data["peak_effort"]) == 3
    profile = reference.joint_profile
    assert profile is not None and data["peak_effort"] == profile.peaks[2].tolist()
    # the planned motion's peaks bound every sample every 1e-4 s (and either side of every knot)
    _, dense = _dense(reference.joint_motion, chain, DOWN)
    top = dense.max(axis=0)
    assert np.all(profile.peaks >= top * (1 - 1e-9)) and np.all(profile.peaks <= top * (1 + 1e-6) + 1e-9)


@pytest.mark.parametrize("chain", [THREE, FOUR], ids=lambda c: c.name)
def test_a_motion_at_rest_at_its_knots_has_no_velocity_jumps(arms, chain):
    """Fuzzing (F2): a cubic motion that stops at its interior knots (straight mode: the tip and the
    free directions at rest there) has joint speeds of 1e-16 rad/s on one side of a knot (rounding)
    and exactly 0 on the other; a jump test relative to those speeds alone called that a velocity
    jump, so its torques were infinite ("order 1: the joint velocities jump"), and retiming failed."""
    arm = arms[chain.name]
    base = np.asarray(chain.base[:2])
    reach = sum(chain.lengths)
    knots = base + reach * np.array([[0.55, 0.35], [0.5, 0.41], [0.45, 0.47], [0.4, 0.53]])
    rest = np.zeros((1, 4, 2))
    tip = Trajectory.through(knots, [0.1, 0.1, 0.1], rest)
    count = chain.dof - 2
    values = np.stack([0.3 + 0.05 * np.arange(4) + 0.6 * k for k in range(count)], axis=-1)
    free = FreeDirections.through(tip.knots, values, np.zeros((1, *values.shape)))
    motion = ArmMotion(arm, tip, 1, free)
    ends = motion.state(np.array([0.1, 0.2])).dq
    assert np.abs(ends).max() < 1e-12  # the premise: at rest at the knots (to rounding)
    profile = joint_profile(arm, motion, None, IN_PLANE)
    assert profile.jumps == ()
    assert np.all(np.isfinite(profile.peaks))
    _, dense = _dense(motion, chain, IN_PLANE)
    top = dense.max(axis=0)
    assert np.all(profile.peaks >= top * (1 - 1e-9))
    assert np.all(profile.peaks <= top * (1 + 1e-6) + 1e-9)
