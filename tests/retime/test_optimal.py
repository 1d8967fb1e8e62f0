"""``--retime optimal``: within 1.02x of toppra's own optimum on a fine grid, every limit kept at 1e-4 s
sampling (one-sided at every grid point and knot) by an independent Pinocchio computation, the
chain rule checked by finite differences, the certified clearance carried over, the time law saved
and rebuilt bit for bit, and order 1 refused."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.dynamics import joint_motion_pinocchio, resolve_limits, torques_rnea
from arm_plan.io.plan_file import PlanFileError, load_plan
from arm_plan.io.plan_outputs import plan_to_dict, to_json
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import plan
from arm_plan.retime.scaling import RetimeError, retime
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits, Scenario, Waypoint
from arm_plan.trajectory.time_law import TimedPath, TimeLaw
from inertial_urdf import ArmSpec, write_urdf
from toppra_reference import toppra_duration

from conftest import assert_one_line_error

#: toppra's reference grid: this many even intervals of path time (plus the knots).
FINE_GRID = 2000
VERTICAL = (0.0, -9.81, 0.0)


def executed_peaks(arm: Arm, motion: TimedPath, gravity, elbow: int, dt: float = 1e-4) -> np.ndarray:
    """(3, 2) largest |qdot|, |qddot|, |tau| sampled every dt seconds and one-sided at both ends of every
    grid interval of the law, by Pinocchio (Jacobian, its time variation, RNEA) from the tip's motion."""
    law = motion.law
    times = np.append(np.arange(0.0, law.duration, dt), law.duration)
    interval = law.interval_of(times)
    ends = np.arange(law.s.size - 1)
    times = np.concatenate([times, law.times[:-1], law.times[1:]])
    interval = np.concatenate([interval, ends, ends])
    p, v, a = motion.tip(interval, times)
    q = arm.inverse_kinematics(p, elbow, continuous=False).reshape(-1, 2)
    qdot, qddot = joint_motion_pinocchio(arm, q, v, a)
    tau = torques_rnea(arm, q, qdot, qddot, gravity)
    return np.abs(np.stack([qdot, qddot, tau], axis=1)).max(axis=0)


def check_optimal(original, reference_grid: int = FINE_GRID, need_reference: bool = True):
    """Retime optimally; assert limits (1e-6 relative, 1e-4 s sampling) and, where toppra finds a
    parametrisation, the 1.02x bound; return both (the reference's duration NaN when toppra found none)."""
    retimed = retime(original, "optimal")
    new = retimed.plan
    assert new.time_law is not None and new.trajectory is original.trajectory  # the same path
    limits = resolve_limits(new.arm, new.scenario.limits).matrix()
    peaks = executed_peaks(new.arm, new.motion, new.scenario.gravity, new.elbow)
    with np.errstate(invalid="ignore"):
        ratio = float(np.nanmax(peaks / limits))
    assert ratio <= 1 + 1e-6, ratio
    # some limit binds (it is not merely slow)
    assert retimed.joints is not None and retimed.joints.worst_ratio >= 1 - 1e-9
    assert ratio >= 0.999, ratio
    reference = toppra_duration(original, reference_grid)
    if need_reference or math.isfinite(reference.duration):
        assert new.duration <= 1.02 * reference.duration, (new.duration, reference.duration)
    assert retimed.joints is not None and retimed.joints.within_limits
    return retimed, reference


@pytest.fixture(scope="module")
def heavy_arm(tmp_path_factory):
    return Arm(write_urdf(tmp_path_factory.mktemp("optimal") / "arm.urdf", ArmSpec(velocity=None, effort=None)))


def test_task3_velocity_and_acceleration_limits_match_toppra(heavy_arm):
    scenario = dataclasses.replace(load_scenario("report-task3"), limits=Limits(velocity=(2.0, 2.0), acceleration=(5.0, 5.0)))
    original = plan(scenario, heavy_arm)
    retimed, reference = check_optimal(original)
    assert 0.95 * reference.duration <= retimed.plan.duration  # not faster than the optimum can be (grid slack)


