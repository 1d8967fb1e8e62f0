"""Retry tactics, and exit 3 that tells the truth (issue 18 item 9).

With ``--shift seed`` or ``bisect`` a straight segment tangent to an obstacle inflated by the margin
(touching it, or within 1e-9 m of it either side) used to exit 3 with "no obstacle blocks the
tip's straight path, yet it is not clear; no via point to move". These cases are rebuilt here (a
point end-effector, and the two-link arm on Task 3) and must now plan; each plan's clearance is
checked by this file's own oracle: the analytic distance from the tip (and from each link, a
segment from the base to the elbow and from the elbow to the tip, by the law of cosines) to the
disc, sampled every 1e-4 s and its smallest sample refined by a bounded scalar minimisation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, load_scenario, plan
from arm_plan.planner import PlanOptions

from conftest import assert_one_line_error, dense_times, max_examples, oracle_arm_clearance, oracle_point_clearance, oracle_point_segment

R = 1.5


def true_minimum(trajectory, clearance) -> float:
    """The smallest of ``clearance(points)`` along ``trajectory``: samples every 1e-4 s, the
    smallest refined between its neighbours (a bounded Brent search on the scalar time)."""
    t = dense_times(trajectory, 1e-4)
    values = clearance(trajectory.position(t))
    k = int(np.argmin(values))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, t.size - 1)]
    refined = minimize_scalar(
        lambda s: float(clearance(trajectory.position(np.array([s])))[0]), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
    )
    return min(float(values[k]), float(refined.fun))


def point_case(delta: float, margin: float, mode: str) -> Scenario:
    """A -> B along the x axis, a disc above it whose margin-inflated circle is ``delta`` metres from
    the segment (0: tangent; negative: overlapping by that much)."""
    return Scenario(
        waypoints=(Waypoint((0.0, 0.0)), Waypoint((10.0, 0.0))),
        durations=(5.0,),
        obstacles=(Obstacle((5.0, R + margin + delta), R),),
        margin=margin,
        mode=mode,
    )


def arm_case(delta: float, margin: float, mode: str) -> Scenario:
    """Task 3 with one disc of radius 0.8 m above segment BC (away from the arm's base), its
    margin-inflated circle ``delta`` metres from BC's midpoint."""
    base = load_scenario("report-task3")
    b, c = np.array([5.0, 8.0]), np.array([14.0, 7.0])
    d = (c - b) / np.hypot(*(c - b))
    centre = b + 0.5 * (c - b) + (0.8 + margin + delta) * np.array([-d[1], d[0]])
    return Scenario(
        waypoints=base.waypoints,
        durations=base.durations,
        obstacles=(Obstacle((float(centre[0]), float(centre[1])), 0.8),),
        order=base.order,
        mode=mode,
        margin=margin,
    )


@pytest.mark.parametrize("shift", ["seed", "bisect"])
@pytest.mark.parametrize("mode", ["straight", "smooth"])
@pytest.mark.parametrize("margin", [0.0, 0.05])
@pytest.mark.parametrize("delta", [0.0, -1e-9, 1e-9, -1e-12])
def test_a_segment_tangent_to_a_disc_is_planned_around_it(delta, margin, mode, shift):
    scenario = point_case(delta, margin, mode)
    # The segment really is tangent: its distance to the centre is the inflated radius, to 1e-9 m.
    assert abs(abs(scenario.obstacles[0].center[1]) - (R + margin)) <= 1e-9 + 1e-15
    result = plan(scenario, None, PlanOptions(shift=shift))
    truth = true_minimum(result.trajectory, lambda p: oracle_point_clearance(p, scenario.obstacles))
    assert truth > margin
    assert margin < result.certified_min_clearance <= truth + 1e-9
    # Where the plan touches down is where the oracle says, and at the plan's own minimum.
    assert result.min_clearance == pytest.approx(truth, abs=1e-9)
    if delta <= 0:  # touching or overlapping: a via point goes around, on the right of the disc seen along AB
        assert [(v.segment, v.side, v.obstacle) for v in result.via_points] == [(0, -1, 0)]
        assert -1e-5 < result.via_points[0].position[1] < 0.0  # a hair below the axis: the path stays nearly straight
        assert result.path_length == pytest.approx(10.0, abs=1e-5)


@pytest.mark.parametrize("shift", ["seed", "bisect"])
@pytest.mark.parametrize("mode", ["straight", "smooth"])
@pytest.mark.parametrize(("delta", "margin"), [(0.0, 0.0), (-1e-9, 0.0), (1e-9, 0.0), (0.0, 0.05), (-1e-9, 0.05), (5e-10, 0.05)])
def test_an_arm_whose_tip_path_is_tangent_to_a_disc_is_planned(delta, margin, mode, shift):
    scenario = arm_case(delta, margin, mode)
    arm = Arm("two_link")
    result = plan(scenario, arm, PlanOptions(shift=shift))
    l1, l2 = arm.link_lengths
    truth = true_minimum(result.trajectory, lambda p: oracle_arm_clearance(p, scenario.obstacles, l1, l2, result.elbow))
    assert truth > margin
    assert margin < result.certified_min_clearance <= truth + 1e-9


def test_the_cli_plans_a_tangent_segment_with_seed(cli, tmp_path):
    path = tmp_path / "tangent.toml"
    path.write_text(
        "durations = [5.0]\n[[waypoints]]\nposition = [0.0, 0.0]\n[[waypoints]]\nposition = [10.0, 0.0]\n"
        "[[obstacles]]\ncenter = [5.0, 1.5]\nradius = 1.5\n"
    )
    for shift in ("seed", "bisect"):
        result = cli("plan", str(path), "--robot", "none", "--shift", shift, "--out", str(tmp_path / f"{shift}.json"))
        assert result.code == 0, result.err
        assert (tmp_path / f"{shift}.json").exists()


def test_random_tangent_segments_plan_with_seed_and_bisect():
    """Random segments, discs tangent to them (or within 1e-9 m, or overlapping the inflated
    circle by 1e-9 m) on a random side, with and without a margin: every one plans, clear by the oracle."""
    stats = {"examples": 0, "planned": 0}

    @settings(max_examples=max_examples(24), deadline=None)
    @given(
        a=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
        heading=st.floats(0, 2 * math.pi),
        length=st.floats(3, 15),
        where=st.floats(0.2, 0.8),
        radius=st.floats(0.3, 2.0),
        side=st.sampled_from([1, -1]),
        delta=st.sampled_from([0.0, 1e-9, -1e-9]),
        margin=st.sampled_from([0.0, 0.02]),
        shift=st.sampled_from(["seed", "bisect"]),
        mode=st.sampled_from(["straight", "smooth"]),
    )
    def run(a, heading, length, where, radius, side, delta, margin, shift, mode):
        stats["examples"] += 1
        u = np.array([math.cos(heading), math.sin(heading)])
        pa = np.array(a)
        pb = pa + length * u
        centre = pa + where * length * u + side * (radius + margin + delta) * np.array([-u[1], u[0]])
        scenario = Scenario(
            waypoints=(Waypoint((float(pa[0]), float(pa[1]))), Waypoint((float(pb[0]), float(pb[1])))),
            durations=(length / 2,),
            obstacles=(Obstacle((float(centre[0]), float(centre[1])), radius),),
            margin=margin,
            mode=mode,
        )
        result = plan(scenario, None, PlanOptions(shift=shift))
        truth = true_minimum(result.trajectory, lambda p: oracle_point_clearance(p, scenario.obstacles))
        assert truth > margin and margin < result.certified_min_clearance <= truth + 1e-9
        stats["planned"] += 1

    run()
    assert stats["examples"] >= max_examples(24) and stats["planned"] == stats["examples"], stats


def test_a_failed_search_says_no_plan_was_found_with_its_shift():
    # Task 3 with a disc below BC that only link 2 sweeps: seed has no link detours, so it finds
    # nothing, and says so; it does not claim that no plan can exist (optimal finds one).
    base = load_scenario("report-task3")
    scenario = Scenario(waypoints=base.waypoints, durations=base.durations, obstacles=(Obstacle((9.25, 5.875), 1.5),), order=base.order)
    arm = Arm("two_link")
    with pytest.raises(PlanningError, match=r"^no plan found with --shift seed: the best attempt .* blocked by link2") as caught:
        plan(scenario, arm, PlanOptions(shift="seed"))
    assert "no plan can exist" not in str(caught.value)
    assert plan(scenario, arm).is_clear


def test_proofs_say_no_plan_can_exist(cli, tmp_path):
    inside = tmp_path / "inside.toml"
    inside.write_text(
        "durations = [3.0]\n[[waypoints]]\nposition = [0.0, 0.0]\n[[waypoints]]\nposition = [10.0, 0.0]\n"
        "[[obstacles]]\ncenter = [10.2, 0.0]\nradius = 0.5\n"
    )
    assert_one_line_error(cli("plan", str(inside), "--robot", "none"), "no plan can exist: waypoint B", code=3)
    ring = "".join(
        f"[[obstacles]]\ncenter = [{10 + 3 * math.cos(a)}, {3 * math.sin(a)}]\nradius = 1.2\n"
        for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)
    )
    walled = tmp_path / "walled.toml"
    walled.write_text("durations = [3.0]\n[[waypoints]]\nposition = [0.0, 0.0]\n[[waypoints]]\nposition = [10.0, 0.0]\n" + ring)
    for shift in ("optimal", "seed"):
        assert_one_line_error(
            cli("plan", str(walled), "--robot", "none", "--shift", shift), "no plan can exist: the obstacles leave no gap", code=3
        )
    far = tmp_path / "far.toml"
    far.write_text('robot = "two_link"\ndurations = [3.0]\n[[waypoints]]\nposition = [2.0, 5.0]\n[[waypoints]]\nposition = [19.0, 1.0]\n')
    assert_one_line_error(cli("plan", str(far)), "no plan can exist: waypoint B", code=3)


