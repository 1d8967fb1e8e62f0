"""Planner benchmark: clusters of discs, Task 3, and the growth of routing with segments.

Run: ``python benchmarks/planner.py`` (about a minute; ``--quick`` for 20 scenarios). Prints
Markdown. The baseline is the planner before the graph router: the whole package at commit
BASELINE (``git archive`` into a temporary directory), run in a child process right after the new
planner on the same inputs (the two packages share the name ``arm_plan``, so they cannot share a
process); ratios compare the two on the same machine load. Without git the baseline columns are
left out.

1. A fixed family of 50 cluster scenarios (seeded): 2 to 6 discs that often touch or overlap, a
   point end-effector, both velocity modes, margins 0 and 0.05. Success rate among those an
   independent visibility graph routes (circumscribed polygons, Dijkstra), tip path over that
   geodesic, and planning time per plan.
2. Report Task 3 with the arm, straight mode, ``--shift bisect`` and ``optimal``.
3. Routing time for 1 to 8 segments with 5 discs blocking each, and its growth exponent.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, load_scenario
from arm_plan.planner import PlanOptions, plan
from arm_plan.planner.routing import routes

BASELINE = "20369dd"
ROOT = Path(__file__).resolve().parents[1]


class Baseline:
    """The planner at commit BASELINE, run in child processes (``python -c`` with the old tree first
    on ``sys.path``): each call sends plain numbers on stdin and reads JSON back."""

    def __init__(self, root: Path):
        self.root = root

    def run(self, section: str, payload: Any) -> Any:
        env = dict(os.environ, PYTHONPATH=str(self.root / "src"))
        done = subprocess.run(
            [sys.executable, "-c", _DRIVER, section],
            input=json.dumps(payload),
            capture_output=True,
            text=True,
            check=True,
            env=env,
            cwd=self.root,
        )
        return json.loads(done.stdout)


def baseline_planner(workdir: Path) -> Baseline | None:
    """The old package extracted under ``workdir``; None without git (or without that commit)."""
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", BASELINE, "src/arm_plan"], capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(workdir, filter="data")
    return Baseline(workdir)


#: The child's side: the old ``arm_plan`` builds the same scenarios from plain numbers and times them.
_DRIVER = r"""
import json, statistics, sys, time
from arm_plan import Arm, Obstacle, PlanningError, Scenario, Waypoint, load_scenario
from arm_plan.planner import PlanOptions, _routes, plan

def scenario(spec):
    return Scenario(waypoints=tuple(Waypoint(tuple(p)) for p in spec["waypoints"]), durations=tuple(spec["durations"]),
                    obstacles=tuple(Obstacle(tuple(c), r) for c, r in spec["obstacles"]), mode=spec["mode"], margin=spec["margin"])

def timed(function, *args):
    start = time.perf_counter()
    try:
        value = function(*args)
    except PlanningError as exc:
        value = exc
    return time.perf_counter() - start, value

section, payload = sys.argv[1], json.load(sys.stdin)
if section == "clusters":
    out = []
    for spec in payload:
        seconds, result = timed(plan, scenario(spec), None, PlanOptions())
        out.append([seconds, None if isinstance(result, Exception) else result.trajectory.arc_length()])
elif section == "task3":
    s, arm = load_scenario("report-task3"), Arm("two_link")
    plan(s, arm, PlanOptions(mode="straight", shift="bisect"))
    runs = [timed(plan, s, arm, PlanOptions(mode="straight", shift="bisect")) for _ in range(7)]
    last = runs[-1][1]
    out = [statistics.median(r[0] for r in runs), last.queries, last.path_length, last.certified_min_clearance]
else:
    out = [min(timed(_routes, scenario(spec), 0.0, PlanOptions())[0] for _ in range(2)) for spec in payload]
print(json.dumps(out))
"""


def _spec(scenario: Scenario) -> dict[str, Any]:
    """A point-and-disc scenario as plain numbers for the baseline's child process."""
    return {
        "waypoints": [list(w.position) for w in scenario.waypoints],
        "durations": list(scenario.durations),
        "obstacles": [[list(o.center), o.radius] for o in scenario.obstacles if isinstance(o, Obstacle)],
        "mode": scenario.mode,
        "margin": scenario.margin,
    }


