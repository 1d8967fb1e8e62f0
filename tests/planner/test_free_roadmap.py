"""The roadmap of free directions: its graph programme against brute force, its graph connected
with small steps, and arms the arc grid cannot do planned (checked by the test's own oracle)."""

from __future__ import annotations

import itertools
import math

import numpy as np

from arm_plan import Arm, Obstacle, Scenario, Waypoint, plan
from arm_plan.planner import chain_plan, free_roadmap
from arm_plan.planner.free_grid import grid
from chain_family import Chain, oracle_clearances, oracle_joint_positions


def _brute(scores: np.ndarray, neighbours: np.ndarray, costs: np.ndarray, seams: np.ndarray | None) -> tuple[float, float]:
    """Max-min, then least squared motion, over every sequence of nodes (a step j' -> j allowed
    when j' is in neighbours[j], and every seam changes by at most pi)."""
    layers, size = scores.shape
    best, least = -math.inf, math.inf
    for path in itertools.product(range(size), repeat=layers):
        cost = 0.0
        for i in range(1, layers):
            j, before = path[i], path[i - 1]
            hits = np.flatnonzero(neighbours[j] == before)
            if not hits.size or (seams is not None and np.any(np.abs(seams[i, j] - seams[i - 1, before]) > math.pi)):
                break
            cost += float(costs[j, hits[0]])
        else:
            worst = min(float(scores[i, j]) for i, j in enumerate(path))
            if worst > best or (worst == best and cost < least):
                best, least = worst, cost
    return best, least


def _random_graph(rng: np.random.Generator, size: int) -> tuple[np.ndarray, np.ndarray]:
    """A random symmetric graph (every node its own neighbour, cost 0) padded with the node itself."""
    edges = np.triu(rng.uniform(size=(size, size)) < 0.4, 1)
    edges = edges | edges.T | np.eye(size, dtype=bool)
    weights = rng.uniform(0.1, 2.0, (size, size))
    weights = np.where(np.eye(size, dtype=bool), 0.0, (weights + weights.T) / 2)
    degree = int(edges.sum(axis=1).max())
    neighbours = np.repeat(np.arange(size)[:, None], degree, axis=1)
    costs = np.zeros((size, degree))
    for j in range(size):
        row = np.flatnonzero(edges[j])
        neighbours[j, : row.size] = row
        costs[j, : row.size] = weights[j, row]
    return neighbours, costs


def test_the_graph_programme_finds_the_best_bottleneck_and_the_least_motion():
    rng = np.random.default_rng(5)
    checked = with_seams = 0
    for k in range(60):
        layers, size = int(rng.integers(2, 5)), int(rng.integers(3, 6))
        neighbours, costs = _random_graph(rng, size)
        scores = rng.uniform(-1, 1, (layers, size))
        scores[rng.uniform(size=scores.shape) < 0.2] = -np.inf
        seams = rng.uniform(0, 2 * math.pi, (layers, size, 2)) if k % 2 else None
        bottleneck, least = _brute(scores, neighbours, costs, seams)
        path, found, worst_layer = free_roadmap.graph_path(scores, neighbours, costs, seams=seams)
        if not math.isfinite(bottleneck):
            assert found == -math.inf
            continue
        assert path and found == bottleneck
        cost = 0.0
        for i in range(1, layers):
            hits = np.flatnonzero(neighbours[path[i]] == path[i - 1])
            assert hits.size  # an edge of the graph
            if seams is not None:
                assert np.all(np.abs(seams[i, path[i]] - seams[i - 1, path[i - 1]]) <= math.pi)
            cost += float(costs[path[i], hits[0]])
        assert min(scores[i, j] for i, j in enumerate(path)) == bottleneck == scores[worst_layer, path[worst_layer]]
        assert abs(cost - least) <= 1e-12
        checked += 1
        with_seams += seams is not None
    assert checked >= 40 and with_seams >= 15, (checked, with_seams)


