"""The joint-space search of an arm of 3 or more joints, when every tip route failed (issue 20 item 1).

:mod:`.chain_plan` routes the tip as a point and then chooses the free directions; when no route
gives a clear motion, :func:`search_chain` searches the joint space itself, one elbow sign of links
1 and 2 at a time (:data:`~.checks.ELBOWS` order; the first that plans wins), held for the whole
plan as the plan's representation requires.

1. **Waypoint configurations.** Per waypoint, :data:`SAMPLES` free-direction samples (for N = 3 the
   last link's direction evenly over a turn; for N >= 4 uniform random, seeded; a waypoint's
   ``orientation`` fixes the last link's), solved by inverse kinematics with the elbow sign; kept
   when :func:`~.joint_edges.node_ok` (every joint :data:`~.joint_edges.KEEP` rad inside its limits, :math:`e \\sin(a_2 - a_1)
   \\ge` :data:`~.joint_edges.MIN_SINE`) and clear by the margin plus the slack; at most :data:`ROOTS` of them,
   spread over the kept ones, are the trees' roots. The configuration reached at a waypoint starts
   the next segment (a segment between two equal waypoints holds that configuration).
2. **Certified straight edges** (:func:`~.joint_edges.certify_edge`, :mod:`.joint_edges`): the
   bodies' speeds along a straight edge in q bound every clearance between samples; intervals are
   split until clear or blocked. An edge between nodes of one branch keeps the elbow rule.
3. **RRT-Connect** in q (Euclidean metric, steps of at most :data:`STEP` rad, samples uniform in the
   limit box, rejected where the elbow rule fails), every edge certified with the margin plus
   :data:`SLACK` of the reach (room for the trajectory between nodes). Budget: :class:`Budget`
   (nodes per segment and elbow, seconds per plan, a fixed seed: the same plan every time unless the
   seconds run out). Then greedy shortcuts (from each node, the farthest later node joined by a
   certified edge), and edges split to at most :data:`STEP` rad.
4. **From a joint path to a plan** (:mod:`.chain_path`): tip via points and free-direction knots at
   the nodes, each segment's time split by the joint path's length; the motion is judged by the
   caller's judge (the planner's: speed limits, then certified or sampled as for a tip route) and,
   when it is not clear, every edge is halved, at most :data:`SUBDIVISIONS` times.
5. **Not found**: "not found within the budget (...)", naming the segment (waypoints B to C) and what
   blocked per elbow. A sampling search never proves that no motion exists.
"""

from __future__ import annotations

import itertools
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.errors import UnreachableError
from arm_plan.planner.chain_path import halved, joint_path_motion
from arm_plan.planner.checks import ELBOWS
from arm_plan.planner.joint_edges import KEEP, certify_edge, node_ok, nodes_ok, same_branch
from arm_plan.planner.judges import FinalCheck
from arm_plan.planner.messages import waypoint_names
from arm_plan.planner.orientation import direction, same_direction
from arm_plan.planner.timing import Candidate
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.scenario import Mode, Scenario
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    pass

__all__ = ["Budget", "ChainSearch", "Judge", "sampled_judge", "search_chain"]

#: Largest edge of the trees, radians (Euclidean in q).
STEP = 0.3
#: Every tree edge and shortcut is certified above the margin plus this fraction of the reach, metres per metre.
SLACK = 0.002
#: Free-direction samples tried per waypoint and elbow, and roots kept among the clear ones.
SAMPLES = 72
ROOTS = 8
#: Times the joint path is subdivided (every edge halved) when the motion between nodes is not clear.
SUBDIVISIONS = 4


@dataclass(frozen=True)
class Budget:
    """What the search may spend.

    Attributes:
        nodes: tree nodes per segment and elbow (both trees together, roots excluded).
        seconds: wall-clock seconds for the whole search (a guard: a search stopped by it may
            differ between runs; the node budget alone is deterministic).
        seed: the seed of :func:`numpy.random.default_rng`.
    """

    nodes: int = 3000
    seconds: float = 30.0
    seed: int = 20

    def describe(self) -> str:
        return f"{self.nodes} nodes per segment and elbow, {self.seconds:g} s, {SAMPLES} free-direction samples per waypoint"


