"""The configuration-space search of two-joint arms (issue 20): sound cell bounds, hand-made cases
the tip-space planner cannot plan, families where a clear motion exists (every one plans) and
families where none exists (every one has the proof), checked by this file's own oracles."""

from __future__ import annotations

import itertools
import json
import math
from importlib import resources

import jsonschema
import numpy as np
import pytest

from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, plan
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.io.plan_file import load_plan
from arm_plan.planner import search as search_module
from arm_plan.planner.checks import allowed_elbows
from arm_plan.planner.cspace_grid import BLOCKED, CLEAR, ElbowGrid, displacement_bound
from arm_plan.planner.cspace_search import connect, segment_clear
from arm_plan.planner.joint_space import search_joint_space
from arm_plan.planner.judges import certified_judge
from arm_plan.planner.timing import given_trajectory
from arm_plan.robot.urdf_writer import make_two_link_urdf
from urdf_family import family, oracle_clearances, write_family

from conftest import assert_one_line_error, dense_times, oracle_ik, oracle_point_segment

RADIUS = 0.05  # capsule radius of the made arms, metres
PROOF = "no plan can exist: no clear motion exists from waypoint A to B with elbow +1 or -1 (checked to "


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    folder = tmp_path_factory.mktemp("joint_space_arms")
    out = {}
    for l1, l2 in ((0.9, 0.7), (0.6, 0.8), (1.0, 0.5)):
        out[(l1, l2)] = Arm(make_two_link_urdf(folder / f"arm_{l1}_{l2}.urdf", l1, l2, RADIUS))
    return out


@pytest.fixture(scope="module")
def gripper(tmp_path_factory):
    paths = write_family(tmp_path_factory.mktemp("joint_space_family"))
    return Arm(paths["gripper"]), family()["gripper"]


def polar(r: float, degrees: float) -> tuple[float, float]:
    return (r * math.cos(math.radians(degrees)), r * math.sin(math.radians(degrees)))


# -- the test's own oracles (numpy only: base at the origin, links along x at q = 0, joints about +z)
def oracle_fk(q: np.ndarray, l1: float, l2: float) -> tuple[np.ndarray, np.ndarray]:
    q = np.atleast_2d(q)
    elbow = l1 * np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], axis=1)
    tip = elbow + l2 * np.stack([np.cos(q[:, 0] + q[:, 1]), np.sin(q[:, 0] + q[:, 1])], axis=1)
    return elbow, tip


def oracle_q_clearance(q: np.ndarray, obstacles, l1: float, l2: float) -> np.ndarray:
    """Smallest clearance of link 1, link 2 (capsules of RADIUS) and the tip at configurations q (n, 2)."""
    elbow, tip = oracle_fk(q, l1, l2)
    base = np.zeros_like(elbow)
    out = np.full(elbow.shape[0], np.inf)
    for o in obstacles:
        c = np.broadcast_to(np.asarray(o.center, dtype=float), elbow.shape)
        d1 = oracle_point_segment(c, base, elbow) - RADIUS - o.radius
        d2 = oracle_point_segment(c, elbow, tip) - RADIUS - o.radius
        d3 = np.hypot(*(tip - c).T) - o.radius
        out = np.minimum(out, np.minimum(d1, np.minimum(d2, d3)))
    return out


def oracle_trajectory_clearance(trajectory, obstacles, l1: float, l2: float, elbow: int, dt: float = 2e-4) -> float:
    """Smallest clearance of the arm along a tip trajectory, sampled every dt seconds (own IK)."""
    points = trajectory.position(dense_times(trajectory, dt))
    elbow_point, tip = oracle_ik(points, l1, l2, elbow)
    q1 = np.arctan2(elbow_point[:, 1], elbow_point[:, 0])
    q2 = np.arctan2(tip[:, 1] - elbow_point[:, 1], tip[:, 0] - elbow_point[:, 0]) - q1
    return float(oracle_q_clearance(np.stack([q1, q2], axis=1), obstacles, l1, l2).min())


