"""The ``arm-plan`` command line: each command's run function and the error handling (the parser's
declarations are in :mod:`arm_plan.cli.parser`).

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
import math
import os
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, TextIO

from arm_plan.cli.parser import DEFAULT_DT
from arm_plan.errors import ArmPlanError

if TYPE_CHECKING:
    from arm_plan.output_files import Output
    from arm_plan.planner import Plan
    from arm_plan.robot.arm import Arm
    from arm_plan.robot.motion import FreeDirections
    from arm_plan.scenario import Scenario
    from arm_plan.trajectory.polynomial import Trajectory

EXIT_INTERRUPTED = 130


class UsageError(ArmPlanError, ValueError):
    """Options that do not go together, or a value out of bounds (exit code 2)."""


def max_samples() -> int:
    """Most samples any command may make (:data:`arm_plan.trajectory.polynomial.MAX_SAMPLES`, 2,000,000)."""
    from arm_plan.trajectory.polynomial import MAX_SAMPLES

    return MAX_SAMPLES


def check_samples(duration: float, dt: float, option: str | None, given: bool = True) -> None:
    """Refuse a sampling period that would make more than :func:`max_samples` samples (counted
    like :meth:`arm_plan.trajectory.polynomial.Trajectory.sample_times`), before any work.

    Args:
        duration: the trajectory's total time, seconds.
        dt: the sampling period, seconds.
        option: the option that sets ``dt`` (``"--dt"``), or None when ``dt`` is a fixed default
            the user cannot change here: the message then blames the durations.
        given: False when ``option`` was not given (its default): the message blames the
            durations first and says which ``option`` would do.

    Raises:
        UsageError: naming the option (or the durations), the count and the limit.
    """
    ratio = duration / dt
    limit = max_samples()
    if not math.isfinite(ratio) or math.ceil(ratio - 1e-9) + 1 > limit:
        if not math.isfinite(ratio):
            count = "infinitely many"
        else:  # a 301-digit count is written 8e+300, not in full
            samples = math.ceil(ratio - 1e-9) + 1
            count = f"{samples:,}" if samples < 10**21 else f"{float(samples):.3g}"
        if option is not None and not given:
            raise UsageError(
                f"the scenario's durations (total {duration:g} s) at the default {option} {dt:g} s make {count} samples, "
                f"more than the limit {limit:,}: shorten the durations, or give {option} >= {duration / (limit - 1) * (1 + 1e-6):.6g}"
            )
        if option is None:
            raise UsageError(
                f"the scenario's durations (total {duration:g} s) make {count} samples of its {dt:g} s clearance "
                f"profile, more than the limit {limit:,}: give durations of at most {dt * (limit - 1):g} s in total"
            )
        raise UsageError(
            f"{option} {dt:g} s over {duration:g} s makes {count} samples, more than the limit {limit:,}; "
            f"use {option} >= {duration / (limit - 1) * (1 + 1e-6):.6g}"
        )


def _dt_given(args: argparse.Namespace) -> bool:
    """True when the user gave ``--dt`` (else a sample-count message blames the durations)."""
    return any(a == "--dt" or a.startswith("--dt=") for a in getattr(args, "given_options", ()))


# ---------------------------------------------------------------------------------------------
# Shared pieces


def _load(args: argparse.Namespace) -> Scenario:
    from arm_plan.io.scenario_file import load_scenario

    return load_scenario(args.scenario)


def _arm_for(scenario: Scenario, robot: str | None) -> Arm | None:
    from arm_plan.robot.arm import Arm

    reference = scenario.robot if robot is None else robot
    if reference is None or reference == "none":
        return None
    return Arm(reference)


def _check_outputs(*outputs: Output | None, args: argparse.Namespace | None = None) -> None:
    """Check the outputs before any work; none may overwrite SCENARIO or --plan."""
    from arm_plan.output_files import check_outputs

    inputs = {} if args is None else {"SCENARIO": getattr(args, "scenario", None), "--plan": getattr(args, "plan", None)}
    check_outputs(outputs, inputs)


def _output(option: str, path: str | None, stdout: bool = False, kind: str = "file") -> Output | None:
    from arm_plan.output_files import Output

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
    given = [
        name
        for name, value in (("SCENARIO", args.scenario), ("--mode", getattr(args, "mode", None)), ("--robot", args.robot))
        if value is not None
    ]
    if given:
        raise UsageError(f"--plan cannot be combined with {', '.join(given)}: the plan file fixes the scenario, mode and robot")


# ---------------------------------------------------------------------------------------------
# Commands


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from arm_plan.io.scenario_file import bundled_scenarios

    scenarios = bundled_scenarios()
    width = max(len(name) for name in scenarios)
    for name, scenario in scenarios.items():
        print(f"{name:<{width}}  {scenario.description or scenario.name}")
    return 0


def _cmd_traj(args: argparse.Namespace) -> int:
    from arm_plan.io.plan_outputs import coefficient_table, to_json, trajectory_to_dict
    from arm_plan.output_files import write_outputs
    from arm_plan.planner import given_trajectory

    out = _output("--out", args.out, stdout=True)
    _check_outputs(out, args=args)
    info = _info(out)
    scenario = _load(args)
    if scenario.oriented:  # an orientation needs an arm of 3 or more joints: the scenario's robot is checked
        from arm_plan.planner.orientation import require_orientable

        require_orientable(scenario, _arm_for(scenario, None))
    trajectory, derivatives = given_trajectory(scenario)
    _say(
        info,
        f"trajectory: {scenario.name or scenario.source} (order {trajectory.order}, {len(trajectory.durations)} segments, "
        f"{trajectory.duration:g} s, mode {scenario.mode} for adjustable velocities)",
    )
    _say(info, coefficient_table(trajectory))
    if out is not None:
        write_outputs([(out, to_json(trajectory_to_dict(scenario, trajectory, derivatives, scenario.mode)))])
        _wrote(info, out)
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from arm_plan.io.plan_outputs import plan_summary, plan_to_dict, profile_csv, to_json
    from arm_plan.output_files import write_outputs
    from arm_plan.planner import PlanOptions, plan

    out, csv = _output("--out", args.out, stdout=True), _output("--csv", args.csv, stdout=True)
    _check_outputs(out, csv, args=args)
    info = _info(out, csv)
    scenario = _load(args)
    check_samples(sum(scenario.durations), args.dt, "--dt", _dt_given(args))
    arm = _arm_for(scenario, args.robot)
    if arm is not None:  # one [limits] number per joint of this arm: say so before planning (exit 2)
        from arm_plan.dynamics.peaks import resolve_limits

        resolve_limits(arm, scenario.limits)
    result = plan(
        scenario,
        arm,
        PlanOptions(mode=args.mode, margin=args.margin, shift=args.shift, check=args.check, dt=args.dt, objective=args.objective),
    )
    from arm_plan.retime.scaling import describe, retime  # dynamics hook: joint limits and retiming (design.md 6.1)

    retimed = retime(result, args.retime)
    result = retimed.plan
    _say(info, "\n".join([plan_summary(result), *describe(retimed)]))
    items: list[tuple[Output, str | bytes]] = []
    if out is not None:
        items.append((out, to_json(plan_to_dict(result))))
    if csv is not None:
        from arm_plan.io.joint_outputs import plan_csv_columns

        items.append((csv, profile_csv(result.profile, extra=plan_csv_columns(result))))
    write_outputs(items)
    _wrote(info, out)
    _wrote(info, csv)
    return 0


def _subject(
    args: argparse.Namespace,
) -> tuple[str, Trajectory, Scenario, Arm | None, list[int | None], float, FreeDirections | None]:
    """What ``clearance`` examines: (label, trajectory, scenario, arm, elbows, margin, the free
    directions of links 3..N of a saved plan of an arm of 3 or more joints)."""
    from arm_plan.planner import given_trajectory

    elbow_choice: list[int | None] = [args.elbow] if args.elbow else []
    if args.plan is not None:
        from arm_plan.io.plan_file import load_plan

        saved = load_plan(args.plan)
        elbows = elbow_choice or [saved.elbow]
        return f"the saved plan {args.plan} (no planning)", saved.trajectory, saved.scenario, saved.arm, elbows, saved.margin, saved.free
    scenario = _load(args)
    arm = _arm_for(scenario, args.robot)
    from arm_plan.planner.orientation import require_orientable

    require_orientable(scenario, arm)
    if arm is not None and arm.dof >= 3:
        from arm_plan.robot.planar import free_links

        raise UsageError(
            f"clearance of the waypoints as given is for a point or two joints; the {arm.dof}-joint arm needs the "
            f"directions of {free_links(arm.dof)}, which a plan chooses: arm-plan plan --out plan.json, then clearance --plan plan.json"
        )
    trajectory, _ = given_trajectory(scenario)
    elbows = [None] if arm is None else (elbow_choice or [1, -1])
    return "the waypoints as given (no planning)", trajectory, scenario, arm, elbows, scenario.margin, None


def _cmd_clearance(args: argparse.Namespace) -> int:
    from arm_plan.clearance.certify import Certification, certify
    from arm_plan.clearance.chain_certify import certify_motion
    from arm_plan.clearance.engine import ClearanceEngine, ClearanceProfile
    from arm_plan.errors import UnreachableError
    from arm_plan.io.plan_outputs import profile_csv, profile_summary
    from arm_plan.output_files import write_outputs
    from arm_plan.planner.result import with_motion_turns
    from arm_plan.robot.motion import ArmMotion

    _exclusive_with_plan(args)
    csv = _output("--csv", args.csv, stdout=True)
    _check_outputs(csv, args=args)
    info = _info(csv)
    what, trajectory, scenario, arm, elbows, margin, free = _subject(args)
    check_samples(trajectory.duration, args.dt, "--dt", _dt_given(args))
    engine = ClearanceEngine(scenario.obstacles, arm)
    if arm is None:
        elbows = [None]
    profiles: dict[str, ClearanceProfile | str] = {}
    certified: dict[str, Certification | str | None] = {}
    failures: list[str] = []
    for elbow in elbows:
        label = "point end-effector" if elbow is None else f"elbow {elbow:+d}"
        try:
            if free is None:
                profiles[label] = engine.profile(trajectory, args.dt, elbow)
            else:  # the saved plan's free directions, in the trajectory's time
                times = trajectory.sample_times(args.dt)
                profile = engine.profile_at(times, trajectory.position(times), elbow, free.at(times))
                if arm is not None and elbow in (1, -1):  # the joint angles with the motion's own whole turns
                    profile = with_motion_turns(profile, ArmMotion(arm, trajectory, 1 if elbow == 1 else -1, free))
                profiles[label] = profile
        except UnreachableError as exc:
            profiles[label] = f"unreachable: {exc}"
            failures.append(str(exc))
            continue
        if not scenario.obstacles:
            certified[label] = None
            continue
        try:
            if free is not None and arm is not None and elbow in (1, -1):
                motion = ArmMotion(arm, trajectory, 1 if elbow == 1 else -1, free)
                certified[label] = certify_motion(engine, motion, margin, tightness=1e-4)
            else:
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
    _clear_or_exit_3(profiles, certified, margin)
    return 0


def _clear_or_exit_3(profiles: Mapping[str, object], certified: Mapping[str, object], margin: float) -> None:
    """``clearance`` exits 0 when some elbow (or the point) is clear - certified clear, or with no
    obstacle at all - and 3 otherwise, the line saying each one's smallest clearance.

    Raises:
        InfeasibleError: no examined elbow is certified clear (exit code 3).
    """
    from arm_plan.clearance.certify import Certification
    from arm_plan.clearance.engine import ClearanceProfile
    from arm_plan.errors import InfeasibleError

    reasons = []
    for label, profile in profiles.items():
        if not isinstance(profile, ClearanceProfile):
            reasons.append(f"{label} unreachable")
            continue
        verdict = certified.get(label)
        if verdict is None or (isinstance(verdict, Certification) and verdict.is_clear):
            return
        worst = profile.worst
        smallest = "" if worst is None else f" (min {worst.clearance:+.6g} m, {worst.body}, t = {worst.time:.3f} s)"
        state = verdict.status if isinstance(verdict, Certification) else "not certified"
        reasons.append(f"{label} {'NOT clear' if state == 'collision' else state}{smallest}")
    raise InfeasibleError(f"the trajectory is not clear at margin {margin:g} m: {'; '.join(reasons)}")


def _plan_for_view(args: argparse.Namespace) -> Plan:
    """The plan a viewer shows: the saved one (--plan), or planned now."""
    _exclusive_with_plan(args)
    if args.plan is not None:
        from arm_plan.io.plan_file import load_plan

        return load_plan(args.plan)
    from arm_plan.planner import PlanOptions, plan

    scenario = _load(args)
    check_samples(sum(scenario.durations), DEFAULT_DT, None)
    return plan(scenario, _arm_for(scenario, args.robot), PlanOptions(mode=args.mode))


def _cmd_plot(args: argparse.Namespace) -> int:
    from arm_plan.viz.plots import plot_plan

    folder = _output("--out-dir", args.out_dir, kind="folder")
    _check_outputs(folder, args=args)
    for path in plot_plan(_plan_for_view(args), args.out_dir):
        print(f"wrote {path}")
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from arm_plan.viz.animation import animate_plan, check_fps, frame_rate, frame_times_count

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
    from arm_plan.viz.meshcat_view import show_plan

    html = _output("--html", args.html)
    _check_outputs(html, args=args)
    written = show_plan(_plan_for_view(args), html=args.html, out=sys.stdout)
    if written is not None:
        print(f"wrote {written}")
    return 0


def _make_urdf_lengths(args: argparse.Namespace) -> tuple[float, ...] | None:
    """The link lengths of ``make-urdf`` (metres) from ``--lengths``, or None for ``--l1``/``--l2``.

    Raises:
        UsageError: ``--lengths`` with ``--l1`` or ``--l2``, one of ``--l1``/``--l2`` alone, neither
            form, or a ``--lengths`` item that is not a number.
    """
    pair = [option for option, value in (("--l1", args.l1), ("--l2", args.l2)) if value is not None]
    if args.lengths is not None:
        if pair:
            raise UsageError(f"--lengths excludes {' and '.join(pair)}: give the lengths one way")
        lengths = []
        for item in args.lengths.split(","):
            try:
                lengths.append(float(item))
            except ValueError:
                message = f"--lengths must be link lengths in metres separated by commas, got {item.strip()!r} in {args.lengths!r}"
                raise UsageError(message) from None
        return tuple(lengths)
    if len(pair) == 1:
        other = "--l2" if pair[0] == "--l1" else "--l1"
        raise UsageError(f"{pair[0]} needs {other} (or give every length with --lengths)")
    if not pair:
        raise UsageError("make-urdf needs the link lengths: --lengths L1,L2,... (2 to 8 links) or --l1 and --l2")
    return None


def _cmd_make_urdf(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from arm_plan.errors import RobotError
    from arm_plan.output_files import write_outputs
    from arm_plan.robot.urdf_writer import make_serial_urdf, make_two_link_urdf, written_arm

    lengths = _make_urdf_lengths(args)
    out = _output("--out", args.out)
    assert out is not None  # --out is required
    _check_outputs(out)
    options = {
        "mass": args.mass,
        "density": args.density,
        "inertia": args.inertia,
        "velocity_limit": args.velocity_limit,
        "effort_limit": args.effort_limit,
    }
    # Built and verified in a private folder, then written by the output rules: the summary reads
    # that copy, never the target (a device or a FIFO cannot be read back).
    with tempfile.TemporaryDirectory(prefix="arm-plan-urdf.") as folder:
        staged = Path(folder) / (Path(args.out).name or "arm.urdf")
        try:
            if lengths is None:
                make_two_link_urdf(staged, args.l1, args.l2, args.radius, **options)
            else:
                make_serial_urdf(staged, lengths, args.radius, **options)
            arm = written_arm(staged)
        except RobotError as exc:  # name the file the user asked for, never the private copy
            raise RobotError(str(exc).replace(str(staged), args.out)) from None
        write_outputs([(out, staged.read_bytes())])
    masses = ", ".join(f"{m:g}" for m in arm.masses)
    if lengths is None:
        shape = f"L1 = {arm.lengths[0]:g} m, L2 = {arm.lengths[1]:g} m"
    else:
        shape = f"{len(arm.lengths)} links of {', '.join(f'{v:g}' for v in arm.lengths)} m"
    print(f"wrote {args.out}: {shape}, capsule radii {arm.radii} m, masses {masses} kg ({args.inertia} inertia)")
    return 0


# ---------------------------------------------------------------------------------------------
# Parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``arm-plan`` (declared in :mod:`arm_plan.cli.parser`)."""
    from arm_plan.cli.parser import build_parser as declare

    return declare(
        {
            "plan": _cmd_plan,
            "traj": _cmd_traj,
            "clearance": _cmd_clearance,
            "plot": _cmd_plot,
            "animate": _cmd_animate,
            "show": _cmd_show,
            "make-urdf": _cmd_make_urdf,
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