def _pocket(gap: float) -> Scenario:
    """B at the centre of a ring of 11 discs (radius 1.2 m, 12 places at radius 2.4 m + ``gap``,
    the one facing A left out): neighbours overlap, and the two beside the missing one leave a gap
    of ``gap`` metres (negative: they overlap) on the straight line from A."""
    rho, r = 2.4 + gap, 1.2
    angles = [2 * math.pi * k / 12 for k in range(12) if k != 6]
    discs = tuple(Obstacle((10.0 + rho * math.cos(a), rho * math.sin(a)), r) for a in angles)
    return Scenario(waypoints=(Waypoint((0.0, 0.0)), Waypoint((10.0, 0.0))), durations=(5.0,), obstacles=discs, mode="straight")


@pytest.mark.parametrize("shift", ["optimal", "bisect"])
def test_a_gap_narrower_than_optimals_slack_is_still_a_gap(shift):
    # A gap of 1e-7 m: optimal routes around discs grown by 1e-7 m and sees none, but a plan exists
    # (the straight line passes 5e-8 m from both discs); it must plan, not claim that none can exist.
    scenario = _pocket(1e-7)
    result = plan(scenario, None, PlanOptions(shift=shift))
    truth = true_minimum(result.trajectory, lambda p: oracle_point_clearance(p, scenario.obstacles))
    assert truth == pytest.approx(5e-8, abs=1e-12)
    assert 0.0 < result.certified_min_clearance <= truth + 1e-12
    with pytest.raises(PlanningError, match=r"^no plan can exist: the obstacles leave no gap"):
        plan(_pocket(-1e-7), None, PlanOptions(shift=shift))


