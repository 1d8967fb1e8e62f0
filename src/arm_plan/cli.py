"""The ``arm-plan`` command line: argument parsing and error handling only.

Exit codes: 0 success; 2 bad input (scenario, URDF, option, output path); 3 a valid problem with
no feasible plan; either with one line ``error: ...`` on stderr and no traceback; 1 only for a bug. SCENARIO is a path or a bundled scenario's name; with none,
the report's Task 3.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable, Sequence

from .errors import ArmPlanError

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {self.prog}: {message} (see --help)\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _scenario_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="a scenario file or a bundled scenario's name (default: report-task3); see 'arm-plan scenarios'")


def _robot_option(parser: argparse.ArgumentParser, none_allowed: bool) -> None:
    extra = "; 'none' plans for a point end-effector" if none_allowed else ""
    parser.add_argument("--robot", metavar="URDF", default=None,
                        help=f"a URDF file or a bundled URDF's name, instead of the scenario's robot{extra}")


def _load(args: argparse.Namespace):  # noqa: ANN202 - internal
    from .scenario import load_scenario

    return load_scenario(args.scenario)


def _arm_for(scenario, robot: str | None):  # noqa: ANN001, ANN202 - internal
    from .robot import Arm

    reference = scenario.robot if robot is None else robot
    if reference is None or reference == "none":
        return None
    return Arm(reference)


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario import bundled_scenarios

    scenarios = bundled_scenarios()
    width = max(len(name) for name in scenarios)
    for name, scenario in scenarios.items():
        print(f"{name:<{width}}  {scenario.description or scenario.name}")
    return 0


def _cmd_traj(args: argparse.Namespace) -> int:
    from .planner import given_trajectory
    from .report import coefficient_table, trajectory_to_dict, write_json

    scenario = _load(args)
    trajectory, derivatives = given_trajectory(scenario)
    print(f"trajectory: {scenario.name or scenario.source} (order {trajectory.order}, {len(trajectory.durations)} segments, "
          f"{trajectory.duration:g} s, mode {scenario.mode} for adjustable velocities)")
    print(coefficient_table(trajectory))
    if args.out:
        write_json(args.out, trajectory_to_dict(scenario, trajectory, derivatives, scenario.mode))
        print(f"wrote {args.out}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from .planner import PlanOptions, plan
    from .report import plan_summary, plan_to_dict, write_json

    scenario = _load(args)
    arm = _arm_for(scenario, args.robot)
    result = plan(scenario, arm, PlanOptions(mode=args.mode, margin=args.margin, shift=args.shift, check=args.check, dt=args.dt))
    from .retime import describe, retime  # dynamics hook: joint limits and retiming (design.md 6.1)
    retimed = retime(result, args.retime)
    result = retimed.plan
    print("\n".join([plan_summary(result), *describe(retimed)]))
    if args.out:
        write_json(args.out, plan_to_dict(result))
        print(f"wrote {args.out}")
    if args.csv:
        from .dynamics.output import write_joint_csv  # dynamics hook: the clearance CSV gains dq1..tau2

        write_joint_csv(args.csv, result)
        print(f"wrote {args.csv}")
    return 0


def _cmd_clearance(args: argparse.Namespace) -> int:
    from .clearance import ClearanceEngine, ClearanceProfile
    from .errors import UnreachableError
    from .planner import given_trajectory
    from .report import profile_summary, write_csv

    scenario = _load(args)
    arm = _arm_for(scenario, args.robot)
    trajectory, _ = given_trajectory(scenario)
    engine = ClearanceEngine(scenario.obstacles, arm)
    elbows: list[int | None] = [None] if arm is None else ([args.elbow] if args.elbow else [1, -1])
    profiles: dict[str, ClearanceProfile | str] = {}
    failures: list[str] = []
    for elbow in elbows:
        label = "point end-effector" if elbow is None else f"elbow {elbow:+d}"
        try:
            profiles[label] = engine.profile(trajectory, args.dt, elbow)
        except UnreachableError as exc:
            profiles[label] = f"unreachable: {exc}"
            failures.append(str(exc))
    if len(failures) == len(elbows):
        raise UnreachableError(failures[0])
    print(f"clearance of the waypoints as given (no planning), sampled every {args.dt:g} s:")
    print(profile_summary(profiles, scenario.margin))
    if args.csv:
        usable = {k: v for k, v in profiles.items() if isinstance(v, ClearanceProfile)}
        label, chosen = max(usable.items(), key=lambda item: item[1].min_clearance)
        write_csv(args.csv, chosen)
        print(f"wrote {args.csv} ({label})")
    return 0


def _plan_for_view(args: argparse.Namespace):  # noqa: ANN202 - internal
    from .planner import PlanOptions, plan

    scenario = _load(args)
    return plan(scenario, _arm_for(scenario, args.robot), PlanOptions(mode=args.mode))


def _cmd_plot(args: argparse.Namespace) -> int:
    from .viz.plots import plot_plan

    for path in plot_plan(_plan_for_view(args), args.out_dir):
        print(f"wrote {path}")
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from .viz.animation import animate_plan

    print(f"wrote {animate_plan(_plan_for_view(args), args.out, fps=args.fps)}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from .viz.meshcat_view import show_plan

    written = show_plan(_plan_for_view(args), html=args.html, out=sys.stdout)
    if written is not None:
        print(f"wrote {written}")
    return 0


def _planning_options(parser: argparse.ArgumentParser) -> None:
    """SCENARIO, --mode and --robot: what every command that plans takes."""
    _scenario_argument(parser)
    parser.add_argument("--mode", choices=("straight", "smooth"),
                        help="velocity mode for adjustable velocities (default: the scenario's)")
    _robot_option(parser, none_allowed=True)


def _cmd_make_urdf(args: argparse.Namespace) -> int:
    from .robot import Arm
    from .urdf_builder import make_two_link_urdf

    path = make_two_link_urdf(args.out, args.l1, args.l2, args.radius, mass=args.mass, density=args.density, inertia=args.inertia,
                              velocity_limit=args.velocity_limit, effort_limit=args.effort_limit)
    arm = Arm(path)
    masses = ", ".join(f"{arm.model.inertias[j].mass:g}" for j in (1, 2))
    print(f"wrote {path}: L1 = {arm.link_lengths[0]:g} m, L2 = {arm.link_lengths[1]:g} m, capsule radii {arm.link_radii} m, "
          f"masses {masses} kg ({args.inertia} inertia)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``arm-plan``."""
    parser = _Parser(prog="arm-plan", description="Plan trajectories of a planar two-link arm around circular obstacles.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"arm-plan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("plan", help="insert via points around obstacles and print the clear plan",
                       description="Plan the scenario: via points around obstacles, the shortest clear trajectory.")
    _planning_options(p)
    p.add_argument("--margin", type=float, help="clearance to exceed in metres (default: the scenario's)")
    p.add_argument("--shift", choices=("optimal", "bisect", "seed"), default="optimal",
                   help="optimal: shortest certified-clear placement of the via points (default); bisect: smallest common outward shift to 1e-6 m; seed: steps of R/50 (the report)")
    p.add_argument("--check", choices=("certified", "sampled"), default="certified",
                   help="certified: clear means a lower bound valid between samples exceeds the margin (default); "
                        "sampled: samples every --dt, local minima refined")
    p.add_argument("--dt", type=float, default=1e-3, help="clearance sampling period in seconds (default 0.001)")
    p.add_argument("--out", metavar="PLAN.json", help="write the plan JSON")
    p.add_argument("--csv", metavar="C.csv", help="write the clearance profile CSV")
    p.add_argument("--retime", choices=("none", "uniform", "segments"), default="none",
                   help="fit the timing to the joint limits: uniform scales every duration by one factor, segments "
                        "chooses each segment's duration (default none: report the limits only)")
    p.set_defaults(run=_cmd_plan)

    p = sub.add_parser("traj", help="the trajectory through the waypoints as given, coefficients in the report's layout",
                       description="No planning: the piecewise polynomial through the waypoints as given.")
    _scenario_argument(p)
    p.add_argument("--out", metavar="TRAJ.json", help="write the trajectory in the plan JSON shape")
    p.set_defaults(run=_cmd_traj)

    p = sub.add_parser("clearance", help="clearance of the waypoints as given, per body, both elbows",
                       description="No planning: clearance of every body along the trajectory through the waypoints as given.")
    _scenario_argument(p)
    _robot_option(p, none_allowed=True)
    p.add_argument("--elbow", type=int, choices=(1, -1), help="one elbow sign (default: both side by side)")
    p.add_argument("--dt", type=float, default=1e-3, help="sampling period in seconds (default 0.001)")
    p.add_argument("--csv", metavar="C.csv", help="write the clearance CSV (with both elbows, the clearer one)")
    p.set_defaults(run=_cmd_clearance)

    p = sub.add_parser("plot", help="PNG figures of the plan", description="Plan, then write PNG figures: positions, "
                       "velocities, the x-y path with obstacles, tangents and the arm, clearance, joints.")
    _planning_options(p)
    p.add_argument("--out-dir", default="figures", help="folder for the PNG files (default: figures)")
    p.set_defaults(run=_cmd_plot)

    p = sub.add_parser("animate", help="a GIF of the arm following the plan",
                       description="Plan, then write a GIF of the arm with its trail and a clearance readout.")
    _planning_options(p)
    p.add_argument("--out", default="arm.gif", help="the GIF to write (default: arm.gif)")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    p.set_defaults(run=_cmd_animate)

    p = sub.add_parser("show", help="the plan in meshcat, live or as a self-contained HTML page",
                       description="Plan, then show it in meshcat: live until Ctrl-C, or with --html write a page and exit.")
    _planning_options(p)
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``arm-plan``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "dt", None) is not None and not (args.dt > 0 and args.dt < float("inf")):
        parser.error(f"--dt must be a finite number of seconds > 0, got {args.dt}")
    run: Callable[[argparse.Namespace], int] = args.run
    try:
        return run(args)
    except ArmPlanError as exc:
        message = " ".join(str(exc).split())
        sys.stderr.write(f"error: {message}\n")
        return exc.exit_code
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
