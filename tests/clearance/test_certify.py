"""Certified clearance: sound on every interval, never "clear" through a collision, and cheap.

The oracle here is independent of arm_plan's geometry: law-of-cosines IK, planar point-segment
distances with each capsule's real end points (written below from the URDF text's numbers), dense
sampling every 1e-5 s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from arm_plan import Arm, ClearanceEngine, Obstacle, PlanOptions, Trajectory, load_scenario, plan
from arm_plan.clearance.certify import CertificationError, certify

from conftest import oracle_arm_clearance, oracle_point_clearance, oracle_point_segment

DENSE = 1e-5  # seconds between oracle samples


def arm_urdf(l1: float, l2: float, radius: float = 0.0, capsule: tuple[float, float] | None = None) -> str:
    """A planar two-link URDF; ``capsule = (start, end)`` puts link 2's capsule axis from x = start
    to x = end in link 2's frame (it may stick out past the tip at x = l2)."""
    start, end = (0.0, l2) if capsule is None else capsule

    def link(name: str, a: float, b: float) -> str:
        return f"""
  <link name="{name}">
    <collision name="{name}_capsule">
      <origin xyz="{(a + b) / 2!r} 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="{radius!r}" length="{b - a!r}"/></geometry>
    </collision>
    <collision_checking><capsule name="{name}_capsule"/></collision_checking>
  </link>"""

    return f"""<?xml version="1.0"?>
<robot name="test_arm">
  <link name="base_link"/>{link("link1", 0.0, l1)}{link("link2", start, end)}
  <link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="10"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="{l1!r} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
  </joint>
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/><origin xyz="{l2!r} 0 0"/></joint>
</robot>
"""


#: (l1, l2, radius, link-2 capsule axis in link 2's frame): equal, unequal, fat, the long capsule.
ARMS = {
    "equal": (9.0, 9.0, 0.0, None),
    "unequal": (7.0, 5.5, 0.0, None),
    "fat": (9.0, 9.0, 0.3, None),
    "long": (9.0, 9.0, 0.05, (-2.0, 11.0)),  # 13 m capsule on a 9 m link, 2 m past the tip
}


@pytest.fixture(scope="module")
def arms(tmp_path_factory) -> dict[str, Arm]:
    folder = tmp_path_factory.mktemp("urdf")
    out = {}
    for name, (l1, l2, radius, capsule) in ARMS.items():
        path = Path(folder) / f"{name}.urdf"
        path.write_text(arm_urdf(l1, l2, radius, capsule))
        out[name] = Arm(path)
    return out


@pytest.fixture(scope="module")
def two_link():
    return Arm("two_link")


def oracle_capsule_clearance(points, obstacles, name: str, elbow: int) -> np.ndarray:
    """Smallest planar clearance of both capsules and the tip, per tip point (base at the origin)."""
    l1, l2, radius, capsule = ARMS[name]
    start, end = (0.0, l2) if capsule is None else capsule
    points = np.asarray(points, dtype=float)
    elbow_point, tip = oracle_elbow(points, l1, l2, elbow)
    u = (tip - elbow_point) / l2
    a2, b2 = elbow_point + start * u, elbow_point + end * u
    base = np.zeros_like(points)
    out = np.full(points.shape[0], np.inf)
    for o in obstacles:
        c = np.broadcast_to(np.asarray(o.center, dtype=float), points.shape)
        d1 = oracle_point_segment(c, base, elbow_point) - radius - o.radius
        d2 = oracle_point_segment(c, a2, b2) - radius - o.radius
        d3 = np.hypot(*(tip - c).T) - o.radius
        out = np.minimum(out, np.minimum(np.minimum(d1, d2), d3))
    return out


def oracle_elbow(points, l1, l2, elbow):
    x, y = points[:, 0], points[:, 1]
    c2 = (x**2 + y**2 - l1**2 - l2**2) / (2 * l1 * l2)
    assert np.all(np.abs(c2) <= 1.0), "oracle: point out of reach"
    q2 = elbow * np.arccos(c2)
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([l1 * np.cos(q1), l1 * np.sin(q1)], axis=1), points