def test_task3_bundled_arm_with_effort_limit_matches_toppra():
    scenario = dataclasses.replace(load_scenario("report-task3"), limits=Limits(velocity=(2.0, 2.0), acceleration=(5.0, 5.0)))
    original = plan(scenario, Arm("two_link"))
    retimed, _ = check_optimal(original)
    uniform = retime(original, "uniform").plan
    assert retimed.plan.duration < uniform.duration / 1.5  # issue 22: uniform was 1.98x toppra's


def _random_scenario(rng: np.random.Generator, order: int, mode: str, limits: Limits) -> Scenario:
    angles = rng.uniform(0.4, 2.6, size=3)
    radii = rng.uniform(6.0, 15.0, size=3)
    points = [(float(r * math.cos(a)), float(r * math.sin(a))) for r, a in zip(radii, angles, strict=True)]
    return Scenario(
        waypoints=tuple(Waypoint(p) for p in points),
        durations=tuple(float(d) for d in rng.uniform(2.0, 6.0, size=2)),
        obstacles=(),
        order=order,
        mode=mode,  # type: ignore[arg-type]
        gravity=VERTICAL,
        limits=limits,
    )


LIMIT_SETS = (
    Limits(velocity=(1.5, 2.5), acceleration=(2.0, 3.0)),
    Limits(acceleration=(1.0, 1.5), effort=(1500.0, 700.0)),
    Limits(velocity=(1.0, 1.2), acceleration=(3.0, 3.0), effort=(1500.0, 500.0)),
)


RANDOM_CASES = ((3, "smooth", 0), (3, "straight", 1), (7, "smooth", 2), (9, "straight", 0), (5, "smooth", 2), (9, "smooth", 1))


def test_random_arm_plans_within_toppra_and_limits(heavy_arm):
    """Orders 3-9, both modes, three limit combinations: limits kept on every case; within 1.02x of
    toppra (1000 even grid intervals plus the knots) on every case toppra parametrises: 4 of these 6
    (measured 1.003-1.008x); it fails on the two order-9 paths, which rest with vanishing
    derivatives (its Seidel LPs return NaN there)."""
    compared = 0
    for order, mode, limits in RANDOM_CASES:
        rng = np.random.default_rng(1000 + order * 10 + limits)
        original = plan(_random_scenario(rng, order, mode, LIMIT_SETS[limits]), heavy_arm)
        _, reference = check_optimal(original, reference_grid=1000, need_reference=False)
        compared += math.isfinite(reference.duration)
    assert compared >= 4, compared


def test_a_path_toppra_cannot_parametrise_is_retimed_within_the_limits(heavy_arm):
    """Order 5, straight mode (the path stops at its interior knot), acceleration and effort limits:
    toppra's Seidel passes fail on this path (also piece by piece between the stops); ours keeps every
    limit, checked independently at 1e-4 s."""
    rng = np.random.default_rng(1000 + 5 * 10 + 1)
    original = plan(_random_scenario(rng, 5, "straight", LIMIT_SETS[1]), heavy_arm)
    assert math.isnan(toppra_duration(original, 1000).duration)
    new = retime(original, "optimal").plan
    limits = resolve_limits(new.arm, new.scenario.limits).matrix()
    with np.errstate(invalid="ignore"):
        ratio = float(np.nanmax(executed_peaks(new.arm, new.motion, new.scenario.gravity, new.elbow) / limits))
    assert 0.999 <= ratio <= 1 + 1e-6