def assert_passes_waypoints(trajectory, scenario: Scenario) -> None:
    times = np.concatenate([[0.0], np.cumsum(scenario.durations)])
    np.testing.assert_allclose(trajectory.position(times), np.asarray(scenario.positions), atol=1e-9)


def run_search(scenario: Scenario, arm: Arm):
    engine = ClearanceEngine(scenario.obstacles, arm)
    elbows = allowed_elbows(scenario, engine, scenario.margin)
    judge = lambda e: certified_judge(engine, e, scenario.margin)  # noqa: E731
    return search_joint_space(scenario, engine, elbows, judge, scenario.mode, scenario.margin)


# -- the bounds ---------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["made", "gripper"])
def test_displacement_bound_holds_for_every_pair(which, arms, gripper):
    """|d(q) - d(c)| <= delta_b for every (body, obstacle) pair and q in the cell of centre c: the
    Lipschitz bound of the cells (exact clearances from the engine, random cells up to 1 rad)."""
    arm = arms[(0.9, 0.7)] if which == "made" else gripper[0]
    scale = 1.0 if which == "made" else 10.0
    rng = np.random.default_rng(20)
    obstacles = [Obstacle(tuple(rng.uniform(-1.6, 1.6, 2) * scale), float(rng.uniform(0.05, 0.3) * scale)) for _ in range(6)]
    engine = ClearanceEngine(obstacles, arm)
    tight = 0
    for _ in range(200):
        c = rng.uniform(-math.pi, math.pi, 2)
        h = rng.uniform(0.0, 0.5, 2) * rng.choice([1e-3, 1e-1, 1.0])
        q = c + rng.uniform(-1, 1, (20, 2)) * h
        d_c, d_q = engine.distances(c)[0], engine.distances(q)
        delta = displacement_bound(engine.levers, h[0], h[1])  # (bodies,)
        change = np.abs(d_q - d_c)  # (20, bodies, obstacles)
        assert np.all(change <= delta[np.newaxis, :, np.newaxis] + 1e-9)
        tight += int(np.any(change[:, -1, :] >= 0.5 * delta[-1]))  # the tip's bound is not vacuous
    assert tight >= 50, tight


def test_cells_are_classified_soundly(arms):
    """Configurations sampled in clear cells are clear and in blocked cells blocked (own oracle)."""
    l1, l2 = 0.9, 0.7
    obstacles = (Obstacle(polar(0.3, 45), 0.1), Obstacle(polar(1.2, 200), 0.2), Obstacle(polar(1.0, -80), 0.15))
    engine = ClearanceEngine(obstacles, arms[(l1, l2)])
    rng = np.random.default_rng(7)
    counts = {CLEAR: 0, BLOCKED: 0}
    for elbow in (1, -1):
        grid = ElbowGrid(engine, elbow, 0.0)
        for _ in range(6):  # refine a few paths' worth of cells
            start, goal = (np.array([rng.uniform(-3, 3), elbow * rng.uniform(0.3, 2.8)]) for _ in range(2))
            connect(grid, start, goal)
        for key, state in grid.status.items():
            if state not in counts or rng.random() > 0.3:
                continue
            (c1, c2), (h1, h2) = grid.centre(key), grid.half(key[0])
            q = np.stack([c1 + rng.uniform(-h1, h1, 8), c2 + rng.uniform(-h2, h2, 8)], axis=1)
            q = np.vstack([q, [[c1 - h1, c2 - h2], [c1 + h1, c2 + h2]]])  # corners of the closed cell too
            d = oracle_q_clearance(q, obstacles, l1, l2)
            assert np.all(d > 0) if state == CLEAR else np.all(d <= 1e-12), (key, state, d)
            counts[state] += 1
    assert counts[CLEAR] >= 200 and counts[BLOCKED] >= 100, counts


