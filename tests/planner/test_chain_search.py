"""The joint-space search of arms of 3 or more joints, checked by the test's own kinematics and distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from chain_oracle import check_plan

from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, plan
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.planner import chain_plan
from arm_plan.planner.chain_path import joint_path_motion
from arm_plan.planner.chain_search import Budget, sampled_judge, search_chain
from arm_plan.robot.motion import ArmMotion
from chain_family import Chain, oracle_clearances, oracle_joint_positions, vector_clearances

GAP_CHAIN = Chain(lengths=(3.0, 2.5, 2.0), radius=0.05, name="gap")


def test_the_vectorised_oracle_is_chain_familys(tmp_path):
    rng = np.random.default_rng(1)
    chain = Chain(lengths=(2.0, 1.0, 1.5, 0.7), radius=0.1, base=(0.5, -0.3, 0.2), yaw=0.4, signs=(1, -1, -1, 1))
    q = rng.uniform(-3, 3, (50, 4))
    discs = [((1.0, 2.0), 0.5), ((-2.0, 0.5), 0.3)]
    np.testing.assert_allclose(vector_clearances(chain, q, discs), oracle_clearances(chain, q, discs), rtol=0, atol=1e-12)


def _gap_discs(gap: float = 0.24) -> list[tuple[tuple[float, float], float]]:
    """A wall along y = 5 m from beyond the reach on the left to beyond it on the right, with a
    ``gap`` at x = 0 narrower than the tip's padded route (2 x (0.05 + 0.01 x 7.5) m) but wide
    enough for link 3 (its capsule has 0.12 - 0.05 = 0.07 m each side at the gap's middle)."""
    discs = []
    for s in (1, -1):
        discs += [((s * (gap / 2 + 0.3 + 0.5 * k), 5.0), 0.3) for k in range(3)]
        discs += [((s * 3.6, 5.3), 2.0), ((s * 7.2, 5.3), 2.0)]
    return discs


def _gap_scenario() -> tuple[Scenario, list]:
    discs = _gap_discs()
    scenario = Scenario(
        waypoints=(Waypoint((0.0, 3.0)), Waypoint((0.0, 6.5))),
        durations=(4.0,),
        obstacles=tuple(Obstacle(c, r) for c, r in discs),
    )
    return scenario, discs


@pytest.fixture(scope="module")
def gap_plan(tmp_path_factory):
    arm = Arm(GAP_CHAIN.write(tmp_path_factory.mktemp("gap")))
    scenario, _ = _gap_scenario()
    return arm, plan(scenario, arm)


def test_the_gap_scenario_has_a_clear_motion_by_construction(tmp_path):
    """The tip straight up through the gap with link 3 pointing up (a_3 = pi/2): clear for both elbows."""
    arm = Arm(GAP_CHAIN.write(tmp_path))
    n = 4001
    tips = np.stack([np.zeros(n), np.linspace(3.0, 6.5, n)], axis=1)
    for elbow in (1, -1):
        q = arm.inverse_kinematics(tips, elbow, np.linspace(0.0, 1.0, n), True, np.full((n, 1), math.pi / 2))
        assert vector_clearances(GAP_CHAIN, q, _gap_discs()).min() > 0.069


def test_every_tip_route_fails_but_the_joint_space_search_plans(gap_plan, monkeypatch):
    arm, result = gap_plan
    scenario, discs = _gap_scenario()
    monkeypatch.setattr(chain_plan, "search_chain", lambda *args, **kwargs: "search switched off")
    with pytest.raises(PlanningError, match=r"tip route 1.*search switched off"):
        plan(scenario, arm)
    assert result.free is not None and result.elbow in (1, -1)
    assert len(result.via_points) >= 1 and all(v.segment == 0 for v in result.via_points)
    assert any("tip route" in line for line in result.rejected)
    true = check_plan(result, GAP_CHAIN, discs, vector_clearances)
    assert result.check == "certified" and result.certified_min_clearance is not None  # judged as a tip route's motion
    assert result.margin < result.certified_min_clearance <= true
    assert true < 0.07  # it went through the gap (0.07 m is the most link 3 can have there)


def test_the_search_is_deterministic(gap_plan):
    arm, first = gap_plan
    scenario, _ = _gap_scenario()
    second = plan(scenario, arm)
    np.testing.assert_array_equal(first.knots, second.knots)
    np.testing.assert_array_equal(first.trajectory.durations, second.trajectory.durations)
    assert first.elbow == second.elbow
    for a, b in zip(first.free.links, second.free.links, strict=True):
        np.testing.assert_array_equal(a.coefficients, b.coefficients)


@pytest.mark.parametrize("turns", [0, 1, -1])
def test_a_four_joint_arm_threads_the_gap_with_an_orientation_and_a_hold(tmp_path, turns):
    """Axes mixed, the last link's direction given at B, B held for 1 s, then back below the wall.
    The hold's end may spell the direction ``turns`` turns apart (review: pi/2 then pi/2 + 2 pi was
    not taken as a hold, the search moved the arm 0.35 rad and back during it, with a via point)."""
    chain = Chain(lengths=(2.5, 2.0, 1.5, 1.5), radius=0.05, base=(0.0, 0.0, 0.1), signs=(1, -1, 1, 1), name="four")
    arm = Arm(chain.write(tmp_path))
    discs = _gap_discs()
    up = Waypoint((0.0, 6.0), orientation=math.pi / 2)
    again = Waypoint((0.0, 6.0), orientation=math.pi / 2 + turns * 2.0 * math.pi)
    scenario = Scenario(
        waypoints=(Waypoint((0.0, 3.0)), up, again, Waypoint((-1.0, 2.5))),
        durations=(4.0, 1.0, 4.0),
        obstacles=tuple(Obstacle(c, r) for c, r in discs),
    )
    result = plan(scenario, arm)
    assert any("tip route" in line for line in result.rejected)
    assert {v.segment for v in result.via_points} == {0, 2}  # the hold gets none
    check_plan(result, chain, discs, vector_clearances)
    held = result.joint_motion.configurations(np.linspace(4.0, 5.0, 101))
    np.testing.assert_allclose(held, np.broadcast_to(held[0], held.shape), rtol=0, atol=1e-12)


def test_a_joint_path_becomes_knots_at_times_split_by_its_length(tmp_path):
    """Repeated nodes are dropped (a segment of one configuration holds it); the via points are the
    nodes' tips; each segment's duration is split in proportion to the joint steps' lengths; the
    free directions are the nodes' links 3..N at the knots."""
    chain = Chain(lengths=(2.0, 1.5, 1.0), signs=(1, 1, -1), name="knots")
    arm = Arm(chain.write(tmp_path))
    q0, q1, q2 = np.array([0.2, 1.0, 0.3]), np.array([0.5, 1.2, -0.1]), np.array([0.9, 1.0, -0.5])
    tips = oracle_joint_positions(chain, np.array([q0, q2]))[:, -1]
    scenario = Scenario(waypoints=(Waypoint(tuple(tips[0])), Waypoint(tuple(tips[0])), Waypoint(tuple(tips[1]))), durations=(1.0, 3.0))
    candidate, free = joint_path_motion(scenario, arm, "smooth", [[q0, q0], [q0, q1, q1, q2]])
    steps = [np.linalg.norm(q1 - q0), np.linalg.norm(q2 - q1)]
    np.testing.assert_allclose(candidate.durations, [1.0, 3.0 * steps[0] / sum(steps), 3.0 * steps[1] / sum(steps)], rtol=1e-15)
    np.testing.assert_array_equal(candidate.is_via, [False, False, True, False])
    np.testing.assert_allclose(candidate.knots[2], oracle_joint_positions(chain, q1)[0, -1], rtol=0, atol=1e-12)
    times = candidate.trajectory.knots
    a = np.array([q[0] + q[1] - q[2] for q in (q0, q0, q1, q2)])  # link 3's direction (signs +, +, -)
    np.testing.assert_allclose(free.at(times)[:, 0], a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(free.at(times[:2], 1), 0.0, atol=0)  # at rest at the start and the hold
    q = ArmMotion(arm, candidate.trajectory, 1, free).configurations(times)
    np.testing.assert_allclose(q, np.array([q0, q0, q1, q2]), rtol=0, atol=1e-9)


def test_the_budget_message_names_the_segment_and_what_blocked(tmp_path):
    arm = Arm(GAP_CHAIN.write(tmp_path))
    scenario, _ = _gap_scenario()
    engine = ClearanceEngine(scenario.obstacles, arm)
    found = search_chain(engine, scenario, "smooth", 0.0, sampled_judge(engine, 0.0, 1e-3), Budget(nodes=40))
    assert isinstance(found, str)
    assert found.startswith("joint-space search: not found within the budget (40 nodes per segment and elbow")
    assert "elbow +1: from waypoint A to B: the trees used 40 nodes" in found
    assert "elbow -1: from waypoint A to B: the trees used 40 nodes" in found
    assert "blocked most often by" in found


def test_a_waypoint_no_configuration_reaches_clear_exits_3(tmp_path, cli):
    """Waypoint B inside a ring of discs whose gap (0.06 m) lets the tip through but no capsule of
    radius 0.05 m: every configuration with the tip at B has a link across the ring."""
    urdf = GAP_CHAIN.write(tmp_path)
    centre, ring = np.array([0.0, 5.5]), 0.8
    angles = np.linspace(0.0, 2 * math.pi, 40, endpoint=False)
    angles = angles[(angles > 0.2) & (angles < 2 * math.pi - 0.2)]  # a gap at angle 0 ...
    discs = [((float(centre[0] + ring * math.cos(a)), float(centre[1] + ring * math.sin(a))), 0.13) for a in angles]
    # ... closed down to 0.06 m by two discs either side of the x axis through the centre.
    half = 0.03 + 0.13
    discs += [((float(centre[0] + ring), float(centre[1] + s * half)), 0.13) for s in (1, -1)]
    lines = [
        "durations = [4.0]",
        "[[waypoints]]",
        "position = [0.0, 3.0]",
        "[[waypoints]]",
        f"position = [{float(centre[0])!r}, {float(centre[1])!r}]",
    ]
    for (x, y), r in discs:
        lines += ["[[obstacles]]", f"center = [{x!r}, {y!r}]", f"radius = {r!r}"]
    path = tmp_path / "ring.toml"
    path.write_text("\n".join(lines) + "\n")
    result = cli("plan", str(path), "--robot", str(urdf), "--out", str(tmp_path / "plan.json"))
    assert result.code == 3, (result.code, result.err)
    assert "not found within the budget" in result.err
    assert "from waypoint A to B: no clear configuration at waypoint B among the samples" in result.err
    assert not (tmp_path / "plan.json").exists()
