"""Regenerate the README's pictures of report-task3 in docs/img (public API only).

Usage: python scripts/make_readme_pictures.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from PIL import Image

from arm_plan import Arm, load_scenario, plan
from arm_plan.viz.animation import animate_plan
from arm_plan.viz.plots import plot_plan

OUT = Path(__file__).resolve().parent.parent / "docs" / "img"
WIDTH = 520


def shrink(source: Path, target: Path) -> None:
    image = Image.open(source).convert("RGB")
    image = image.resize((WIDTH, round(image.height * WIDTH / image.width)), Image.Resampling.LANCZOS)
    image.quantize(colors=96).save(target, optimize=True)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    result = plan(load_scenario("report-task3"), Arm("two_link"))
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        plot_plan(result, tmp)
        shrink(tmp / "path.png", OUT / "task3_path.png")
        shrink(tmp / "clearance.png", OUT / "task3_clearance.png")
        gif = animate_plan(result, tmp / "arm.gif", fps=2, progress=None)
        frames = Image.open(gif)
        frames.seek(11)  # t = 5.5 s, the arm passing under the obstacle
        frames.convert("RGB").save(tmp / "frame.png")
        shrink(tmp / "frame.png", OUT / "task3_frame.png")
    for name in ("task3_path.png", "task3_clearance.png", "task3_frame.png"):
        print(f"wrote {OUT / name} ({(OUT / name).stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