def test_segment_clear_agrees_with_dense_samples(arms):
    """A straight joint segment proven clear has every densely sampled configuration clear."""
    l1, l2 = 0.9, 0.7
    obstacles = (Obstacle(polar(0.3, 45), 0.1), Obstacle(polar(1.2, 200), 0.2))
    engine = ClearanceEngine(obstacles, arms[(l1, l2)])
    grid = ElbowGrid(engine, 1, 0.0)
    rng = np.random.default_rng(3)
    proven = refused = 0
    for _ in range(120):
        a = np.array([rng.uniform(-3, 3), rng.uniform(0.2, 2.9)])
        b = a + rng.uniform(-1.5, 1.5, 2) * np.array([1.0, 0.5])
        s = np.linspace(0, 1, 20001)[:, None]
        dense = oracle_q_clearance(a + s * (b - a), obstacles, l1, l2)
        if segment_clear(grid, a, b, 0.01):
            assert dense.min() > 0.01 - 1e-12
            proven += 1
        else:  # refusing is no claim (the bisection's budget may end first): only "clear" is
            refused += 1
    assert proven >= 30 and refused >= 20, (proven, refused)


# -- hand-made cases the tip-space planner cannot plan -------------------------------------------
def _link_wall_scenario(mode: str, scale: float = 1.0, radius: float = 0.1) -> Scenario:
    """Link 1 cannot turn past 45 degrees (an obstacle 0.3 m from the base): the tip must go the long
    way round, which no route around the obstacle gives."""
    return Scenario(
        waypoints=(Waypoint(polar(1.2 * scale, -30)), Waypoint(polar(1.2 * scale, 120))),
        durations=(4.0,),
        obstacles=(Obstacle(polar(0.3 * scale, 45), radius * scale),),
        mode=mode,  # type: ignore[arg-type]
    )


def _without_search(monkeypatch):
    def off(*args, **kwargs):
        raise PlanningError("tip-space planner only")

    monkeypatch.setattr(search_module._Search, "joint_space", off)


@pytest.mark.parametrize("mode", ["straight", "smooth"])
def test_made_arm_needs_and_gets_the_search(mode, arms, monkeypatch):
    """The make-urdf --l1 0.9 --l2 0.7 --radius 0.05 arm: the tip-space planner alone exits 3, the
    search plans, and the plan is clear by this file's own dense check."""
    arm, scenario = arms[(0.9, 0.7)], _link_wall_scenario(mode)
    with monkeypatch.context() as patch:
        _without_search(patch)
        with pytest.raises(PlanningError, match="tip-space planner only"):
            plan(scenario, arm)
    result = plan(scenario, arm)
    assert result.via_points and result.certified_min_clearance is not None and result.certified_min_clearance > 0
    assert oracle_trajectory_clearance(result.trajectory, scenario.obstacles, 0.9, 0.7, result.elbow) > 0
    assert_passes_waypoints(result.trajectory, scenario)
    assert any("not clear" in r or "no link-aware" in r for r in result.rejected)


def test_made_arm_second_case_three_waypoints(arms, monkeypatch):
    """The same arm, three waypoints: A to B is free, B to C must go the long way round the obstacle
    near the base, past a second obstacle on that side (smooth mode)."""
    scenario = Scenario(
        waypoints=(Waypoint(polar(1.0, -100)), Waypoint(polar(1.2, -30)), Waypoint(polar(1.2, 120))),
        durations=(2.0, 4.0),
        obstacles=(Obstacle(polar(0.3, 45), 0.1), Obstacle(polar(1.3, -65), 0.12)),
        mode="smooth",
    )
    arm = arms[(0.9, 0.7)]
    with monkeypatch.context() as patch:
        _without_search(patch)
        with pytest.raises(PlanningError, match="tip-space planner only"):
            plan(scenario, arm)
    result = plan(scenario, arm)
    assert result.certified_min_clearance is not None and result.certified_min_clearance > 0
    assert oracle_trajectory_clearance(result.trajectory, scenario.obstacles, 0.9, 0.7, result.elbow) > 0
    assert_passes_waypoints(result.trajectory, scenario)
    assert {v.segment for v in result.via_points} == {1}  # only B -> C needed the search's via points


