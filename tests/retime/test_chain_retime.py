"""``--retime uniform`` and ``--retime optimal`` for arms of 3 and 4 joints (issue 19 item 5, issue 22).

Bundled ``three_link`` and ``four_link`` on Task 3 and a hand-written chain (``tests/chain_family.py``)
under in-plane gravity, with velocity, acceleration and effort limits in several combinations.
Oracles written here: a vectorised planar Newton-Euler computation of uniform 1 kg rods (the
bundled arms' links and the chain's are such rods) for the torques, sampled every 1e-4 s of the
retimed plan's :class:`~arm_plan.robot.motion.ArmMotion` and just before every knot and grid point
(one-sided values); toppra on the same path (``tests/toppra_reference.py``: the plan's own joint
motion along the path, 2000 even intervals plus every knot of the tip and the free directions);
the original plan's configurations, waypoints and certified bound.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from arm_plan.io.plan_file import load_plan
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import plan
from arm_plan.retime.scaling import retime
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits
from arm_plan.trajectory.time_law import TimedPath
from chain_family import Chain
from toppra_reference import toppra_duration

from conftest import assert_one_line_error

DT = 1e-4
IN_PLANE = (0.0, -9.81, 0.0)
HAND = Chain(lengths=(7.0, 6.0, 5.0), yaw=0.3, signs=(1, -1, 1), name="hand")
#: The bundled arms as rods (base at the origin, yaw 0, every axis +z): checked against the arm below.
BUNDLED = {"three_link": Chain(lengths=(7.0, 6.0, 5.0)), "four_link": Chain(lengths=(5.0, 5.0, 4.0, 4.0))}


def oracle_torques(chain: Chain, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, gravity) -> np.ndarray:
    """``(n, N)`` joint torques (N m) of uniform 1 kg rods (centre of mass mid-link, inertia L^2/12),
    planar Newton-Euler: link k's world angle θ_k = yaw + Σ_{i<=k} s_i q_i, rate ω_k, angular
    acceleration α_k likewise; joint k+1's acceleration a_{k+1} = a_k + L_k (α_k J u_k - ω_k^2 u_k),
    the centre's with L_k / 2; backward F_k = m (a_c - g) + F_{k+1}, n_k = I α_k + n_{k+1}
    - (j_k - c) x F_k + (j_{k+1} - c) x F_{k+1}; τ_k = s_k n_k."""
    signs = np.asarray(chain.axis_signs, dtype=float)
    lengths = np.asarray(chain.lengths, dtype=float)
    theta = chain.yaw + np.cumsum(signs * q, axis=1)
    omega, alpha = np.cumsum(signs * dq, axis=1), np.cumsum(signs * ddq, axis=1)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    perp = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    step = alpha[..., None] * perp - (omega**2)[..., None] * u  # (n, N, 2)
    n, dof = q.shape
    joint, acc = np.broadcast_to(np.asarray(chain.base[:2], dtype=float), (n, 2)), np.zeros((n, 2))
    frames = []
    for k in range(dof):
        centre = joint + lengths[k] / 2 * u[:, k]
        nxt = joint + lengths[k] * u[:, k]
        frames.append((joint, centre, nxt, acc + lengths[k] / 2 * step[:, k]))
        joint, acc = nxt, acc + lengths[k] * step[:, k]

    def cross(r: np.ndarray, f: np.ndarray) -> np.ndarray:
        return r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]

    g = np.asarray(gravity[:2], dtype=float)
    force, moment = np.zeros((n, 2)), np.zeros(n)
    tau = np.zeros((n, dof))
    for k in range(dof - 1, -1, -1):
        j_k, c, j_next, a_c = frames[k]
        new_force = (a_c - g) + force
        moment = lengths[k] ** 2 / 12 * alpha[:, k] + moment - cross(j_k - c, new_force) + cross(j_next - c, force)
        force = new_force
        tau[:, k] = signs[k] * moment
    return tau


def _sample_times(new) -> np.ndarray:
    """Every 1e-4 s, and 1e-9 s before every place the motion's acceleration may jump (the left
    one-sided values): the law's grid points, or the tip's and free directions' knots."""
    motion = new.motion
    times = np.append(np.arange(0.0, new.duration, DT), new.duration)
    if isinstance(motion, TimedPath):
        jumps = motion.law.times[1:]
    else:
        jumps = np.union1d(new.trajectory.knots[1:], new.free.knots[1:])
    return np.sort(np.concatenate([times, jumps - 1e-9, jumps[:-1]]))


