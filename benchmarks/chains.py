"""Arms of N joints: plan time for Task 3, and the clearance profile against the bare coal loop.

Run: ``python benchmarks/chains.py [--quick]`` (about a minute; prints, asserts nothing).

1. **Plan time** of the report's Task 3 with the bundled ``two_link`` (the baseline), ``three_link``
   and ``four_link``: CPU seconds per plan, median and worst over the repeats, and the ratio of the
   medians to two_link's, measured interleaved in the same process (issue 19's target: a median
   under 200 ms).
2. **Clearance profile per timestep** of the three_link and four_link plans, every 1 ms:
   ``ClearanceEngine.profile_at`` (IK with the free directions, then every (body, obstacle)
   clearance) and ``ClearanceEngine.distances`` (no IK) against the bare loop:
   ``pin.computeDistances`` once per timestep over the URDF's own geometry model, every geometry
   and the tip paired with every obstacle, nothing read back (target: profile under 1.5x).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from bodies import bare_loop

from arm_plan import Arm, ClearanceEngine, load_scenario, plan


def plan_times(names: tuple[str, ...], repeats: int) -> dict[str, list[float]]:
    """CPU seconds of each arm's Task 3 plan, ``repeats`` interleaved rounds (one warm-up first)."""
    scenario = load_scenario("report-task3")
    arms = {name: Arm(name) for name in names}
    for arm in arms.values():
        plan(scenario, arm)
    out: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(repeats):
        for name, arm in arms.items():
            start = time.process_time()
            plan(scenario, arm)
            out[name].append(time.process_time() - start)
    return out


def profile_ratios(name: str, repeats: int) -> tuple[int, dict[str, float]]:
    """Timesteps and the smallest CPU time of the bare loop, the profile and the distances."""
    scenario = load_scenario("report-task3")
    arm = Arm(name)
    result = plan(scenario, arm)
    motion = result.joint_motion
    assert motion is not None
    times = result.trajectory.sample_times(1e-3)
    points, free = result.trajectory.position(times), motion.free_at(times)
    q = motion.configurations(times)
    engine = ClearanceEngine(scenario.obstacles, arm)
    bare = bare_loop(arm, list(scenario.obstacles))
    functions: dict[str, Callable[[], object]] = {
        "bare": lambda: bare(q),
        "profile": lambda: engine.profile_at(times, points, result.elbow, free),
        "distances": lambda: engine.distances(q),
    }
    best = dict.fromkeys(functions, float("inf"))
    for _ in range(repeats):
        for key, function in functions.items():
            start = time.process_time()
            function()
            best[key] = min(best[key], time.process_time() - start)
    return len(times), best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    names = ("two_link", "three_link", "four_link")
    times = plan_times(names, repeats)
    base = statistics.median(times["two_link"])
    print(f"Task 3 plan, CPU seconds over {repeats} plans each (interleaved):")
    print("| arm | median s | worst s | median / two_link |")
    print("|---|---|---|---|")
    for name in names:
        median = statistics.median(times[name])
        print(f"| {name} | {median:.3f} | {max(times[name]):.3f} | {median / base:.2f}x |")
    print("\nClearance per timestep every 1 ms of the Task 3 plan, against the bare loop:")
    print("| arm | timesteps | bare us/step | profile (IK + all pairs) | distances (no IK) |")
    print("|---|---|---|---|---|")
    for name in names[1:]:
        n, best = profile_ratios(name, repeats)
        print(
            f"| {name} | {n} | {best['bare'] / n * 1e6:.2f} | {best['profile'] / best['bare']:.2f}x | "
            f"{best['distances'] / best['bare']:.2f}x |"
        )


if __name__ == "__main__":
    main()