def _dense(result, trajectory, obstacles, arm_name, elbow, step=DENSE):
    """Dense analytic minimum of each final interval (all of them sampled in one pass)."""
    counts = np.maximum(np.ceil((result.hi - result.lo) / step).astype(int) + 1, 3)
    t = np.concatenate([np.linspace(lo, hi, n) for lo, hi, n in zip(result.lo, result.hi, counts, strict=True)])
    owner = np.repeat(np.arange(result.lo.size), counts)
    values = np.empty(t.size)
    for chunk in range(0, t.size, 200_000):
        p = trajectory.position(t[chunk : chunk + 200_000])
        if arm_name is None:
            values[chunk : chunk + 200_000] = oracle_point_clearance(p, obstacles)
        else:
            values[chunk : chunk + 200_000] = oracle_capsule_clearance(p, obstacles, arm_name, elbow)
    minima = np.full(result.lo.size, np.inf)
    np.minimum.at(minima, owner, values)
    return minima


def _random_trajectory(rng, reach: tuple[float, float], order: int, segments: int, duration: tuple[float, float]):
    low, high = reach
    r = rng.uniform(low, high, segments + 1)
    a = rng.uniform(-math.pi, math.pi, segments + 1)
    points = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    n = (order + 1) // 2
    derivatives = rng.uniform(-3, 3, size=(n - 1, segments + 1, 2))
    if n > 1:
        derivatives[:, [0, -1]] = 0.0
    return Trajectory.through(points, rng.uniform(*duration, segments), derivatives)


def _reachable(trajectory, arm_model, slack=0.05):
    t = np.linspace(0, trajectory.duration, 4001)
    r = np.hypot(*trajectory.position(t).T)
    return bool(np.all((r > arm_model.min_reach + slack) & (r < arm_model.reach - slack)))


def _obstacles_near(rng, trajectory, count, spread=2.0):
    out = []
    for _ in range(count):
        c = trajectory.position(rng.uniform(0, trajectory.duration)) + rng.uniform(-spread, spread, 2)
        out.append(Obstacle((float(c[0]), float(c[1])), float(rng.uniform(0.05, 1.5))))
    return out


def test_levers_follow_the_geometry(arms):
    """The long capsule's far end is 11 m + 0.05 m from joint 2 (not L2 = 9 m)."""
    engine = ClearanceEngine([], arms["long"])
    assert engine.body_joints == (1, 2, 2)
    np.testing.assert_allclose(engine.levers, [[9.05, 0.0], [9.0, 11.05], [9.0, 9.0]], atol=1e-12)
    assert ClearanceEngine([], None).levers.tolist() == [[0.0, 0.0]]


def test_long_capsule_is_never_over_certified(arms):
    """Issue 11's regression: 150 random trajectories, 0 intervals claiming more than the truth."""
    rng = np.random.default_rng(11)
    arm = arms["long"]
    over = intervals = checked = 0
    while checked < 150:
        trajectory = _random_trajectory(rng, (3.0, 16.0), int(rng.choice([1, 3, 5])), 1, (0.3, 1.0))
        if not _reachable(trajectory, arm):
            continue
        checked += 1
        obstacles = _obstacles_near(rng, trajectory, int(rng.integers(1, 4)), spread=4.0)
        result = certify(ClearanceEngine(obstacles, arm), trajectory, 1, -1e9 if checked % 3 == 0 else 0.0)
        dense = _dense(result, trajectory, obstacles, "long", 1)
        over += int(np.count_nonzero(result.bounds > dense + 1e-9))
        intervals += result.bounds.size
    assert intervals > 3000
    assert over == 0, f"{over} of {intervals} intervals over-certified"


@st.composite
def cases(draw):
    kind = draw(st.sampled_from([None, "equal", "unequal", "fat", "long"]))
    order = draw(st.sampled_from([1, 3, 5]))
    seed = draw(st.integers(0, 2**32 - 1))
    margin = draw(st.sampled_from([-1e9, 0.0, 0.05]))
    return kind, order, seed, margin