def oracle_ratio(new, chain: Chain) -> tuple[float, np.ndarray]:
    """The largest sampled |q̇|, |q̈|, |τ| over its limit (``new``'s scenario limits and URDF), and the
    ``(3, N)`` sampled peaks: ArmMotion.state of the retimed plan, torques by :func:`oracle_torques`."""
    from arm_plan.dynamics.peaks import resolve_limits

    state = new.joint_motion.state(_sample_times(new))
    tau = oracle_torques(chain, state.q, state.dq, state.ddq, new.scenario.gravity)
    peaks = np.abs(np.stack([state.dq, state.ddq, tau], axis=1)).max(axis=0)
    limits = resolve_limits(new.arm, new.scenario.limits).matrix()
    with np.errstate(invalid="ignore"):
        return float(np.nanmax(peaks / limits)), peaks


@pytest.fixture(scope="module")
def hand_arm(tmp_path_factory):
    return Arm(HAND.write(tmp_path_factory.mktemp("chain_retime")))


def _task3(arm: Arm, limits: Limits, gravity=None):
    scenario = load_scenario("report-task3")
    scenario = dataclasses.replace(scenario, limits=limits, gravity=gravity or scenario.gravity)
    return plan(scenario, arm)


CASES = {
    "three-velocity-acceleration": ("three_link", Limits(velocity=(1.0, 1.0, 1.0), acceleration=(2.0, 2.0, 2.0)), None),
    "three-acceleration-effort": ("three_link", Limits(acceleration=(3.0, 2.0, 4.0), effort=(120.0, 80.0, 30.0)), None),
    "four-all": (
        "four_link",
        Limits(velocity=(0.8, 1.0, 1.2, 1.5), acceleration=(2.0, 2.0, 3.0, 3.0), effort=(600.0, 200.0, 60.0, 20.0)),
        None,
    ),
    "hand-velocity-effort": ("hand", Limits(velocity=(0.6, 0.9, 1.2), effort=(420.0, 200.0, 60.0)), IN_PLANE),
    "hand-all": ("hand", Limits(velocity=(1.0, 1.0, 1.0), acceleration=(1.5, 2.0, 2.5), effort=(400.0, 180.0, 55.0)), IN_PLANE),
}


@pytest.fixture(scope="module")
def originals(hand_arm):
    cache: dict[str, tuple] = {}

    def get(case: str):
        if case not in cache:
            name, limits, gravity = CASES[case]
            arm = hand_arm if name == "hand" else Arm(name)
            chain = HAND if name == "hand" else BUNDLED[name]
            cache[case] = (_task3(arm, limits, gravity), chain)
        return cache[case]

    return get


def test_bundled_arms_are_the_oracle_rods():
    """The rods the oracle assumes are the bundled arms' (joint axes by forward kinematics)."""
    from chain_family import oracle_joint_positions

    q = np.random.default_rng(3).uniform(-2.0, 2.0, (7, 4))
    for name, chain in BUNDLED.items():
        arm = Arm(name)
        got = arm.joint_positions(q[:, : chain.dof])
        assert np.max(np.abs(got - oracle_joint_positions(chain, q[:, : chain.dof]))) < 1e-12
        assert [float(v) for v in arm.link_lengths] == list(chain.lengths)
        for j, length in enumerate(chain.lengths, start=1):  # 1 kg, centre mid-link, L^2/12 about it
            body = arm.model.inertias[j]
            assert float(body.mass) == 1.0 and np.allclose(np.asarray(body.lever), [length / 2, 0.0, 0.0], atol=1e-15)
            assert float(np.asarray(body.inertia)[2, 2]) == pytest.approx(length**2 / 12, rel=1e-15)


