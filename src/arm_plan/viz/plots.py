"""PNG figures of a plan with matplotlib (no window: figures render through the Agg canvas).

``plot_plan(plan, out_dir)`` writes positions.png, velocities.png, path.png, clearance.png
(only when there are obstacles: without any there is nothing to be clear of, and no such file is
written) and, for an arm, joints.png. Axes are in metres, seconds and radians; obstacles are
drawn to scale on equal axes. Every figure is rendered in memory first, then all are written by
the output rules of :mod:`arm_plan.output_files` (all or nothing). Curves are sampled every 0.01 s,
coarser for long trajectories (at most :data:`CURVE_SAMPLES` samples).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from arm_plan.geometry.obstacles import Obstacle
from arm_plan.geometry.tangents import tangent_points, via_candidates
from arm_plan.planner import Plan
from arm_plan.viz.figures import figure_png, new_figure, save_figure

__all__ = [
    "CURVE_SAMPLES",
    "LINK_COLOURS",
    "curve_times",
    "draw_arm",
    "draw_scene",
    "figure_png",
    "joint_speeds",
    "joints_figure",
    "plot_plan",
    "render_figures",
    "save_figure",
]

#: Most samples of a plotted curve.
CURVE_SAMPLES = 20_000

OBSTACLE_COLOUR = "#d62728"
#: Link k's colour (k from 0), for up to 8 links: matplotlib's tab10 without the colours of the
#: obstacles (red), the trail and tip (purple) and the via points (green).
LINK_COLOURS = ("#1f77b4", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#393b79")


def curve_times(plan: Plan) -> Any:
    """Times at which curves are drawn: every 0.01 s (or duration/200), at most CURVE_SAMPLES."""
    motion = plan.motion  # executed time (a time law's, when retimed optimally)
    duration = motion.duration
    return motion.sample_times(max(min(0.01, duration / 200), duration / (CURVE_SAMPLES - 1)))


def draw_scene(ax: Any, plan: Plan, tangents: bool = True) -> None:
    """Obstacles, waypoints, via points, tangent lines and the tip path on one axes (metres)."""
    from matplotlib.patches import Circle
    from matplotlib.patches import Polygon as PolygonPatch

    for k, o in enumerate(plan.scenario.obstacles):
        label = "obstacle" if k == 0 else None
        if isinstance(o, Obstacle):
            ax.add_patch(Circle(o.center, o.radius, color=OBSTACLE_COLOUR, alpha=0.35, label=label))
            if plan.margin > 0:
                ax.add_patch(Circle(o.center, o.radius + plan.margin, fill=False, ls=":", color=OBSTACLE_COLOUR))
            continue
        ax.add_patch(PolygonPatch(o.outline(), closed=True, color=OBSTACLE_COLOUR, alpha=0.35, label=label))
        if plan.margin > 0:
            ax.add_patch(PolygonPatch(o.outline(plan.margin), closed=True, fill=False, ls=":", color=OBSTACLE_COLOUR))
    t = curve_times(plan)
    path = plan.motion.position(t)
    ax.plot(path[:, 0], path[:, 1], color="black", lw=1.5, label="tip path")
    waypoints = np.array(plan.scenario.positions)
    ax.plot(waypoints[:, 0], waypoints[:, 1], "o", color="black", ms=6, label="waypoints")
    for name, (x, y) in zip("ABCDEFGHIJKLMNOPQRSTUVWXYZ", waypoints, strict=False):
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(5, 5))
    if plan.via_points:
        via = np.array([v.position for v in plan.via_points])
        ax.plot(via[:, 0], via[:, 1], "s", color="tab:green", ms=7, label="via points")
        if tangents:
            for n, v in enumerate(plan.via_points):
                o = plan.scenario.obstacles[v.obstacle]
                if not isinstance(o, Obstacle):
                    continue  # a polygon's via point is at (or rounds) a corner: no tangent construction
                i = int(np.flatnonzero(np.all(np.isclose(plan.knots, v.position), axis=1))[0])
                before, after = plan.knots[i - 1], plan.knots[i + 1]
                for end in (before, after):
                    for tp in tangent_points(end, o.center, o.radius + plan.margin):
                        ax.plot([end[0], tp[0]], [end[1], tp[1]], color="tab:gray", lw=0.6, ls="--")
                reach = 3 * (o.radius + plan.margin)  # between two close via points the tangents are nearly parallel
                candidates = [
                    c
                    for c in via_candidates(before, after, o.center, o.radius + plan.margin).values()
                    if c is not None and np.hypot(*(c - np.asarray(o.center))) <= reach
                ]
                if candidates:
                    ax.plot(*np.array(candidates).T, "x", color="tab:green", ms=8, mew=2, label="tangent candidates" if n == 0 else None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)


def joint_speeds(plan: Plan, q: Any, times: Any) -> Any:
    """``(n, N)`` joint speeds in rad/s of the plan's arm at executed ``times`` (seconds): for two
    joints the inverse Jacobian at the configurations ``q`` ``(n, 2)`` of the tip's velocity; for
    more the exact rates of the tip and the free directions
    (:meth:`arm_plan.robot.motion.ArmMotion.state`, which solves q again at ``times``)."""
    arm, joints = plan.arm, plan.joint_motion
    assert arm is not None and joints is not None
    if arm.dof == 2:
        return arm.joint_velocities(q, plan.motion.velocity(times))
    return joints.state(times).dq


def draw_arm(ax: Any, plan: Plan, indices: np.ndarray) -> None:
    """Every link of the arm at the profile's samples ``indices``, fainter for earlier ones."""
    if plan.arm is None or plan.profile.q is None:
        return
    chains = plan.arm.joint_positions(plan.profile.q[indices])  # (k, N + 1, 2): joint axes, then the tip
    base = plan.arm.base
    for n, chain in enumerate(chains):
        alpha = 0.25 + 0.75 * n / max(len(indices) - 1, 1)
        for k in range(chain.shape[0] - 1):
            ax.plot(
                [chain[k, 0], chain[k + 1, 0]],
                [chain[k, 1], chain[k + 1, 1]],
                color=LINK_COLOURS[k % len(LINK_COLOURS)],
                lw=2,
                alpha=alpha,
                label=f"link {k + 1}" if n == 0 else None,
            )
    ax.plot(*base, "k^", ms=8)


