"""The ``arm-plan sweep`` subcommand (design.md 6.2): its options and what it runs.

cli.py registers it with :func:`add_sweep_command`. The sweep writes its CSV atomically to
``--out`` (default ``sweep.csv``), journals finished rows to ``--journal`` (default
``<out>.journal`` beside a regular ``--out``; an ``--out`` that is a device, a FIFO or a descriptor
needs ``--journal``: no journal is ever put beside ``/dev/null``) meanwhile and removes the
journal once the CSV is written. Without ``--resume`` an existing journal is not touched (exit 2:
it may hold an interrupted sweep); with it, the same command continues from the journal, and
says on one line how many journal rows it could not trust (unreadable, or a failed checksum)
and computed again. Ctrl-C or SIGTERM stops the workers and exits 130, keeping the journal.
``--workers`` is capped at the cores and at the grid's points (a note says so).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from arm_plan.cli.interrupts import interrupts_raise
from arm_plan.errors import ArmPlanError

if TYPE_CHECKING:
    from arm_plan.planner import PlanOptions
    from arm_plan.sweeps.grid import Grid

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
        "waypoints[i].position.x, waypoints[i].position.y, durations[i], margin, robot.lengths[i] (link i + 1, i from 0), "
        "robot.l1, robot.l2 (robot.lengths[0], [1]), robot.radius",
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
    p.add_argument(
        "--retime",
        choices=("none", "uniform", "optimal", "segments"),
        default="none",
        help="retime every planned point to the joint limits, as plan --retime (the duration column is then the retimed one)",
    )
    p.add_argument("--out", default="sweep.csv", metavar="SWEEP.csv", help="the CSV to write (default: sweep.csv)")
    p.add_argument("--plot", metavar="MAP.png", help="a heat map (two keys) or line plot (one key) of the minimum clearance")
    p.add_argument(
        "--journal",
        metavar="FILE",
        help="where finished rows are journaled (default: OUT.journal beside a regular --out; needed when --out is a device or FIFO)",
    )
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep of the same command from its journal")
    p.set_defaults(run=_cmd_sweep)


def _journal(args: argparse.Namespace) -> Path:
    """The journal's path: ``--journal``, or ``<out>.journal`` beside a regular ``--out``.

    Raises:
        SweepError: ``--out`` is not a regular file and no ``--journal`` is given.
    """
    from arm_plan.output_files import Output, check_output, is_regular_output
    from arm_plan.sweeps.grid import SweepError
    from arm_plan.sweeps.journal import journal_path

    if args.journal is not None:
        journal = Path(args.journal)
    elif is_regular_output(args.out):
        journal = journal_path(args.out)
    else:
        raise SweepError(
            f"--out {args.out} is not a regular file, and the journal never goes beside a device or FIFO: "
            "give --journal FILE (for example --journal sweep.journal)"
        )
    check_output(Output("--journal", str(journal)))
    if not is_regular_output(str(journal)):
        raise SweepError(f"--journal {journal}: a journal is a regular file (it is read back on --resume)")
    return journal


def _workers(args: argparse.Namespace, points: int) -> int | None:
    """``--workers`` capped at the cores and the grid's points, with a note when capped."""
    from arm_plan.sweeps.executors import capped_workers, cores

    if args.workers is None:
        return None
    capped = capped_workers(args.workers, points)
    if capped < args.workers:
        limit = f"the {cores()} cores" if capped == cores() else f"the grid's {points} points"
        sys.stderr.write(f"note: --workers {args.workers} capped at {capped} ({limit})\n")
    return capped


def _check_request(args: argparse.Namespace) -> tuple[Grid, PlanOptions, Path]:
    """Everything checked before any work: the grid, options, outputs and the journal."""
    from arm_plan.output_files import Output, check_outputs
    from arm_plan.planner import PlanOptions
    from arm_plan.sweeps.grid import Grid, SweepError, parse_vary

    grid = Grid(tuple(parse_vary(text) for text in args.vary))
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers must be >= 1, got {args.workers}")
    outputs = [Output("--out", args.out), None if args.plot is None else Output("--plot", args.plot)]
    check_outputs(outputs, inputs={"SCENARIO": args.scenario})
    journal = _journal(args)
    check_outputs([*outputs, Output("--journal", str(journal))], inputs={"SCENARIO": args.scenario})
    if args.plot:
        from arm_plan.viz.sweep_plot import plotted_axes

        plotted_axes(grid)
    chosen = {key: value for key, value in (("shift", args.shift), ("objective", args.objective)) if value is not None}
    options = PlanOptions(mode=args.mode, **chosen)
    if journal.exists() and not args.resume:
        raise SweepError(f"{journal} exists (an interrupted sweep?): pass --resume to continue it, or delete it")
    return grid, options, journal


def _cmd_sweep(args: argparse.Namespace) -> int:
    from arm_plan.io.scenario_file import load_scenario
    from arm_plan.output_files import OutputError, atomic_write
    from arm_plan.sweeps.grid import SweepError
    from arm_plan.sweeps.result import csv_text
    from arm_plan.sweeps.run import sweep

    grid, options, journal = _check_request(args)
    scenario = load_scenario(args.scenario)
    robot = args.robot if args.robot is not None else scenario.robot
    if options.objective == "joint-motion" and (robot is None or str(robot).lower() == "none"):
        raise SweepError("--objective joint-motion needs an arm: the scenario has no robot (give --robot URDF, or --objective path)")
    if args.resume and not journal.exists():
        sys.stderr.write(f"note: no journal {journal}: nothing to resume, starting from the beginning\n")
    workers = _workers(args, grid.size)
    try:
        with interrupts_raise():  # SIGTERM too: the workers stop, the journal is closed
            result = sweep(
                scenario,
                grid,
                arm=args.robot,
                options=options,
                workers=workers,
                scheduler=args.scheduler,
                journal=journal,
                progress=None,
                retime=args.retime,
            )
    except KeyboardInterrupt:
        raise SweepInterrupted(f"interrupted: finished rows are kept in {journal}; the same command with --resume continues") from None
    if result.discarded:
        sys.stderr.write(
            f"note: {result.discarded} row(s) of {journal} were unreadable or failed their checksum (edited?): computed again\n"
        )
    try:
        atomic_write(args.out, csv_text(result), option="--out")
    except OutputError as exc:  # known only now (a FIFO nobody reads, a full disk): the rows stay
        raise OutputError(f"{exc}; the {grid.size} rows are kept in {journal}: the same command with --resume writes them") from None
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
