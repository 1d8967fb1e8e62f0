"""A GIF of the arm (or the point) following a plan, with its trail and a live clearance readout.

Frames are rendered with matplotlib's Agg canvas (no window) and encoded with Pillow in memory,
then written by the output rules of :mod:`arm_plan.output_files`.

**Frame rate.** A GIF frame delay is a whole number of hundredths of a second, and browsers play
delays below 2/100 s as 10/100 s (a 60 fps GIF would play 6x slow). So the delay is
``n = max(2, round(100 / fps))`` hundredths and the effective rate ``100 / n`` fps (at most 50):
:func:`frame_rate`. Frames are ``plan.motion.sample_times(n / 100)``, one per delay from 0 and
the final instant, so the GIF plays in real time. The longest delay a GIF holds is 65535/100 s, so
``fps`` must be at least 100/65535 (:data:`MIN_FPS`).

**Progress.** A tqdm bar on stderr, only when stderr is a terminal (``disable=None``); it is
cleared when it closes (also on Ctrl-C), so the only line left after an interruption is the
command's ``error: interrupted``.
"""

from __future__ import annotations

import io
import math
import sys
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.errors import ArmPlanError
from arm_plan.output_files import Output, check_outputs, write_outputs
from arm_plan.planner import Plan
from arm_plan.types import FloatArray
from arm_plan.viz.plots import LINK_COLOURS, draw_scene

__all__ = ["MAX_FRAMES", "MIN_FPS", "GifScene", "animate_plan", "check_fps", "frame_delay", "frame_rate", "frame_times_count", "render_gif"]

#: Most frames a GIF may have.
MAX_FRAMES = 10_000
#: Shortest GIF frame delay that browsers honour, in 1/100 s.
MIN_DELAY = 2
#: Longest GIF frame delay (a 16-bit field), in 1/100 s, and the smallest frame rate it allows.
MAX_DELAY = 65535
MIN_FPS = 100.0 / MAX_DELAY


def check_fps(fps: float) -> None:
    """Refuse a frame rate outside [:data:`MIN_FPS`, 100] frames per second.

    Raises:
        ArmPlanError: naming ``--fps``.
    """
    if not (math.isfinite(fps) and MIN_FPS <= fps <= 100):
        raise ArmPlanError(
            f"--fps must be in [{MIN_FPS:.6g}, 100] frames per second (a GIF frame lasts at most {MAX_DELAY / 100:g} s), got {fps!r}"
        )


def frame_delay(fps: float) -> int:
    """GIF frame delay in 1/100 s for a requested rate: ``max(2, round(100 / fps))``."""
    check_fps(fps)
    return max(MIN_DELAY, round(100.0 / fps))


def frame_rate(fps: float) -> float:
    """The rate a GIF really plays at for a requested ``fps``: ``100 / frame_delay(fps)``."""
    return 100.0 / frame_delay(fps)


def frame_times_count(duration: float, fps: float) -> int:
    """Number of frames of a ``duration``-second animation at ``fps``.

    Raises:
        ArmPlanError: more than :data:`MAX_FRAMES`, naming ``--fps`` and the limit.
    """
    count = math.ceil(duration * frame_rate(fps) - 1e-9) + 1
    if count > MAX_FRAMES:
        raise ArmPlanError(f"--fps {fps:g} over {duration:g} s makes {count:,} frames, more than the limit {MAX_FRAMES:,}")
    return count


#: ``progress="stderr"``: a progress bar on ``sys.stderr`` (as it is when called) when it is a
#: terminal; a stream: a bar on it always; None: no bar.
Progress = TextIO | None | Literal["stderr"]


def animate_plan(plan: Plan, path: str | Path, fps: float = 10.0, progress: Progress = "stderr") -> Path:
    """Write the animation GIF (see :func:`render_gif`); the path is checked before rendering.

    Raises:
        ArmPlanError: a bad ``fps``, too many frames, or an output path that cannot be written.
    """
    output = Output("--out", str(path))
    check_outputs([output])
    write_outputs([(output, render_gif(plan, fps, progress))])
    return Path(path)