def test_no_path_names_the_first_layer_no_path_reaches_above_the_margin():
    neighbours = np.array([[0, 1], [1, 0], [2, 2]])  # node 2 is alone
    costs = np.array([[0.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    scores = np.array([[0.5, -np.inf, -np.inf], [-np.inf, 0.2, -np.inf], [-np.inf, -np.inf, 0.9]])
    assert free_roadmap.graph_path(scores, neighbours, costs, margin=0.0) == ([], -math.inf, 2)
    assert free_roadmap.graph_path(scores, neighbours, costs, margin=0.3) == ([], 0.2, 1)


def _steps(road: free_roadmap.Roadmap) -> np.ndarray:
    """Every edge's largest component change on the torus, radians."""
    change = np.remainder(road.nodes[road.neighbours] - road.nodes[:, None, :] + math.pi, 2 * math.pi) - math.pi
    return np.max(np.abs(change), axis=-1)


def test_the_four_joint_roadmap_is_the_whole_torus_connected_with_steps_of_two_cells():
    road = free_roadmap.torus_roadmap()
    cell = 2 * math.pi / free_roadmap.TORUS_CELLS
    assert road.nodes.shape == (36 * 36, 2)
    assert np.unique(np.round(road.nodes / cell).astype(int), axis=0).shape[0] == 36 * 36  # every lattice pair once
    assert road.neighbours.shape == (36 * 36, 25)  # a 5 x 5 block around each node, itself included
    assert np.all(_steps(road) <= 2 * cell * (1 + 1e-9))
    assert np.unique(free_roadmap.components(road)).size == 1
    change = np.remainder(road.nodes[road.neighbours] - road.nodes[:, None, :] + math.pi, 2 * math.pi) - math.pi
    np.testing.assert_allclose(road.costs, np.sum(change**2, axis=-1), rtol=0, atol=1e-15)
    assert np.all(np.sort(np.round(change / cell).astype(int)[0], axis=0)[[0, -1]] == [[-2, -2], [2, 2]])


def test_the_sampled_roadmaps_are_connected_with_small_steps_and_reachable_nodes():
    rng = np.random.default_rng(3)
    for dof in (5, 8):
        chain = Chain(lengths=tuple(float(v) for v in rng.uniform(1.0, 3.0, dof)))
        planar = _arm(chain).planar
        reach = sum(chain.lengths)
        arc = grid(dof - 2, 0.0).reshape(-1, dof - 2)
        chord = sum(chain.lengths[k] * np.array([math.cos(arc[40, k - 2]), math.sin(arc[40, k - 2])]) for k in range(2, dof))
        start = 0.7 * (chain.lengths[0] + chain.lengths[1]) * np.array([1.0, 0.0]) + chord  # arc node 40 reaches it
        points = start + np.linspace(0.0, 0.2, 20)[:, None] * reach * np.array([0.0, 1.0])
        offsets = np.zeros(20)
        road = free_roadmap.roadmap(planar, points, offsets, {}, 2 * math.pi / 36)
        assert road.nodes.shape[0] >= 1000  # the tree grows until SAMPLES nodes or ROUNDS rounds
        assert np.unique(free_roadmap.components(road)).size == 1
        assert np.all(_steps(road) <= free_roadmap.SAMPLE_STEP * (1 + 1e-9))
        n = road.nodes  # every pair within the step is an edge (brute force over all pairs, 200 rows at a time)
        edges = np.zeros((n.shape[0], n.shape[0]), dtype=bool)
        edges[np.repeat(np.arange(n.shape[0]), road.neighbours.shape[1]), road.neighbours.ravel()] = True
        for start in range(0, n.shape[0], 200):
            change = np.abs(np.remainder(n[start : start + 200, None, :] - n[None, :, :] + math.pi, 2 * math.pi) - math.pi)
            assert np.array_equal(change.max(axis=-1) <= free_roadmap.SAMPLE_STEP, edges[start : start + 200])
        rows = {tuple(v) for v in np.round(road.nodes, 9)}
        wrapped = np.remainder(arc + math.pi, 2 * math.pi) - math.pi  # the same directions in [-pi, pi)
        inside = np.array([tuple(v) in rows for v in np.round(wrapped, 9)])
        always = _reaches(planar, points[:1], arc, every=True)  # at the first layer (one the module tests)
        assert always[40] and np.all(inside[always]), (always.sum(), inside[always].mean())  # the arc nodes reaching there kept
        grown = road.nodes[~np.array([tuple(v) in {tuple(a) for a in np.round(wrapped, 9)} for v in np.round(road.nodes, 9)])]
        assert np.mean(_reaches(planar, points, grown)) > 0.9  # all but the bridges reach at some layer


#: Problem 2 of benchmarks/random_chains.py --seed 21, as drawn there: 6 joints.
SIX = dict(
    lengths=(1.0284364377940365, 1.3852679339532237, 2.842401489918955, 2.423414068308544, 2.160519010109727, 1.8032567412416496),
    radius=0.02,
    base=(1.2716938975438121, -0.9472599458974185, 0.0),
    yaw=0.8361113971170302,
    signs=(-1, -1, -1, 1, 1, 1),
    name="random2",
)
WAY6 = ((8.91595863064842, 0.9233148126465889), (2.3244244949879116, 3.654435788373257), (-1.2449663021937698, 3.0207596152840663))
DUR6 = (7.13493826501897, 3.6252029122997023)
DISC6 = ((5.451643585448148, 1.882086382624145), 0.6237547212303457)

#: Problem 29 of benchmarks/random_chains.py (seed 19), as drawn there: 8 joints.
EIGHT = dict(
    lengths=(
        2.7106813972491537,
        1.183905125718369,
        2.083379856203833,
        2.6075767538475927,
        2.5401703862590477,
        1.794244319509446,
        1.7222742212856652,
        1.5612168394836283,
    ),
    radius=0.02,
    base=(0.9784465208516031, -1.117975049171171, 0.0),
    yaw=-0.6019788589431618,
    signs=(-1, -1, 1, 1, 1, -1, 1, 1),
    name="random29",
)
WAY8 = ((8.697852412524371, 6.146250257209116), (-0.185012770032023, 9.40148885690919), (-6.812866515759966, 1.259377195004268))
DUR8 = (9.460542912140399, 10.498686945979866)
DISC8 = ((4.086862025050471, 7.311181800654268), 1.0373786873097801)

_ARMS: dict[Chain, Arm] = {}


def _arm(chain: Chain) -> Arm:
    import tempfile

    if chain not in _ARMS:
        _ARMS[chain] = Arm(chain.write(tempfile.mkdtemp()))
    return _ARMS[chain]


def _reaches(planar, points: np.ndarray, free: np.ndarray, every: bool = False) -> np.ndarray:
    """Per free-direction vector, whether links 1 and 2 reach the wrist at some tip of ``points``
    (written here: w = p - sum L_k u(a_k), |L1 - L2| <= |w - base| <= L1 + L2); ``every``: at
    every tip, 0.3 m inside that annulus (so |sin(a_2 - a_1)| is not small)."""
    lengths = planar.lengths
    chord = sum(lengths[k] * np.stack([np.cos(free[:, k - 2]), np.sin(free[:, k - 2])], axis=1) for k in range(2, len(lengths)))
    r = np.linalg.norm(points[:, None, :] - chord[None] - planar.axes[0], axis=-1)
    if every:
        return np.all((r >= abs(lengths[0] - lengths[1]) + 0.3) & (r <= lengths[0] + lengths[1] - 0.3), axis=0)
    return np.any((r >= abs(lengths[0] - lengths[1])) & (r <= lengths[0] + lengths[1]), axis=0)


def _check(result, chain: Chain, discs) -> np.ndarray:
    """The plan is clear (oracle distances every 1e-3 s), follows its tip path, keeps its joint
    limits and passes its waypoints; returns the configurations."""
    t = np.append(np.arange(0.0, result.duration, 1e-3), result.duration)
    q = result.joint_motion.configurations(t)
    points = oracle_joint_positions(chain, q)
    np.testing.assert_allclose(points[:, -1], result.trajectory.position(t), rtol=0, atol=1e-6)
    arm = result.arm
    assert np.all(q >= arm.lower - 1e-12) and np.all(q <= arm.upper + 1e-12)
    true = float(oracle_clearances(chain, q, discs).min())
    assert true > result.margin
    assert result.certified_min_clearance is not None and result.certified_min_clearance <= true
    for w, time in zip(result.scenario.waypoints, np.concatenate([[0.0], np.cumsum(result.scenario.durations)]), strict=True):
        np.testing.assert_allclose(oracle_joint_positions(chain, result.joint_motion.configurations([time]))[0, -1], w.position, atol=1e-9)
    return q


def _no_joint_space_search(monkeypatch) -> None:
    """Fail the test if the planner falls back to the joint-space search (the plan must come from
    a tip route, its free directions chosen by the grid or the roadmap)."""

    def refuse(*args, **kwargs):
        raise AssertionError("the joint-space search ran")

    monkeypatch.setattr(chain_plan, "search_chain", refuse)


def test_a_four_joint_arm_whose_tip_is_near_its_base_folds_link_four_back_over_link_three(tmp_path, monkeypatch):
    """Links 1-2 reach 0..3 m, links 3-4 are 4 m each and the tip stays within 1.3 m of the base:
    the wrist needs |4 u(a_3) + 4 u(a_4)| <= 4.3 m, so |a_3 - a_4| >= 2 acos(4.3 / 8) > 1.2 rad,
    outside the arc grid (|a_3 - a_4| <= 1.2 rad)."""
    chain = Chain(lengths=(1.5, 1.5, 4.0, 4.0), radius=0.05, signs=(1, -1, 1, 1))
    disc = ((-3.0, -3.0), 0.8)
    scenario = Scenario(
        waypoints=(Waypoint((1.0, 0.5)), Waypoint((0.3, 1.2)), Waypoint((-0.8, 0.6))),
        durations=(2.0, 2.0),
        obstacles=(Obstacle(*disc),),
    )
    arc = grid(2, 0.0).reshape(-1, 2)
    tips = np.array([w.position for w in scenario.waypoints])
    assert not np.any(_reaches(_arm(chain).planar, tips, arc))  # no arc node reaches any waypoint
    _no_joint_space_search(monkeypatch)  # (main planned it so, by RRT-Connect)
    result = plan(scenario, Arm(chain.write(tmp_path)))
    q = _check(result, chain, [disc])
    points = oracle_joint_positions(chain, q)
    link3, link4 = points[:, 3] - points[:, 2], points[:, 4] - points[:, 3]
    fold = np.arccos(np.clip(np.sum(link3 * link4, axis=1) / 16.0, -1.0, 1.0))
    assert float(fold.min()) > 2 * math.acos(4.3 / 8) - 1e-9 > 1.2


def test_an_eight_joint_arm_that_exited_3_is_planned(tmp_path, monkeypatch):
    """Problem 29 of benchmarks/random_chains.py (seed 19): before the roadmap every route and
    elbow failed on the arc grid ("no continuous choice ... stays above the margin") and the
    joint-space search found nothing (exit 3)."""
    chain = Chain(**EIGHT)
    scenario = Scenario(waypoints=tuple(Waypoint(p) for p in WAY8), durations=DUR8, obstacles=(Obstacle(*DISC8),))
    _no_joint_space_search(monkeypatch)
    result = plan(scenario, Arm(chain.write(tmp_path)))
    _check(result, chain, [DISC8])


def test_a_six_joint_arm_that_exited_3_is_planned(tmp_path, monkeypatch):
    """Problem 2 of benchmarks/random_chains.py --seed 21: before the roadmap no configuration on
    the arc grid was reachable at t = 2.68 s for any route and elbow, and the joint-space search
    found nothing (exit 3)."""
    chain = Chain(**SIX)
    scenario = Scenario(waypoints=tuple(Waypoint(p) for p in WAY6), durations=DUR6, obstacles=(Obstacle(*DISC6),))
    _no_joint_space_search(monkeypatch)
    result = plan(scenario, Arm(chain.write(tmp_path)))
    _check(result, chain, [DISC6])


def test_a_sampled_roadmap_where_nothing_reaches_is_the_arc_family():
    chain = Chain(lengths=(1.0, 1.0, 1.0, 1.0, 1.0))
    planar = _arm(chain).planar
    points = np.array([[40.0, 0.0], [41.0, 0.0]])  # 8 times the reach away: no wrist in reach
    road = free_roadmap.roadmap(planar, points, np.zeros(2), {}, 2 * math.pi / 36)
    arc = np.remainder(grid(3, 0.0).reshape(-1, 3) + math.pi, 2 * math.pi) - math.pi
    assert not np.any(_reaches(planar, points, road.nodes))
    np.testing.assert_array_equal(road.nodes[: arc.shape[0]], arc)
    assert np.unique(free_roadmap.components(road)).size == 1