def test_bounds_are_sound_on_every_interval(arms):
    """Every interval's bound is at or below the dense true minimum, on random arms, orders and
    margins; the examples must include arms and near obstacles often enough to mean something
    (counted here, in the same test, so running it alone checks the same)."""
    counts = {"examples": 0, "arm": 0, "close": 0}

    @settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
    @given(case=cases())
    def check(case):
        kind, order, seed, margin = case
        rng = np.random.default_rng(seed)
        model = None if kind is None else arms[kind]
        reach = (3.0, 16.0) if model is None else (model.min_reach + 0.3, model.reach - 0.3)
        trajectory = _random_trajectory(rng, reach, order, int(rng.integers(1, 3)), (0.3, 1.5))
        if model is not None and not _reachable(trajectory, model):
            model, kind = None, None
        obstacles = _obstacles_near(rng, trajectory, int(rng.integers(1, 4)))
        elbow = None if model is None else 1
        result = certify(ClearanceEngine(obstacles, model), trajectory, elbow, margin)
        dense = _dense(result, trajectory, obstacles, kind, elbow)
        assert np.all(result.bounds <= dense + 1e-9), float(np.max(result.bounds - dense))
        true_min = dense.min()
        if result.status == "clear":
            assert true_min > margin and result.lower_bound <= true_min + 1e-9
        if true_min <= margin:
            assert result.status != "clear"
        counts["examples"] += 1
        counts["arm"] += model is not None
        counts["close"] += bool(true_min < 0.5)

    check()
    assert counts["examples"] >= 50
    assert counts["arm"] >= 0.4 * counts["examples"], counts
    assert counts["close"] >= 0.3 * counts["examples"], counts


def _graze(trajectory, distance, gap):
    """The obstacle radius making the exact minimum over time of ``distance(t) - radius`` equal
    ``gap`` metres: dense samples, then a bounded scalar minimisation around the best one."""
    t = np.linspace(0, trajectory.duration, 200_001)
    d = distance(t)
    i = int(np.argmin(d))
    step = t[1] - t[0]
    found = minimize_scalar(
        lambda s: float(distance(np.array([s]))[0]),
        bounds=(t[max(i - 2, 0)], t[min(i + 2, t.size - 1)]),
        method="bounded",
        options={"xatol": 1e-13},
    )
    return float(min(found.fun, d.min())) - gap, float(found.x), step


def _link_distance(trajectory, centre, l1, l2, which):
    def distance(t):
        p = trajectory.position(t)
        elbow_point, tip = oracle_elbow(p, l1, l2, 1)
        a, b = (np.zeros_like(p), elbow_point) if which == 1 else (elbow_point, tip)
        return oracle_point_segment(np.broadcast_to(centre, p.shape), a, b)

    return distance


def _near_miss_arm(gap):
    """The bundled arm's link 1 (mid-link, not an end) passes ``gap`` metres from a disc."""
    # link 1 swings to its largest angle (0.7176 rad at t = 2.07 s) and back: the disc sits just past it
    trajectory = Trajectory.through([[12.0, -6.0], [3.0, 14.0], [12.0, -2.0]], [2.0, 2.0], np.array([[[0, 0], [-3.0, 1.0], [0, 0]]]))
    centre = (4.5 * math.cos(0.8176), 4.5 * math.sin(0.8176))
    radius, when, _ = _graze(trajectory, _link_distance(trajectory, np.array(centre), 9.0, 9.0, 1), gap)
    return trajectory, [Obstacle(centre, radius), Obstacle((14.0, 6.0), 1.0)], when


def _near_miss_point(gap):
    trajectory = Trajectory.through([[2.0, 5.0], [10.0, 9.0], [14.0, 7.0]], [3.0, 5.0], np.array([[[0, 0], [1.0, 0.2], [0, 0]]]))
    centre = np.array([9.0, 7.0])
    radius, when, _ = _graze(trajectory, lambda t: np.hypot(*(trajectory.position(t) - centre).T), gap)
    return trajectory, [Obstacle((9.0, 7.0), radius)], when


@pytest.mark.parametrize("kind", ["arm", "point"])
def test_near_miss_is_certified_with_few_queries(kind, two_link):
    """+1e-7 m at the closest approach: clear, with fewer than 8,000 distance queries (issue 12)."""
    trajectory, obstacles, _ = _near_miss_arm(1e-7) if kind == "arm" else _near_miss_point(1e-7)
    arm, elbow = (two_link, 1) if kind == "arm" else (None, None)
    dense = (
        oracle_arm_clearance(trajectory.position(np.linspace(0, trajectory.duration, 400_001)), obstacles, 9.0, 9.0, 1)
        if kind == "arm"
        else oracle_point_clearance(trajectory.position(np.linspace(0, trajectory.duration, 400_001)), obstacles)
    )
    assert 0 < dense.min() < 2e-7  # the oracle agrees it is a near miss
    result = certify(ClearanceEngine(obstacles, arm), trajectory, elbow, 0.0)
    assert result.status == "clear"
    assert 0 < result.lower_bound <= 1e-7 + 1e-12
    assert result.queries < 8000, result.queries
    if kind == "arm":
        assert result.sampled.body == "link1"