def test_made_arm_plan_through_the_command_line(arms, tmp_path, cli):
    scenario = tmp_path / "wall.toml"
    scenario.write_text(
        f'robot = "{arms[(0.9, 0.7)].urdf_path}"\ndurations = [4.0]\n'
        f"[[waypoints]]\nposition = [{polar(1.2, -30)[0]!r}, {polar(1.2, -30)[1]!r}]\n"
        f"[[waypoints]]\nposition = [{polar(1.2, 120)[0]!r}, {polar(1.2, 120)[1]!r}]\n"
        f"[[obstacles]]\ncenter = [{polar(0.3, 45)[0]!r}, {polar(0.3, 45)[1]!r}]\nradius = 0.1\n"
    )
    result = cli("plan", str(scenario), "--out", str(tmp_path / "plan.json"))
    assert result.code == 0, result.err
    data = json.loads((tmp_path / "plan.json").read_text())
    schema = json.loads((resources.files("arm_plan") / "data" / "schema" / "plan.schema.json").read_text(encoding="utf-8"))
    jsonschema.validate(data, schema)  # the search's via points are ordinary via points of the file
    loaded = load_plan(tmp_path / "plan.json")
    assert len(loaded.via_points) == len(data["via_points"]) > 3
    assert data["certified_min_clearance"] > 0
    assert oracle_trajectory_clearance(loaded.trajectory, loaded.scenario.obstacles, 0.9, 0.7, data["elbow"]) > 0


def test_gripper_arm_needs_and_gets_the_search(gripper, monkeypatch):
    """The arm with a gripper sphere (and a base dome): the same wall at ten times the size."""
    arm, member = gripper
    scenario = _link_wall_scenario("straight", scale=10.0)
    with monkeypatch.context() as patch:
        _without_search(patch)
        with pytest.raises(PlanningError):
            plan(scenario, arm)
    result = plan(scenario, arm)
    assert_passes_waypoints(result.trajectory, scenario)
    points = result.trajectory.position(dense_times(result.trajectory, 2e-4))
    elbow_point, tip = oracle_ik(points, 9.0, 9.0, result.elbow)
    q1 = np.arctan2(elbow_point[:, 1], elbow_point[:, 0])
    q = np.stack([q1, np.arctan2(tip[:, 1] - elbow_point[:, 1], tip[:, 0] - elbow_point[:, 0]) - q1], axis=1)
    assert float(oracle_clearances(member, q, scenario.obstacles).min()) > 0
    assert result.certified_min_clearance is not None and result.certified_min_clearance > 0


# -- families ----------------------------------------------------------------------------------
def _clear_by_construction(rng: np.random.Generator, lengths: tuple[float, float]):
    """A random joint path with its elbow, obstacles at least 4 cm (sampled) from every body along
    it, waypoints on it. None when no obstacle could be placed."""
    l1, l2 = lengths
    elbow = int(rng.choice([1, -1]))
    pieces = int(rng.integers(1, 4))
    q1 = rng.uniform(-math.pi, math.pi) + np.concatenate([[0.0], np.cumsum(rng.uniform(-2.5, 2.5, pieces))])
    knots = np.stack([q1, elbow * rng.uniform(0.35, 2.8, pieces + 1)], axis=1)
    s = np.linspace(0, 1, 1500)[:, None]
    dense = np.vstack([a + s * (b - a) for a, b in itertools.pairwise(knots)])
    tips = oracle_fk(knots, l1, l2)[1]
    # Half the candidates on the arm where the straight tip line between waypoints would put it.
    line = np.vstack([a + s * (b - a) for a, b in itertools.pairwise(tips)])
    reach = (np.hypot(*line.T) < l1 + l2 - 1e-6) & (np.hypot(*line.T) > abs(l1 - l2) + 1e-6)
    on_line = np.concatenate([f * oracle_ik(line[reach], l1, l2, elbow)[0] for f in (0.6, 0.9)]) if reach.any() else line
    obstacles: list[Obstacle] = []
    for n in range(60):
        centre = on_line[rng.integers(len(on_line))] if n % 2 else rng.uniform(-1.1, 1.1, 2) * (l1 + l2)
        o = Obstacle((float(centre[0]), float(centre[1])), float(rng.uniform(0.05, 0.3)))
        if oracle_q_clearance(dense, [o], l1, l2).min() >= 0.04:
            obstacles.append(o)
        if len(obstacles) == 4:
            break
    if not obstacles:
        return None
    waypoints = tuple(Waypoint((float(p[0]), float(p[1]))) for p in tips)
    mode = str(rng.choice(["straight", "smooth"]))
    durations = tuple(float(d) for d in rng.uniform(2.0, 5.0, pieces))
    return Scenario(waypoints=waypoints, durations=durations, obstacles=tuple(obstacles), mode=mode), elbow  # type: ignore[arg-type]