def plot_plan(plan: Plan, out_dir: str | Path, instants: int = 6) -> list[Path]:
    """Write the figures of a plan into ``out_dir`` (created if needed); returns the paths.

    Raises:
        OutputError: ``out_dir`` is a file, or a folder where files cannot be created.
    """
    from arm_plan.output_files import Output, check_outputs, write_outputs

    check_outputs([Output("--out-dir", str(out_dir), "folder")])
    figures = render_figures(plan, instants)
    out = Path(out_dir)
    outputs = [(Output("--out-dir", str(out / name), "file"), png) for name, png in figures.items()]
    if out.is_dir():
        check_outputs([o for o, _ in outputs])  # e.g. path.png must not be a folder
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        from arm_plan.output_files import OutputError

        raise OutputError(f"--out-dir {out_dir}: cannot create the folder: {exc.strerror}") from None
    write_outputs(outputs)
    from arm_plan.viz.joint_plots import plot_joint_limits

    return [Path(o.path) for o, _ in outputs] + plot_joint_limits(plan, out)


def render_figures(plan: Plan, instants: int = 6) -> dict[str, bytes]:
    """Every figure of a plan as PNG bytes, by file name (see the module docstring)."""
    trajectory = plan.motion  # executed time (a time law's, when retimed optimally)
    t = curve_times(plan)
    knots = trajectory.knots
    written: dict[str, bytes] = {}

    for name, derivative, unit, title in (("positions", 0, "m", "Displacement"), ("velocities", 1, "m/s", "Velocity")):
        figure = new_figure()
        ax = figure.subplots()
        evaluate = trajectory.position if derivative == 0 else trajectory.velocity
        values, at_knots = evaluate(t), evaluate(knots)
        for axis, label in enumerate(("x", "y")):
            symbol = label if derivative == 0 else f"d{label}/dt"
            ax.plot(t, values[:, axis], label=f"{symbol}(t)")
            ax.plot(knots, at_knots[:, axis], "o", color=ax.lines[-1].get_color())
        for k in knots:
            ax.axvline(k, color="gray", lw=0.5, ls=":")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"[{unit}]")
        ax.set_title(f"{title} against time (knots marked)")
        ax.legend()
        ax.grid(True, alpha=0.3)
        written[f"{name}.png"] = figure_png(figure)

    figure = new_figure(7, 6)
    ax = figure.subplots()
    draw_scene(ax, plan)
    indices = np.linspace(0, plan.profile.times.size - 1, instants).astype(int)
    draw_arm(ax, plan, indices)
    ax.set_title(f"x-y path, {plan.mode} mode" + ("" if plan.elbow is None else f", elbow {plan.elbow:+d}"))
    ax.legend(loc="best", fontsize=8)
    written["path.png"] = figure_png(figure)

    profile = plan.profile
    if profile.clearances.shape[2]:  # without obstacles there is no clearance to draw: no figure
        figure = new_figure()
        ax = figure.subplots()
        for b, body in enumerate(profile.bodies):
            ax.plot(profile.times, profile.clearances[:, b, :].min(axis=1), label=body)
        ax.axhline(plan.margin, color=OBSTACLE_COLOUR, ls="--", label=f"margin {plan.margin:g} m")
        if plan.min_clearance_time is not None:
            ax.plot(plan.min_clearance_time, plan.min_clearance, "kv", label=f"min {plan.min_clearance:.4g} m")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("clearance [m]")
        ax.set_title("Clearance to the nearest obstacle, per body")
        ax.legend()
        ax.grid(True, alpha=0.3)
        written["clearance.png"] = figure_png(figure)

    if plan.arm is not None and profile.q is not None:
        written["joints.png"] = figure_png(joints_figure(plan))
    return written


def joints_figure(plan: Plan) -> Any:
    """The figure of joints.png: q1..qN (rad) and their speeds (rad/s) against executed time (s)
    at the profile's samples, for an arm (N from the profile's configurations)."""
    profile = plan.profile
    assert plan.arm is not None and profile.q is not None
    figure = new_figure(7, 6)
    top, bottom = figure.subplots(2, 1, sharex=True)
    qdot = joint_speeds(plan, profile.q, profile.times)
    for j in range(profile.q.shape[1]):
        top.plot(profile.times, profile.q[:, j], label=f"q{j + 1}")
        bottom.plot(profile.times, qdot[:, j], label=f"dq{j + 1}/dt")
    top.set_ylabel("angle [rad]")
    bottom.set_ylabel("speed [rad/s]")
    bottom.set_xlabel("t [s]")
    top.set_title("Joint angles and speeds")
    for ax in (top, bottom):
        ax.legend()
        ax.grid(True, alpha=0.3)
    return figure
