"""Which link lengths L1, L2 do Task 3 with at least 5 cm clearance? A robot.l1 x robot.l2 sweep.

Usage: python scripts/link_lengths.py [SCENARIO] [--l1 6:12:7] [--l2 6:12:7] [--radius R] [--clearance 0.05] [--workers N]

Every grid point is an arm made like ``arm-plan make-urdf --l1 L1 --l2 L2 --radius R`` (default R:
the scenario arm's capsule radius), planned with the scenario's settings. The table shows the minimum clearance in
centimetres: ``*`` marks the arms with at least ``--clearance``, ``x`` an infeasible point (out of
reach, or no clear plan), ``-`` an invalid one.
"""

from __future__ import annotations

import argparse

from arm_plan import load_scenario
from arm_plan.sweeps import sweep


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=None, help="a scenario with an arm (default: report-task3)")
    parser.add_argument("--l1", default="6:12:7", metavar="START:STOP:COUNT", help="first link lengths in metres (default 6:12:7)")
    parser.add_argument("--l2", default="6:12:7", metavar="START:STOP:COUNT", help="second link lengths in metres (default 6:12:7)")
    parser.add_argument("--radius", type=float, default=None, help="capsule radius in metres (default: the scenario arm's)")
    parser.add_argument("--clearance", type=float, default=0.05, help="clearance wanted in metres (default 0.05)")
    parser.add_argument("--workers", type=int, default=None, help="local processes (default: the cores)")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    axes = [f"robot.l1={args.l1}", f"robot.l2={args.l2}"]
    if args.radius is not None:
        axes.append(f"robot.radius={args.radius!r}:{args.radius!r}:1")
    result = sweep(scenario, axes, workers=args.workers)
    l1_values, l2_values = (axis.values for axis in result.grid.axes[:2])
    print(f"{scenario.name or 'scenario'}: minimum clearance in cm; * = at least {100 * args.clearance:g} cm, x = infeasible, - = invalid")
    corner = "L1 \\ L2 (m)"
    print(f"{corner:>12}" + "".join(f"{l2:>9.3g}" for l2 in l2_values))
    good = []
    for i, l1 in enumerate(l1_values):
        cells = []
        for j, l2 in enumerate(l2_values):
            row = result.rows[i * len(l2_values) + j]
            if row.status != "planned" or row.min_clearance is None:
                cells.append("x" if row.status == "infeasible" else "-")
                continue
            ok = row.min_clearance >= args.clearance
            cells.append(f"{100 * row.min_clearance:.2f}{'*' if ok else ' '}")
            if ok:
                good.append((l1, l2, row.min_clearance))
        print(f"{l1:>12.3g}" + "".join(f"{c:>9}" for c in cells))
    if good:
        l1, l2, clearance = min(good, key=lambda g: (g[0] + g[1], -g[2]))
        print(
            f"{len(good)} of {len(result.rows)} arms clear by {100 * args.clearance:g} cm; the shortest: "
            f"L1 = {l1:g} m, L2 = {l2:g} m ({100 * clearance:.2f} cm)"
        )
    else:
        print(f"no arm of the grid clears by {100 * args.clearance:g} cm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
