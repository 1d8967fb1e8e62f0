"""The ``arm-plan sweep`` subcommand (design.md 6.2): its options and what it runs.

cli.py registers it with :func:`add_sweep_command`. The sweep writes its CSV atomically to
``--out`` (default ``sweep.csv``), journals finished rows to ``<out>.journal`` meanwhile and removes
the journal once the CSV is written. Without ``--resume`` an existing journal is not touched (exit
2: it may hold an interrupted sweep); with it, the same command continues from the journal. Ctrl-C
or SIGTERM stops the workers and exits 130, keeping the journal.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from arm_plan.errors import ArmPlanError

__all__ = ["SweepInterrupted", "add_sweep_command"]


class SweepInterrupted(ArmPlanError):
    """Ctrl-C or SIGTERM during a sweep: finished rows are in the journal (exit code 130)."""

    exit_code = 130


def add_sweep_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``sweep`` to the ``arm-plan`` subcommands."""
    p = sub.add_parser(
        "sweep",
        help="plan a grid of scenario variants; one CSV row per grid point",
        description="Plan every point of the product of --vary ranges (numpy.linspace(START, STOP, COUNT)) "
        "on local processes or a Dask cluster; rows are journaled as they finish.",
    )
    p.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="a scenario file or a bundled scenario's name (default: report-task3); see 'arm-plan scenarios'",
    )
    p.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="KEY=START:STOP:COUNT",
        help="a scenario number and its range, repeatable: obstacles[i].center.x, obstacles[i].center.y, obstacles[i].radius, "
        "obstacles[i].angle, obstacles[i].size[0], obstacles[i].size[1] (rectangles), obstacles[i].offset.x, obstacles[i].offset.y, "
        "waypoints[i].position.x, waypoints[i].position.y, durations[i], margin, robot.l1, robot.l2, robot.radius",
    )
    p.add_argument(
        "--robot",
        metavar="URDF",
        default=None,
        help="a URDF file or a bundled URDF's name, instead of the scenario's robot; 'none' plans for a point end-effector",
    )
    p.add_argument("--mode", choices=("straight", "smooth"), help="velocity mode for adjustable velocities (default: the scenario's)")
    p.add_argument(
        "--shift", metavar="STRATEGY", help="how via points are shifted, as for 'arm-plan plan --shift' (default: the planner's)"
    )
    p.add_argument(
        "--objective",
        choices=("path", "joint-motion"),
        default=None,
        help="what placement and the route choice minimise, as for 'arm-plan plan --objective' (default: path)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, default=None, metavar="N", help="local worker processes (default: the cores; 1 = in this process)"
    )
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786 (needs arm_plan[cluster])")
    p.add_argument("--out", default="sweep.csv", metavar="SWEEP.csv", help="the CSV to write (default: sweep.csv)")
    p.add_argument("--plot", metavar="MAP.png", help="a heat map (two keys) or line plot (one key) of the minimum clearance")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep of the same command from its journal")
    p.set_defaults(run=_cmd_sweep)


@contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt here, so the workers stop and the journal is closed."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from arm_plan.io.scenario_file import load_scenario
    from arm_plan.output_files import Output, atomic_write, check_outputs
    from arm_plan.planner import PlanOptions
    from arm_plan.sweeps.grid import Grid, SweepError, parse_vary
    from arm_plan.sweeps.journal import journal_path
    from arm_plan.sweeps.result import csv_text
    from arm_plan.sweeps.run import sweep

    grid = Grid(tuple(parse_vary(text) for text in args.vary))
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers must be >= 1, got {args.workers}")
    check_outputs(
        [Output("--out", args.out), None if args.plot is None else Output("--plot", args.plot)], inputs={"SCENARIO": args.scenario}
    )
    if args.plot:
        from arm_plan.viz.sweep_plot import plotted_axes

        plotted_axes(grid)
    chosen = {key: value for key, value in (("shift", args.shift), ("objective", args.objective)) if value is not None}
    options = PlanOptions(mode=args.mode, **chosen)
    scenario = load_scenario(args.scenario)
    robot = args.robot if args.robot is not None else scenario.robot
    if options.objective == "joint-motion" and (robot is None or str(robot).lower() == "none"):
        raise SweepError("--objective joint-motion needs an arm: the scenario has no robot (give --robot URDF, or --objective path)")
    journal = journal_path(args.out)
    if journal.exists() and not args.resume:
        raise SweepError(f"{journal} exists (an interrupted sweep?): pass --resume to continue it, or delete it")
    if args.resume and not journal.exists():
        sys.stderr.write(f"note: no journal {journal}: nothing to resume, starting from the beginning\n")
    try:
        with _sigterm_interrupts():
            result = sweep(
                scenario,
                grid,
                arm=args.robot,
                options=options,
                workers=args.workers,
                scheduler=args.scheduler,
                journal=journal,
                progress=None,
            )
    except KeyboardInterrupt:
        raise SweepInterrupted(f"interrupted: finished rows are kept in {journal}; the same command with --resume continues") from None
    atomic_write(args.out, csv_text(result))
    journal.unlink(missing_ok=True)
    counts = result.counts()
    reused = grid.size - result.evaluated
    print(
        f"wrote {args.out}: {grid.size} points ({', '.join(f'{n} {s}' for s, n in counts.items())}); "
        f"{result.evaluated} computed now, {reused} taken from the journal"
    )
    if args.plot:
        from arm_plan.viz.sweep_plot import plot_sweep

        print(f"wrote {plot_sweep(result, args.plot)}")
    return 0