def cluster_family(count: int, seed: int = 2026) -> list[Scenario]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        n = int(rng.integers(2, 7))
        obstacles = tuple(
            Obstacle((float(rng.uniform(3, 9)), float(rng.uniform(-2.5, 2.5))), float(rng.uniform(0.5, 2.0))) for _ in range(n)
        )
        a, b = (0.0, float(rng.uniform(-1.5, 1.5))), (12.0, float(rng.uniform(-1.5, 1.5)))
        out.append(
            Scenario(
                waypoints=(Waypoint(a), Waypoint(b)),
                durations=(float(rng.uniform(4, 12)),),
                obstacles=obstacles,
                mode="straight" if k % 2 == 0 else "smooth",
                margin=0.0 if (k // 2) % 2 == 0 else 0.05,
            )
        )
    return out


def geodesic(scenario: Scenario, m: int = 96) -> float:
    """Shortest clear path (circumscribed polygons of m vertices, visibility graph, Dijkstra), metres."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    total = 0.0
    centres = np.array([o.center for o in scenario.obstacles])
    radii = np.array([o.radius for o in scenario.obstacles]) + scenario.margin
    ring = np.stack([np.cos(2 * np.pi * np.arange(m) / m), np.sin(2 * np.pi * np.arange(m) / m)], axis=1)
    for a, b in zip(scenario.positions[:-1], scenario.positions[1:], strict=True):
        v = np.vstack([np.array([a, b])] + [c + r / math.cos(math.pi / m) * (1 + 1e-9) * ring for c, r in zip(centres, radii, strict=True)])
        inside = np.any(np.hypot(*(v[:, None] - centres[None]).transpose(2, 0, 1)) <= radii, axis=1)
        inside[:2] = False
        v = v[~inside]
        p, d = v[:, None], v[None] - v[:, None]
        length2 = np.einsum("ijk,ijk->ij", d, d)
        ok = np.ones(length2.shape, bool)
        for c, r in zip(centres, radii, strict=True):
            t = np.clip(np.einsum("ijk,ijk->ij", c - p, d) / np.where(length2 > 0, length2, 1), 0, 1)
            q = p + t[..., None] * d
            ok &= np.hypot(q[..., 0] - c[0], q[..., 1] - c[1]) >= r * (1 - 1e-12)
        w = np.where(ok, np.sqrt(length2), 0.0)
        np.fill_diagonal(w, 0.0)
        total += float(dijkstra(csr_matrix(w), indices=0)[1])
    return total


def timed(function: Any, *args: Any) -> tuple[float, Any]:
    start = time.perf_counter()
    try:
        value = function(*args)
    except PlanningError as exc:
        value = exc
    return time.perf_counter() - start, value


def clusters(count: int, old: Baseline | None) -> None:
    family = cluster_family(count)
    rows: dict[str, dict[str, list[float]]] = {"new": {"t": [], "ratio": []}, "old": {"t": [], "ratio": []}}
    success = {"new": 0, "old": 0}
    routable = []
    for scenario in family:
        g = geodesic(scenario)
        if not math.isfinite(g):
            continue
        routable.append((scenario, g))
        seconds, result = timed(plan, scenario, None, PlanOptions())
        rows["new"]["t"].append(seconds)
        if not isinstance(result, Exception):
            success["new"] += 1
            rows["new"]["ratio"].append(result.trajectory.arc_length() / g)
    if old:
        for (_, g), (seconds, length) in zip(routable, old.run("clusters", [_spec(s) for s, _ in routable]), strict=True):
            rows["old"]["t"].append(seconds)
            if length is not None:
                success["old"] += 1
                rows["old"]["ratio"].append(length / g)
    print(f"## 1. {count} cluster scenarios (point, both modes, margins 0 and 0.05): {len(routable)} routable\n")
    print("| planner | planned | median ms | worst ms | median path / geodesic | worst path / geodesic |")
    print("|---|---|---|---|---|---|")
    for name in ("new", "old") if old else ("new",):
        t, r = rows[name]["t"], rows[name]["ratio"]
        print(
            f"| {name} | {success[name]}/{len(routable)} | {1e3 * statistics.median(t):.1f} | {1e3 * max(t):.1f} | "
            f"{statistics.median(r):.4f} | {max(r):.4f} |"
        )
    if old:
        print(
            f"\nnew / old: median time {statistics.median(rows['new']['t']) / statistics.median(rows['old']['t']):.2f}x, "
            f"worst time {max(rows['new']['t']) / max(rows['old']['t']):.2f}x"
        )
    print("\nTargets: median <= 50 ms, worst <= 500 ms per plan; median path <= 1.02x, worst <= 1.10x the geodesic.\n")


def task3(old: Baseline | None) -> None:
    print("## 2. Report Task 3 with the arm, straight mode\n")
    print("| planner | shift | median ms (7 runs) | distance queries | path m | certified >= m |\n|---|---|---|---|---|---|")
    scenario, arm = load_scenario("report-task3"), Arm("two_link")
    medians = {}
    for shift in ("bisect", "optimal"):
        plan(scenario, arm, PlanOptions(mode="straight", shift=shift))  # warm up
        runs = [timed(plan, scenario, arm, PlanOptions(mode="straight", shift=shift)) for _ in range(7)]
        seconds, result = statistics.median(r[0] for r in runs), runs[-1][1]
        medians[shift] = seconds
        print(
            f"| new | {shift} | {seconds * 1e3:.1f} | {result.queries} | {result.path_length:.6f} | {result.certified_min_clearance:.3e} |"
        )
    if old:
        seconds, queries, path, certified = old.run("task3", None)
        print(f"| old | bisect | {seconds * 1e3:.1f} | {queries} | {path:.6f} | {certified:.3e} |")
        print(f"\nnew / old (bisect): {medians['bisect'] / seconds:.3f}x")
    print("\nTarget: straight + bisect <= 50 ms (screened steps, one certificate: the answer's).\n")


def segments_scenario(count: int, seed: int = 7) -> Scenario:
    rng = np.random.default_rng(seed)
    waypoints = [Waypoint((12.0 * k, 0.0 if k % 2 == 0 else 3.0)) for k in range(count + 1)]
    obstacles = []
    for k in range(count):
        (ax, ay), (bx, by) = waypoints[k].position, waypoints[k + 1].position
        for _ in range(5):
            s = rng.uniform(0.3, 0.7)
            obstacles.append(
                Obstacle(
                    (ax + s * (bx - ax) + rng.uniform(-1, 1), ay + s * (by - ay) + rng.uniform(-1.5, 1.5)), float(rng.uniform(0.5, 1.2))
                )
            )
    return Scenario(waypoints=tuple(waypoints), durations=(5.0,) * count, obstacles=tuple(obstacles))


def routing(old: Baseline | None) -> None:
    print("## 3. Routing time, 5 discs per segment\n")
    counts = list(range(1, 9))
    new_ms = []
    for count in counts:
        scenario = segments_scenario(count)
        inflation = [1e-7] * len(scenario.obstacles)
        seconds = min(timed(routes, scenario, inflation, 8, math.radians(30))[0] for _ in range(3))
        new_ms.append(seconds * 1e3)
    old_ms = [v * 1e3 for v in old.run("routing", [_spec(segments_scenario(count)) for count in counts[:3]])] if old else []
    print("| segments | " + " | ".join(map(str, counts)) + " | growth exponent |")
    print("|---|" + "---|" * len(counts) + "---|")
    exponent = np.polyfit(np.log(counts), np.log(new_ms), 1)[0]
    print("| new ms | " + " | ".join(f"{v:.1f}" for v in new_ms) + f" | {exponent:.2f} |")
    if old_ms:
        cells = [f"{v:.1f}" for v in old_ms] + ["-"] * (len(counts) - len(old_ms))
        print("| old ms | " + " | ".join(cells) + " | (product over segments) |")
        print(f"\nnew / old at {len(old_ms)} segments: {new_ms[len(old_ms) - 1] / old_ms[-1]:.3f}x")
    print(
        f"\nRouting time grows like segments^{exponent:.2f} (linear: each segment is routed alone, combinations are "
        "enumerated lazily by total length).\n"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20 cluster scenarios instead of 50")
    parser.add_argument("--no-baseline", action="store_true", help="skip the old planner")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="arm_plan_baseline_") as workdir:
        old = None if args.no_baseline else baseline_planner(Path(workdir))
        print(f"# Planner benchmark\n\nbaseline: {'the package at ' + BASELINE + ' (child processes)' if old else 'none'}\n")
        clusters(20 if args.quick else 50, old)
        task3(old)
        routing(old)


if __name__ == "__main__":
    main()