@pytest.mark.parametrize("kind", ["arm", "point"])
def test_dip_of_a_tenth_of_a_micrometre_is_found(kind, two_link):
    """-1e-7 m between samples: a collision, with the sample that shows it."""
    trajectory, obstacles, when = _near_miss_arm(-1e-7) if kind == "arm" else _near_miss_point(-1e-7)
    arm, elbow = (two_link, 1) if kind == "arm" else (None, None)
    result = certify(ClearanceEngine(obstacles, arm), trajectory, elbow, 0.0)
    assert result.status == "collision"
    assert result.sampled_min <= 0 and abs(result.sampled_min_time - when) < 1e-2


def test_assumptions_are_enforced(two_link):
    """What the certificate rests on is checked, not assumed (docs/certification.md)."""
    trajectory = Trajectory.through([[12.0, -6.0], [8.0, 9.0]], [1.0])
    obstacles = [Obstacle((0.0, 12.0), 1.0)]
    engine = ClearanceEngine(obstacles, two_link)
    with pytest.raises(CertificationError, match="elbow"):
        certify(engine, trajectory, None)
    engine.levers = np.zeros((2, 2))
    with pytest.raises(CertificationError, match="levers"):
        certify(engine, trajectory, 1)
    engine = ClearanceEngine(obstacles, two_link)
    engine.body_joints = (1, 3, 2)
    with pytest.raises(CertificationError, match="joint 3"):
        certify(engine, trajectory, 1)


def test_body_speed_and_acceleration_bounds_hold(arms):
    """Finite differences of the long capsule's real end points never beat the interval bounds,
    and the old assumption (every link point no faster than the elbow) would fail here."""
    from arm_plan.clearance.bounds import body_bounds, interval_kinematics
    from arm_plan.robot.link_shadows import shadows_of

    arm = arms["long"]
    engine = ClearanceEngine([], arm)
    shadows = shadows_of(engine)
    rng = np.random.default_rng(5)
    checked, beyond_elbow = 0, 0
    while checked < 400:
        trajectory = _random_trajectory(rng, (3.0, 16.0), 5, 1, (0.5, 1.5))
        if not _reachable(trajectory, arm, 0.5):
            continue
        edges = np.linspace(0, trajectory.duration, 21)
        lo, hi = edges[:-1], edges[1:]
        kin = interval_kinematics(
            trajectory, np.zeros(20, dtype=int), lo, hi, trajectory.position(lo), trajectory.position(hi), arm.link_lengths, arm.base
        )
        speed, accel = body_bounds(kin, engine.levers, engine.body_joints, shadows, arm.link_lengths)
        for i in np.flatnonzero(np.isfinite(accel[:, 1])):
            checked += 1
            t = np.linspace(lo[i], hi[i], 2001)
            step = t[1] - t[0]
            elbow_point, tip = oracle_elbow(trajectory.position(t), 9.0, 9.0, 1)
            u = (tip - elbow_point) / 9.0
            for b, points in ((0, [elbow_point]), (1, [elbow_point - 2.0 * u, elbow_point + 11.0 * u]), (2, [tip])):
                for x in points:
                    v = np.hypot(*np.gradient(x, step, axis=0).T)
                    a = np.hypot(*(np.diff(x, 2, axis=0) / step**2).T)
                    assert v.max() <= speed[i, b] * (1 + 1e-6), (b, v.max(), speed[i, b])
                    assert a.max() <= accel[i, b] * (1 + 1e-4), (b, a.max(), accel[i, b])
            far = np.hypot(*np.gradient(elbow_point + 11.0 * u, step, axis=0).T).max()
            beyond_elbow += bool(far > kin.elbow_speed[i])
    assert beyond_elbow >= 10  # the far end outruns the elbow's bound: the old V = S / sin bound is unsound


def _grazing_point():
    # Rest-to-rest cubic along y = 0 from x = 0 to 10 in 1 s; peak speed 15 m/s.
    trajectory = Trajectory.through([[0.0, 0.0], [10.0, 0.0]], [1.0])
    t_star = 0.5004  # between the 1 ms samples 0.500 and 0.501
    x_star = float(trajectory.position(t_star)[0])
    radius, depth = 0.01, 1e-4
    return trajectory, [Obstacle((x_star, radius - depth), radius)]


