"""A GIF of the arm (or the point) following a plan, with its trail and a live clearance readout.

Frames are rendered with matplotlib's Agg canvas (no window) and written with Pillow, through a
temporary file and a rename. Frames are ``plan.trajectory.sample_times(1 / fps)``: one every
1/fps seconds from 0, and the final instant.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TextIO

import numpy as np

from ..clearance import ClearanceEngine
from ..errors import ArmPlanError
from ..files import atomic_path
from ..planner import Plan
from .plots import LINK_COLOURS, draw_scene

__all__ = ["animate_plan"]


def animate_plan(plan: Plan, path: str | Path, fps: float = 10.0, progress: TextIO | None = sys.stderr) -> Path:
    """Write the animation GIF; a progress bar goes to ``progress`` (None for silence)."""
    if not (math.isfinite(fps) and 0 < fps <= 100):
        raise ArmPlanError(f"--fps must be in (0, 100], got {fps!r}")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    target = Path(path)
    times = plan.trajectory.sample_times(1.0 / fps)
    count = times.size
    points = plan.trajectory.position(times)
    profile = ClearanceEngine(plan.scenario.obstacles, plan.arm).profile_at(times, points, plan.elbow)
    q, clearance = profile.q, profile.by_time

    figure = Figure(figsize=(6, 5), dpi=80, layout="constrained")
    canvas = FigureCanvasAgg(figure)
    ax = figure.subplots()
    draw_scene(ax, plan, tangents=False)
    if plan.arm is not None:
        ax.plot(*plan.arm.base, "k^", ms=8)  # the base, so that autoscaling keeps it in view
        elbows, _ = plan.arm.positions(q)
        ax.plot(elbows[:, 0], elbows[:, 1], alpha=0)  # and every elbow position
    trail, = ax.plot([], [], color="tab:purple", lw=2)
    link1, = ax.plot([], [], color=LINK_COLOURS[0], lw=3)
    link2, = ax.plot([], [], color=LINK_COLOURS[1], lw=3)
    tip, = ax.plot([], [], "o", color="tab:purple")
    readout = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
    from ..dynamics.output import limit_ratio_readout  # dynamics hook: the worst peak-over-limit ratio so far

    limit_ratio = limit_ratio_readout(plan, times)
    frames = []
    for i, t in enumerate(times):
        trail.set_data(points[: i + 1, 0], points[: i + 1, 1])
        tip.set_data([points[i, 0]], [points[i, 1]])
        if q is not None:
            elbow, end = plan.arm.positions(q[i])
            base = plan.arm.base
            link1.set_data([base[0], elbow[0]], [base[1], elbow[1]])
            link2.set_data([elbow[0], end[0]], [elbow[1], end[1]])
        readout.set_text(f"t = {t:5.2f} s\nclearance {clearance[i]:+.3f} m" + limit_ratio[i])
        canvas.draw()
        frames.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3]))
        if progress is not None:
            done = int(30 * (i + 1) / count)
            progress.write(f"\rframes [{'#' * done}{'.' * (30 - done)}] {i + 1}/{count}")
            progress.flush()
    if progress is not None:
        progress.write("\n")
    palette = [f.quantize(colors=128, method=Image.Quantize.MEDIANCUT) for f in frames]
    with atomic_path(target) as temporary:
        palette[0].save(temporary, format="GIF", save_all=True, append_images=palette[1:], duration=int(round(1000 / fps)), loop=0)
    return target