class GifScene:
    """The figure of the animation and its frames (matplotlib's Agg canvas, no window).

    Attributes:
        times: ``(n,)`` the frames' executed times, seconds.
        chains: ``(n, N + 1, 2)`` the arm's joint axes then its tip at each frame (metres,
            ``arm.joint_positions``), or None for a point end-effector.
        figure: the matplotlib Figure.
        links: one line per link (link 1 first), drawn at the frame of the last :meth:`draw`.
    """

    def __init__(self, plan: Plan, times: FloatArray) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.times = times
        self.points = plan.motion.position(times)
        joints = plan.joint_motion
        free = None if joints is None else joints.free_at(times)
        profile = ClearanceEngine(plan.scenario.obstacles, plan.arm).profile_at(times, self.points, plan.elbow, free)
        self.clearance = profile.by_time
        self.chains = None if plan.arm is None or profile.q is None else plan.arm.joint_positions(profile.q)
        self.figure = Figure(figsize=(6, 5), dpi=80, layout="constrained")
        self.canvas = FigureCanvasAgg(self.figure)
        ax = self.figure.subplots()
        draw_scene(ax, plan, tangents=False)
        if plan.arm is not None and self.chains is not None:
            ax.plot(*plan.arm.base, "k^", ms=8)  # the base, so that autoscaling keeps it in view
            inner = self.chains[:, 1:-1].reshape(-1, 2)
            ax.plot(inner[:, 0], inner[:, 1], alpha=0)  # and every joint between the base and the tip
        (self.trail,) = ax.plot([], [], color="tab:purple", lw=2)
        count = 0 if self.chains is None else self.chains.shape[1] - 1
        self.links = [ax.plot([], [], color=LINK_COLOURS[k % len(LINK_COLOURS)], lw=3)[0] for k in range(count)]
        (self.tip,) = ax.plot([], [], "o", color="tab:purple")
        self.readout = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
        from arm_plan.io.joint_outputs import limit_ratio_readout  # dynamics hook: the worst peak-over-limit ratio so far

        self.limit_ratio = limit_ratio_readout(plan, times)

    def draw(self, i: int) -> Any:
        """Frame ``i`` as an RGB ``PIL.Image``."""
        from PIL import Image

        points = self.points
        self.trail.set_data(points[: i + 1, 0], points[: i + 1, 1])
        self.tip.set_data([points[i, 0]], [points[i, 1]])
        if self.chains is not None:
            for k, line in enumerate(self.links):
                line.set_data(self.chains[i, k : k + 2, 0], self.chains[i, k : k + 2, 1])
        self.readout.set_text(f"t = {self.times[i]:5.2f} s\nclearance {self.clearance[i]:+.3f} m" + self.limit_ratio[i])
        self.canvas.draw()  # type: ignore[no-untyped-call]
        return Image.fromarray(np.asarray(self.canvas.buffer_rgba())[..., :3])  # type: ignore[no-untyped-call]


def render_gif(plan: Plan, fps: float = 10.0, progress: Progress = "stderr") -> bytes:
    """The animation GIF's bytes; a progress bar goes to ``progress`` (a stream; ``"stderr"`` for
    the current ``sys.stderr`` when it is a terminal; None for silence).

    ``fps`` is rounded to whole 1/100 s frame delays, at least 2/100 s (:func:`frame_rate`).
    """
    from PIL import Image
    from tqdm import tqdm

    stream = sys.stderr if progress == "stderr" else progress
    delay = frame_delay(fps)
    frame_times_count(plan.motion.duration, fps)
    scene = GifScene(plan, plan.motion.sample_times(delay / 100.0))
    frames = []
    bar = tqdm(
        total=scene.times.size,
        unit="frame",
        file=stream,
        disable=True if stream is None else (None if progress == "stderr" else False),
        leave=False,
        dynamic_ncols=True,
        delay=0.05,  # the constructor prints nothing: a Ctrl-C cannot leave a bar it did not clear
    )
    try:
        for i in range(scene.times.size):
            frames.append(scene.draw(i))
            bar.update(1)
    except BaseException:
        bar.clear()  # also when the signal came as the bar was drawn, before tqdm knew it had drawn it
        raise
    finally:
        bar.close()
    palette = [f.quantize(colors=128, method=Image.Quantize.MEDIANCUT) for f in frames]
    buffer = io.BytesIO()
    palette[0].save(buffer, format="GIF", save_all=True, append_images=palette[1:], duration=10 * delay, loop=0)
    return buffer.getvalue()
