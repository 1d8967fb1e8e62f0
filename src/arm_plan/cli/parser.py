"""The ``arm-plan`` argument parser: every subcommand, its options and their help texts.

Declarations only: :mod:`arm_plan.cli.commands` supplies the function that runs each command, handles
errors and sets exit codes. A usage error is one line ``error: ...`` and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping

__all__ = ["DEFAULT_DT", "EPILOG", "EXIT_BAD_INPUT", "Run", "add_commands", "build_parser"]

EXIT_BAD_INPUT = 2
#: Default sampling period of clearance profiles, seconds.
DEFAULT_DT = 1e-3

Run = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {self.prog}: {message} (see --help)\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _scenario_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="a scenario file or a bundled scenario's name (default: report-task3); see 'arm-plan scenarios'",
    )


def _robot_option(parser: argparse.ArgumentParser, none_allowed: bool) -> None:
    extra = "; 'none' plans for a point end-effector" if none_allowed else ""
    parser.add_argument(
        "--robot", metavar="URDF", default=None, help=f"a URDF file or a bundled URDF's name, instead of the scenario's robot{extra}"
    )


def _plan_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plan",
        metavar="PLAN.json",
        default=None,
        help="use a saved plan (arm-plan plan --out) instead of planning; excludes SCENARIO, --mode and --robot",
    )


def _planning_options(parser: argparse.ArgumentParser, saved: bool = False) -> None:
    """SCENARIO, --mode and --robot: what every command that plans takes (and --plan for viewers)."""
    _scenario_argument(parser)
    parser.add_argument("--mode", choices=("straight", "smooth"), help="velocity mode for adjustable velocities (default: the scenario's)")
    _robot_option(parser, none_allowed=True)
    if saved:
        _plan_option(parser)


def _dt_option(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--dt", type=float, default=DEFAULT_DT, help=f"{what} in seconds (default 0.001; at most 2,000,000 samples)")


def _add_plan(sub: argparse._SubParsersAction[_Parser], runs: Mapping[str, Run]) -> None:
    p = sub.add_parser(
        "plan",
        help="insert via points around obstacles and print the clear plan",
        description="Plan the scenario: via points around obstacles, the shortest clear trajectory. "
        "Exit 3 when the problem is valid but no plan was found (the line says whether one can exist).",
    )
    _planning_options(p)
    p.add_argument("--margin", type=float, help="clearance to exceed in metres (default: the scenario's)")
    p.add_argument(
        "--shift",
        choices=("optimal", "bisect", "seed"),
        default="optimal",
        help="optimal: via points moved in the plane to shorten the path (or --objective), certified clear (default); "
        "bisect: smallest common outward shift to 1e-6 m; seed: steps of R/50 (the report)",
    )
    p.add_argument(
        "--objective",
        choices=("path", "joint-motion"),
        default="path",
        help="what --shift optimal and the choice among clear routes minimise: path = the tip path length "
        "(default), joint-motion = the total joint motion sum |dq1| + |dq2| (needs an arm)",
    )
    p.add_argument(
        "--check",
        choices=("certified", "sampled"),
        default="certified",
        help="certified: clear means a lower bound valid between samples exceeds the margin (default); "
        "sampled: samples every --dt, local minima refined (not certified)",
    )
    _dt_option(p, "clearance sampling period")
    p.add_argument("--out", metavar="PLAN.json", help="write the plan JSON (lossless, schema_version 3); '-' for stdout")
    p.add_argument("--csv", metavar="C.csv", help="write the clearance profile CSV; '-' for stdout")
    p.add_argument(
        "--retime",
        choices=("none", "uniform", "optimal", "segments"),
        default="none",
        help="fit the timing to the joint limits: uniform scales every duration by one factor, optimal is the "
        "fastest time law along the same path, segments (deprecated) chooses each segment's duration "
        "(default none: report the limits only)",
    )
    p.set_defaults(run=runs["plan"])


def _add_traj_and_clearance(sub: argparse._SubParsersAction[_Parser], runs: Mapping[str, Run]) -> None:
    p = sub.add_parser(
        "traj",
        help="the trajectory through the waypoints as given, coefficients in the report's layout",
        description="No planning: the piecewise polynomial through the waypoints as given.",
    )
    _scenario_argument(p)
    p.add_argument("--out", metavar="TRAJ.json", help="write the trajectory in the plan JSON shape; '-' for stdout")
    p.set_defaults(run=runs["traj"])

    p = sub.add_parser(
        "clearance",
        help="clearance of the waypoints as given (or a saved plan), per body, sampled and certified",
        description="No planning: clearance of every body along the trajectory through the waypoints as given "
        "(or of a saved plan with --plan), sampled every --dt and certified per elbow. Exit 0 when some elbow is "
        "certified clear, 3 when none is (the CSV is written either way).",
    )
    _scenario_argument(p)
    _robot_option(p, none_allowed=True)
    _plan_option(p)
    p.add_argument("--elbow", type=int, choices=(1, -1), help="one elbow sign (default: both side by side; with --plan the plan's)")
    _dt_option(p, "sampling period")
    p.add_argument("--csv", metavar="C.csv", help="write the clearance CSV (with both elbows, the clearer one); '-' for stdout")
    p.set_defaults(run=runs["clearance"])


def _add_viewers(sub: argparse._SubParsersAction[_Parser], runs: Mapping[str, Run]) -> None:
    """plot, animate and show: they plan (or load --plan), then draw."""
    p = sub.add_parser(
        "plot",
        help="PNG figures of the plan",
        description="Plan (or load --plan), then write PNG figures: "
        "positions, velocities, the x-y path with obstacles, tangents and the arm, clearance (only with "
        "obstacles), joints (only for an arm).",
    )
    _planning_options(p, saved=True)
    p.add_argument("--out-dir", default="figures", help="folder for the PNG files, created if missing (default: figures)")
    p.set_defaults(run=runs["plot"])

    p = sub.add_parser(
        "animate",
        help="a GIF of the arm following the plan",
        description="Plan (or load --plan), then write a GIF of the arm with its trail and a clearance readout.",
    )
    _planning_options(p, saved=True)
    p.add_argument("--out", default="arm.gif", help="the GIF to write (default: arm.gif)")
    p.add_argument(
        "--fps",
        type=float,
        default=10.0,
        help="frames per second, in (0, 100]; rounded to 100/n (whole 1/100 s delays), at most 50 (default 10)",
    )
    p.set_defaults(run=runs["animate"])

    p = sub.add_parser(
        "show",
        help="the plan in meshcat, live or as a self-contained HTML page",
        description="Plan (or load --plan), then show it in meshcat: live until Ctrl-C (exit 130; the server "
        "stops with arm-plan), or with --html write a page and exit.",
    )
    _planning_options(p, saved=True)
    p.add_argument("--html", metavar="SCENE.html", help="write a self-contained page instead of serving live")
    p.set_defaults(run=runs["show"])


def _add_make_urdf(sub: argparse._SubParsersAction[_Parser], runs: Mapping[str, Run]) -> None:
    p = sub.add_parser(
        "make-urdf",
        help="write a planar arm's URDF (2 to 8 links) with capsule collisions",
        description="Write a planar serial arm's URDF (yourdfpy): joints joint1..jointN about +z, links link1..linkN, a tip "
        "frame at the end of the last link; and check it loads in Pinocchio with capsules. Give the link lengths with "
        "--lengths, or --l1 and --l2 for two links.",
    )
    p.add_argument(
        "--lengths",
        metavar="L1,L2,...",
        help="the link lengths in metres from the base to the tip, 2 to 8 of them separated by commas (e.g. 7,6,5)",
    )
    p.add_argument("--l1", type=float, help="first link length in metres (two links; excludes --lengths)")
    p.add_argument("--l2", type=float, help="second link length in metres (two links; excludes --lengths)")
    p.add_argument(
        "--radius",
        type=float,
        default=0.0,
        help="collision capsule radius in metres (default 0, the report's line skeleton; Drake needs > 0)",
    )
    weight = p.add_mutually_exclusive_group()
    weight.add_argument("--mass", type=float, help="mass of each link in kg (default 1)")
    weight.add_argument("--density", type=float, help="density in kg/m^3 of the cylinder of the collision radius (needs --radius > 0)")
    p.add_argument(
        "--inertia",
        choices=("rod", "cylinder"),
        default="rod",
        help="each link's inertia: a uniform rod (default) or a solid cylinder of the collision radius",
    )
    p.add_argument("--velocity-limit", type=float, default=10.0, help="joint speed limit in rad/s (default 10)")
    p.add_argument("--effort-limit", type=float, default=100.0, help="joint torque limit in N m (default 100)")
    p.add_argument("--out", required=True, metavar="FILE.urdf", help="where to write the URDF")
    p.set_defaults(run=runs["make-urdf"])


def add_commands(sub: argparse._SubParsersAction[_Parser], runs: Mapping[str, Run]) -> None:
    """Every subcommand of ``arm-plan``; ``runs`` maps a command's name to the function that runs it."""
    _add_plan(sub, runs)
    _add_traj_and_clearance(sub, runs)
    _add_viewers(sub, runs)
    _add_make_urdf(sub, runs)
    from arm_plan.cli.sweep import add_sweep_command

    add_sweep_command(sub)

    p = sub.add_parser("scenarios", help="list the bundled scenarios", description="List the bundled scenarios.")
    p.set_defaults(run=runs["scenarios"])


EPILOG = (
    "exit codes: 0 success; 2 bad input (scenario, URDF, option, plan file, output path); 3 a valid problem "
    "with no plan found ('no plan can exist' only with a proof), or a trajectory 'clearance' finds not clear; "
    "130 interrupted (Ctrl-C, also the end of "
    "a live 'show'); 1 a bug. Errors are one line 'error: ...' on stderr. Outputs are "
    "checked before any work and written all-or-nothing; '-' is stdout for JSON and CSV."
)


def build_parser(runs: Mapping[str, Run]) -> argparse.ArgumentParser:
    """The argument parser of ``arm-plan``, each command's ``run`` default taken from ``runs``."""
    from arm_plan import __version__

    parser = _Parser(
        prog="arm-plan", description="Plan trajectories of a planar two-link arm around circular and polygonal obstacles.", epilog=EPILOG
    )
    parser.add_argument("--version", action="version", version=f"arm-plan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    add_commands(sub, runs)
    return parser
