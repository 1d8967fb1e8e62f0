"""Minimum clearance per timestep of a scenario's plan, on any URDF (public API only).

Usage: python scripts/clearance_report.py [SCENARIO] [URDF] [--dt 0.001] [--every 100]

Plans the scenario (on URDF if given, else the scenario's robot), then prints one line every
``--every`` timesteps: time, tip position, joint angles and the smallest clearance of each body
over that window, in metres.
"""

from __future__ import annotations

import argparse
import sys

from arm_plan import Arm, ArmPlanError, ClearanceEngine, PlanOptions, load_scenario, plan
from arm_plan.cli.common import check_samples


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=None)
    parser.add_argument("urdf", nargs="?", default=None)
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--every", type=int, default=100)
    args = parser.parse_args(argv)
    if args.every < 1 or not (args.dt > 0 and args.dt < float("inf")):
        parser.error("--every must be >= 1 and --dt a finite number of seconds > 0")
    try:
        scenario = load_scenario(args.scenario)
        check_samples(sum(scenario.durations), args.dt, "--dt")
        reference = args.urdf or scenario.robot
        arm = Arm(reference) if reference else None
        result = plan(scenario, arm, PlanOptions(dt=args.dt))
        profile = ClearanceEngine(scenario.obstacles, arm).profile(result.trajectory, args.dt, result.elbow)
    except ArmPlanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    per_body = profile.clearances.min(axis=2)  # (n, bodies)
    print(
        "t [s]      x [m]     y [m]   "
        + ("q1 [rad]  q2 [rad]  " if profile.q is not None else "")
        + "  ".join(f"{b:>9}" for b in profile.bodies)
    )
    for start in range(0, profile.times.size, args.every):
        window = slice(start, start + args.every)
        i = start
        q = f"{profile.q[i, 0]:8.4f}  {profile.q[i, 1]:8.4f}  " if profile.q is not None else ""
        lows = per_body[window].min(axis=0)
        print(
            f"{profile.times[i]:7.3f}  {profile.points[i, 0]:8.4f}  {profile.points[i, 1]:8.4f}  {q}" + "  ".join(f"{v:9.5f}" for v in lows)
        )
    worst = profile.worst
    if worst is not None:
        print(f"minimum {worst.clearance:.9f} m: {worst.body} vs obstacle {worst.obstacle} at t = {worst.time:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
