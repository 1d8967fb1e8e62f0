"""The ``arm-plan`` command line: the parser wired to each command's run function, and the error
handling (the parser's declarations are in :mod:`arm_plan.cli.parser`; the commands in
:mod:`arm_plan.cli.plan_commands`, :mod:`arm_plan.cli.view_commands` and :mod:`arm_plan.cli.make_urdf`).

Exit codes: 0 success; 2 bad input (scenario, URDF, option, plan file, output path); 3 a valid
problem with no plan found (the message names what blocks, and says
"no plan can exist" only when a check proves it); either with one line
``error: ...`` on stderr and no traceback; 130 interrupted (Ctrl-C); 1 only for a bug.
SCENARIO is a path or a bundled scenario's name; with none, the report's Task 3. Warnings from
libraries (numpy, matplotlib, ...) never reach stderr, unless Python runs with ``-W``.

Every output path is checked before any work (:mod:`arm_plan.output_files`); ``-`` means stdout for the
JSON and CSV outputs (the summary then goes to stderr).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Callable, Sequence

from arm_plan.cli.make_urdf import cmd_make_urdf
from arm_plan.cli.plan_commands import cmd_clearance, cmd_plan, cmd_traj
from arm_plan.cli.view_commands import cmd_animate, cmd_plot, cmd_show
from arm_plan.errors import ArmPlanError

EXIT_INTERRUPTED = 130


# ---------------------------------------------------------------------------------------------
# Commands (the others: plan_commands, view_commands, make_urdf)


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from arm_plan.io.scenario_file import bundled_scenarios

    scenarios = bundled_scenarios()
    width = max(len(name) for name in scenarios)
    for name, scenario in scenarios.items():
        print(f"{name:<{width}}  {scenario.description or scenario.name}")
    return 0


# ---------------------------------------------------------------------------------------------
# Parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``arm-plan`` (declared in :mod:`arm_plan.cli.parser`)."""
    from arm_plan.cli.parser import build_parser as declare

    return declare(
        {
            "plan": cmd_plan,
            "traj": cmd_traj,
            "clearance": cmd_clearance,
            "plot": cmd_plot,
            "animate": cmd_animate,
            "show": cmd_show,
            "make-urdf": cmd_make_urdf,
            "scenarios": _cmd_scenarios,
        }
    )


def _run(run: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    try:
        return run(args)
    except ArmPlanError as exc:
        message = " ".join(str(exc).split())
        sys.stderr.write(f"error: {message}\n")
        return exc.exit_code
    except BrokenPipeError:  # the reader went away (`| head`): stop quietly, and silence the final flush
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return EXIT_INTERRUPTED


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``arm-plan``; returns the exit code (130 for a Ctrl-C at any moment, parsing included)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return EXIT_INTERRUPTED


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    arguments = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(arguments)
    args.given_options = tuple(a for a in arguments if a.startswith("--"))
    if getattr(args, "dt", None) is not None and not (args.dt > 0 and args.dt < float("inf")):
        parser.error(f"--dt must be a finite number of seconds > 0, got {args.dt}")
    run: Callable[[argparse.Namespace], int] = args.run
    with warnings.catch_warnings():
        if not sys.warnoptions:  # `python -W ...` still shows what was asked for
            warnings.simplefilter("ignore")
        return _run(run, args)
