"""Joint-space search benchmark (issue 20): plans that need the search beside plans that do not.

Run: ``python benchmarks/joint_space.py`` (about a minute; ``--quick`` for a few cases). Prints
Markdown. Times are wall-clock seconds on this (shared, 2-core) machine.

1. **Plans that need the search**: the hand-made cases (the ``make-urdf --l1 0.9 --l2 0.7 --radius
   0.05`` arm in both modes, the gripper arm of ``tests/urdf_family.py``: link 1 cannot turn past an
   obstacle near the base, the tip must go the long way round) and a seeded family of random
   problems with a clear joint motion by construction whose tip-space attempts all failed. For
   each: the whole ``plan()`` and the search alone (median, worst).
2. **Proofs**: a seeded family walled in by construction (two obstacles link 1 cannot pass): the
   whole ``plan()`` to its exit-3 proof, and the search alone.
3. **Plans that do not need the search**: bundled arm scenarios, ``plan()`` with the search hook
   as it is and with it removed (the search runs only after every route and elbow failed, so the
   ratio should be 1).
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, load_scenario, plan
from arm_plan.planner import search as search_module
from arm_plan.robot.urdf_writer import make_two_link_urdf

ROOT = Path(__file__).resolve().parents[1]
RADIUS = 0.05


def polar(r: float, degrees: float) -> tuple[float, float]:
    return (r * math.cos(math.radians(degrees)), r * math.sin(math.radians(degrees)))


def link_wall(mode: str, scale: float = 1.0) -> Scenario:
    return Scenario(
        waypoints=(Waypoint(polar(1.2 * scale, -30)), Waypoint(polar(1.2 * scale, 120))),
        durations=(4.0,),
        obstacles=(Obstacle(polar(0.3 * scale, 45), 0.1 * scale),),
        mode=mode,  # type: ignore[arg-type]
    )


def arm_clearance(q: np.ndarray, obstacles: list[Obstacle], l1: float, l2: float) -> np.ndarray:
    """Smallest clearance of two capsules of RADIUS and the tip, per configuration (numpy only)."""
    e = l1 * np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], axis=1)
    t = e + l2 * np.stack([np.cos(q[:, 0] + q[:, 1]), np.sin(q[:, 0] + q[:, 1])], axis=1)
    out = np.full(q.shape[0], np.inf)
    for o in obstacles:
        c = np.asarray(o.center)
        for a, b, r in ((np.zeros_like(e), e, RADIUS), (e, t, RADIUS), (t, t, 0.0)):
            ab = b - a
            s = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
            out = np.minimum(out, np.hypot(*(a + s[:, None] * ab - c).T) - r - o.radius)
    return out


def clear_family(rng: np.random.Generator, count: int, lengths: tuple[float, float]) -> list[Scenario]:
    """Random joint paths, obstacles at least 4 cm from the arm along them, waypoints on them."""
    l1, l2 = lengths
    out = []
    while len(out) < count:
        elbow = int(rng.choice([1, -1]))
        pieces = int(rng.integers(1, 3))
        q1 = rng.uniform(-math.pi, math.pi) + np.concatenate([[0.0], np.cumsum(rng.uniform(-2.5, 2.5, pieces))])
        knots = np.stack([q1, elbow * rng.uniform(0.35, 2.8, pieces + 1)], axis=1)
        s = np.linspace(0, 1, 1500)[:, None]
        dense = np.vstack([a + s * (b - a) for a, b in itertools.pairwise(knots)])
        e = l1 * np.stack([np.cos(dense[:, 0]), np.sin(dense[:, 0])], axis=1)
        obstacles: list[Obstacle] = []
        for n in range(80):
            centre = e[rng.integers(len(e))] * rng.uniform(0.3, 1.6) if n % 2 else rng.uniform(-1.1, 1.1, 2) * (l1 + l2)
            o = Obstacle((float(centre[0]), float(centre[1])), float(rng.uniform(0.05, 0.3)))
            if arm_clearance(dense, [o], l1, l2).min() >= 0.04:
                obstacles.append(o)
            if len(obstacles) == 4:
                break
        if obstacles:
            tips = l1 * np.stack([np.cos(knots[:, 0]), np.sin(knots[:, 0])], axis=1)
            tips += l2 * np.stack([np.cos(knots[:, 0] + knots[:, 1]), np.sin(knots[:, 0] + knots[:, 1])], axis=1)
            waypoints = tuple(Waypoint((float(p[0]), float(p[1]))) for p in tips)
            durations = tuple(float(d) for d in rng.uniform(2.0, 5.0, pieces))
            out.append(Scenario(waypoints=waypoints, durations=durations, obstacles=tuple(obstacles)))
    return out


def long_way_family(rng: np.random.Generator, count: int, l1: float, l2: float) -> list[Scenario]:
    """One obstacle nearer the base than link 1's length between the waypoints' link-1 directions
    (the short way): the joint path the long way round, linear in both joints, is at least 4 cm
    clear (sampled), so a clear motion exists; the tip-space routes all go the short way."""
    out = []
    while len(out) < count:
        elbow = int(rng.choice([1, -1]))
        alpha = rng.uniform(-math.pi, math.pi)
        q1a = alpha - rng.uniform(0.6, 1.4)
        q1b = alpha + rng.uniform(0.6, 1.4)
        q2 = elbow * rng.uniform(0.5, 2.6, 2)
        path = np.stack([np.linspace(q1a, q1b - 2 * math.pi, 3000), np.linspace(q2[0], q2[1], 3000)], axis=1)
        rho = rng.uniform(0.25, l1 - 0.1)
        o = Obstacle(polar(float(rho), math.degrees(alpha)), float(rng.uniform(0.05, 0.15)))
        if arm_clearance(path, [o], l1, l2).min() < 0.04:
            continue
        ends = path[[0, -1]]
        tips = l1 * np.stack([np.cos(ends[:, 0]), np.sin(ends[:, 0])], axis=1)
        tips += l2 * np.stack([np.cos(ends[:, 0] + ends[:, 1]), np.sin(ends[:, 0] + ends[:, 1])], axis=1)
        waypoints = tuple(Waypoint((float(p[0]), float(p[1]))) for p in tips)
        out.append(Scenario(waypoints=waypoints, durations=(float(rng.uniform(2.0, 5.0)),), obstacles=(o,)))
    return out


def wall_family(rng: np.random.Generator, count: int, l1: float, l2: float) -> list[Scenario]:
    """Two obstacles nearer the base than link 1's length, waypoints with link 1 on opposite sides
    of them for both elbows (each configuration clear)."""
    out = []
    while len(out) < count:
        angles = rng.uniform(-math.pi, math.pi) + np.array([0.0, rng.uniform(1.5, 2 * math.pi - 1.5)])
        rho, radii = rng.uniform(0.3, min(0.7, l1 - 0.05), 2), rng.uniform(0.06, 0.15, 2)
        obstacles = [Obstacle(polar(float(r), math.degrees(a)), float(w)) for r, a, w in zip(rho, angles, radii, strict=True)]
        r = rng.uniform(abs(l1 - l2) + 0.05, l1 + l2 - 0.05, 2)
        points = np.stack([polar(float(x), float(a)) for x, a in zip(r, rng.uniform(-180, 180, 2), strict=True)])
        ok = True
        for elbow in (1, -1):
            c2 = (np.sum(points**2, axis=1) - l1**2 - l2**2) / (2 * l1 * l2)
            q2 = elbow * np.arccos(np.clip(c2, -1, 1))
            q1 = np.arctan2(points[:, 1], points[:, 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
            side = (q1 - angles[0]) % (2 * math.pi) > (angles[1] - angles[0]) % (2 * math.pi)
            ok &= bool(side[0] != side[1]) and arm_clearance(np.stack([q1, q2], axis=1), obstacles, l1, l2).min() > 0.01
        if ok:
            out.append(
                Scenario(
                    waypoints=tuple(Waypoint((float(p[0]), float(p[1]))) for p in points), durations=(3.0,), obstacles=tuple(obstacles)
                )
            )
    return out


class SearchTimer:
    """Times ``_Search.joint_space`` (the search alone) while installed."""

    def __init__(self) -> None:
        self.seconds: list[float] = []
        self.original = search_module._Search.joint_space
        timer = self

        def timed(search: object, elbows: list[int]) -> None:
            start = time.perf_counter()
            try:
                timer.original(search, elbows)  # type: ignore[arg-type]
            finally:
                timer.seconds.append(time.perf_counter() - start)

        search_module._Search.joint_space = timed  # type: ignore[assignment,method-assign]

    def close(self) -> None:
        search_module._Search.joint_space = self.original  # type: ignore[method-assign]


def timed_plans(cases: list[tuple[Scenario, Arm]]) -> tuple[list[float], list[float], list[str]]:
    """Per case: the whole plan's seconds, the search's seconds (nan when it did not run), outcome."""
    timer = SearchTimer()
    total, alone, outcomes = [], [], []
    try:
        for scenario, arm in cases:
            before = len(timer.seconds)
            start = time.perf_counter()
            try:
                result = plan(scenario, arm)
                outcomes.append("search" if result.rejected and len(timer.seconds) > before else "tip-space")
            except PlanningError as exc:
                outcomes.append("proof" if str(exc).startswith("no plan can exist: no clear motion") else "exit 3")
            total.append(time.perf_counter() - start)
            alone.append(timer.seconds[-1] if len(timer.seconds) > before else math.nan)
    finally:
        timer.close()
    return total, alone, outcomes


def row(label: str, values: list[float]) -> str:
    v = [x for x in values if not math.isnan(x)]
    if not v:
        return f"| {label} | 0 | | |"
    return f"| {label} | {len(v)} | {1e3 * statistics.median(v):.0f} | {1e3 * max(v):.0f} |"


def with_and_without_hook(function: Callable[[], object], repeats: int = 7) -> tuple[float, float]:
    """Median seconds of ``function`` with the search hook and with it removed, runs interleaved."""
    original = search_module._Search.joint_space
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(repeats):
        for k in (0, 1):
            if k:
                search_module._Search.joint_space = lambda self, elbows: None  # type: ignore[assignment,method-assign]
            start = time.perf_counter()
            try:
                function()
            finally:
                search_module._Search.joint_space = original  # type: ignore[method-assign]
            times[k].append(time.perf_counter() - start)
    return statistics.median(times[0]), statistics.median(times[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few cases per family")
    count = 4 if parser.parse_args().quick else 12
    folder = Path(tempfile.mkdtemp())
    made = Arm(make_two_link_urdf(folder / "arm_09_07.urdf", 0.9, 0.7, RADIUS))
    sys.path.insert(0, str(ROOT / "tests"))
    from urdf_family import write_family

    gripper = Arm(write_family(folder)["gripper"])
    rng = np.random.default_rng(2026)
    hand = [(link_wall("straight"), made), (link_wall("smooth"), made), (link_wall("straight", 10.0), gripper)]
    family = [(s, made) for s in clear_family(rng, count, (0.9, 0.7)) + long_way_family(rng, 3 * count, 0.9, 0.7)]
    walls = [(s, made) for s in wall_family(rng, count, 0.9, 0.7)]
    print("## Joint-space search (issue 20)\n")
    print("| plans | count | median ms | worst ms |\n|---|---|---|---|")
    total, alone, outcomes = timed_plans(hand)
    assert outcomes == ["search"] * 3, outcomes
    print(row("hand-made, whole plan()", total))
    print(row("hand-made, the search alone", alone))
    total, alone, outcomes = timed_plans(family)
    needed = [k for k, o in enumerate(outcomes) if o == "search"]
    print(row("random, a clear motion by construction, tip-space failed: whole plan()", [total[k] for k in needed]))
    print(row("random, a clear motion by construction, tip-space failed: the search alone", [alone[k] for k in needed]))
    print(
        row(
            "random, a clear motion by construction, planned in tip space (no search)",
            [t for t, o in zip(total, outcomes, strict=True) if o == "tip-space"],
        )
    )
    if any(o not in ("search", "tip-space") for o in outcomes):
        print(f"| NOT PLANNED | {sum(o not in ('search', 'tip-space') for o in outcomes)} | | |")
    total, alone, outcomes = timed_plans(walls)
    assert outcomes == ["proof"] * len(walls), outcomes
    print(row("walled in by construction: whole plan() to the proof", total))
    print(row("walled in by construction: the search alone", alone))
    print("\n| no search needed (median of 7, interleaved) | with the hook ms | hook removed ms | ratio |\n|---|---|---|---|")
    for name in ("report-task3", "three-obstacles-arm", "quintic-task3"):
        scenario = load_scenario(name)
        arm = Arm(scenario.robot or "two_link")
        plan(scenario, arm)  # warm-up
        with_hook, bare = with_and_without_hook(lambda s=scenario, a=arm: plan(s, a))
        print(f"| {name} | {1e3 * with_hook:.0f} | {1e3 * bare:.0f} | {with_hook / bare:.2f} |")


if __name__ == "__main__":
    main()