@pytest.mark.parametrize("case", list(CASES))
def test_optimal_keeps_every_limit_and_matches_toppra(originals, case):
    original, chain = originals(case)
    retimed = retime(original, "optimal")
    new = retimed.plan
    assert new.time_law is not None and new.trajectory is original.trajectory and new.free is original.free
    ratio, _ = oracle_ratio(new, chain)
    assert 0.999 <= ratio <= 1 + 1e-6, ratio  # every limit kept; one binds
    assert retimed.joints is not None and retimed.joints.within_limits
    reference = toppra_duration(original, 2000)
    assert math.isfinite(reference.duration)
    assert new.duration <= 1.02 * reference.duration, (new.duration, reference.duration)
    assert 0.95 * reference.duration <= new.duration  # not faster than the optimum can be (grid slack)
    # the same configurations: the certified bound carries over; waypoints at their executed times
    assert new.certified_min_clearance == original.certified_min_clearance
    motion = new.motion
    assert isinstance(motion, TimedPath)
    assert np.max(np.abs(motion.position(motion.knots) - original.knots)) < 1e-9
    s = np.linspace(0.0, original.trajectory.duration, 501)
    times = new.time_law.time_of(s)
    got = new.joint_motion.configurations(times)
    want = original.joint_motion.configurations(s)
    assert np.max(np.abs(got - want)) < 1e-9


@pytest.mark.parametrize("case", list(CASES))
def test_uniform_keeps_every_limit_and_the_path(originals, case):
    original, chain = originals(case)
    retimed = retime(original, "uniform")
    new, k = retimed.plan, retimed.scale
    assert new.time_law is None and new.free is not None
    assert new.duration == pytest.approx(k * original.duration, rel=1e-14)
    assert np.allclose(new.free.links[0].durations, k * original.free.links[0].durations, rtol=1e-14, atol=0.0)
    ratio, _ = oracle_ratio(new, chain)
    assert 0.999 <= ratio <= 1 + 1e-6, ratio
    # the same configurations at k times the times, the waypoints at k times their times
    t = np.linspace(0.0, original.duration, 501)
    assert np.max(np.abs(new.joint_motion.configurations(k * t) - original.joint_motion.configurations(t))) < 1e-9
    assert np.max(np.abs(new.trajectory.position(new.trajectory.knots) - original.knots)) < 1e-9
    # a tip knot that was a knot of the free directions still is, exactly (the certificate needs it)
    shared = np.isin(original.trajectory.knots, original.free.knots)
    assert shared.sum() >= 2 and np.array_equal(np.isin(new.trajectory.knots, new.free.knots), shared)
    # re-certified: the same bound (the same configurations), to rounding
    assert new.check == "certified" and new.certified_min_clearance is not None
    assert abs(new.certified_min_clearance - original.certified_min_clearance) <= 1e-12 * original.certified_min_clearance
    # the slower of uniform and optimal is uniform
    assert retime(original, "optimal").plan.duration < new.duration