def test_grazing_point_between_samples_is_never_certified():
    trajectory, obstacles = _grazing_point()
    samples = trajectory.sample_times(1e-3)
    assert oracle_point_clearance(trajectory.position(samples), obstacles).min() > 0  # 1 kHz sampling misses it
    dense = np.linspace(0, 1, 100001)
    assert oracle_point_clearance(trajectory.position(dense), obstacles).min() < 0  # it is a collision
    result = certify(ClearanceEngine(obstacles), trajectory)
    assert result.status in ("collision", "uncertain")
    assert result.sampled_min < 0  # certification split down to the dip and found it


def test_grazing_arm_between_samples_is_never_certified(two_link):
    """The arm's tip (the end of link 2) dips 0.1 mm into a small obstacle for about 0.1 ms."""
    trajectory = Trajectory.through([[12.0, -6.0], [8.0, 9.0]], [1.0])
    t_star = 0.5004
    times = np.array([t_star])
    tip = trajectory.position(times)[0]
    velocity = trajectory.velocity(times)[0]
    elbow_point, _ = two_link.positions(two_link.inverse_kinematics(tip, 1))
    normal = np.array([-velocity[1], velocity[0]]) / np.linalg.norm(velocity)
    if np.dot(normal, elbow_point[0] - tip) > 0:
        normal = -normal  # on the side away from link 2, so only the tip's end grazes it
    radius, depth = 0.01, 1e-4
    obstacles = [Obstacle(tuple(tip + normal * (radius - depth)), radius)]
    samples = trajectory.sample_times(1e-3)
    sampled = oracle_arm_clearance(trajectory.position(samples), obstacles, 9, 9, 1)
    dense = oracle_arm_clearance(trajectory.position(np.linspace(0, 1, 200001)), obstacles, 9, 9, 1)
    assert dense.min() < 0 and sampled.min() > 0  # a collision that 1 kHz sampling misses
    result = certify(ClearanceEngine(obstacles, two_link), trajectory, 1)
    assert result.status in ("collision", "uncertain")
    assert result.sampled_min < 0


def test_task3_certified_with_a_tenth_of_the_queries(two_link):
    result = plan(load_scenario("report-task3"), two_link)
    engine = ClearanceEngine(result.scenario.obstacles, two_link)
    certified = certify(engine, result.trajectory, result.elbow, 0.0)
    sampled_queries = result.trajectory.sample_times(1e-3).size * engine.pair_count
    assert certified.is_clear
    assert certified.queries * 10 <= sampled_queries
    assert 0 < certified.lower_bound <= result.profile.min_clearance
    assert result.check == "certified" and result.certified_min_clearance <= result.min_clearance
    assert result.certified_min_clearance > result.min_clearance - 2e-4  # the reported bound is tight


def test_plan_json_reports_the_certified_bound(cli, tmp_path):
    import json

    out = tmp_path / "p.json"
    assert cli("plan", "--out", str(out)).code == 0
    data = json.loads(out.read_text())
    assert data["check"] == "certified" and 0 < data["certified_min_clearance"] <= data["min_clearance"]
    assert data["distance_queries"] > 0
    assert cli("plan", "--check", "sampled", "--out", str(out)).code == 0
    data = json.loads(out.read_text())
    assert data["check"] == "sampled" and data["certified_min_clearance"] is None


def test_sampled_and_certified_checks_agree_on_the_task3_via_point(two_link):
    certified = plan(load_scenario("report-task3"), two_link, PlanOptions(mode="straight", check="certified"))
    sampled = plan(load_scenario("report-task3"), two_link, PlanOptions(mode="straight", check="sampled"))
    np.testing.assert_allclose(certified.via_points[0].position, sampled.via_points[0].position, atol=2e-6)


