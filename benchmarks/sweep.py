"""Sweep throughput: plans per second on 1 and 2 local workers and a 2-worker Dask LocalCluster.

Run: ``python benchmarks/sweep.py [--size 20] [--sample 40]``. The grid is Task 3's obstacle centre
over x in [8, 12] m, y in [5, 9] m, ``--size`` values each (default 20: 400 plans). Every run
starts its own workers, so the times include their start-up (spawned processes import Pinocchio
and coal). Reported as ratios to the serial run of the same process:

- throughput = grid points / wall time, for each executor;
- per-task overhead = (wall time x slots - sum of the rows' own ``seconds``) / tasks: dispatch,
  pickling, start-up and idle slots at the end, shared out per task (the start-up of 2 local
  workers is also timed alone, with a 2-point sweep);
- the sweep's own cost per point against a bare ``plan()`` loop on ``--sample`` of the points
  (the rows' ``seconds`` also cover building the variant scenario and fetching the cached arm).

The machine may be shared: the ratios are noisy; nothing here is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

from arm_plan.errors import ArmPlanError
from arm_plan.planner import plan
from arm_plan.robot import Arm
from arm_plan.scenario import load_scenario
from arm_plan.sweeps import SweepResult, sweep
from arm_plan.sweeps.run import MAX_CHUNK


def _overhead(result: SweepResult, wall: float, slots: int, chunk: int) -> float:
    tasks = math.ceil(len(result.rows) / chunk)
    return (wall * slots - sum(row.seconds for row in result.rows)) / tasks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=20, help="values per axis (default 20: a 20 x 20 grid)")
    parser.add_argument("--sample", type=int, default=40, help="points of the bare plan() loop (default 40)")
    args = parser.parse_args()
    scenario = load_scenario("report-task3")
    grid = [f"obstacles[0].center.x=8:12:{args.size}", f"obstacles[0].center.y=5:9:{args.size}"]
    points = args.size**2
    chunk = min(MAX_CHUNK, math.ceil(points / 8))  # the same chunks everywhere: 4 tasks per slot of 2 at least

    runs: dict[str, tuple[SweepResult, float, int]] = {}

    def timed(label: str, slots: int, **where: object) -> None:
        start = time.perf_counter()
        result = sweep(scenario, grid, chunk_size=chunk, **where)  # type: ignore[arg-type]
        runs[label] = (result, time.perf_counter() - start, slots)

    timed("serial (workers=1)", 1, workers=1)
    timed("2 local workers", 2, workers=2)
    try:
        import distributed
    except ImportError:
        distributed = None
    if distributed is not None:
        start = time.perf_counter()
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            cluster_start = time.perf_counter() - start
            timed("Dask LocalCluster, 2 workers", 2, scheduler=cluster.scheduler_address)

    start = time.perf_counter()
    tiny = sweep(scenario, ["obstacles[0].center.x=10:10:2"], workers=2, chunk_size=1)
    startup = time.perf_counter() - start - max(row.seconds for row in tiny.rows)

    serial, serial_wall, _ = runs["serial (workers=1)"]
    reference = [row.outcome() for row in serial.rows]
    print(f"Task 3, obstacle centre grid {args.size} x {args.size} = {points} plans, {chunk} points per task; "
          f"{serial.counts()}")
    print(f"{'executor':<32} {'wall s':>8} {'plans/s':>8} {'x serial':>9} {'overhead/task ms':>17}  rows equal serial")
    for label, (result, wall, slots) in runs.items():
        same = [row.outcome() for row in result.rows] == reference
        print(f"{label:<32} {wall:8.2f} {points / wall:8.2f} {serial_wall / wall:9.2f} "
              f"{1e3 * _overhead(result, wall, slots, chunk):17.1f}  {same}")
    print(f"start-up of 2 local workers (spawn, imports, first arm), in the times above: about {startup:.2f} s")
    if distributed is not None:
        print(f"LocalCluster start-up, not in the times above: {cluster_start:.2f} s")

    arm = Arm("two_link")
    step = max(1, points // args.sample)
    sample = serial.rows[::step][: args.sample]
    start = time.perf_counter()
    for row in sample:
        obstacle = dataclasses.replace(scenario.obstacles[0], center=row.values)
        try:
            plan(dataclasses.replace(scenario, obstacles=(obstacle,)), arm)
        except ArmPlanError:  # infeasible points cost time too
            pass
    bare = time.perf_counter() - start
    in_sweep = sum(row.seconds for row in sample)
    per_point = (serial_wall - sum(row.seconds for row in serial.rows)) / points
    print(f"bare plan() loop on {len(sample)} of the points: {bare:.2f} s; the same points inside the serial sweep: "
          f"{in_sweep:.2f} s (x {in_sweep / bare:.3f}); serial sweep overhead outside the points {1e3 * per_point:.2f} ms per point")
    print("target: 2 local workers >= 1.7 x serial (the machine is shared: noisy)")


if __name__ == "__main__":
    main()
