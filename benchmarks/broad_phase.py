"""Far obstacles are (almost) free: Task 3 with 64 discs far off the arm's path against Task 3
alone, planned in this process (default options), interleaved, medians of several runs. Prints
both times (wall and CPU), their ratios (target: under 2), the distance queries, and whether the
two plans are the same (every number of ``plan_to_dict`` but the obstacle list and the query count).

Run: ``python benchmarks/broad_phase.py [--repeats 7]``. The 64 discs (radius 0.5 m) lie on an
8 x 8 grid at x = -17 .. -3 m, y = -10.5 .. 10.5 m: inside the arm's reach (18 m) for many, at
least 2.5 m from every body of the arm along the plan, so the broad phase
(``arm_plan.clearance.broad_phase``, ``tip_bounds``' segment boxes) rules them out.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from typing import Any

from arm_plan.geometry.obstacles import Obstacle
from arm_plan.io.plan_outputs import plan_to_dict
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import PlanOptions, plan
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Scenario

FAR = tuple(Obstacle((-17.0 + 2 * i, -10.5 + 3 * j), 0.5) for i in range(8) for j in range(8))


def with_far_discs(scenario: Scenario) -> Scenario:
    """The scenario with the 64 far discs after its own obstacles."""
    return dataclasses.replace(scenario, obstacles=scenario.obstacles + FAR)


def comparable(data: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in data.items() if k not in ("obstacles", "distance_queries")}
    out["scenario"] = {k: v for k, v in data["scenario"].items() if k != "obstacles"}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    one = load_scenario("report-task3")
    many = with_far_discs(one)
    arm = Arm(one.robot or "two_link")
    plan(one, arm, PlanOptions()), plan(many, arm, PlanOptions())  # warm-up: lazy imports, caches
    times: dict[str, list[float]] = {"1": [], "65": []}
    cpu: dict[str, list[float]] = {"1": [], "65": []}
    results = {}
    for _ in range(args.repeats):
        for name, scenario in (("1", one), ("65", many)):
            start, start_cpu = time.perf_counter(), time.process_time()
            results[name] = plan(scenario, arm, PlanOptions())
            times[name].append(time.perf_counter() - start)
            cpu[name].append(time.process_time() - start_cpu)
    a, b = statistics.median(times["1"]), statistics.median(times["65"])
    ca, cb = statistics.median(cpu["1"]), statistics.median(cpu["65"])
    same = comparable(plan_to_dict(results["1"])) == comparable(plan_to_dict(results["65"]))
    print(f"Task 3, 1 disc:               median {a * 1e3:.1f} ms of {args.repeats}, {results['1'].queries} distance queries")
    print(f"Task 3 + 64 far discs (65):   median {b * 1e3:.1f} ms of {args.repeats}, {results['65'].queries} distance queries")
    print(f"ratio: {b / a:.2f}x wall, {cb / ca:.2f}x CPU time (target < 2; on a shared machine the CPU time is the steadier)")
    print(f"same plan (every number but the obstacles and the query count): {same}")


if __name__ == "__main__":
    main()