def _walled_gap(gap: float) -> Scenario:
    """A below a wall of unit discs along y = 0 (centres -12 .. 0 m, then 2 + ``gap`` .. 14 + ``gap``
    m, 1.5 m apart: neighbours overlap), the wall closed into a U below A, so the only way out is
    the ``gap`` metres between the discs at 0 and 2 + ``gap``; B above the wall, up and to the left:
    the way through the gap wraps about 140 degrees around the disc at the origin."""

    def line(p: tuple[float, float], q: tuple[float, float]) -> list[tuple[float, float]]:
        n = math.ceil(math.hypot(q[0] - p[0], q[1] - p[1]) / 1.5)
        return [(p[0] + (q[0] - p[0]) * k / n, p[1] + (q[1] - p[1]) * k / n) for k in range(n + 1)]

    right = 14.0 + gap
    centres = [(-12.0 + 1.5 * k, 0.0) for k in range(9)] + [(2.0 + gap + 1.5 * k, 0.0) for k in range(9)]
    centres += line((-12.0, 0.0), (-12.0, -8.0)) + line((-12.0, -8.0), (right, -8.0)) + line((right, -8.0), (right, 0.0))
    discs = tuple(Obstacle(c, 1.0) for c in dict.fromkeys(centres))
    return Scenario(waypoints=(Waypoint((-3.0, -2.5)), Waypoint((-4.0, 2.2))), durations=(5.0,), obstacles=discs, mode="straight")


