"""Certified clearance for arms of N joints: time per second of motion against dense sampling.

Run: ``python benchmarks/chain_certify.py``. A three_link-like arm (7, 6, 5 m, capsules of radius
0.05 m, written by tests/chain_family.py), seeded random motions (tip order 5, one free direction
on its own knots) and three discs whose minimum clearance is set to 0.02 to 0.3 m. Prints, per
motion, :func:`arm_plan.clearance.chain_certify.certify_motion` plain and at the planner's
tightness (1e-4 m) against the engine sampled every 1e-4 s (``ClearanceEngine.at_points`` with
the free directions), one warmed engine per motion: median wall time per second of motion and pair queries.
"""

from __future__ import annotations

import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from arm_plan import Arm, ClearanceEngine, Obstacle
from arm_plan.clearance.chain_certify import certify_motion
from arm_plan.errors import UnreachableError
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from chain_family import Chain


def motion_and_discs(rng: np.random.Generator, arm: Arm, chain: Chain) -> tuple[ArmMotion, list[Obstacle]] | None:
    """A random reachable motion and three discs near it (None if the motion leaves the reach)."""
    base = np.array(chain.base[:2])
    free = FreeDirections.through([0.0, 0.75, 1.5], rng.uniform(-3, 3, (3, 1)), rng.normal(0, 1, (1, 3, 1)))
    f = free.at(np.array([0.0, 0.5, 1.5]))[:, 0]
    r, turn = rng.uniform(4, 10, 3), rng.uniform(-math.pi, math.pi, 3)
    tip = base + r[:, None] * np.stack([np.cos(turn), np.sin(turn)], 1) + 5.0 * np.stack([np.cos(f), np.sin(f)], 1)
    motion = ArmMotion(arm, Trajectory.through(tip, [0.5, 1.0], rng.normal(0, 2, (2, 3, 2))), 1, free)
    times = np.linspace(0, motion.duration, 1501)
    try:
        engine = ClearanceEngine([], arm)
        engine.at_points(motion.tip.position(times), 1, times, free=motion.free_at(times))
    except UnreachableError:
        return None
    discs = []
    points = arm.joint_positions(motion.configurations(times))
    for _ in range(3):
        i, k = rng.integers(0, times.size), rng.integers(0, 3)
        centre = (points[i, k] + points[i, k + 1]) / 2 + rng.normal(0, 1.5, 2)
        probe = ClearanceEngine([Obstacle((float(centre[0]), float(centre[1])), 1e-3)], arm)
        lowest = float(probe.at_points(motion.tip.position(times), 1, times, free=motion.free_at(times))[1].min()) + 1e-3
        radius = lowest - rng.uniform(0.02, 0.3)
        if radius > 0.1:
            discs.append(Obstacle((float(centre[0]), float(centre[1])), radius))
    return (motion, discs) if discs else None


def main() -> None:
    chain = Chain((7.0, 6.0, 5.0), 0.05, (1.0, -2.0, 0.3), 0.4, (1, -1, 1), name="three")
    with tempfile.TemporaryDirectory() as folder:
        arm = Arm(chain.write(folder))
    rng = np.random.default_rng(2026)
    rows: dict[str, list[float]] = {"plain": [], "tight": [], "sampled": []}
    queries: dict[str, list[int]] = {"plain": [], "tight": [], "sampled": []}
    while len(rows["plain"]) < 12:
        found = motion_and_discs(rng, arm, chain)
        if found is None:
            continue
        motion, discs = found
        engine = ClearanceEngine(discs, arm)
        warm = np.linspace(0, motion.duration, 17)
        engine.at_points(motion.tip.position(warm), 1, warm, free=motion.free_at(warm))  # builds the batched model once
        for name, tightness in (("plain", None), ("tight", 1e-4)):
            before = engine.queries
            start = time.perf_counter()
            result = certify_motion(engine, motion, 0.0, tightness=tightness)
            rows[name].append((time.perf_counter() - start) / motion.duration)
            queries[name].append(result.queries)
            assert result.queries == engine.queries - before
        before = engine.queries
        times = np.linspace(0, motion.duration, math.ceil(motion.duration / 1e-4) + 1)
        start = time.perf_counter()
        engine.at_points(motion.tip.position(times), 1, times, free=motion.free_at(times))
        rows["sampled"].append((time.perf_counter() - start) / motion.duration)
        queries["sampled"].append(engine.queries - before)
    for name in rows:
        median, worst, count = 1e3 * statistics.median(rows[name]), 1e3 * max(rows[name]), statistics.median(queries[name])
        print(f"{name:8s} median {median:8.1f} ms per s of motion, max {worst:8.1f}, median queries {count:9.0f}")


if __name__ == "__main__":
    main()
