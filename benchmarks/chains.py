"""Arms of N joints: plan time for Task 3, and the clearance profile against the bare coal loop.

Run: ``python benchmarks/chains.py [--quick] [--clearance-only]`` (about a minute; prints, asserts
nothing).

1. **Plan time** of the report's Task 3 with the bundled ``two_link`` (the baseline), ``three_link``
   and ``four_link``: CPU seconds per plan, median and worst over the repeats, and the ratio of the
   medians to two_link's, measured interleaved in the same process (issue 19's target: a median
   under 200 ms).
2. **Clearance profile per timestep** of the three_link and four_link plans, every 1 ms:
   ``ClearanceEngine.profile_at`` (IK with the free directions, then every (body, obstacle)
   clearance) and ``ClearanceEngine.distances`` (no IK) against the bare loop:
   ``pin.computeDistances`` once per timestep over the URDF's own geometry model, every geometry
   and the tip paired with every obstacle, nothing read back (target: profile under 1.5x). The
   three run in many short interleaved rounds (``ROUNDS``, each one pass over the plan, their order
   turned every round, the garbage collector off): each ratio divides the smallest CPU time of one
   by the bare loop's smallest, so it stays put when a second process loads the other core; the
   median over the rounds of the ratio within each round is printed beside it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

from bodies import bare_loop, timings

from arm_plan import Arm, ClearanceEngine, load_scenario, plan

#: Interleaved rounds of the clearance timings (``--quick``, full): about 25 ms each per arm.
ROUNDS = (61, 151)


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


def profile_ratios(name: str, rounds: int) -> tuple[int, dict[str, float], dict[str, float]]:
    """Timesteps, the smallest CPU seconds of the bare loop, the profile and the distances over
    ``rounds`` interleaved rounds, and the median over the rounds of each one's ratio to the bare
    loop in the same round."""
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
    seconds = timings(functions, rounds)
    best = {key: min(values) for key, values in seconds.items()}
    median = {key: statistics.median(v / b for v, b in zip(values, seconds["bare"], strict=True)) for key, values in seconds.items()}
    return len(times), best, median


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--clearance-only", action="store_true", help="only the clearance table (part 2)")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    names = ("two_link", "three_link", "four_link")
    if not args.clearance_only:
        times = plan_times(names, repeats)
        base = statistics.median(times["two_link"])
        print(f"Task 3 plan, CPU seconds over {repeats} plans each (interleaved):")
        print("| arm | median s | worst s | median / two_link |")
        print("|---|---|---|---|")
        for name in names:
            median = statistics.median(times[name])
            print(f"| {name} | {median:.3f} | {max(times[name]):.3f} | {median / base:.2f}x |")
    rounds = ROUNDS[0] if args.quick else ROUNDS[1]
    print(f"\nClearance per timestep every 1 ms of the Task 3 plan, against the bare loop ({rounds} interleaved rounds;")
    print("the smallest CPU time of each over the bare loop's, the median of the per-round ratios in brackets):")
    print("| arm | timesteps | bare us/step | profile (IK + all pairs) | distances (no IK) |")
    print("|---|---|---|---|---|")
    for name in names[1:]:
        n, best, median = profile_ratios(name, rounds)
        print(
            f"| {name} | {n} | {best['bare'] / n * 1e6:.2f} | {best['profile'] / best['bare']:.2f}x ({median['profile']:.2f}x) | "
            f"{best['distances'] / best['bare']:.2f}x ({median['distances']:.2f}x) |"
        )
    print(f"\nLoad average at the end: {os.getloadavg()[0]:.1f}.")


if __name__ == "__main__":
    main()