def _witness_through_the_gap(scenario: Scenario, gap: float) -> np.ndarray:
    """This file's own polyline from A to B through the gap: the tangents from A and B to the circle
    of radius 1 + gap/2 about the origin, and that circle's arc between them (counter-clockwise
    through angle 0, between the two discs) as 4000 chords, each well beyond radius 1 + gap/4."""
    rho = 1.0 + gap / 2
    a, b = (np.array(w.position) for w in scenario.waypoints)
    # The tangent points' angles about the origin: A's below the wall, B's above it.
    start = math.atan2(a[1], a[0]) + math.acos(rho / math.hypot(*a))
    end = math.atan2(b[1], b[0]) - math.acos(rho / math.hypot(*b))
    assert -math.pi / 2 < start < 0 < end < math.pi / 2
    angles = np.linspace(start, end, 4001)
    return np.vstack([a, rho * np.stack([np.cos(angles), np.sin(angles)], axis=1), b])


@pytest.mark.parametrize("shift", ["optimal", "seed"])
def test_a_gap_too_narrow_for_the_routers_via_points_is_not_a_proof(shift):
    # A gap of 1e-5 m: the router's corners around the disc at the origin, even cut to 1/16 of the
    # usual arc, stick out further than that, so it finds no route; but a path exists (the witness,
    # clear of every disc by this file's exact point-segment distance), so the planner must not
    # claim that none can exist.
    gap = 1e-5
    scenario = _walled_gap(gap)
    witness = _witness_through_the_gap(scenario, gap)
    a, b = witness[:-1], witness[1:]
    clearance = min(float(np.min(oracle_point_segment(np.broadcast_to(o.center, a.shape), a, b))) - o.radius for o in scenario.obstacles)
    assert 0.0 < clearance <= gap / 2 + 1e-12
    with pytest.raises(PlanningError) as caught:
        plan(scenario, None, PlanOptions(shift=shift))
    assert str(caught.value).startswith(f"no plan found with --shift {shift}: "), caught.value
    assert "no plan can exist" not in str(caught.value)
    # A gap that is not there: the discs at 0 and 2 - 1e-5 m overlap, and that is a proof.
    with pytest.raises(PlanningError, match=r"^no plan can exist: the obstacles leave no gap"):
        plan(_walled_gap(-gap), None, PlanOptions(shift=shift))
