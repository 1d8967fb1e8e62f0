"""Polygon benchmark: plan time and path length for point scenes of rectangles, polygons and circles.

Run: ``python benchmarks/polygons.py [--quick]`` (under a minute). Prints Markdown.

A fixed family of seeded scenes: 1 to 10 obstacles (rectangles, random convex polygons and
circles, overlapping at times), a point end-effector, straight mode, margin 0, two waypoints.
For each: the plan's time, and for polygon-only scenes the tip path over the shortest path of an
independent visibility graph (polygon corners, Dijkstra; exact for margin 0). Targets (issue 21):
median plan time under 50 ms, worst under 500 ms; path within 1.02 (median) and 1.10 (worst).
Wall times and the process's CPU times are both printed: on a shared machine the CPU time is the
cost of the plan, the wall time what the load made of it.
"""

from __future__ import annotations

import argparse
import heapq
import math
import statistics
import time

import numpy as np

from arm_plan import Obstacle, PlanningError, Polygon, Rectangle, Scenario, Waypoint, plan


def _blocked(p: np.ndarray, q: np.ndarray, ccw: np.ndarray) -> bool:
    """True when the segment p -> q crosses the polygon's interior (Cyrus-Beck clipping)."""
    lo, hi, d = 0.0, 1.0, q - p
    normals = [(ccw[i], np.array([e[1], -e[0]]) / math.hypot(*e)) for i, e in enumerate(np.roll(ccw, -1, axis=0) - ccw)]
    for corner, n in normals:
        num, den = float(n @ (p - corner)), float(n @ d)
        if abs(den) < 1e-15:
            if num >= -1e-12:
                return False
            continue
        t = -num / den
        lo, hi = (lo, min(hi, t)) if den > 0 else (max(lo, t), hi)
    middle = p + (lo + hi) / 2 * d
    return hi - lo > 1e-9 and max(float(n @ (middle - corner)) for corner, n in normals) < -1e-9


def visibility_length(a: np.ndarray, b: np.ndarray, polygons: list[np.ndarray]) -> float:
    nodes = [a, b] + [c for poly in polygons for c in poly]
    best = {0: 0.0}
    heap = [(0.0, 0)]
    while heap:
        cost, u = heapq.heappop(heap)
        if u == 1:
            return cost
        if cost > best.get(u, math.inf):
            continue
        for w in range(len(nodes)):
            if w != u and not any(_blocked(nodes[u], nodes[w], poly) for poly in polygons):
                c = cost + float(np.hypot(*(nodes[w] - nodes[u])))
                if c < best.get(w, math.inf) - 1e-12:
                    best[w] = c
                    heapq.heappush(heap, (c, w))
    return math.inf


def scene(rng: np.random.Generator, count: int, circles: bool) -> list:
    out: list = []
    for i in range(count):
        c = rng.uniform(-6, 6, 2)
        kind = i % 3 if circles else i % 2
        if kind == 0:
            out.append(
                Rectangle((float(c[0]), float(c[1])), (float(rng.uniform(0.3, 3)), float(rng.uniform(0.3, 2))), float(rng.uniform(-3, 3)))
            )
        elif kind == 1:
            angles = np.sort(rng.uniform(0, 2 * math.pi, int(rng.integers(3, 8))))
            if np.max(np.diff(np.concatenate([angles, angles[:1] + 2 * math.pi]))) >= math.pi:
                angles = np.linspace(0, 2 * math.pi, 5, endpoint=False)
            size = float(rng.uniform(0.5, 1.8))
            out.append(Polygon(tuple((float(c[0] + size * math.cos(t)), float(c[1] + size * math.sin(t))) for t in angles)))
        else:
            out.append(Obstacle((float(c[0]), float(c[1])), float(rng.uniform(0.3, 1.5))))
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(21)
    times: dict[int, list[float]] = {}
    cpu_times: dict[int, list[float]] = {}  # CPU seconds of this process: what a loaded machine does not inflate
    ratios: list[float] = []
    infeasible = 0
    per_count = 3 if args.quick else 8
    for count in range(1, 11):
        for k in range(per_count):
            circles = k % 2 == 1
            obstacles = scene(rng, count, circles)
            while True:
                a, b = rng.uniform(-8, 8, (2, 2))
                if np.hypot(*(a - b)) > 8 and all(float(o.signed_distance(p)) > 0.1 for o in obstacles for p in (a, b)):
                    break
            scenario = Scenario(waypoints=(Waypoint(tuple(a)), Waypoint(tuple(b))), durations=(10.0,), obstacles=tuple(obstacles))
            start, cpu = time.perf_counter(), time.process_time()
            try:
                result = plan(scenario)
            except PlanningError:
                infeasible += 1
                continue
            finally:
                times.setdefault(count, []).append(time.perf_counter() - start)
                cpu_times.setdefault(count, []).append(time.process_time() - cpu)
            if not circles:
                shortest = visibility_length(a, b, [np.asarray(o.ccw) for o in obstacles])
                ratios.append(result.trajectory.arc_length() / shortest)
    every = [t for ts in times.values() for t in ts]
    every_cpu = [t for ts in cpu_times.values() for t in ts]
    print("| obstacles | scenes | median plan ms | worst plan ms | median CPU ms | worst CPU ms |")
    print("|---|---|---|---|---|---|")
    for count, ts in times.items():
        cs = cpu_times[count]
        wall = f"{1e3 * statistics.median(ts):.1f} | {1e3 * max(ts):.1f}"
        print(f"| {count} | {len(ts)} | {wall} | {1e3 * statistics.median(cs):.1f} | {1e3 * max(cs):.1f} |")
    print(
        f"| all | {len(every)} | {1e3 * statistics.median(every):.1f} | {1e3 * max(every):.1f} | "
        f"{1e3 * statistics.median(every_cpu):.1f} | {1e3 * max(every_cpu):.1f} |"
    )
    print()
    print(f"infeasible: {infeasible}; polygon-only scenes compared: {len(ratios)}; path / visibility-graph shortest: "
          f"median {statistics.median(ratios):.6f}, worst {max(ratios):.6f}")  # fmt: skip


if __name__ == "__main__":
    main()