def test_chain_rule_against_finite_differences():
    original = plan(dataclasses.replace(load_scenario("report-task3"), limits=Limits(acceleration=(5.0, 5.0))), Arm("two_link"))
    motion = retime(original, "optimal").plan.motion
    assert isinstance(motion, TimedPath)
    law = motion.law
    mids = (law.times[:-1] + law.times[1:]) / 2  # inside intervals: everything smooth there
    h = 1e-6 * float(np.diff(law.times).min())
    numeric_v = (motion.position(mids + h) - motion.position(mids - h)) / (2 * h)
    numeric_a = (motion.position(mids + h) - 2 * motion.position(mids) + motion.position(mids - h)) / h**2
    assert np.allclose(motion.velocity(mids), numeric_v, rtol=0, atol=1e-6 * np.abs(numeric_v).max())
    h2 = 1e-3 * float(np.diff(law.times).min())
    numeric_a = (motion.position(mids + h2) - 2 * motion.position(mids) + motion.position(mids - h2)) / h2**2
    assert np.allclose(motion.acceleration(mids), numeric_a, rtol=0, atol=1e-4 * np.abs(numeric_a).max())


def test_certified_clearance_carries_over_and_bounds_the_retimed_motion():
    original = plan(dataclasses.replace(load_scenario("report-task3"), limits=Limits(acceleration=(5.0, 5.0))), Arm("two_link"))
    new = retime(original, "optimal").plan
    assert new.certified_min_clearance == original.certified_min_clearance
    motion = new.motion
    times = motion.sample_times(1e-4)
    dense = ClearanceEngine(new.scenario.obstacles, new.arm).profile_at(times, motion.position(times), new.elbow)
    assert new.certified_min_clearance is not None
    assert new.certified_min_clearance <= dense.min_clearance
    # the same configurations: the minimum of the path and of the motion agree to the sampling
    assert abs(dense.min_clearance - original.min_clearance) < 1e-6
    # the minimum clearance's time is executed time: the tip is where the path had it
    assert new.worst is not None and original.worst is not None
    assert np.allclose(motion.position(np.array([new.worst.time]))[0], original.worst.point, atol=1e-9)


def test_plan_file_keeps_the_time_law_bit_for_bit(tmp_path):
    original = plan(dataclasses.replace(load_scenario("report-task3"), limits=Limits(acceleration=(5.0, 5.0))), Arm("two_link"))
    new = retime(original, "optimal").plan
    data = plan_to_dict(new)
    assert data["duration"] == new.duration and data["schema_version"] == 3
    path = tmp_path / "plan.json"
    path.write_text(to_json(data), encoding="utf-8")
    loaded = load_plan(path)
    assert loaded.time_law is not None and new.time_law is not None
    for name in ("s", "sdot", "times", "sddot"):
        assert np.array_equal(getattr(loaded.time_law, name), getattr(new.time_law, name))
    assert to_json(plan_to_dict(loaded)) == to_json(data)
    assert loaded.joint_profile is not None and loaded.joint_profile.within_limits
    edited = json.loads(path.read_text())
    edited["time_law"]["t"][5] *= 1.001
    path.write_text(json.dumps(edited))
    with pytest.raises(PlanFileError, match=r"time_law\.t"):
        load_plan(path)


def test_segments_is_never_faster_than_optimal_and_says_it_is_deprecated(cli):
    original = plan(dataclasses.replace(load_scenario("report-task3"), limits=Limits(acceleration=(5.0, 5.0))), Arm("two_link"))
    optimal = retime(original, "optimal").plan.duration
    segments = retime(original, "segments").plan.duration
    assert optimal < segments
    result = cli("plan", "report-task3", "--robot", "two_link", "--retime", "segments")
    assert result.code == 0 and "deprecated" in result.out