def test_cli_retimes_three_link_and_writes_its_plan(cli, tmp_path):
    """``arm-plan plan --robot three_link --retime uniform|optimal``: exit 0, the ``limits`` and
    ``retime`` lines, the plan JSON (time law or time scale, free directions) read back to the same
    motion, the CSV's joint columns the retimed ArmMotion's; ``segments`` exits 2 in one line."""
    import csv

    for method in ("uniform", "optimal"):
        out, table = tmp_path / f"{method}.json", tmp_path / f"{method}.csv"
        result = cli("plan", "report-task3", "--robot", "three_link", "--retime", method, "--out", str(out), "--csv", str(table))
        assert result.code == 0, result.err
        assert f"  retime     {method}: " in result.out and "within limits" in result.out
        data = json.loads(out.read_text())
        loaded = load_plan(out)
        assert loaded.free is not None and loaded.arm is not None and loaded.arm.dof == 3
        assert data["duration"] == loaded.duration and math.isclose(data["joints"]["time_scale"], loaded.duration / 8.0, rel_tol=1e-12)
        assert (data["time_law"] is not None) == (method == "optimal") == (loaded.time_law is not None)
        peaks = np.array([data["joints"]["peak_velocity"], data["joints"]["peak_effort"]])
        limits = np.array([data["joints"]["velocity_limit"], data["joints"]["effort_limit"]])
        assert np.max(peaks / limits) == pytest.approx(1.0, abs=1e-6)  # the URDF's effort limit binds
        with table.open() as handle:
            rows = list(csv.DictReader(handle))
        times = np.array([float(r["t"]) for r in rows])
        state = loaded.joint_motion.state(times)
        assert times[-1] == loaded.duration
        for j in range(3):
            assert np.max(np.abs(np.array([float(r[f"dq{j + 1}"]) for r in rows]) - state.dq[:, j])) <= 1e-12
            assert np.max(np.abs(np.array([float(r[f"q{j + 1}"]) for r in rows]) - state.q[:, j])) <= 1e-12
    assert_one_line_error(
        cli("plan", "report-task3", "--robot", "three_link", "--retime", "segments"), "--retime segments is for arms of two joints"
    )


@pytest.mark.parametrize("method", ["uniform", "optimal"])
def test_tip_limits_with_joint_limits_of_three_joints(method):
    """tip_speed and tip_acceleration with the joints' acceleration limits: all kept (sampled
    every 1e-4 s, the tip's speed and acceleration from the retimed motion), one binds."""
    original = _task3(Arm("three_link"), Limits(acceleration=(2.0, 2.0, 2.0), tip_speed=1.5, tip_acceleration=0.8))
    retimed = retime(original, method)
    new = retimed.plan
    ratio, _ = oracle_ratio(new, BUNDLED["three_link"])
    times = _sample_times(new)
    speed = float(np.max(np.linalg.norm(new.motion.velocity(times), axis=1))) / 1.5
    acceleration = float(np.max(np.linalg.norm(new.motion.acceleration(times), axis=1))) / 0.8
    assert max(ratio, speed, acceleration) <= 1 + 1e-6, (ratio, speed, acceleration)
    assert max(ratio, speed, acceleration) >= 0.999
    assert retimed.tip is not None and retimed.tip.worst_ratio <= 1 + 1e-9


def test_order_1_and_gravity_refuse_for_three_joints():
    """Order 1 with an acceleration limit: the joint velocity jump named (exit 3, RetimeError);
    an effort limit below gravity's own torque somewhere on the path: named too."""
    from arm_plan.retime.scaling import RetimeError

    arm = Arm("three_link")
    jumpy = plan(dataclasses.replace(load_scenario("report-task3"), order=1, limits=Limits(acceleration=(2.0, 2.0, 2.0))), arm)
    heavy = _task3(arm, Limits(effort=(50.0, 50.0, 50.0)), IN_PLANE)
    state = heavy.joint_motion.state(heavy.trajectory.sample_times(1e-3))
    static = oracle_torques(BUNDLED["three_link"], state.q, 0 * state.dq, 0 * state.ddq, IN_PLANE)
    assert np.abs(static[:, 0]).max() > 50.0  # the oracle agrees gravity alone is too much
    for method in ("uniform", "optimal"):
        with pytest.raises(RetimeError, match=r"order 1: the joint velocities jump from \(0, 0, 0\) to \(.*\) rad/s at t = 0 s"):
            retime(jumpy, method)
        with pytest.raises(RetimeError, match="no timing meets the effort limit of joint1: gravity alone needs"):
            retime(heavy, method)
