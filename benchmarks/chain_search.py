"""Joint-space search benchmark for arms of 3 or more joints (issue 20 item 1, issue 19 item 7).

Run: ``python benchmarks/chain_search.py`` (under a minute; ``--quick`` for one repeat). Prints
Markdown. Wall-clock seconds on this (shared, 2-core) machine.

The case is the one of ``tests/planner/test_chain_search.py``: a 3 m + 2.5 m + 2 m arm (capsules of
0.05 m), a wall of discs along y = 5 m beyond the reach on both sides with a 0.24 m gap at x = 0,
narrower than the tip's padded route, so every tip route of ``plan_chain`` fails and the search
threads link 3 through the gap. Reported: the whole ``plan()`` and the search alone (median and
worst over repeats; the search is seeded, so every repeat does the same work), then the search alone
under other seeds (its spread: how much the fixed seed matters).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from arm_plan import Arm, Obstacle, Scenario, Waypoint, plan
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.planner.chain_search import Budget, sampled_judge, search_chain

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from chain_family import Chain


def gap_case(folder: Path) -> tuple[Arm, Scenario]:
    chain = Chain(lengths=(3.0, 2.5, 2.0), radius=0.05, name="gap")
    discs = []
    for s in (1, -1):
        discs += [((s * (0.12 + 0.3 + 0.5 * k), 5.0), 0.3) for k in range(3)]
        discs += [((s * 3.6, 5.3), 2.0), ((s * 7.2, 5.3), 2.0)]
    scenario = Scenario(
        waypoints=(Waypoint((0.0, 3.0)), Waypoint((0.0, 6.5))), durations=(4.0,), obstacles=tuple(Obstacle(c, r) for c, r in discs)
    )
    return Arm(chain.write(folder)), scenario


def timed(function: object, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()  # type: ignore[operator]
        out.append(time.perf_counter() - start)
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    repeats = 1 if parser.parse_args().quick else 3
    with tempfile.TemporaryDirectory() as folder:
        arm, scenario = gap_case(Path(folder))
        engine = ClearanceEngine(scenario.obstacles, arm)
        judge = sampled_judge(engine, 0.0, 1e-3)
        print("| what | median s | worst s |")
        print("|---|---|---|")
        whole = timed(lambda: plan(scenario, arm), repeats)
        print(f"| gap case, whole plan() (tip routes fail, then the search) | {statistics.median(whole):.2f} | {max(whole):.2f} |")
        alone = timed(lambda: search_chain(engine, scenario, "smooth", 0.0, judge), repeats)
        print(f"| gap case, search alone (seed {Budget().seed}) | {statistics.median(alone):.2f} | {max(alone):.2f} |")
        seeds = (
            []
            if repeats == 1
            else [timed(lambda s=s: search_chain(engine, scenario, "smooth", 0.0, judge, Budget(seed=s)), 1)[0] for s in range(1, 6)]
        )
        if seeds:
            print(f"| gap case, search alone, seeds 1-5 | {statistics.median(seeds):.2f} | {max(seeds):.2f} |")


if __name__ == "__main__":
    main()