def test_time_law_algebra():
    rng = np.random.default_rng(7)
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 1.0, 30))])
    sdot = np.concatenate([[0.0], rng.uniform(0.2, 3.0, 29), [0.0]])
    law = TimeLaw.from_grid(s, sdot)
    point = law.at(law.times[1:], np.arange(30))  # each interval's own end
    assert np.allclose(point.s, s[1:], rtol=1e-13) and np.allclose(point.sdot, sdot[1:], atol=1e-12)
    t = np.sort(rng.uniform(0, law.duration, 200))
    assert np.allclose(law.time_of(law.at(t).s), t, rtol=0, atol=1e-9 * law.duration)
    h = 1e-7
    numeric = (law.at(t + h).s - law.at(t - h).s) / (2 * h)
    assert np.allclose(numeric, law.at(t).sdot, atol=1e-6)
    assert law.scaled(2.0).duration == pytest.approx(2 * law.duration, rel=1e-14)


def _order1_scenario(limits: Limits) -> Scenario:
    return dataclasses.replace(load_scenario("report-task3"), order=1, mode="straight", obstacles=(), limits=limits)


def test_order_1_accelerations_and_torques_are_infinite_at_the_jumps():
    arm = Arm("two_link")
    order1 = plan(_order1_scenario(Limits(acceleration=(0.5, 0.5))), arm)
    profile = order1.joint_profile
    assert profile is not None and profile.jumps
    assert profile.jumps[0].time == 0.0 and profile.jumps[0].before == (0.0, 0.0)
    assert np.all(np.isinf(profile.peaks[1])) and np.all(np.isinf(profile.peaks[2]))
    assert not profile.within_limits
    assert len(profile.jumps) == 3  # t = 0, the knot, the end
    from arm_plan.io.joint_outputs import limits_lines

    assert "jump at 3 instants" in limits_lines(order1)[0]
    # the first jump's velocities are the first segment's joint speeds (an independent Jacobian solve)
    q0 = arm.inverse_kinematics(order1.trajectory.position(np.array([0.0])), order1.elbow, continuous=False).reshape(-1, 2)
    expected = np.linalg.solve(arm.jacobians(q0)[0], order1.trajectory.velocity(np.array([0.0]))[0])
    assert np.allclose(profile.jumps[0].after, expected, rtol=1e-9)
    with pytest.raises(RetimeError, match="jump"):
        retime(order1, "optimal")
    with pytest.raises(RetimeError, match="jump"):
        retime(order1, "uniform")
    # one-sided knot velocities in the plan file, not zeros
    data = plan_to_dict(order1)
    assert all(v is None for v in data["velocities"])
    slopes = [
        [(b - a) / d for a, b in zip(p, q, strict=True)]
        for p, q, d in zip(data["waypoints"], data["waypoints"][1:], data["durations"], strict=False)
    ]
    assert np.allclose(data["knot_velocities_one_sided"]["after"][:-1], slopes, rtol=1e-12)
    assert np.allclose(data["knot_velocities_one_sided"]["before"][1:], slopes, rtol=1e-12)


def test_order_1_with_only_velocity_limits_is_finite():
    order1 = plan(_order1_scenario(Limits(velocity=(0.5, 0.5))), Arm("two_link"))
    profile = order1.joint_profile
    assert profile is not None and np.all(np.isfinite(profile.peaks[0]))


def test_cli_order_1_retime_exits_3_naming_the_jump(cli, tmp_path):
    scenario = tmp_path / "order1.toml"
    text = (
        'order = 1\nmode = "straight"\nrobot = "two_link"\ndurations = [3.0, 5.0]\n[limits]\nacceleration = [0.5, 0.5]\n'
        "[[waypoints]]\nposition = [2.0, 5.0]\n[[waypoints]]\nposition = [5.0, 8.0]\n[[waypoints]]\nposition = [14.0, 7.0]\n"
    )
    scenario.write_text(text, encoding="utf-8")
    assert_one_line_error(cli("plan", str(scenario), "--retime", "optimal"), "jump", code=3)