class ChainSearch(NamedTuple):
    """A clear motion found by the joint-space search: what :func:`.chain_plan.plan_chain` needs.

    Attributes:
        candidate: the tip's trajectory through the waypoints and the joint path's via points.
        free: the free directions at the same knots.
        elbow: the elbow sign of links 1 and 2.
        final: the judge's final check of the motion.
        nodes: tree nodes grown for this elbow, all segments together (roots excluded).
    """

    candidate: Candidate
    free: FreeDirections
    elbow: ElbowSign
    final: FinalCheck
    nodes: int


class _Search:
    """One elbow's search: its engine, margins, budget and random generator, and what blocked."""

    def __init__(self, engine: ClearanceEngine, elbow: ElbowSign, margin: float, budget: Budget, deadline: float) -> None:
        assert engine.arm is not None
        self.engine, self.arm, self.elbow, self.margin = engine, engine.arm, elbow, margin
        self.edge_margin = margin + SLACK * engine.arm.reach
        self.budget, self.deadline = budget, deadline
        self.rng = np.random.default_rng(budget.seed)
        self.blocked: Counter[tuple[int, int]] = Counter()
        self.nodes = 0  # this segment's
        self.grown = 0  # every segment's
        self.queue: list[FloatArray] = []

    def edge_ok(self, qa: FloatArray, qb: FloatArray) -> bool:
        if not (node_ok(self.arm, qb, self.elbow) and same_branch(self.arm, qa, qb, self.elbow)):
            return False
        check = certify_edge(self.engine, qa, qb, self.edge_margin)
        if check.pair is not None:
            self.blocked[check.pair] += 1
        return check.clear

    def roots(self, position: tuple[float, float], orientation: float | None) -> FloatArray:
        """``(k, N)`` clear configurations with the tip at ``position`` (step 1), k <= ROOTS."""
        arm, count = self.arm, self.arm.dof - 2
        orientation = None if orientation is None else direction(orientation)
        if count == 1:
            free = np.linspace(-math.pi, math.pi, SAMPLES, endpoint=False)[:, None]
            if orientation is not None:
                free = np.array([[orientation]])
        else:
            free = self.rng.uniform(-math.pi, math.pi, (SAMPLES, count))
            if orientation is not None:
                free[:, -1] = orientation
        found = []
        for f in free:
            try:
                q = arm.inverse_kinematics(np.asarray(position, dtype=float), self.elbow, free=f[None, :])[0]
            except UnreachableError:
                continue
            if node_ok(arm, q, self.elbow) and float(self.engine.distances(q).min(initial=math.inf)) > self.edge_margin:
                found.append(q)
        if not found:
            return np.empty((0, arm.dof))
        keep = np.unique(np.linspace(0, len(found) - 1, min(ROOTS, len(found))).round().astype(int))
        return np.array([found[i] for i in keep])

    def sample(self) -> FloatArray:
        """A random configuration inside the limits (less KEEP) with the elbow rule, drawn in batches."""
        while not self.queue:
            q = self.rng.uniform(self.arm.lower + KEEP, self.arm.upper - KEEP, (256, self.arm.dof))
            self.queue = list(q[nodes_ok(self.arm, q, self.elbow)])
        return self.queue.pop()

    def out_of_budget(self) -> bool:
        return self.nodes >= self.budget.nodes or time.perf_counter() > self.deadline


