"""Link-aware via points: how many of Task 3's obstacle centres are infeasible without and with them.

Run: ``python benchmarks/links.py [--size 13] [--shift optimal]``. The grid is the README's sweep
(Task 3's obstacle centre over x in [7, 13] m, y in [4, 10] m, ``--size`` values each; the README's
picture uses 17). It is planned twice in this process with ``arm_plan.sweeps.sweep(workers=1)``:
once with the link-aware move switched off (``LinkDetour.propose`` of ``planner.link_detours``
replaced by a function that proposes nothing: the planner as it was), once as shipped. Printed: the row counts per status, the
centres whose status changed and why they were infeasible before, the wall time of each run and
the plan time of the rescued centres, and the cost of the move elsewhere: ``--sample`` centres
whose status did not change, planned with ``plan()`` alternately without and with it (so both see
the same load). Nothing is asserted (the machine may be shared: times are noisy).
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import statistics
import time
from typing import Any

from arm_plan.errors import ArmPlanError
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import PlanOptions, plan
from arm_plan.planner.link_detours import LinkDetour
from arm_plan.robot.arm import Arm
from arm_plan.sweeps import SweepResult, sweep


def _no_link_moves(self: Any, context: Any, attempt: Any, round_: int, limit: float) -> None:
    return None


def _run(size: int, options: PlanOptions) -> tuple[SweepResult, float]:
    scenario = load_scenario("report-task3")
    axes = [f"obstacles[0].center.x=7:13:{size}", f"obstacles[0].center.y=4:10:{size}"]
    start = time.perf_counter()
    result = sweep(scenario, axes, options=options, workers=1)
    return result, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=13, help="values per axis (default 13: 169 plans per run)")
    parser.add_argument("--shift", default="optimal", help="placement strategy (link moves run with optimal only)")
    parser.add_argument("--sample", type=int, default=24, help="centres of unchanged status timed alternately (default 24)")
    args = parser.parse_args()
    options = PlanOptions(shift=args.shift)
    shipped = LinkDetour.propose
    LinkDetour.propose = _no_link_moves  # type: ignore[method-assign]
    try:
        before, before_s = _run(args.size, options)
    finally:
        LinkDetour.propose = shipped
    after, after_s = _run(args.size, options)
    counts = [collections.Counter(row.status for row in r.rows) for r in (before, after)]
    points = len(after.rows)
    print(f"Task 3, obstacle centre grid {args.size} x {args.size} = {points} plans, shift {args.shift}")
    print(f"{'':<22} {'planned':>8} {'infeasible':>11} {'invalid':>8} {'wall s':>7}")
    for label, c, wall in (("without link moves", counts[0], before_s), ("with link moves", counts[1], after_s)):
        print(f"{label:<22} {c['planned']:>8} {c['infeasible']:>11} {c['invalid']:>8} {wall:7.1f}")
    rescued = [(b, a) for b, a in zip(before.rows, after.rows, strict=True) if b.status != a.status]
    lost = [a for b, a in rescued if a.status != "planned"]
    print(f"{len(rescued) - len(lost)} centres rescued, {len(lost)} lost; still infeasible, by cause:")
    causes = collections.Counter(_cause(a.error) for a in after.rows if a.status == "infeasible")
    for cause, n in causes.most_common():
        print(f"  {n:4d}  {cause}")
    for b, a in rescued:
        print(
            f"  centre ({a.values[0]:.4g}, {a.values[1]:.4g}): {b.status} -> {a.status}; path {a.path_length:.4f} m, "
            f"certified >= {a.certified_min_clearance:.3g} m, elbow {a.elbow:+d}, {a.seconds:.3f} s; before: {_cause(b.error)}"
        )
    if rescued:
        times = [a.seconds for _, a in rescued]
        print(f"rescued plans: median {1e3 * statistics.median(times):.0f} ms, worst {1e3 * max(times):.0f} ms")
    same = [index for index, (b, a) in enumerate(zip(before.rows, after.rows, strict=True)) if b.status == a.status]
    sample = same[:: max(1, len(same) // args.sample)][: args.sample]
    without = with_ = 0.0
    scenario = load_scenario("report-task3")
    arm = Arm("two_link")
    for index in sample:  # alternately, so both see the same load
        variant = dataclasses.replace(scenario, obstacles=(dataclasses.replace(scenario.obstacles[0], center=after.rows[index].values),))
        for moves in (False, True):
            LinkDetour.propose = shipped if moves else _no_link_moves  # type: ignore[method-assign]
            start = time.perf_counter()
            try:
                plan(variant, arm, options)
            except ArmPlanError:
                pass
            elapsed = time.perf_counter() - start
            with_, without = (with_ + elapsed, without) if moves else (with_, without + elapsed)
    LinkDetour.propose = shipped
    print(
        f"{len(sample)} centres of unchanged status, planned alternately: {without:.2f} s without, {with_:.2f} s with "
        f"link moves (x {with_ / without:.2f})"
    )


def _cause(error: str | None) -> str:
    """The error's kind, without its numbers."""
    if not error:
        return "-"
    if error.startswith("no feasible plan"):
        return "no feasible plan (" + error.split(" is blocked by ")[1].split(" against")[0] + " blocked the best attempt)"
    return error.split(":")[0]


if __name__ == "__main__":
    main()
