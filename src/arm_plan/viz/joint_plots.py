"""Joint speed and torque against time with the limits drawn (PNG through the Agg canvas).

``plot_joint_limits(plan, out_dir)`` writes ``joint_limits.png``: |q̇_j| (rad/s) and τ_j (N m)
against executed time (s; the time law's for a plan retimed ``optimal``) for every joint, the
limits as dashed lines (±effort, +velocity), each peak marked where :mod:`arm_plan.dynamics`
found it over the continuous motion. Nothing for a point end-effector.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.io.joint_outputs import joint_columns
from arm_plan.viz.figures import new_figure, save_figure

if TYPE_CHECKING:
    from arm_plan.planner import Plan

__all__ = ["plot_joint_limits"]

JOINT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def plot_joint_limits(plan: Plan, out_dir: str | Path) -> list[Path]:
    """Write ``joint_limits.png`` into ``out_dir``; returns ``[]`` for a point end-effector."""

    profile = plan.joint_profile
    if profile is None:
        return []
    trajectory = plan.motion  # executed time (a time law's, when retimed optimally)
    times = trajectory.sample_times(min(0.01, trajectory.duration / 400))
    columns = joint_columns(plan, times)
    assert columns is not None
    figure = new_figure(7, 6)
    speed_ax, torque_ax = figure.subplots(2, 1, sharex=True)
    limits = profile.limits
    dof = len(profile.names)
    for j, name in enumerate(profile.names):
        colour = JOINT_COLOURS[j % len(JOINT_COLOURS)]
        speed_ax.plot(times, np.abs(columns[:, j]), color=colour, label=f"|dq{j + 1}/dt| {name}")
        speed_ax.plot(profile.peak_times[0, j], profile.peaks[0, j], "v", color=colour)
        torque_ax.plot(times, columns[:, 2 * dof + j], color=colour, label=f"tau{j + 1} {name}")
        signed = columns[int(np.argmin(np.abs(times - profile.peak_times[2, j]))), 2 * dof + j]
        torque_ax.plot(profile.peak_times[2, j], np.copysign(profile.peaks[2, j], signed), "v", color=colour)
        if np.isfinite(limits.velocity[j]):
            speed_ax.axhline(limits.velocity[j], color=colour, ls="--", lw=1, label=f"limit {limits.velocity[j]:g} rad/s")
        if np.isfinite(limits.effort[j]):
            for sign in (1, -1):
                torque_ax.axhline(
                    sign * limits.effort[j], color=colour, ls="--", lw=1, label=f"limit ±{limits.effort[j]:g} N m" if sign > 0 else None
                )
    for k in trajectory.knots:
        for ax in (speed_ax, torque_ax):
            ax.axvline(k, color="gray", lw=0.5, ls=":")
    speed_ax.set_ylabel("joint speed [rad/s]")
    torque_ax.set_ylabel("torque [N m]")
    torque_ax.set_xlabel("t [s]")
    worst = profile.worst
    verdict = "" if worst is None else f"; worst {profile.names[worst[1]]} {worst[0]} at {worst[2]:.3g} x its limit"
    speed_ax.set_title(f"Joint speeds and torques (gravity {tuple(round(g, 3) for g in profile.gravity)} m/s^2){verdict}", fontsize=9)
    for ax in (speed_ax, torque_ax):
        ax.legend(fontsize=7, loc="best")
        ax.grid(True, alpha=0.3)
    return [save_figure(figure, Path(out_dir) / "joint_limits.png")]