def test_certificate_is_sound_for_the_urdf_family(tmp_path):
    """Issue 11: every body of every URDF of the family (base bodies, gripper sphere, boxes,
    tilted capsules, a moved and rotated base, -z axes) against the family's own planar oracle."""
    from arm_plan.errors import UnreachableError
    from urdf_family import family, oracle_clearances, oracle_positions, write_family

    members, paths = family(), write_family(tmp_path)
    rng = np.random.default_rng(12)
    checked: dict[str, int] = {}
    intervals = 0
    for name, member in members.items():
        arm = Arm(paths[name])
        checked[name] = 0
        for _ in range(40):
            if checked[name] == 4:
                break
            lo_r, hi_r = arm.min_reach + 0.5, arm.reach - 0.5
            trajectory = _random_trajectory(rng, (lo_r, hi_r), int(rng.choice([3, 5])), 1, (0.3, 1.0))
            trajectory = Trajectory.from_coefficients(  # around the arm's base
                trajectory.durations,
                *(
                    m + np.array([[arm.base[i]], [0], [0], [0], [0], [0]])[: m.shape[0]]
                    for i, m in enumerate(trajectory.coefficient_matrices())
                ),
            )
            if not _reachable_from(trajectory, arm, 0.3):
                continue
            obstacles = _obstacles_near(rng, trajectory, 2)
            try:
                result = certify(ClearanceEngine(obstacles, arm), trajectory, 1, -1e9 if checked[name] % 2 else 0.0)
            except UnreachableError:
                continue  # a joint limit on the way
            counts = np.maximum(np.ceil((result.hi - result.lo) / DENSE).astype(int) + 1, 3)
            t = np.concatenate([np.linspace(a, b, c) for a, b, c in zip(result.lo, result.hi, counts, strict=True)])
            q = arm.inverse_kinematics(trajectory.position(t), 1, t)
            assert np.allclose(oracle_positions(member, q)[3], trajectory.position(t), atol=1e-9)  # the oracle's own FK
            values = oracle_clearances(member, q, obstacles).min(axis=(1, 2))
            dense = np.full(result.lo.size, np.inf)
            np.minimum.at(dense, np.repeat(np.arange(result.lo.size), counts), values)
            assert np.all(result.bounds <= dense + 1e-9), (name, float(np.max(result.bounds - dense)))
            checked[name] += 1
            intervals += result.bounds.size
    assert all(v >= 2 for v in checked.values()), checked
    assert intervals > 300


def test_certificate_is_sound_for_the_urdf_family_property(tmp_path_factory):
    """Issue 11, as a property: hypothesis draws the family member, the order (1 to 9), the
    segments, the obstacles and the margin; every final interval's bound is at most the family
    oracle's dense minimum (every geometry, every 1e-5 s). Counted: enough examples must reach the
    oracle (reachable without a joint limit), over most members, so the test cannot pass vacuously."""
    from arm_plan.errors import UnreachableError
    from urdf_family import family, oracle_clearances, oracle_positions, write_family

    members = family()
    paths = write_family(tmp_path_factory.mktemp("family"))
    arms = {name: Arm(paths[name]) for name in members}
    checked: dict[str, int] = {}

    @settings(
        max_examples=40,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )
    @given(
        name=st.sampled_from(sorted(members)),
        seed=st.integers(0, 2**32 - 1),
        order=st.sampled_from([1, 3, 5, 7, 9]),
        segments=st.integers(1, 2),
        loose=st.booleans(),
    )
    def check(name: str, seed: int, order: int, segments: int, loose: bool) -> None:
        arm, member = arms[name], members[name]
        rng = np.random.default_rng(seed)
        trajectory = _random_trajectory(rng, (arm.min_reach + 0.5, arm.reach - 0.5), order, segments, (0.3, 1.5))
        x, y = trajectory.coefficient_matrices()
        x[0] += arm.base[0]
        y[0] += arm.base[1]
        trajectory = Trajectory.from_coefficients(trajectory.durations, x, y)  # around the arm's base
        if not _reachable_from(trajectory, arm, 0.3):
            return
        obstacles = _obstacles_near(rng, trajectory, 2)
        try:
            result = certify(ClearanceEngine(obstacles, arm), trajectory, 1, -1e9 if loose else 0.0)
        except UnreachableError:
            return  # a joint limit on the way
        counts = np.maximum(np.ceil((result.hi - result.lo) / DENSE).astype(int) + 1, 3)
        t = np.concatenate([np.linspace(a, b, c) for a, b, c in zip(result.lo, result.hi, counts, strict=True)])
        q = arm.inverse_kinematics(trajectory.position(t), 1, t)
        assert np.allclose(oracle_positions(member, q)[3], trajectory.position(t), atol=1e-9)
        values = oracle_clearances(member, q, obstacles).min(axis=(1, 2))
        dense = np.full(result.lo.size, np.inf)
        np.minimum.at(dense, np.repeat(np.arange(result.lo.size), counts), values)
        assert np.all(result.bounds <= dense + 1e-9), (name, order, float(np.max(result.bounds - dense)))
        checked[name] = checked.get(name, 0) + 1

    check()
    assert sum(checked.values()) >= 15 and len(checked) >= 5, checked