def test_every_problem_with_a_clear_motion_by_construction_plans(arms):
    """Resolution-complete: on random problems where a clear joint motion exists by construction,
    the search (on its own, without the tip-space planner) finds a clear trajectory, every time."""
    rng = np.random.default_rng(2020)
    meaningful = planned = 0
    for n in range(40):
        lengths = list(arms)[n % len(arms)]
        made = _clear_by_construction(rng, lengths)
        if made is None:
            continue
        scenario, elbow = made
        given, _ = given_trajectory(scenario)
        try:
            direct = oracle_trajectory_clearance(given, scenario.obstacles, *lengths, elbow)
        except AssertionError:  # the oracle IK: out of reach
            direct = -1.0
        meaningful += direct <= 0  # the waypoints' direct trajectory is blocked: the search has work
        outcome = run_search(scenario, arms[lengths])
        assert outcome.placement is not None, (n, outcome.message)
        trajectory = outcome.placement.candidate.trajectory
        assert_passes_waypoints(trajectory, scenario)
        assert oracle_trajectory_clearance(trajectory, scenario.obstacles, *lengths, outcome.elbow) > 0, n
        planned += 1
    assert planned >= 30 and meaningful >= 10, (planned, meaningful)


def _wall_by_construction(rng: np.random.Generator, l1: float, l2: float):
    """Two obstacles nearer the base than link 1's length, which link 1 cannot pass (pointing at an
    obstacle's centre it overlaps it), and waypoints whose configurations, both elbows, are clear
    but with link 1 on opposite sides of the two directions."""
    angles = rng.uniform(-math.pi, math.pi) + np.array([0.0, rng.uniform(1.5, 2 * math.pi - 1.5)])
    rho = rng.uniform(0.3, min(0.7, l1 - 0.05), 2)  # closer to the base than link 1's length:
    radii = rng.uniform(0.06, 0.15, 2)  # link 1 pointing at obstacle k's centre overlaps it
    obstacles = tuple(Obstacle(polar(float(r), math.degrees(a)), float(w)) for r, a, w in zip(rho, angles, radii, strict=True))

    def side(a1: np.ndarray) -> np.ndarray:  # 0 in the arc from band 0 to band 1 (counterclockwise), 1 in the other
        return ((a1 - angles[0]) % (2 * math.pi) > (angles[1] - angles[0]) % (2 * math.pi)).astype(int)

    for _ in range(200):
        radii_w = rng.uniform(abs(l1 - l2) + 0.05, l1 + l2 - 0.05, 2)
        points = np.stack([polar(float(r), float(a)) for r, a in zip(radii_w, rng.uniform(-180, 180, 2), strict=True)])
        sides = []
        for elbow in (1, -1):
            elbow_point, _ = oracle_ik(points, l1, l2, elbow)
            a1 = np.arctan2(elbow_point[:, 1], elbow_point[:, 0])
            q = np.stack([a1, np.arctan2(points[:, 1] - elbow_point[:, 1], points[:, 0] - elbow_point[:, 0]) - a1], axis=1)
            if oracle_q_clearance(q, obstacles, l1, l2).min() <= 0.01:
                break
            sides.append(side(a1))
        if len(sides) == 2 and all(s[0] != s[1] for s in sides):
            waypoints = tuple(Waypoint((float(p[0]), float(p[1]))) for p in points)
            return Scenario(waypoints=waypoints, durations=(3.0,), obstacles=obstacles)
    return None


