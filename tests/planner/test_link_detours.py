"""Link-aware via points: the tip's path is clear, a link sweeps into an obstacle mid-segment.

The oracle is written here: the bundled arms' inverse kinematics (base at the origin, L1 = L2 =
9 m, law of cosines with the plan's elbow sign), each link a segment (a capsule of the link
radius for ``two_link_r005``), the clearance of a segment to a disc in closed form, sampled
every 1e-3 s over the plan's trajectory. "Main's planner" is the same planner with the link-aware
move switched off (:class:`~arm_plan.planner.link_detours.LinkDetour` proposing nothing).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, load_scenario, plan
from arm_plan.planner import search
from arm_plan.planner.link_detours import LinkDetour

from conftest import assert_one_line_error, max_examples

L1 = L2 = 9.0
TASK3 = np.array([(2.0, 5.0), (5.0, 8.0), (14.0, 7.0)])


def ik(points: np.ndarray, elbow: int) -> np.ndarray:
    """Elbow positions (n, 2) putting the tip at ``points`` (n, 2), base at the origin."""
    x, y = points[:, 0], points[:, 1]
    c2 = (x**2 + y**2 - L1**2 - L2**2) / (2 * L1 * L2)
    assert np.all(np.abs(c2) < 1), "out of reach"
    q2 = elbow * np.arccos(c2)
    q1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.stack([L1 * np.cos(q1), L1 * np.sin(q1)], axis=1)


def segment_gap(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from the point ``c`` (2,) to every segment ``a[i] -> b[i]`` (n, 2)."""
    ab, ac = b - a, c - a
    t = np.clip(np.sum(ac * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300), 0, 1)
    return np.hypot(*(a + t[:, None] * ab - c).T)


def clearances(points, obstacles, elbow: int, radius: float) -> dict[str, np.ndarray]:
    """Per body (link1, link2, tip), the smallest clearance to any obstacle at each tip point, metres."""
    points = np.asarray(points, dtype=float)
    elbows = ik(points, elbow)
    out = {name: np.full(len(points), np.inf) for name in ("link1", "link2", "tip")}
    for o in obstacles:
        c = np.asarray(o.center, dtype=float)
        out["link1"] = np.minimum(out["link1"], segment_gap(np.zeros_like(points), elbows, c) - o.radius - radius)
        out["link2"] = np.minimum(out["link2"], segment_gap(elbows, points, c) - o.radius - radius)
        out["tip"] = np.minimum(out["tip"], np.hypot(*(points - c).T) - o.radius)
    return out


def polyline(knots, per_piece: int = 2000) -> np.ndarray:
    s = np.linspace(0, 1, per_piece)[:, None]
    return np.concatenate([a + s * (b - a) for a, b in itertools.pairwise(knots)])


def assert_clear(result, radius: float) -> None:
    """The plan is clear by the dense oracle and by its certified bound, and both agree."""
    t = np.linspace(0, result.trajectory.duration, math.ceil(result.trajectory.duration / 1e-3) + 1)
    dense = clearances(result.trajectory.position(t), result.scenario.obstacles, result.elbow, radius)
    smallest = min(float(v.min()) for v in dense.values())
    assert smallest > result.margin, smallest
    assert result.certified_min_clearance > result.margin
    assert result.certified_min_clearance <= smallest + 1e-9  # a lower bound


def without_link_moves(monkeypatch) -> None:
    monkeypatch.setattr(LinkDetour, "propose", lambda self, context, attempt, round_, limit: None)
    monkeypatch.setattr(search._Search, "joint_space", lambda self, elbows: None)  # nor the joint-space search


def planned_only_with_link_moves(scenario: Scenario, arm: Arm, body: str, radius: float, monkeypatch):
    """Without link moves ``body`` blocks every attempt; with them the plan (elbow +1) is clear."""
    with monkeypatch.context() as m:
        without_link_moves(m)
        with pytest.raises(PlanningError, match=rf"blocked by {body} against obstacle 0 at t = "):
            plan(scenario, arm)
    result = plan(scenario, arm)
    assert result.elbow == 1
    assert_clear(result, radius)
    return result