def _reachable_from(trajectory, arm_model, slack):
    t = np.linspace(0, trajectory.duration, 4001)
    r = np.hypot(*(trajectory.position(t) - arm_model.base).T)
    return bool(np.all((r > arm_model.min_reach + slack) & (r < arm_model.reach - slack)))


def test_combine_finds_the_crossing_when_the_curvatures_nearly_agree():
    """``combine`` is ``min_u max(qa, qb)`` of two parabolas; when ``ka`` and ``kb`` differ only in
    their last digits the textbook root formula lost the crossing (a bound 1.35 m too high).
    Oracle: the two parabolas sampled on a fine grid (their true minimum is at most that)."""
    from arm_plan.clearance.bounds import combine

    rng = np.random.default_rng(5)
    n = 4000
    tau = rng.uniform(1e-6, 1.0, n)
    ca, cb = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    ba, bb = rng.normal(0, 3, n), rng.normal(0, 3, n)
    ka = rng.normal(0, 10, n)
    kind = np.arange(n) % 4
    kb = np.select(
        [kind == 0, kind == 1, kind == 2], [ka, ka * (1 + rng.normal(0, 1e-14, n)), ka + rng.normal(0, 1e-12, n)], rng.normal(0, 10, n)
    )
    cases = [
        (
            0.5009170921365532,
            -2.5975152437841453,
            1.0077810674077878,
            0.5293019839635359,
            6.339732327940014,
            1.0077810674077856,
            0.6918044488666316,
        )
    ]  # the case that exposed it
    columns = [np.concatenate([v, [c[i] for c in cases]]) for i, v in enumerate((ca, ba, ka, cb, bb, kb, tau))]
    ca, ba, ka, cb, bb, kb, tau = (v[:, np.newaxis] for v in columns)
    out = combine(ca, ba, ka, cb, bb, kb, tau)[:, 0]
    u = np.linspace(0.0, 1.0, 2001)[np.newaxis, :] * tau
    grid = np.maximum(ca + ba * u - ka * u**2 / 2, cb + bb * (u - tau) - kb * (u - tau) ** 2 / 2).min(axis=1)
    scale = 1 + np.abs(ca[:, 0]) + np.abs(cb[:, 0]) + (np.abs(ba[:, 0]) + np.abs(bb[:, 0])) * tau[:, 0] + np.abs(ka[:, 0]) * tau[:, 0] ** 2
    assert np.all(out <= grid + 1e-12 * scale), float(np.max(out - grid))
    assert np.count_nonzero(out < grid - 1e-3 * scale) < 0.01 * out.size  # and not loose: the grid's minimum, nearly


def test_in_time_maps_every_time_and_keeps_the_bounds():
    """Certification.in_time: the sample's time, the intervals and the worst one mapped by the
    function given (here t -> 2 t + 1, by hand), the bounds and the status unchanged."""
    from arm_plan.clearance.certification import Certification
    from arm_plan.clearance.engine import Worst

    lo, hi, bounds = np.array([0.0, 1.0, 2.5]), np.array([1.0, 2.5, 4.0]), np.array([0.3, 0.1, 0.2])
    original = Certification("clear", 0.1, Worst(1.75, "link2", 0, 0.15, (1.0, 2.0)), 42, lo, hi, bounds, (1.0, 2.5), 1e-4)
    mapped = original.in_time(lambda t: 2.0 * np.asarray(t) + 1.0)
    assert mapped.sampled == Worst(4.5, "link2", 0, 0.15, (1.0, 2.0))
    np.testing.assert_array_equal(mapped.lo, [1.0, 3.0, 6.0])
    np.testing.assert_array_equal(mapped.hi, [3.0, 6.0, 9.0])
    assert mapped.worst_interval == (3.0, 6.0)
    assert mapped.status == "clear" and mapped.lower_bound == 0.1 and mapped.queries == 42 and mapped.tightness == 1e-4
    assert np.array_equal(mapped.bounds, bounds)
