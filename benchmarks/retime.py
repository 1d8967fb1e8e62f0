"""``--retime optimal`` against toppra on the same path: wall time and duration; ratios to ``uniform``
and ``segments``.

Run: ``PYTHONPATH=src python benchmarks/retime.py`` (about a minute on 2 shared cores). For Task 3
(the bundled arm, and an arm without URDF limits) and seeded random arm plans (orders 3-9, both
modes, velocity, acceleration and effort limits in three combinations), it prints our retime's
wall time (best of 3, the whole ``retime(plan, "optimal")``: constraints, reachability, peak check)
beside toppra's own time on the same path (its constraint evaluation and passes, the reference of
``tests/toppra_reference.py``), both durations, and the durations of ``uniform`` and ``segments``
over ours. No assertions. Arms of 3 and 4 joints (``three_link``, ``four_link`` on Task 3) come
first, their toppra on the same grid size as ours (``CHAIN_GRID_POINTS``); ``chains`` as the only
argument runs those rows alone (about 40 s).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import Plan, plan
from arm_plan.retime.optimal import CHAIN_GRID_POINTS, GRID_POINTS
from arm_plan.retime.scaling import retime
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits, Scenario, Waypoint
from inertial_urdf import ArmSpec, write_urdf
from toppra_reference import toppra_duration

LIMIT_SETS = (
    Limits(velocity=(1.5, 2.5), acceleration=(2.0, 3.0)),
    Limits(acceleration=(1.0, 1.5), effort=(1500.0, 700.0)),
    Limits(velocity=(1.0, 1.2), acceleration=(3.0, 3.0), effort=(1500.0, 500.0)),
)
CASES = ((3, "smooth", 0), (3, "straight", 1), (5, "smooth", 2), (7, "smooth", 2), (9, "smooth", 0), (7, "straight", 0), (5, "smooth", 1))


def _random(rng: np.random.Generator, order: int, mode: str, limits: Limits) -> Scenario:
    angles, radii = rng.uniform(0.4, 2.6, size=3), rng.uniform(6.0, 15.0, size=3)
    points = [(float(r * math.cos(a)), float(r * math.sin(a))) for r, a in zip(radii, angles, strict=True)]
    return Scenario(
        waypoints=tuple(Waypoint(p) for p in points),
        durations=tuple(float(d) for d in rng.uniform(2.0, 6.0, size=2)),
        order=order,
        mode=mode,  # type: ignore[arg-type]
        gravity=(0.0, -9.81, 0.0),
        limits=limits,
    )


def _best_of(function, repeat: int = 3) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = function()
        best = min(best, time.perf_counter() - start)
    return best, out


def _row(label: str, original: Plan, reference_grid: int, with_segments: bool) -> dict[str, float]:
    seconds, retimed = _best_of(lambda: retime(original, "optimal"))
    ours = retimed.plan.duration  # type: ignore[attr-defined]
    grid = GRID_POINTS if original.free is None else CHAIN_GRID_POINTS
    same_grid = toppra_duration(original, grid)
    fine = toppra_duration(original, reference_grid)
    uniform = retime(original, "uniform").plan.duration
    segments = retime(original, "segments").plan.duration if with_segments else math.nan
    print(
        f"{label:<26} ours {ours:8.4f} s in {seconds:6.3f} s | toppra {grid} pts: {same_grid.duration:8.4f} s in "
        f"{same_grid.seconds:6.3f} s; {reference_grid} pts: {fine.duration:8.4f} s | ours/toppra_fine {ours / fine.duration:7.4f} "
        f"| uniform/ours {uniform / ours:6.3f} | segments/ours {segments / ours:6.3f}"
    )
    return {"time_ratio": seconds / same_grid.seconds, "duration_ratio": ours / fine.duration, "uniform": uniform / ours}


CHAIN_LIMITS = {
    "three_link": Limits(velocity=(1.0, 1.0, 1.0), acceleration=(2.0, 2.0, 2.0)),
    "four_link": Limits(velocity=(0.8, 1.0, 1.2, 1.5), acceleration=(2.0, 2.0, 3.0, 3.0), effort=(600.0, 200.0, 60.0, 20.0)),
}


def main() -> None:
    rows = []
    for name, limits in CHAIN_LIMITS.items():
        chain = dataclasses.replace(load_scenario("report-task3"), limits=limits)
        rows.append(_row(f"Task 3, {name}", plan(chain, Arm(name)), 2000, False))
    if sys.argv[1:] == ["chains"]:
        return
    task3 = dataclasses.replace(load_scenario("report-task3"), limits=Limits(velocity=(2.0, 2.0), acceleration=(5.0, 5.0)))
    rows.append(_row("Task 3, two_link (100 N m)", plan(task3, Arm("two_link")), 2000, True))
    with tempfile.TemporaryDirectory() as folder:
        heavy = Arm(write_urdf(Path(folder) / "arm.urdf", ArmSpec(velocity=None, effort=None)))
    rows.append(_row("Task 3, no URDF limits", plan(task3, heavy), 2000, True))
    for order, mode, limits in CASES:
        rng = np.random.default_rng(1000 + order * 10 + limits)
        rows.append(
            _row(f"random P={order} {mode} L{limits}", plan(_random(rng, order, mode, LIMIT_SETS[limits]), heavy), 1000, order == 3)
        )
    finite = [r for r in rows if math.isfinite(r["duration_ratio"])]
    print(
        f"\nmedian: retime time / toppra's ({GRID_POINTS} pts) {statistics.median(r['time_ratio'] for r in rows):.3f}; "
        f"duration / toppra's fine {statistics.median(r['duration_ratio'] for r in finite):.4f} "
        f"(worst {max(r['duration_ratio'] for r in finite):.4f}, {len(finite)} of {len(rows)} parametrised by toppra); "
        f"uniform / ours {statistics.median(r['uniform'] for r in rows):.3f}"
    )


if __name__ == "__main__":
    main()
