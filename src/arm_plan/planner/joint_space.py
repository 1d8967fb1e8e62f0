"""The configuration-space search of a two-joint arm: a plan when the tip-space planner found none,
or a proof that none exists (issue 20).

For each elbow sign, :class:`~arm_plan.planner.cspace_grid.ElbowGrid` decides, between the
configurations of consecutive waypoints (their inverse kinematics with that elbow), whether a clear
joint motion exists in the elbow's half of the torus, to a stated resolution (by default cells whose
every body point stays within 1 mm of where it is at the cell's centre). The certified cells are
shared by the segments of one elbow; nothing is kept between plans.

From a joint path to a plan:

1. the cell path is shortened (greedy shortcuts, each straight joint segment proven clear by
   :func:`.cspace_search.segment_clear` with a slack above the margin, the larger of
   :data:`SHORTCUT_SLACK` resolutions and a quarter of the grid's comfort clearance, so the
   tip-space curve has room to deviate from it);
2. joint points along it, at most :data:`VIA_STEPS` ``[level]`` radians apart (no points but the
   shortcut corners at level 0), become tip via points (forward kinematics) of their scenario
   segment; the segment keeps its duration, split in proportion to the straight lengths of its
   pieces, as for every via point (:func:`~arm_plan.planner.timing.build_candidate`), so the tip
   still passes every waypoint at its time;
3. the trajectory is judged by the planner's check (certified by default). When it is blocked, the
   scenario segment where it was blocked gets denser via points (the next level) and the trajectory
   is judged again, at most :data:`MAX_ATTEMPTS` times.

The first elbow (in the planner's order) that gives a clear trajectory wins. When none does, the
answer says, per elbow, whether it is proven impossible (a waypoint's configuration is blocked, or
the search proved that no clear motion joins two consecutive waypoints) or only not found (cells
undecided at the resolution, the budget, or no certified trajectory after the attempts).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.errors import UnreachableError
from arm_plan.planner.checks import NO_PLAN, clear_elbows
from arm_plan.planner.context import Counter
from arm_plan.planner.cspace_grid import Connection, ElbowGrid, GridUnsupported
from arm_plan.planner.cspace_search import connect, segment_clear
from arm_plan.planner.judges import JudgeFn
from arm_plan.planner.messages import waypoint_names
from arm_plan.planner.outcome import Placement
from arm_plan.planner.result import ViaPoint
from arm_plan.planner.timing import build_candidate
from arm_plan.planner.verdict import Verdict
from arm_plan.scenario import Mode, Scenario
from arm_plan.types import ElbowSign, FloatArray

__all__ = ["MAX_ATTEMPTS", "RESOLUTION", "SHORTCUT_SLACK", "VIA_STEPS", "JointSpaceOutcome", "search_joint_space"]

#: Default resolution, metres: finest cells keep every body point within this of its place at the
#: cell's centre.
RESOLUTION = 1e-3
#: Shortcuts must stay this many resolutions above the margin.
SHORTCUT_SLACK = 10.0
#: Largest joint step (radians, the larger of the two joints) between consecutive via points, per
#: densification level; level 0 keeps only the shortcut corners.
VIA_STEPS = (math.inf, 0.3, 0.1, 0.03, 0.01)
#: Most trajectories judged per elbow.
MAX_ATTEMPTS = 10


@dataclass(frozen=True)
class JointSpaceOutcome:
    """The search's answer.

    Attributes:
        placement: the clear trajectory found (its candidate and verdict), or None.
        elbow: its elbow sign, or None.
        label: ``[joint-space search; elbow +1; n via points]`` for the plan's record.
        message: when nothing was found, the one-line reason: a proof (starting "no plan can
            exist: no clear motion exists ..."), or what the search did not find.
        proof: True when the message proves that no clear motion exists.
        resolution: ``(cell size in radians, body displacement in metres)`` of the finest cells.
    """

    placement: Placement | None
    elbow: ElbowSign | None
    label: str
    message: str
    proof: bool
    resolution: tuple[float, float]


@dataclass(frozen=True)
class _Failure:
    elbow: ElbowSign
    proof: bool
    text: str
    segment: int | None = None
    detail: str = ""


def search_joint_space(
    scenario: Scenario,
    engine: ClearanceEngine,
    elbows: Sequence[ElbowSign],
    judge_for: Callable[[ElbowSign], JudgeFn],
    mode: Mode,
    margin: float,
    counter: Counter | None = None,
    resolution: float = RESOLUTION,
) -> JointSpaceOutcome:
    """Search each elbow's half of joint space for a clear motion through the waypoints.

    Args:
        scenario: waypoints, durations, obstacles (positions metres, durations seconds).
        engine: the clearance engine of the scenario's obstacles and the arm.
        elbows: the elbow signs clear at every waypoint (the others are reported as blocked there).
        judge_for: the planner's check of a trajectory, per elbow.
        mode: velocity mode of the via points.
        margin: clearance to exceed, metres.
        counter: counts the trajectories judged.
        resolution: finest cells' largest body displacement from the cell's centre, metres.
    """
    assert engine.arm is not None, "the joint-space search needs an arm"
    counter = counter or Counter()
    failures: list[_Failure] = []
    cell = (math.nan, math.nan)
    signs: tuple[ElbowSign, ...] = (1, -1)
    for elbow in signs:
        if elbow not in elbows:
            failures.append(_blocked_waypoint(scenario, engine, elbow, margin))
            continue
        try:
            grid = ElbowGrid(engine, elbow, margin, resolution)
        except GridUnsupported as exc:
            failures.append(_Failure(elbow, False, str(exc)))
            continue
        cell = (grid.cell_size, grid.body_resolution)
        paths = _joint_paths(scenario, engine, grid, failures)
        if paths is None:
            continue
        threshold = margin + max(SHORTCUT_SLACK * grid.body_resolution, grid.comfort / 4)
        short = [None if p is None else _shortcut(grid, p, threshold) for p in paths]
        outcome = _trajectory(scenario, engine, short, judge_for(elbow), mode, counter)
        if isinstance(outcome, Placement):
            vias = len(outcome.candidate.vias)
            return JointSpaceOutcome(outcome, elbow, f"[joint-space search; elbow {elbow:+d}; {vias} via points]", "", False, cell)
        failures.append(_Failure(elbow, False, outcome))
    proof = all(f.proof for f in failures)
    return JointSpaceOutcome(None, None, "", _message(scenario, failures, cell, proof), proof, cell)


def _blocked_waypoint(scenario: Scenario, engine: ClearanceEngine, elbow: ElbowSign, margin: float) -> _Failure:
    """The first waypoint where ``elbow`` is not clear (a proof); not a proof if none is."""
    names = waypoint_names(len(scenario.waypoints))
    for i, w in enumerate(scenario.waypoints):
        why = clear_elbows(engine, w.position, margin)[elbow]
        if why is not None:
            return _Failure(elbow, True, f"with elbow {elbow:+d}: not clear at waypoint {names[i]} ({why.reason})")
    return _Failure(elbow, False, f"with elbow {elbow:+d}: not searched")


def _joint_paths(scenario: Scenario, engine: ClearanceEngine, grid: ElbowGrid, failures: list[_Failure]) -> list[FloatArray | None] | None:
    """Per scenario segment, a certified joint path (None for a hold), or None after recording why not."""
    names = waypoint_names(len(scenario.waypoints))
    elbow: ElbowSign = 1 if grid.elbow > 0 else -1
    q = engine.configurations(np.asarray(scenario.positions, dtype=float), elbow)
    assert q is not None
    paths: list[FloatArray | None] = []
    for k in range(len(scenario.waypoints) - 1):
        a, b = scenario.positions[k], scenario.positions[k + 1]
        if math.hypot(b[0] - a[0], b[1] - a[1]) <= 1e-12:
            paths.append(None)
            continue
        found: Connection = connect(grid, q[k], q[k + 1])
        if found.path is None:
            where = f"from waypoint {names[k]} to {names[k + 1]} with elbow {elbow:+d}"
            if found.proof:
                failures.append(_Failure(elbow, True, where, k, _blocked_by(found)))
            else:
                failures.append(_Failure(elbow, False, f"{where}: {found.reason}", k))
            return None
        paths.append(found.path)
    return paths


def _blocked_by(found: Connection) -> str:
    if not found.blockers:
        return ""
    names = ", ".join(f"{body} against obstacle {k}" for body, k in found.blockers[:3])
    return f"blocked by {names}"


def _shortcut(grid: ElbowGrid, path: FloatArray, threshold: float) -> FloatArray:
    """Greedy shortcuts: from each kept point, the farthest later point of the path joined by a
    straight joint segment proven clear above ``threshold`` (binary search), else the next point."""
    kept = [0]
    i, last = 0, path.shape[0] - 1
    while i < last:
        lo, hi = i + 1, last  # lo: reachable (a piece of the certified cell path)
        if segment_clear(grid, path[i], path[hi], threshold):
            lo = hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if segment_clear(grid, path[i], path[mid], threshold):
                lo = mid
            else:
                hi = mid
        kept.append(lo)
        i = lo
    return path[kept]


def _densify(path: FloatArray, step: float) -> FloatArray:
    """The inner points of ``path`` (n, 2) with each piece split into equal parts at most ``step``
    radians long (in the larger joint step)."""
    points: list[FloatArray] = []
    for a, b in itertools.pairwise(path):
        parts = 1 if not math.isfinite(step) else max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
        points.extend(a + (b - a) * (n / parts) for n in range(parts))
    return np.asarray(np.array(points[1:], dtype=np.float64).reshape(-1, 2), dtype=np.float64)


def _via(tip: FloatArray, segment: int, scenario: Scenario) -> ViaPoint:
    """A via point of the joint-space search: labelled with the nearest obstacle and the side of the
    segment's straight line the obstacle's centre is on."""
    p = (float(tip[0]), float(tip[1]))
    centres = np.array([o.center for o in scenario.obstacles], dtype=float).reshape(-1, 2)
    clearances = [float(o.signed_distance(tip[np.newaxis])[0]) for o in scenario.obstacles]
    nearest = int(np.argmin(clearances)) if clearances else 0
    a, b = scenario.positions[segment], scenario.positions[segment + 1]
    side = 1
    if clearances:
        c = centres[nearest]
        side = -1 if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0 else 1
    return ViaPoint(p, p, nearest, segment, side)


def _trajectory(
    scenario: Scenario, engine: ClearanceEngine, paths: list[FloatArray | None], judge: JudgeFn, mode: Mode, counter: Counter
) -> Placement | str:
    """The trajectory through the joint paths' via points, densified where it is blocked."""
    arm = engine.arm
    assert arm is not None
    levels = [0] * len(paths)
    ends = np.cumsum(scenario.durations)
    reason = "no attempt"
    for attempt in range(MAX_ATTEMPTS):
        vias: list[ViaPoint] = []
        for k, path in enumerate(paths):
            if path is not None:
                inner = _densify(path, VIA_STEPS[levels[k]])
                vias.extend(_via(tip, k, scenario) for tip in arm.positions(inner)[1])
        candidate = build_candidate(scenario, vias, mode)
        counter.evaluations += 1
        time: float | None
        try:
            verdict: Verdict = judge(candidate.trajectory)
            if verdict.clear:
                return Placement(candidate, verdict, 0.0, attempt + 1)
            reason = verdict.reason()
            time = None if verdict.worst is None else verdict.worst.time
        except UnreachableError as exc:
            reason, time = str(exc), exc.time
        grow = [k for k in range(len(paths)) if paths[k] is not None and levels[k] + 1 < len(VIA_STEPS)]
        if time is not None:
            at = min(int(np.searchsorted(ends, time)), len(paths) - 1)
            grow = [at] if at in grow else []
        if not grow:
            break
        for k in grow:
            levels[k] += 1
    return f"no certified trajectory through its joint path's via points ({reason})"


def _message(scenario: Scenario, failures: list[_Failure], cell: tuple[float, float], proof: bool) -> str:
    names = waypoint_names(len(scenario.waypoints))
    checked = (
        f"checked to {cell[0]:.3g} rad of joint-space resolution, {cell[1] * 1e3:.3g} mm of body motion"
        if math.isfinite(cell[0])
        else "no elbow searched"
    )
    segments = {f.segment for f in failures}
    if proof and len(failures) == 2 and len(segments) == 1 and None not in segments:
        k = failures[0].segment
        assert k is not None
        detail = "; ".join(f"elbow {f.elbow:+d} {f.detail or 'blocked'}" for f in failures)
        return f"{NO_PLAN}: no clear motion exists from waypoint {names[k]} to {names[k + 1]} with elbow +1 or -1 ({checked}): {detail}"
    parts = "; ".join(f.text + (f" {f.detail}" if f.detail else "") for f in failures)
    if proof:
        return f"{NO_PLAN}: no clear motion exists ({checked}): {parts}"
    return f"the joint-space search found no clear motion ({checked}): {parts}"
