"""Pictures of the bundled polygon scenarios for the README, from real runs (public API only).

Plans ``wall-door-point``, ``table-edge-arm`` and ``boxes-and-circles-arm`` (each in its own
mode) and writes their x-y path figures to docs/img as ``polygons_<name>.png``, with one line per
scenario on stdout: via points, path length, smallest and certified clearance.

Usage: python scripts/polygon_pictures.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from make_readme_pictures import shrink  # the same size and palette as the other README pictures

from arm_plan import Arm, load_scenario, plan
from arm_plan.viz.plots import plot_plan

OUT = Path(__file__).resolve().parent.parent / "docs" / "img"
SCENARIOS = ("wall-door-point", "table-edge-arm", "boxes-and-circles-arm")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name in SCENARIOS:
        scenario = load_scenario(name)
        result = plan(scenario, None if scenario.robot is None else Arm(scenario.robot))
        target = OUT / f"polygons_{name}.png"
        with tempfile.TemporaryDirectory() as folder:
            plot_plan(result, Path(folder))
            shrink(Path(folder) / "path.png", target)
        print(
            f"{name}: {len(result.via_points)} via points, path {result.trajectory.arc_length():.6f} m, "
            f"min clearance {result.min_clearance:.9f} m ({result.min_clearance_body} vs obstacle {result.min_clearance_obstacle}), "
            f"certified >= {result.certified_min_clearance:.9f} m; wrote {target} ({target.stat().st_size // 1024} KiB)"
        )


if __name__ == "__main__":
    main()