def task3_with(center, radius, mode="smooth", margin=0.0) -> Scenario:
    base = load_scenario("report-task3")
    return Scenario(
        waypoints=base.waypoints,
        durations=base.durations,
        obstacles=(Obstacle(center, radius),),
        order=base.order,
        mode=mode,
        margin=margin,
    )


@pytest.mark.parametrize("mode", ["straight", "smooth"])
@pytest.mark.parametrize("name", ["two_link", "two_link_r005"])
def test_link2_sweeping_a_disc_below_bc_gets_a_detour(name, mode, monkeypatch):
    # Task 3 with its obstacle moved to (9.25, 5.875): the tip's path passes 1.64 m from the
    # centre, clear; elbow -1's link 2 lies on the disc at C, and elbow +1's link 2 (from the elbow
    # near (9, 0) up to the tip) sweeps through it while the tip crosses over it.
    arm = Arm(name)
    radius = arm.link_radii[0]
    obstacle = Obstacle((9.25, 5.875), 1.5)
    path = polyline(TASK3)
    assert clearances(path, [obstacle], 1, radius)["tip"].min() > 0.1
    assert clearances(TASK3[2:], [obstacle], -1, radius)["link2"][0] < 0  # elbow -1 blocked at C
    at_knots = clearances(TASK3, [obstacle], 1, radius)
    assert min(v.min() for v in at_knots.values()) > 0  # elbow +1 clear at every waypoint
    swept = clearances(path, [obstacle], 1, radius)["link2"]
    worst = int(np.argmin(swept))
    assert swept[worst] < -1.0 and 2000 < worst < 3999  # deep, and inside segment BC
    scenario = task3_with(obstacle.center, obstacle.radius, mode)

    result = planned_only_with_link_moves(scenario, arm, "link2", radius, monkeypatch)
    vias = [v for v in result.via_points if v.obstacle == 0]
    assert vias and all(v.segment == 1 for v in vias)
    # The detour passes below the centre (right of it seen along B -> C): side -1, as recorded.
    t = np.linspace(3.0, 8.0, 5001)
    p = result.trajectory.position(t)
    crossing = int(np.argmin(np.abs(p[:, 0] - obstacle.center[0])))
    assert p[crossing, 1] < obstacle.center[1] - obstacle.radius
    assert all(v.side == -1 for v in vias)


@pytest.mark.parametrize("name", ["two_link", "two_link_r005"])
def test_link1_overshooting_into_a_disc_gets_a_detour(name, monkeypatch):
    # Along the straight path A -> B (it passes 2.8 m from the base) link 1's angle overshoots
    # the range between its values at A and B and crosses the small disc 0 at 5 m from the base;
    # disc 1 lies on elbow -1's link 1 at A. The tip stays 4.8 m from both.
    arm = Arm(name)
    radius = arm.link_radii[0]
    a, b = (-5.45, -9.35), (1.24, 14.86)
    obstacles = (Obstacle((3.777, 3.276), 0.4), Obstacle((1.55, -3.687), 0.4))
    path = polyline(np.array([a, b]))
    assert clearances(path, obstacles, 1, radius)["tip"].min() > 4
    assert clearances(np.array([a]), obstacles, -1, radius)["link1"][0] < 0
    ends = clearances(np.array([a, b]), obstacles, 1, radius)
    assert min(v.min() for v in ends.values()) > 0.4
    swept = clearances(path, obstacles, 1, radius)
    assert swept["link1"].min() < -0.3 and swept["link2"].min() > 0
    scenario = Scenario(waypoints=(Waypoint(a), Waypoint(b)), durations=(5.0,), obstacles=obstacles, mode="straight")

    result = planned_only_with_link_moves(scenario, arm, "link1", radius, monkeypatch)
    assert any(v.obstacle == 0 for v in result.via_points)


