"""Sweep throughput: plans per second on 1 and 2 local workers and a 2-worker Dask LocalCluster.

Run: ``python benchmarks/sweep.py [--size 20] [--sample 24]``. The grid is Task 3's obstacle centre
over x in [8, 12] m, y in [5, 9] m, ``--size`` values each (default 20: 400 plans). Every run
starts its own workers, so its times include their start-up (spawned processes import Pinocchio
and coal). Reported, as ratios to the serial run of the same process:

- throughput = grid points / wall time, for each executor (the target: 2 local workers >= 1.7 x
  serial);
- CPU: seconds of processor time (this process, its children, the Dask workers) and the cores it
  got (CPU / wall). On a shared machine the wall-time ratios mostly say how many cores the others
  left us; CPU per plan does not depend on that, so the table also gives the speed-up the run
  would have on two idle cores, ``2 x serial CPU / parallel CPU`` (a projection: it assumes the
  work splits evenly, which chunking nearly gives);
- per-task overhead = (wall time x slots - sum of the rows' own ``seconds``) / tasks;
- the sweep's own cost per point against a bare ``plan()`` loop: ``--sample`` points timed
  alternately with :func:`arm_plan.sweeps.run.evaluate` (variant scenario, cached arm, row) and
  with ``plan()`` on a scenario built by hand, so both see the same load.

The machine may be shared: wall-time figures are noisy; nothing here is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from typing import Any

from arm_plan.errors import ArmPlanError
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import PlanOptions, plan
from arm_plan.robot.arm import Arm
from arm_plan.sweeps import Grid, SweepResult, parse_vary, sweep
from arm_plan.sweeps.run import MAX_CHUNK, Job, evaluate

#: The report's shift strategy (quick); the sweep machinery's costs do not depend on the planner's.
OPTIONS = PlanOptions(shift="bisect")


def _own_cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _process_cpu() -> float:
    t = os.times()
    return t.user + t.system


@dataclasses.dataclass
class Run:
    result: SweepResult
    wall: float
    cpu: float
    slots: int


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=20, help="values per axis (default 20: a 20 x 20 grid)")
    parser.add_argument("--sample", type=int, default=24, help="points timed with and without the sweep machinery (default 24)")
    args = parser.parse_args()
    scenario = load_scenario("report-task3")
    grid = Grid((parse_vary(f"obstacles[0].center.x=8:12:{args.size}"), parse_vary(f"obstacles[0].center.y=5:9:{args.size}")))
    points = grid.size
    chunk = min(MAX_CHUNK, math.ceil(points / 8))  # the same chunks everywhere: 4 tasks per slot of 2 at least
    runs: dict[str, Run] = {}

    def timed(label: str, slots: int, extra_cpu: Any = None, **where: Any) -> None:
        before = (_own_cpu(), extra_cpu() if extra_cpu else 0.0)
        start = time.perf_counter()
        result = sweep(scenario, grid, options=OPTIONS, chunk_size=chunk, **where)
        wall = time.perf_counter() - start
        cpu = _own_cpu() - before[0] + ((extra_cpu() - before[1]) if extra_cpu else 0.0)
        runs[label] = Run(result, wall, cpu, slots)

    timed("serial (workers=1)", 1, workers=1)
    timed("2 local workers", 2, workers=2)
    try:
        import distributed
    except ImportError:
        distributed = None
    cluster_start = math.nan
    if distributed is not None:
        start = time.perf_counter()
        with (
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
            distributed.Client(cluster) as client,
        ):
            cluster_start = time.perf_counter() - start

            def workers_cpu() -> float:
                return float(sum(client.run(_process_cpu).values()))

            timed("Dask LocalCluster, 2 workers", 2, extra_cpu=workers_cpu, scheduler=cluster.scheduler_address)

    serial = runs["serial (workers=1)"]
    reference = [row.outcome() for row in serial.result.rows]
    print(
        f"Task 3, obstacle centre grid {args.size} x {args.size} = {points} plans, {chunk} points per task; "
        f"{serial.result.counts()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    print(
        f"{'executor':<30} {'wall s':>7} {'plans/s':>8} {'x serial':>9} {'CPU s':>7} {'cores got':>9} "
        f"{'x serial on 2 idle cores':>24} {'overhead/task ms':>17}  rows = serial"
    )
    for label, run in runs.items():
        tasks = math.ceil(points / chunk)
        overhead = (run.wall * run.slots - sum(row.seconds for row in run.result.rows)) / tasks
        projected = run.slots * serial.cpu / run.cpu if run.slots > 1 else 1.0
        same = [row.outcome() for row in run.result.rows] == reference
        print(
            f"{label:<30} {run.wall:7.2f} {points / run.wall:8.2f} {serial.wall / run.wall:9.2f} {run.cpu:7.2f} "
            f"{run.cpu / run.wall:9.2f} {projected:24.2f} {1e3 * overhead:17.1f}  {same}"
        )
    if distributed is not None:
        print(f"LocalCluster start-up, not in the times above: {cluster_start:.2f} s")

    arm = Arm("two_link")
    job = Job(scenario, grid, "two_link", None, OPTIONS)
    step = max(1, points // args.sample)
    sample = list(range(0, points, step))[: args.sample]
    bare = inside = 0.0
    for index in sample:
        start = time.perf_counter()
        evaluate(job, index)
        inside += time.perf_counter() - start
        obstacle = dataclasses.replace(scenario.obstacles[0], center=grid.point(index))
        start = time.perf_counter()
        try:
            plan(dataclasses.replace(scenario, obstacles=(obstacle,)), arm, OPTIONS)
        except ArmPlanError:  # infeasible points cost time too
            pass
        bare += time.perf_counter() - start
    outside = (serial.wall - sum(row.seconds for row in serial.result.rows)) / points
    print(
        f"{len(sample)} points, alternately: bare plan() {bare:.2f} s, through the sweep's evaluate() {inside:.2f} s "
        f"(x {inside / bare:.3f}); the serial sweep spends {1e3 * outside:.2f} ms per point outside evaluate()"
    )
    print("target: 2 local workers >= 1.7 x serial (wall time; the machine is shared: noisy)")


if __name__ == "__main__":
    main()
