"""The ``arm-plan`` viewers: ``plot`` (PNG figures), ``animate`` (a GIF at ``--fps`` frames per
second) and ``show`` (meshcat, or a standalone HTML file), each of a saved plan (``--plan``) or
one planned now.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from arm_plan.cli.common import arm_for, check_command_outputs, check_samples, exclusive_with_plan, load, output
from arm_plan.cli.parser import DEFAULT_DT

if TYPE_CHECKING:
    from arm_plan.planner import Plan

__all__ = ["cmd_animate", "cmd_plot", "cmd_show"]


def _plan_for_view(args: argparse.Namespace) -> Plan:
    """The plan a viewer shows: the saved one (--plan), or planned now."""
    exclusive_with_plan(args)
    if args.plan is not None:
        from arm_plan.io.plan_file import load_plan

        return load_plan(args.plan)
    from arm_plan.planner import PlanOptions, plan

    scenario = load(args)
    check_samples(sum(scenario.durations), DEFAULT_DT, None)
    return plan(scenario, arm_for(scenario, args.robot), PlanOptions(mode=args.mode))


def cmd_plot(args: argparse.Namespace) -> int:
    from arm_plan.viz.plots import plot_plan

    folder = output("--out-dir", args.out_dir, kind="folder")
    check_command_outputs(folder, args=args)
    for path in plot_plan(_plan_for_view(args), args.out_dir):
        print(f"wrote {path}")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from arm_plan.viz.animation import animate_plan, check_fps, frame_rate, frame_times_count

    check_fps(args.fps)
    out = output("--out", args.out)
    check_command_outputs(out, args=args)
    view = _plan_for_view(args)
    frame_times_count(view.trajectory.duration, args.fps)  # refuses too many frames before rendering
    effective = frame_rate(args.fps)
    note = "" if effective == args.fps else f" (--fps {args.fps:g} -> {effective:g}: GIF frame delays are whole 1/100 s, at least 2/100 s)"
    print(f"wrote {animate_plan(view, args.out, fps=args.fps)} at {effective:g} fps{note}")
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from arm_plan.viz.meshcat_view import show_plan

    html = output("--html", args.html)
    check_command_outputs(html, args=args)
    written = show_plan(_plan_for_view(args), html=args.html, out=sys.stdout)
    if written is not None:
        print(f"wrote {written}")
    return 0
