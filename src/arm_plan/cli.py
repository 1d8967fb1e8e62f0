"""The ``arm-plan`` command line: argument parsing and error handling only.

Exit codes: 0 success; 2 bad input (scenario, URDF, option, plan file, output path); 3 a valid
problem with no feasible plan (the message names what blocks); either with one line
``error: ...`` on stderr and no traceback; 130 interrupted (Ctrl-C); 1 only for a bug.
SCENARIO is a path or a bundled scenario's name; with none, the report's Task 3. Warnings from
libraries (numpy, matplotlib, ...) never reach stderr, unless Python runs with ``-W``.

Every output path is checked before any work (:mod:`arm_plan.files`); ``-`` means stdout for the
JSON and CSV outputs (the summary then goes to stderr).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, TextIO

from .errors import ArmPlanError

if TYPE_CHECKING:
    from .files import Output
    from .planner import Plan
    from .polynomial import Trajectory
    from .robot import Arm
    from .scenario import Scenario

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
#: Default sampling period of clearance profiles, seconds.
DEFAULT_DT = 1e-3


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {self.prog}: {message} (see --help)\n")
        raise SystemExit(EXIT_BAD_INPUT)


class UsageError(ArmPlanError, ValueError):
    """Options that do not go together, or a value out of bounds (exit code 2)."""


def max_samples() -> int:
    """Most samples any command may make (:data:`arm_plan.polynomial.MAX_SAMPLES`, 2,000,000)."""
    from .polynomial import MAX_SAMPLES

    return MAX_SAMPLES


def check_samples(duration: float, dt: float, option: str) -> None:
    """Refuse a sampling period that would make more than :func:`max_samples` samples (counted
    like :meth:`arm_plan.polynomial.Trajectory.sample_times`), before any work.

    Raises:
        UsageError: naming ``option``, the count and the limit.
    """
    ratio = duration / dt
    limit = max_samples()
    if not math.isfinite(ratio) or math.ceil(ratio - 1e-9) + 1 > limit:
        count = f"{math.ceil(ratio - 1e-9) + 1:,}" if math.isfinite(ratio) else "infinitely many"
        raise UsageError(f"{option} {dt:g} s over {duration:g} s makes {count} samples, more than the limit {limit:,}; "
                         f"use {option} >= {duration / (limit - 1) * (1 + 1e-6):.6g}")


# ---------------------------------------------------------------------------------------------
# Shared pieces


def _scenario_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="a scenario file or a bundled scenario's name (default: report-task3); see 'arm-plan scenarios'")


def _robot_option(parser: argparse.ArgumentParser, none_allowed: bool) -> None:
    extra = "; 'none' plans for a point end-effector" if none_allowed else ""
    parser.add_argument("--robot", metavar="URDF", default=None,
                        help=f"a URDF file or a bundled URDF's name, instead of the scenario's robot{extra}")


def _plan_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--plan", metavar="PLAN.json", default=None,
                        help="use a saved plan (arm-plan plan --out) instead of planning; excludes SCENARIO, --mode and --robot")


def _load(args: argparse.Namespace) -> Scenario:
    from .scenario import load_scenario

    return load_scenario(args.scenario)


def _arm_for(scenario: Scenario, robot: str | None) -> Arm | None:
    from .robot import Arm

    reference = scenario.robot if robot is None else robot
    if reference is None or reference == "none":
        return None
    return Arm(reference)


def _check_outputs(*outputs: Output | None, args: argparse.Namespace | None = None) -> None:
    """Check the outputs before any work; none may overwrite SCENARIO or --plan."""
    from .files import check_outputs

    inputs = {} if args is None else {"SCENARIO": getattr(args, "scenario", None), "--plan": getattr(args, "plan", None)}
    check_outputs(outputs, inputs)


def _output(option: str, path: str | None, stdout: bool = False, kind: str = "file") -> Output | None:
    from .files import Output

    if path is None:
        return None
    return Output(option, path, "folder" if kind == "folder" else "file", stdout)


def _info(*outputs: Output | None) -> TextIO:
    """Where human-readable lines go: stderr when an output is stdout, else stdout."""
    return sys.stderr if any(o is not None and o.reaches_stdout for o in outputs) else sys.stdout


def _say(stream: TextIO, text: str) -> None:
    stream.write(text + "\n")


def _wrote(stream: TextIO, output: Output | None, note: str = "") -> None:
    if output is not None and not output.reaches_stdout:
        _say(stream, f"wrote {output.path}{note}")


def _exclusive_with_plan(args: argparse.Namespace) -> None:
    if args.plan is None:
        return
    given = [name for name, value in (("SCENARIO", args.scenario), ("--mode", getattr(args, "mode", None)),
                                      ("--robot", args.robot)) if value is not None]
    if given:
        raise UsageError(f"--plan cannot be combined with {', '.join(given)}: the plan file fixes the scenario, mode and robot")


# ---------------------------------------------------------------------------------------------
# Commands


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario import bundled_scenarios

    scenarios = bundled_scenarios()
    width = max(len(name) for name in scenarios)
    for name, scenario in scenarios.items():
        print(f"{name:<{width}}  {scenario.description or scenario.name}")
    return 0


def _cmd_traj(args: argparse.Namespace) -> int:
    from .files import write_outputs
    from .planner import given_trajectory
    from .report import coefficient_table, to_json, trajectory_to_dict

    out = _output("--out", args.out, stdout=True)
    _check_outputs(out, args=args)
    info = _info(out)
    scenario = _load(args)
    trajectory, derivatives = given_trajectory(scenario)
    _say(info, f"trajectory: {scenario.name or scenario.source} (order {trajectory.order}, {len(trajectory.durations)} segments, "
               f"{trajectory.duration:g} s, mode {scenario.mode} for adjustable velocities)")
    _say(info, coefficient_table(trajectory))
    if out is not None:
        write_outputs([(out, to_json(trajectory_to_dict(scenario, trajectory, derivatives, scenario.mode)))])
        _wrote(info, out)
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from .files import write_outputs
    from .planner import PlanOptions, plan
    from .report import plan_summary, plan_to_dict, profile_csv, to_json

    out, csv = _output("--out", args.out, stdout=True), _output("--csv", args.csv, stdout=True)
    _check_outputs(out, csv, args=args)
    info = _info(out, csv)
    scenario = _load(args)
    check_samples(sum(scenario.durations), args.dt, "--dt")
    arm = _arm_for(scenario, args.robot)
    result = plan(scenario, arm, PlanOptions(mode=args.mode, margin=args.margin, shift=args.shift, check=args.check, dt=args.dt))
    from .retime import describe, retime  # dynamics hook: joint limits and retiming (design.md 6.1)

    retimed = retime(result, args.retime)
    result = retimed.plan
    _say(info, "\n".join([plan_summary(result), *describe(retimed)]))
    items: list[tuple[Output, str | bytes]] = []
    if out is not None:
        items.append((out, to_json(plan_to_dict(result))))
    if csv is not None:
        from .dynamics.output import plan_csv_columns  # dynamics hook: dq1..tau2 after min_clearance

        items.append((csv, profile_csv(result.profile, extra=plan_csv_columns(result))))
    write_outputs(items)
    _wrote(info, out)
    _wrote(info, csv)
    return 0


def _subject(args: argparse.Namespace) -> tuple[str, Trajectory, Scenario, Arm | None, list[int | None], float]:
    """What ``clearance`` examines: (label, trajectory, scenario, arm, elbows, margin)."""
    from .planner import given_trajectory

    elbow_choice: list[int | None] = [args.elbow] if args.elbow else []
    if args.plan is not None:
        from .planfile import load_plan

        saved = load_plan(args.plan)
        elbows = elbow_choice or [saved.elbow]
        return f"the saved plan {args.plan} (no planning)", saved.trajectory, saved.scenario, saved.arm, elbows, saved.margin
    scenario = _load(args)
    arm = _arm_for(scenario, args.robot)
    trajectory, _ = given_trajectory(scenario)
    elbows = [None] if arm is None else (elbow_choice or [1, -1])
    return "the waypoints as given (no planning)", trajectory, scenario, arm, elbows, scenario.margin


def _cmd_clearance(args: argparse.Namespace) -> int:
    from .certify import Certification, certify
    from .clearance import ClearanceEngine, ClearanceProfile
    from .errors import UnreachableError
    from .files import write_outputs
    from .report import profile_csv, profile_summary

    _exclusive_with_plan(args)
    csv = _output("--csv", args.csv, stdout=True)
    _check_outputs(csv, args=args)
    info = _info(csv)
    what, trajectory, scenario, arm, elbows, margin = _subject(args)
    check_samples(trajectory.duration, args.dt, "--dt")
    engine = ClearanceEngine(scenario.obstacles, arm)
    if arm is None:
        elbows = [None]
    profiles: dict[str, ClearanceProfile | str] = {}
    certified: dict[str, Certification | str | None] = {}
    failures: list[str] = []
    for elbow in elbows:
        label = "point end-effector" if elbow is None else f"elbow {elbow:+d}"
        try:
            profiles[label] = engine.profile(trajectory, args.dt, elbow)
        except UnreachableError as exc:
            profiles[label] = f"unreachable: {exc}"
            failures.append(str(exc))
            continue
        if not scenario.obstacles:
            certified[label] = None
            continue
        try:
            certified[label] = certify(engine, trajectory, elbow, margin, tightness=1e-4)
        except UnreachableError as exc:
            certified[label] = f"unreachable between samples: {exc}"
    if len(failures) == len(elbows):
        raise UnreachableError(failures[0])
    _say(info, f"clearance of {what}, sampled every {args.dt:g} s; certified over the whole continuous trajectory:")
    _say(info, profile_summary(profiles, margin, certified))
    if csv is not None:
        usable = {k: v for k, v in profiles.items() if isinstance(v, ClearanceProfile)}
        label, chosen = max(usable.items(), key=lambda item: item[1].min_clearance)
        write_outputs([(csv, profile_csv(chosen))])
        _wrote(info, csv, f" ({label})")
    return 0


def _plan_for_view(args: argparse.Namespace) -> Plan:
    """The plan a viewer shows: the saved one (--plan), or planned now."""
    _exclusive_with_plan(args)
    if args.plan is not None:
        from .planfile import load_plan

        return load_plan(args.plan)
    from .planner import PlanOptions, plan

    scenario = _load(args)
    check_samples(sum(scenario.durations), DEFAULT_DT, "the profile's sampling period")
    return plan(scenario, _arm_for(scenario, args.robot), PlanOptions(mode=args.mode))


def _cmd_plot(args: argparse.Namespace) -> int:
    from .viz.plots import plot_plan

    folder = _output("--out-dir", args.out_dir, kind="folder")
    _check_outputs(folder, args=args)
    for path in plot_plan(_plan_for_view(args), args.out_dir):
        print(f"wrote {path}")
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from .viz.animation import animate_plan, check_fps, frame_rate, frame_times_count

    check_fps(args.fps)
    out = _output("--out", args.out)
    _check_outputs(out, args=args)
    view = _plan_for_view(args)
    frame_times_count(view.trajectory.duration, args.fps)  # refuses too many frames before rendering
    effective = frame_rate(args.fps)
    note = "" if effective == args.fps else f" (--fps {args.fps:g} -> {effective:g}: GIF frame delays are whole 1/100 s, at least 2/100 s)"
    print(f"wrote {animate_plan(view, args.out, fps=args.fps)} at {effective:g} fps{note}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from .viz.meshcat_view import show_plan

    html = _output("--html", args.html)
    _check_outputs(html, args=args)
    written = show_plan(_plan_for_view(args), html=args.html, out=sys.stdout)
    if written is not None:
        print(f"wrote {written}")
    return 0


def _cmd_make_urdf(args: argparse.Namespace) -> int:
    from .robot import Arm
    from .urdf_builder import make_two_link_urdf

    _check_outputs(_output("--out", args.out))
    path = make_two_link_urdf(args.out, args.l1, args.l2, args.radius, mass=args.mass, density=args.density, inertia=args.inertia,
                              velocity_limit=args.velocity_limit, effort_limit=args.effort_limit)
    arm = Arm(path)
    masses = ", ".join(f"{arm.model.inertias[j].mass:g}" for j in (1, 2))
    print(f"wrote {path}: L1 = {arm.link_lengths[0]:g} m, L2 = {arm.link_lengths[1]:g} m, capsule radii {arm.link_radii} m, "
          f"masses {masses} kg ({args.inertia} inertia)")
    return 0


# ---------------------------------------------------------------------------------------------
# Parser


def _planning_options(parser: argparse.ArgumentParser, saved: bool = False) -> None:
    """SCENARIO, --mode and --robot: what every command that plans takes (and --plan for viewers)."""
    _scenario_argument(parser)
    parser.add_argument("--mode", choices=("straight", "smooth"),
                        help="velocity mode for adjustable velocities (default: the scenario's)")
    _robot_option(parser, none_allowed=True)
    if saved:
        _plan_option(parser)


def _dt_option(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--dt", type=float, default=DEFAULT_DT,
                        help=f"{what} in seconds (default 0.001; at most 2,000,000 samples)")


def _add_commands(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("plan", help="insert via points around obstacles and print the clear plan",
                       description="Plan the scenario: via points around obstacles, the shortest clear trajectory. "
                                   "Exit 3 when the problem is valid but no feasible plan exists.")
    _planning_options(p)
    p.add_argument("--margin", type=float, help="clearance to exceed in metres (default: the scenario's)")
    p.add_argument("--shift", choices=("optimal", "bisect", "seed"), default="optimal",
                   help="optimal: shortest certified-clear placement of the via points (default); "
                        "bisect: smallest common outward shift to 1e-6 m; seed: steps of R/50 (the report)")
    p.add_argument("--check", choices=("certified", "sampled"), default="certified",
                   help="certified: clear means a lower bound valid between samples exceeds the margin (default); "
                        "sampled: samples every --dt, local minima refined (not certified)")
    _dt_option(p, "clearance sampling period")
    p.add_argument("--out", metavar="PLAN.json", help="write the plan JSON (lossless, schema_version 2); '-' for stdout")
    p.add_argument("--csv", metavar="C.csv", help="write the clearance profile CSV; '-' for stdout")
    p.add_argument("--retime", choices=("none", "uniform", "segments"), default="none",
                   help="fit the timing to the joint limits: uniform scales every duration by one factor, segments "
                        "chooses each segment's duration (default none: report the limits only)")
    p.set_defaults(run=_cmd_plan)

    p = sub.add_parser("traj", help="the trajectory through the waypoints as given, coefficients in the report's layout",
                       description="No planning: the piecewise polynomial through the waypoints as given.")
    _scenario_argument(p)
    p.add_argument("--out", metavar="TRAJ.json", help="write the trajectory in the plan JSON shape; '-' for stdout")
    p.set_defaults(run=_cmd_traj)

    p = sub.add_parser("clearance", help="clearance of the waypoints as given (or a saved plan), per body, sampled and certified",
                       description="No planning: clearance of every body along the trajectory through the waypoints as given "
                                   "(or of a saved plan with --plan), sampled every --dt and certified per elbow.")
    _scenario_argument(p)
    _robot_option(p, none_allowed=True)
    _plan_option(p)
    p.add_argument("--elbow", type=int, choices=(1, -1), help="one elbow sign (default: both side by side; with --plan the plan's)")
    _dt_option(p, "sampling period")
    p.add_argument("--csv", metavar="C.csv", help="write the clearance CSV (with both elbows, the clearer one); '-' for stdout")
    p.set_defaults(run=_cmd_clearance)

    p = sub.add_parser("plot", help="PNG figures of the plan", description="Plan (or load --plan), then write PNG figures: "
                       "positions, velocities, the x-y path with obstacles, tangents and the arm, clearance (only with "
                       "obstacles), joints (only for an arm).")
    _planning_options(p, saved=True)
    p.add_argument("--out-dir", default="figures", help="folder for the PNG files, created if missing (default: figures)")
    p.set_defaults(run=_cmd_plot)

    p = sub.add_parser("animate", help="a GIF of the arm following the plan",
                       description="Plan (or load --plan), then write a GIF of the arm with its trail and a clearance readout.")
    _planning_options(p, saved=True)
    p.add_argument("--out", default="arm.gif", help="the GIF to write (default: arm.gif)")
    p.add_argument("--fps", type=float, default=10.0,
                   help="frames per second, in (0, 100]; rounded to 100/n (whole 1/100 s delays), at most 50 (default 10)")
    p.set_defaults(run=_cmd_animate)

    p = sub.add_parser("show", help="the plan in meshcat, live or as a self-contained HTML page",
                       description="Plan (or load --plan), then show it in meshcat: live until Ctrl-C, or with --html write "
                                   "a page and exit.")
    _planning_options(p, saved=True)
    p.add_argument("--html", metavar="SCENE.html", help="write a self-contained page instead of serving live")
    p.set_defaults(run=_cmd_show)

    p = sub.add_parser("make-urdf", help="write a two-link URDF with capsule collisions",
                       description="Write a planar two-link URDF (yourdfpy) and check it loads in Pinocchio with capsules.")
    p.add_argument("--l1", type=float, required=True, help="first link length in metres")
    p.add_argument("--l2", type=float, required=True, help="second link length in metres")
    p.add_argument("--radius", type=float, default=0.0,
                   help="collision capsule radius in metres (default 0, the report's line skeleton; Drake needs > 0)")
    weight = p.add_mutually_exclusive_group()
    weight.add_argument("--mass", type=float, help="mass of each link in kg (default 1)")
    weight.add_argument("--density", type=float, help="density in kg/m^3 of the cylinder of the collision radius (needs --radius > 0)")
    p.add_argument("--inertia", choices=("rod", "cylinder"), default="rod",
                   help="each link's inertia: a uniform rod (default) or a solid cylinder of the collision radius")
    p.add_argument("--velocity-limit", type=float, default=10.0, help="joint speed limit in rad/s (default 10)")
    p.add_argument("--effort-limit", type=float, default=100.0, help="joint torque limit in N m (default 100)")
    p.add_argument("--out", required=True, metavar="FILE.urdf", help="where to write the URDF")
    p.set_defaults(run=_cmd_make_urdf)

    from .sweeps.command import add_sweep_command

    add_sweep_command(sub)

    p = sub.add_parser("scenarios", help="list the bundled scenarios", description="List the bundled scenarios.")
    p.set_defaults(run=_cmd_scenarios)


EPILOG = ("exit codes: 0 success; 2 bad input (scenario, URDF, option, plan file, output path); 3 a valid problem "
          "with no feasible plan; 130 interrupted; 1 a bug. Errors are one line 'error: ...' on stderr. Outputs are "
          "checked before any work and written all-or-nothing; '-' is stdout for JSON and CSV.")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``arm-plan``."""
    from . import __version__

    parser = _Parser(prog="arm-plan", description="Plan trajectories of a planar two-link arm around circular obstacles.",
                     epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"arm-plan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    _add_commands(sub)
    return parser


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
    """Run ``arm-plan``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "dt", None) is not None and not (args.dt > 0 and args.dt < float("inf")):
        parser.error(f"--dt must be a finite number of seconds > 0, got {args.dt}")
    run: Callable[[argparse.Namespace], int] = args.run
    with warnings.catch_warnings():
        if not sys.warnoptions:  # `python -W ...` still shows what was asked for
            warnings.simplefilter("ignore")
        return _run(run, args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