def test_every_problem_behind_a_wall_has_the_proof(arms):
    """No clear motion by construction (link 1 walled in between two obstacles): every one gets
    the proof message for both elbows, never a plan."""
    rng = np.random.default_rng(11)
    proven = 0
    for n in range(40):
        lengths = list(arms)[n % len(arms)]
        scenario = _wall_by_construction(rng, *lengths)
        if scenario is None:
            continue
        outcome = run_search(scenario, arms[lengths])
        assert outcome.placement is None and outcome.proof, (n, outcome.message)
        assert outcome.message.startswith(PROOF), outcome.message
        assert "link1 against obstacle" in outcome.message
        proven += 1
    assert proven >= 25, proven


def test_a_wall_exits_3_with_the_proof_on_the_command_line(arms, tmp_path, cli):
    scenario = _wall_by_construction(np.random.default_rng(5), 0.9, 0.7)
    assert scenario is not None
    lines = [f'robot = "{arms[(0.9, 0.7)].urdf_path}"', "durations = [3.0]"]
    for w in scenario.waypoints:
        lines += ["[[waypoints]]", f"position = [{w.position[0]!r}, {w.position[1]!r}]"]
    for o in scenario.obstacles:
        lines += ["[[obstacles]]", f"center = [{o.center[0]!r}, {o.center[1]!r}]", f"radius = {o.radius!r}"]
    path = tmp_path / "walled.toml"
    path.write_text("\n".join(lines) + "\n")
    result = cli("plan", str(path), "--out", str(tmp_path / "plan.json"))
    assert_one_line_error(result, PROOF, "mm of body motion", "tip-space attempts", code=3)
    assert not (tmp_path / "plan.json").exists()


def test_every_waypoint_blocked_in_both_configurations_is_proven(arms):
    """A waypoint whose two configurations are both blocked (an obstacle on each elbow point): the
    answer names that waypoint (no motion can pass it), for both elbows."""
    l1, l2 = 0.9, 0.7
    rng = np.random.default_rng(4)
    proven = 0
    for _ in range(30):
        points = np.stack([polar(float(r), float(a)) for r, a in zip(rng.uniform(0.5, 1.5, 3), rng.uniform(-180, 180, 3), strict=True)])
        elbows = [oracle_ik(points[1:2], l1, l2, e)[0][0] for e in (1, -1)]
        obstacles = tuple(Obstacle((float(p[0]), float(p[1])), 0.04) for p in elbows)
        blocked = []
        for e in (1, -1):
            elbow_point, _ = oracle_ik(points, l1, l2, e)
            a1 = np.arctan2(elbow_point[:, 1], elbow_point[:, 0])
            q = np.stack([a1, np.arctan2(points[:, 1] - elbow_point[:, 1], points[:, 0] - elbow_point[:, 0]) - a1], axis=1)
            blocked.append(oracle_q_clearance(q, obstacles, l1, l2) <= 0)
        if np.any(blocked[0][[0, 2]] & blocked[1][[0, 2]]) or np.hypot(*(points[:, None] - np.array(elbows)).T).min() <= 0.05:
            continue  # another waypoint blocked too, or a waypoint inside an obstacle
        waypoints = tuple(Waypoint((float(p[0]), float(p[1]))) for p in points)
        scenario = Scenario(waypoints=waypoints, durations=(2.0, 2.0), obstacles=obstacles)
        with pytest.raises(PlanningError, match=r"^no plan can exist: no elbow is clear at waypoint B "):
            plan(scenario, arms[(l1, l2)])
        proven += 1
    assert proven >= 15, proven