class _Tree:
    """Nodes (joint angles), their parents (-1 at a root) and roots."""

    def __init__(self, roots: FloatArray) -> None:
        self.q = [np.asarray(r, dtype=float) for r in roots]
        self.parent = [-1] * len(self.q)
        self.array = np.zeros((max(64, 2 * len(self.q)), roots.shape[1]))
        self.array[: len(self.q)] = roots

    def nearest(self, q: FloatArray) -> int:
        return int(np.argmin(((self.array[: len(self.q)] - q) ** 2).sum(axis=1)))

    def add(self, q: FloatArray, parent: int) -> int:
        if len(self.q) == self.array.shape[0]:
            self.array = np.concatenate([self.array, np.zeros_like(self.array)])
        self.array[len(self.q)] = q
        self.q.append(q)
        self.parent.append(parent)
        return len(self.q) - 1

    def path(self, i: int) -> list[FloatArray]:
        """Root to node ``i``."""
        out = []
        while i >= 0:
            out.append(self.q[i])
            i = self.parent[i]
        return out[::-1]


def _extend(search: _Search, tree: _Tree, target: FloatArray) -> tuple[str, int]:
    """One step of at most STEP rad from the nearest node toward ``target``: ("reached" | "advanced" | "trapped", node)."""
    i = tree.nearest(target)
    gap = target - tree.q[i]
    distance = float(np.linalg.norm(gap))
    reached = distance <= STEP
    new = target if reached else tree.q[i] + gap * (STEP / distance)
    if search.out_of_budget() or not search.edge_ok(tree.q[i], new):
        return "trapped", i
    search.nodes += 1
    search.grown += 1
    return ("reached" if reached else "advanced"), tree.add(np.asarray(new, dtype=float), i)


def _connect(search: _Search, tree: _Tree, target: FloatArray) -> tuple[str, int]:
    """Extend ``tree`` toward ``target`` until it is reached or blocked."""
    while True:
        status, i = _extend(search, tree, target)
        if status != "advanced":
            return status, i


def _rrt_connect(search: _Search, starts: FloatArray, goals: FloatArray) -> list[FloatArray] | str:
    """A certified joint path from one of ``starts`` to one of ``goals``, or why none was found."""
    trees = (_Tree(starts), _Tree(goals))
    forward = True  # trees[0] grows from the starts
    a, b = trees
    status, j = _connect(search, b, a.q[0])
    if status == "reached":
        return [*a.path(0), *b.path(j)[::-1][1:]]
    while not search.out_of_budget():
        status, i = _extend(search, a, search.sample())
        if status != "trapped":
            status, j = _connect(search, b, a.q[i])
            if status == "reached":
                first, second = (a.path(i), b.path(j)) if forward else (b.path(j), a.path(i))
                return [*first, *second[::-1][1:]]
        a, b, forward = b, a, not forward
    gap = min(float(np.sqrt(((trees[1].array[: len(trees[1].q)] - q) ** 2).sum(axis=1)).min()) for q in trees[0].q)
    what = "the time" if search.nodes < search.budget.nodes else f"{search.nodes} nodes"
    blocking = ""
    if search.blocked:
        (body, obstacle), _ = search.blocked.most_common(1)[0]
        blocking = f", blocked most often by {search.engine.bodies[body]} against obstacle {obstacle}"
    return f"the trees used {what} and stayed {gap:.3g} rad apart{blocking}"


def _shortcut(search: _Search, path: list[FloatArray]) -> list[FloatArray]:
    """Greedy shortcuts keeping every edge certified, then edges split to at most STEP rad."""
    kept, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not search.edge_ok(path[i], path[j]):
            j -= 1
        kept.append(path[j])
        i = j
    out = [kept[0]]
    for qa, qb in itertools.pairwise(kept):
        parts = max(1, math.ceil(float(np.linalg.norm(qb - qa)) / STEP))
        out.extend(qa + (qb - qa) * (k / parts) for k in range(1, parts + 1))
    return out


