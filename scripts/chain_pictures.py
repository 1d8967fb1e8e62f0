"""The README's picture of an arm of N joints, from a real run (public API only).

Plans the report's Task 3 for the bundled ``three_link`` arm (7, 6, 5 m), writes its x-y path
figure (every link at six instants) to docs/img/three_link_task3.png and prints one line: the
elbow, path length, the smallest clearance and where, and the joint angles at 0, 4 and 8 s.

Usage: python scripts/chain_pictures.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from make_readme_pictures import shrink  # the same size and palette as the other README pictures

from arm_plan import Arm, load_scenario, plan
from arm_plan.viz.plots import render_figures

OUT = Path(__file__).resolve().parent.parent / "docs" / "img"


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    result = plan(load_scenario("report-task3"), Arm("three_link"))
    target = OUT / "three_link_task3.png"
    with tempfile.TemporaryDirectory() as folder:
        source = Path(folder) / "path.png"
        source.write_bytes(render_figures(result)["path.png"])
        shrink(source, target)
    motion = result.joint_motion
    assert motion is not None and result.worst is not None
    q = "; ".join(np.array2string(row, precision=6, separator=", ") for row in motion.configurations([0.0, 4.0, 8.0]))
    print(
        f"three_link Task 3: elbow {result.elbow:+d}, path {result.path_length:.6f} m, min clearance "
        f"{result.min_clearance:.9f} m ({result.worst.body} at t = {result.worst.time:.3f} s); q(0, 4, 8 s) = {q} rad; "
        f"wrote {target} ({target.stat().st_size // 1024} KiB)"
    )


if __name__ == "__main__":
    main()