def _long_way_by_construction(rng: np.random.Generator, l1: float, l2: float):
    """One obstacle nearer the base than link 1's length, between the waypoints' link-1 directions:
    the joint path the long way round (linear in both joints) is at least 4 cm clear (sampled)."""
    for _ in range(200):
        elbow = int(rng.choice([1, -1]))
        alpha = rng.uniform(-math.pi, math.pi)
        q1a, q1b = alpha - rng.uniform(0.6, 1.4), alpha + rng.uniform(0.6, 1.4)
        q2 = elbow * rng.uniform(0.5, 2.6, 2)
        path = np.stack([np.linspace(q1a, q1b - 2 * math.pi, 3000), np.linspace(q2[0], q2[1], 3000)], axis=1)
        o = Obstacle(polar(float(rng.uniform(0.25, l1 - 0.1)), math.degrees(alpha)), float(rng.uniform(0.05, 0.15)))
        if oracle_q_clearance(path, [o], l1, l2).min() >= 0.04:
            tips = oracle_fk(path[[0, -1]], l1, l2)[1]
            waypoints = tuple(Waypoint((float(p[0]), float(p[1]))) for p in tips)
            mode = str(rng.choice(["straight", "smooth"]))
            return Scenario(waypoints=waypoints, durations=(float(rng.uniform(2.0, 5.0)),), obstacles=(o,), mode=mode)  # type: ignore[arg-type]
    return None


def test_every_long_way_round_plans_through_plan(arms, monkeypatch):
    """End to end (``plan()``): a clear motion exists by construction the long way round an
    obstacle that link 1 cannot pass; every one plans, clear by the own oracle, most through the
    joint-space search (the tip-space routes go the short way)."""
    rng = np.random.default_rng(99)
    calls = []
    original = search_module._Search.joint_space
    monkeypatch.setattr(search_module._Search, "joint_space", lambda self, elbows: calls.append(1) or original(self, elbows))
    planned = 0
    for n in range(8):
        lengths = list(arms)[n % len(arms)]
        scenario = _long_way_by_construction(rng, *lengths)
        assert scenario is not None
        result = plan(scenario, arms[lengths])
        assert_passes_waypoints(result.trajectory, scenario)
        assert oracle_trajectory_clearance(result.trajectory, scenario.obstacles, *lengths, result.elbow) > 0, n
        planned += 1
    assert planned == 8 and len(calls) >= 4, (planned, len(calls))  # 5 of 8 need the search


def test_the_answer_says_per_elbow_what_proves_it_and_what_only_failed(arms):
    """One elbow walled in and the other blocked at waypoint B: a proof naming both reasons. The
    same with the other elbow merely not searched: no proof, "found no clear motion"."""
    l1, l2 = 0.9, 0.7
    rng = np.random.default_rng(5)
    for _ in range(20):
        scenario = _wall_by_construction(rng, l1, l2)
        assert scenario is not None
        b = np.array([scenario.waypoints[1].position])
        knee = oracle_ik(b, l1, l2, -1)[0][0]  # elbow -1's elbow point at B
        extra = Obstacle((float(knee[0]), float(knee[1])), 0.03)
        points = np.array(scenario.positions)
        elbow_point, tip = oracle_ik(points, l1, l2, 1)
        q1 = np.arctan2(elbow_point[:, 1], elbow_point[:, 0])
        q = np.stack([q1, np.arctan2(tip[:, 1] - elbow_point[:, 1], tip[:, 0] - elbow_point[:, 0]) - q1], axis=1)
        if oracle_q_clearance(q, [extra], l1, l2).min() > 0.01 and np.hypot(*(points - knee).T).min() > 0.05:
            break
    else:
        pytest.fail("no walled scenario left elbow +1 clear at the waypoints")
    blocked = Scenario(waypoints=scenario.waypoints, durations=scenario.durations, obstacles=(*scenario.obstacles, extra))
    outcome = run_search(blocked, arms[(l1, l2)])
    assert outcome.proof and outcome.placement is None
    assert outcome.message.startswith("no plan can exist: no clear motion exists (checked to "), outcome.message
    assert "from waypoint A to B with elbow +1 blocked by link1" in outcome.message
    assert "with elbow -1: not clear at waypoint B (link1 is " in outcome.message
    engine = ClearanceEngine(scenario.obstacles, arms[(l1, l2)])
    judge = lambda e: certified_judge(engine, e, 0.0)  # noqa: E731
    only = search_joint_space(scenario, engine, [1], judge, "straight", 0.0)
    assert not only.proof and only.placement is None
    assert only.message.startswith("the joint-space search found no clear motion (checked to "), only.message
    assert "with elbow -1: not searched" in only.message