def _joint_path(search: _Search, scenario: Scenario) -> list[list[FloatArray]] | str:
    """Per segment, the certified joint path's nodes (waypoint to waypoint), or why not."""
    names = waypoint_names(len(scenario.waypoints))
    waypoints = scenario.waypoints
    starts = search.roots(waypoints[0].position, waypoints[0].orientation)
    if not starts.size:
        return f"no clear configuration at waypoint {names[0]} among the samples"
    segments: list[list[FloatArray]] = []
    for k in range(len(waypoints) - 1):
        here, there = waypoints[k], waypoints[k + 1]
        held = there.orientation is None or same_direction(there.orientation, here.orientation)  # pi/2 and pi/2 + 2 pi too
        if here.position == there.position and held and len(starts) == 1:
            segments.append([starts[0]])  # a hold keeps its configuration
            continue
        goals = search.roots(there.position, there.orientation)
        if not goals.size:
            return f"from waypoint {names[k]} to {names[k + 1]}: no clear configuration at waypoint {names[k + 1]} among the samples"
        search.nodes = 0
        found = _rrt_connect(search, starts, goals)
        if isinstance(found, str):
            return f"from waypoint {names[k]} to {names[k + 1]}: {found}"
        segments.append(_shortcut(search, found))
        starts = found[-1][np.newaxis]
    return segments


#: Judges a motion: its final check when clear (and within the speed limits), else what blocks.
Judge = Callable[[ArmMotion], FinalCheck | str]


def sampled_judge(engine: ClearanceEngine, margin: float, dt: float) -> Judge:
    """A judge sampling the motion's clearance every ``dt`` seconds against ``margin`` metres
    (no speed limits: :func:`.chain_plan.plan_chain` passes its own judge, certified by default)."""

    def judge(motion: ArmMotion) -> FinalCheck | str:
        times = motion.tip.path.sample_times(dt) if isinstance(motion.tip, TimedPath) else motion.tip.sample_times(dt)
        try:
            profile = engine.profile_at(times, motion.tip.position(times), motion.elbow, motion.free_at(times))
        except UnreachableError as exc:
            return str(exc)
        worst = profile.worst
        if worst is None or worst.clearance > margin:
            return FinalCheck(worst, None, profile)
        return f"{worst.body} against obstacle {worst.obstacle} at t = {worst.time:.6g} s (clearance {worst.clearance:.6g} m)"

    return judge


def _plan_elbow(scenario: Scenario, mode: Mode, judge: Judge, search: _Search) -> ChainSearch | str:
    """The clear motion of one elbow, or why not."""
    arm = search.arm
    segments = _joint_path(search, scenario)
    if isinstance(segments, str):
        return segments
    failure = ""
    for attempt in range(SUBDIVISIONS + 1):
        candidate, free = joint_path_motion(scenario, arm, mode, segments)
        final = judge(ArmMotion(arm, candidate.trajectory, search.elbow, free))
        if not isinstance(final, str):
            return ChainSearch(candidate, free, search.elbow, final, search.grown)
        failure = final
        if attempt < SUBDIVISIONS:
            segments = halved(segments)
    return f"a joint path was found, but after {SUBDIVISIONS} subdivisions the motion between its nodes is not clear: {failure}"


def search_chain(
    engine: ClearanceEngine, scenario: Scenario, mode: Mode, margin: float, judge: Judge, budget: Budget | None = None
) -> ChainSearch | str:
    """A clear motion of the scenario for the engine's arm (3 or more joints) found in joint space,
    or the reason none was found ("not found within the budget ...", per elbow); see the module
    docstring. ``margin`` in metres; ``judge`` decides whether the motion through the joint path's
    nodes is clear (:func:`sampled_judge`, or the planner's)."""
    assert engine.arm is not None and engine.arm.dof >= 3
    budget = budget or Budget()
    deadline = time.perf_counter() + budget.seconds
    why = []
    for elbow in ELBOWS:
        found = _plan_elbow(scenario, mode, judge, _Search(engine, elbow, margin, budget, deadline))
        if not isinstance(found, str):
            return found
        why.append(f"elbow {elbow:+d}: {found}")
    return f"joint-space search: not found within the budget ({budget.describe()}): " + "; ".join(why)