def test_executed_profile_peaks_are_never_below_dense_samples(heavy_arm):
    """The peak search on a time law's intervals against 2,001 samples per interval, in units of the
    limit, on the order-9 case whose acceleration peaks just inside an interval's end. Near the
    path's rests the order-9 polynomials' derivatives carry round-off of ~1e-6 relative
    (cancellation): a sample can exceed a refined peak by ~1e-7 of the limit there (measured), so
    the bound is the 1e-6 of the limits' contract; it does not resolve the 2e-7 that the end
    bracket's midpoint probe alone missed (fixed with the probe just inside the end)."""
    from arm_plan.dynamics.model import PlanarModel
    from arm_plan.dynamics.peaks import evaluate

    rng = np.random.default_rng(1000 + 9 * 10 + 0)
    new = retime(plan(_random_scenario(rng, 9, "straight", LIMIT_SETS[0]), heavy_arm), "optimal").plan
    profile, motion = new.joint_profile, new.motion
    assert profile is not None and profile.piece_peaks is not None and isinstance(motion, TimedPath)
    law, planar = motion.law, PlanarModel.from_arm(heavy_arm)
    limits = profile.limits.matrix()
    fraction = np.linspace(0.0, 1.0, 2001)
    worst = 0.0
    for chunk in np.array_split(np.arange(law.s.size - 1), 8):
        times = (law.times[chunk, None] + fraction * np.diff(law.times)[chunk, None]).reshape(-1)
        values, _ = evaluate(planar, new.elbow, motion.tip, new.scenario.gravity, np.repeat(chunk, fraction.size), times)
        dense = values.reshape(chunk.size, fraction.size, 3, 2).max(axis=1)
        with np.errstate(invalid="ignore"):
            worst = max(worst, float(np.nanmax((dense - profile.piece_peaks[chunk]) / limits)))
    assert worst <= 1e-6, worst


def test_sweep_retime_option_gives_the_retimed_duration():
    from arm_plan.sweeps.run import sweep

    scenario = dataclasses.replace(load_scenario("report-task3"), limits=Limits(acceleration=(5.0, 5.0)))
    result = sweep(scenario, ["margin=0:0.001:2"], arm="two_link", workers=1, retime="optimal")
    expected = [retime(plan(dataclasses.replace(scenario, margin=m), Arm("two_link")), "optimal").plan.duration for m in (0.0, 0.001)]
    assert [row.duration for row in result.rows] == expected


def test_cli_csv_and_json_are_in_executed_time(cli, tmp_path):
    out, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    result = cli("plan", "report-task3", "--retime", "optimal", "--out", str(out), "--csv", str(csv))
    assert result.code == 0 and "retime     optimal:" in result.out
    data = json.loads(out.read_text())
    assert data["time_law"] is not None and data["duration"] == data["time_law"]["t"][-1] < math.fsum(data["durations"])
    table = np.genfromtxt(csv, delimiter=",", names=True)
    assert table["t"][0] == 0.0 and table["t"][-1] == data["duration"]
    loaded = load_plan(out)
    motion = loaded.motion
    assert isinstance(motion, TimedPath)
    # rest at both ends (the scenario's): the law starts and ends at sdot = 0
    assert loaded.time_law is not None and loaded.time_law.sdot[0] == 0.0 and loaded.time_law.sdot[-1] == 0.0
    assert np.all(motion.velocity(np.array([0.0, motion.duration])) == 0.0)
    # the CSV's joint speeds at executed times: Pinocchio's J^-1 of the executed tip velocity
    rows = np.arange(0, table.size, 97)
    t = table["t"][rows]
    q = np.stack([table["q1"][rows], table["q2"][rows]], axis=1)
    velocity = motion.velocity(t)
    expected, _ = joint_motion_pinocchio(loaded.arm, q, velocity, np.zeros_like(velocity))
    assert np.allclose(np.stack([table["dq1"][rows], table["dq2"][rows]], axis=1), expected, rtol=1e-9, atol=1e-12)
    assert np.allclose(np.stack([table["x"][rows], table["y"][rows]], axis=1), motion.position(t), rtol=0, atol=1e-12)