def test_truly_infeasible_still_exits_3_naming_a_link(cli, tmp_path):
    # From (12, -6) to (12, 6) link 1's angle must move between its values at the two waypoints,
    # the short way or the long way round; a disc at 5 m from the base blocks each way, for each
    # elbow (shown below with the oracle's IK): no tip path whatever frees link 1.
    discs = [((5 * math.cos(a), 5 * math.sin(a)), 0.5) for a in (math.radians(-40), math.radians(40))]
    ends = np.array([(12.0, -6.0), (12.0, 6.0)])
    for elbow in (1, -1):
        e = ik(ends, elbow)
        q_a, q_b = np.arctan2(e[:, 1], e[:, 0])
        short = np.linspace(q_a, q_b, 2001)
        long = np.linspace(q_a, q_b - np.sign(q_b - q_a) * 2 * math.pi, 2001)
        for way in (short, long):
            links = np.stack([L1 * np.cos(way), L1 * np.sin(way)], axis=1)
            gaps = [segment_gap(np.zeros_like(links), links, np.array(c)) - r for c, r in discs]
            assert min(g.min() for g in gaps) < 0
    lines = ['robot = "two_link"', "durations = [5.0]"]
    lines += [f"[[waypoints]]\nposition = [{x}, {y}]" for x, y in ends]
    lines += [f"[[obstacles]]\ncenter = [{c[0]}, {c[1]}]\nradius = {r}" for c, r in discs]
    path = tmp_path / "blocked.toml"
    path.write_text("\n".join(lines) + "\n")
    result = cli("plan", str(path))
    # The joint-space search proves it (issue 20), naming link 1; the tip-space attempts follow.
    proof = "no plan can exist: no clear motion exists from waypoint A to B with elbow +1 or -1 (checked to "
    assert_one_line_error(result, proof, "blocked by link1 against obstacle", "tip-space attempts", "t = ", code=3)


@st.composite
def discs_below_bc(draw):
    """One disc below Task 3's segment BC, clear of it by ``gap``: often in elbow -1's link 2 at C
    and in elbow +1's link 2 sweep while the tip crosses over it."""
    f = draw(st.floats(0.1, 0.9))
    radius = draw(st.floats(0.5, 2.0))
    gap = draw(st.floats(0.05, 0.8))
    margin = draw(st.sampled_from([0.0, 0.05]))
    mode = draw(st.sampled_from(["straight", "smooth"]))
    b, c = TASK3[1], TASK3[2]
    d = c - b
    below = np.array([d[1], -d[0]]) / np.hypot(*d)
    centre = b + f * d + (radius + gap) * below
    return task3_with((float(centre[0]), float(centre[1])), radius, mode, margin)


def test_random_discs_blocking_only_a_link_get_plans(monkeypatch):
    arm = Arm("two_link")
    stats = {"examples": 0, "link_blocked": 0, "planned": 0, "main_rejects": 0}
    path = polyline(TASK3, 400)

    @settings(max_examples=max_examples(90), deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(scenario=discs_below_bc())
    def run(scenario):
        stats["examples"] += 1
        obstacles, margin = scenario.obstacles, scenario.margin
        if clearances(path, obstacles, 1, 0.0)["tip"].min() <= margin + 0.02:
            return  # the point planner would route around it: not a link case
        allowed = [e for e in (1, -1) if min(v.min() for v in clearances(TASK3, obstacles, e, 0.0).values()) > margin]
        swept = {e: min(v.min() for v in clearances(path, obstacles, e, 0.0).values()) for e in allowed}
        if not allowed or any(s > margin for s in swept.values()):
            return  # no elbow at the waypoints, or one whose straight path is already clear
        stats["link_blocked"] += 1
        if stats["main_rejects"] < 3:
            with monkeypatch.context() as m:
                without_link_moves(m)
                with pytest.raises(PlanningError, match=r"blocked by link"):
                    plan(scenario, arm)
            stats["main_rejects"] += 1
        try:
            result = plan(scenario, arm)
        except PlanningError:
            return
        stats["planned"] += 1
        assert_clear(result, 0.0)

    run()
    assert stats["link_blocked"] >= 8, stats
    assert stats["planned"] >= max(8, 0.8 * stats["link_blocked"]), stats
