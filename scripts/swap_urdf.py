"""Plan one scenario on several arms side by side: only the URDF changes (public API only).

Usage: python scripts/swap_urdf.py [SCENARIO] [--arms 9x9 10x8 8x10 12x8 7x5] [--radius 0]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from arm_plan import Arm, ArmPlanError, PlanOptions, load_scenario, make_two_link_urdf, plan


def _arm_spec(spec: str) -> tuple[float, float]:
    """``"9x7"`` -> (9.0, 7.0) metres; a ValueError names the bad spec."""
    parts = spec.split("x")
    try:
        l1, l2 = (float(v) for v in parts)
    except ValueError:
        raise ValueError(f"--arms: {spec!r} is not L1xL2 in metres (e.g. 9x9)") from None
    return l1, l2


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=None)
    parser.add_argument("--arms", nargs="+", default=["9x9", "10x8", "8x10", "12x8", "7x5"], help="L1xL2 in metres")
    parser.add_argument("--radius", type=float, default=0.0, help="capsule radius in metres")
    args = parser.parse_args(argv)
    try:
        arms = [_arm_spec(spec) for spec in args.arms]
        scenario = load_scenario(args.scenario)
    except (ArmPlanError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{'arm':>9}  {'elbow':>5}  {'via point':>22}  {'min clearance':>14}  {'path':>9}  note")
    with tempfile.TemporaryDirectory() as folder:
        for spec, (l1, l2) in zip(args.arms, arms, strict=True):
            try:
                urdf = make_two_link_urdf(Path(folder) / f"arm_{spec}.urdf", l1, l2, args.radius)
                result = plan(scenario, Arm(urdf), PlanOptions())
            except ArmPlanError as exc:
                print(f"{spec:>9}  {'-':>5}  {'-':>22}  {'-':>14}  {'-':>9}  {str(exc)[:90]}")
                continue
            via = ", ".join(f"({v.position[0]:.3f}, {v.position[1]:.3f})" for v in result.via_points) or "none"
            print(f"{spec:>9}  {result.elbow:>+5d}  {via:>22}  {result.min_clearance:>12.6f} m  {result.path_length:>7.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
