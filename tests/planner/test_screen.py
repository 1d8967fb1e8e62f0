"""The screen (a sampled, refined minimum) and the bisection that uses it instead of certifying every step.

Oracles: the analytic clearance of the test's own two-link IK and segment-disc distance (conftest),
sampled every 0.1 ms and refined by a golden-section search written here; and the plain bisection
(every step certified), obtained by making the planner's screen the certifying judge and switching
its root-finding off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import arm_plan.planner.common_shift as stepping
import arm_plan.planner.judges as judges
from arm_plan import Arm, ClearanceEngine, Obstacle, Scenario, Waypoint, load_scenario, plan
from arm_plan.planner import PlanOptions
from arm_plan.planner.screen import screen

from conftest import dense_times, oracle_arm_clearance, oracle_point_clearance


def _oracle_minimum(result) -> float:
    """Smallest clearance of the plan: dense analytic samples, then golden section around the smallest."""

    def clearance(t: np.ndarray) -> np.ndarray:
        points = result.trajectory.position(np.atleast_1d(t))
        if result.arm is None:
            return oracle_point_clearance(points, result.scenario.obstacles)
        l1, l2 = result.arm.link_lengths
        return oracle_arm_clearance(points, result.scenario.obstacles, l1, l2, result.elbow, result.arm.link_radii[0])

    t = dense_times(result.trajectory, 1e-4)
    values = clearance(t)
    best = float(values.min())
    for i in np.argsort(values)[:5]:  # the smallest samples, each refined between its neighbours
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
        ratio = (math.sqrt(5) - 1) / 2
        for _ in range(80):
            x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
            if clearance(np.array([x1]))[0] <= clearance(np.array([x2]))[0]:
                hi = x2
            else:
                lo = x1
        best = min(best, float(clearance(np.array([(lo + hi) / 2]))[0]))
    return best


@pytest.mark.parametrize(
    ("name", "robot", "mode", "shift"),
    [
        ("report-task2", None, "straight", "bisect"),
        ("report-task2", None, "smooth", "optimal"),
        ("report-task3", "two_link", "straight", "bisect"),
        ("report-task3", "two_link", "smooth", "optimal"),
        ("report-task3", "two_link_r005", "straight", "seed"),
    ],
)
def test_the_screen_finds_the_true_minimum(name, robot, mode, shift):
    arm = None if robot is None else Arm(robot)
    result = plan(load_scenario(name), arm, PlanOptions(mode=mode, shift=shift))
    engine = ClearanceEngine(result.scenario.obstacles, arm)
    found = screen(engine, result.trajectory, result.elbow)
    truth = _oracle_minimum(result)
    assert found is not None
    # An evaluated clearance (never below the true minimum, up to rounding) that is the minimum.
    assert truth - 1e-12 <= found.clearance <= truth + 1e-9, (found.clearance, truth)
    assert result.certified_min_clearance is not None
    assert result.certified_min_clearance <= truth + 1e-12 <= result.min_clearance + 2e-12
    p = result.trajectory.position(np.array([found.time]))[0]
    assert found.point == (float(p[0]), float(p[1]))


def _point_scenarios() -> list[tuple[str, Scenario, Arm | None]]:
    rng = np.random.default_rng(12)
    out: list[tuple[str, Scenario, Arm | None]] = [
        ("task2", load_scenario("report-task2"), None),
        ("task3-arm", load_scenario("report-task3"), Arm("two_link")),
        ("case3-arm", load_scenario("report-case3"), Arm("two_link")),
    ]
    for k in range(4):
        a, b = (0.0, float(rng.uniform(-1, 1))), (10.0, float(rng.uniform(-1, 1)))
        disc = Obstacle((float(rng.uniform(4, 6)), float(rng.uniform(-0.8, 0.8))), float(rng.uniform(0.8, 2.0)))
        out.append((f"disc{k}", Scenario(waypoints=(Waypoint(a), Waypoint(b)), durations=(6.0,), obstacles=(disc,)), None))
    return out


@pytest.mark.parametrize(("label", "scenario", "arm"), _point_scenarios(), ids=lambda v: v if isinstance(v, str) else "")
def test_bisect_gives_the_plain_bisections_answer_with_one_certificate(label, scenario, arm, monkeypatch):
    options = PlanOptions(mode="straight", shift="bisect")
    calls = {"certify": 0}
    certify = judges.certify

    def counting(*args, **kwargs):
        calls["certify"] += 1
        return certify(*args, **kwargs)

    monkeypatch.setattr(judges, "certify", counting)
    fast = plan(scenario, arm, options)
    fast_certificates = calls["certify"]
    # The plain bisection: every step (and every midpoint) certified, no root-finding.
    monkeypatch.setattr(judges.CertifiedJudge, "screen", lambda self, elbow: self.search(elbow))
    monkeypatch.setattr(stepping, "_root", lambda *args: None)
    calls["certify"] = 0
    plain = plan(scenario, arm, options)
    assert plain.shift == fast.shift and plain.shift_iterations == fast.shift_iterations
    assert [v.position for v in plain.via_points] == [v.position for v in fast.via_points]
    assert plain.certified_min_clearance == fast.certified_min_clearance
    assert fast.shift > 0 and fast.is_clear
    # The plain one certifies every halving (from R/50 down to 1e-6 m: at least 10 of them); the
    # fast one its answer only (once per route that has one).
    assert calls["certify"] >= 10
    assert fast_certificates <= 2


def test_the_profile_is_computed_on_first_use_and_never_stale():
    import dataclasses

    scenario, arm = load_scenario("report-task3"), Arm("two_link")
    result = plan(scenario, arm, PlanOptions(mode="straight", dt=2e-3))
    assert result._computed.profile is None  # the planner did not sample it
    fresh = ClearanceEngine(scenario.obstacles, arm).profile(result.trajectory, 2e-3, result.elbow)
    profile = result.profile
    np.testing.assert_array_equal(profile.times, fresh.times)
    np.testing.assert_array_equal(profile.clearances, fresh.clearances)
    assert result.profile is profile  # computed once
    # The smallest clearance found is an evaluated one at or below every sample of the profile.
    assert result.min_clearance <= profile.min_clearance
    other = plan(scenario, arm, PlanOptions(mode="smooth", dt=2e-3))
    copy = dataclasses.replace(result, trajectory=other.trajectory)
    assert copy.profile.times[-1] == other.trajectory.duration
    np.testing.assert_array_equal(copy.profile.clearances, other.profile.clearances)
    short = ClearanceEngine(scenario.obstacles, arm).profile_at([0.0, 1.0], result.trajectory.position(np.array([0.0, 1.0])), 1)
    with pytest.raises(ValueError, match="spans"):
        result.keep_profile(short)
    # The cache is the plan's own: a copy has its own, the joint profile is computed once, the
    # plan's fields stay frozen.
    assert copy._computed is not result._computed
    joints = result.joint_profile
    assert joints is not None and result.joint_profile is joints
    assert dataclasses.replace(result).joint_profile is not joints
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.shift = 1.0  # type: ignore[misc]


def test_a_wrong_root_is_caught_by_the_certificate_and_the_bisection_goes_on(monkeypatch):
    scenario, arm = load_scenario("report-task3"), Arm("two_link")
    options = PlanOptions(mode="straight", shift="bisect")
    right = plan(scenario, arm, options)
    # A root far below the real one: every halving is decided "clear", the answer is blocked.
    monkeypatch.setattr(stepping, "_root", lambda trial, screen, n, margin, lo, hi, seen: (lo + 1e-12, 0.0))
    wrong = plan(scenario, arm, options)
    assert wrong.is_clear and wrong.certified_min_clearance > 0
    assert abs(wrong.shift - right.shift) <= 2 * stepping.BISECT_TOLERANCE
    t = dense_times(wrong.trajectory, 1e-4)
    l1, l2 = arm.link_lengths
    assert oracle_arm_clearance(wrong.trajectory.position(t), scenario.obstacles, l1, l2, wrong.elbow).min() > 0


def test_a_screener_keeps_its_last_answer_and_nothing_is_kept_outside_it():
    import arm_plan.planner.screen as screen_module
    from arm_plan.planner.screen import Screener

    assert not hasattr(screen_module, "_last")  # no module-level cache
    scenario, arm = load_scenario("report-task3"), Arm("two_link")
    result = plan(scenario, arm)
    other = plan(scenario, arm, PlanOptions(mode="straight"))
    engine = ClearanceEngine(scenario.obstacles, arm)
    screener = Screener(engine)
    first = screener(result.trajectory, result.elbow)
    spent = engine.queries
    assert spent > 0 and first == screen(ClearanceEngine(scenario.obstacles, arm), result.trajectory, result.elbow)
    assert screener(result.trajectory, result.elbow) == first and engine.queries == spent  # the same object: free
    assert screener(other.trajectory, other.elbow) != first and engine.queries > spent  # another: computed
    fresh = Screener(engine)  # a second screener shares nothing with the first
    before = engine.queries
    assert fresh(other.trajectory, other.elbow) == screener(other.trajectory, other.elbow)
    assert engine.queries > before
    again = engine.queries
    screener(other.trajectory, other.elbow)
    assert engine.queries == again


def test_the_refinement_skips_far_pairs_and_finds_the_same_minimum():
    from arm_plan.planner import given_trajectory
    from arm_plan.planner.screen import _picked

    scenario, arm = load_scenario("report-task3"), Arm("two_link")
    trajectory = given_trajectory(scenario)[0]
    far = [Obstacle((-17.0 + 2 * i, -10.5 + 3 * j), 0.5) for i in range(8) for j in range(8)]
    near = [*scenario.obstacles, Obstacle((6.0, 3.0), 0.5)]  # a second disc the arm passes close to
    alone, crowded = ClearanceEngine(near, arm), ClearanceEngine(near + far, arm)
    found_alone = screen(alone, trajectory, 1)
    before = crowded.queries
    found_crowded = screen(crowded, trajectory, 1)
    assert found_crowded == found_alone and found_alone is not None  # the same time, body, obstacle and float
    pairs = len(crowded.bodies) * len(crowded.obstacles)
    samples = 2 * 48 + 1
    assert crowded.queries - before < samples * pairs + 100 * len(crowded.bodies) * len(near)  # the refinement skipped the far discs
    # The fallback: entries above exact_below may be bounds, so those are computed again in full.
    times = np.linspace(0.0, trajectory.duration, 40)
    columns = np.arange(40) % pairs
    full = crowded.at_points(trajectory.position(times), 1)[1].reshape(40, -1)[np.arange(40), columns]
    for exact_below in (-1.0, 0.5, 3.0, None):
        assert np.array_equal(_picked(crowded, trajectory, 1, times, columns, exact_below), full)
    assert np.sum(full > 3.0) > 10  # far pairs were picked too, so a bound would have shown