def test_velocity_limits_alone_near_vanishing_derivatives_are_not_slowed_down(heavy_arm):
    """Order 9, velocity limits only (u unbounded): near the rests q' vanishes to fourth order, so the
    velocity rows' u coefficient 2 lambda delta q'^2 / v^2 is tiny next to other rows'. Such a row must
    still bound u through x(s) = x_i + 2 u (s - s_i): dropping its u term let x jump between grid points,
    the continuous peaks then exceeded the limit 4.65x and the whole law was slowed 4.65x (11.84 s
    against toppra's 2.55 s on this path, 1.56x slower than the planned timing itself)."""
    scenario = Scenario(
        waypoints=(
            Waypoint((3.2230137140153943, 11.512049317821397)),
            Waypoint((8.262377067773434, 10.048970003564166)),
            Waypoint((-4.240215103258281, 6.561213144588207)),
        ),
        durations=(2.5374069491935702, 5.054500358550685),
        obstacles=(),
        order=9,
        mode="smooth",
        gravity=VERTICAL,
        limits=Limits(velocity=(0.7, 0.8)),
    )
    original = plan(scenario, heavy_arm)
    retimed, reference = check_optimal(original, reference_grid=1000)
    assert retimed.slowdown < 1.001, retimed.slowdown
    assert 0.98 * reference.duration <= retimed.plan.duration < original.duration  # measured 0.998x toppra's


def test_order_1_massless_arm_with_an_effort_limit_is_retimed(tmp_path):
    """A massless arm's torques are 0 even at order 1's jumps (no impulse without inertia): the plan is
    within its effort limit, so retiming must not refuse it for 'unbounded torque'."""
    arm = Arm(write_urdf(tmp_path / "massless.urdf", ArmSpec(velocity=None, effort=None, inertial=False)))
    order1 = plan(_order1_scenario(Limits(velocity=(0.5, 0.5), effort=(10.0, 10.0))), arm)
    assert order1.joint_profile is not None and order1.joint_profile.jumps and order1.joint_profile.within_limits
    for method in ("uniform", "optimal"):
        retimed = retime(order1, method)
        assert retimed.joints is not None and retimed.joints.within_limits
        assert retimed.joints.peaks[0].max() == pytest.approx(0.5, rel=1e-6)  # the velocity limit binds


def test_ten_segments_whose_durations_sum_apart_from_their_last_knot_are_retimed(tmp_path):
    """Fuzzing (F2): ten 0.1 s segments end at knot 0.9999999999999999 s (a running sum) while
    numpy's pairwise sum of the durations is 1.0 s; the law's grid ends at the last knot, so binding
    it to the path compared it with the wrong end and a valid problem was refused (exit 2)."""
    durations = [0.1] * 10
    assert float(np.cumsum(durations)[-1]) != float(np.sum(durations))  # the premise
    waypoints = tuple(Waypoint((10.0, 5.0 + 0.01 * i)) for i in range(11))
    original = plan(Scenario(name="ten", waypoints=waypoints, durations=tuple(durations), robot="two_link"), Arm("two_link"))
    assert original.trajectory.knots[-1] != original.trajectory.duration
    retimed = retime(original, "optimal")
    new = retimed.plan
    assert new.time_law is not None and new.time_law.s[-1] == original.trajectory.knots[-1]
    assert retimed.joints is not None and retimed.joints.within_limits
    # the executed motion ends where the path ends, at rest
    end = new.motion.position(np.array([new.duration]))[0]
    assert np.array_equal(end, original.trajectory.position(np.array([original.trajectory.knots[-1]]))[0])
    assert abs(end[1] - 5.1) < 1e-9
    # it round-trips through the plan file
    path = tmp_path / "plan.json"
    path.write_text(to_json(plan_to_dict(new)), encoding="utf-8")
    assert load_plan(path).duration == new.duration
