"""The ``arm-plan`` commands that work on a trajectory: ``traj`` (the waypoints' polynomial),
``plan`` (plan, retime, write the plan JSON and the clearance CSV) and ``clearance`` (sampled and
certified clearance of the waypoints as given or of a saved plan; exit 3 when no elbow is clear).
Clearances in metres, times in seconds.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from typing import TYPE_CHECKING, NamedTuple

from arm_plan.cli.common import (
    UsageError,
    arm_for,
    check_command_outputs,
    check_samples,
    dt_given,
    exclusive_with_plan,
    info_stream,
    load,
    output,
    say,
    wrote,
)

if TYPE_CHECKING:
    from arm_plan.clearance.certify import Certification
    from arm_plan.clearance.engine import ClearanceEngine, ClearanceProfile
    from arm_plan.output_files import Output
    from arm_plan.robot.arm import Arm
    from arm_plan.robot.motion import FreeDirections
    from arm_plan.scenario import Scenario
    from arm_plan.trajectory.polynomial import Trajectory
    from arm_plan.trajectory.time_law import TimedPath

__all__ = ["cmd_clearance", "cmd_plan", "cmd_traj"]


def cmd_traj(args: argparse.Namespace) -> int:
    from arm_plan.io.plan_outputs import coefficient_table, to_json, trajectory_to_dict
    from arm_plan.output_files import write_outputs
    from arm_plan.planner import given_trajectory

    out = output("--out", args.out, stdout=True)
    check_command_outputs(out, args=args)
    info = info_stream(out)
    scenario = load(args)
    if scenario.oriented:  # an orientation needs an arm of 3 or more joints: the scenario's robot is checked
        from arm_plan.planner.orientation import require_orientable

        require_orientable(scenario, arm_for(scenario, None))
    trajectory, derivatives = given_trajectory(scenario)
    say(
        info,
        f"trajectory: {scenario.name or scenario.source} (order {trajectory.order}, {len(trajectory.durations)} segments, "
        f"{trajectory.duration:g} s, mode {scenario.mode} for adjustable velocities)",
    )
    say(info, coefficient_table(trajectory))
    if out is not None:
        write_outputs([(out, to_json(trajectory_to_dict(scenario, trajectory, derivatives, scenario.mode)))])
        wrote(info, out)
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    from arm_plan.io.plan_outputs import plan_summary, plan_to_dict, profile_csv, to_json
    from arm_plan.output_files import write_outputs
    from arm_plan.planner import PlanOptions, plan

    out, csv = output("--out", args.out, stdout=True), output("--csv", args.csv, stdout=True)
    check_command_outputs(out, csv, args=args)
    info = info_stream(out, csv)
    scenario = load(args)
    check_samples(sum(scenario.durations), args.dt, "--dt", dt_given(args))
    arm = arm_for(scenario, args.robot)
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
    say(info, "\n".join([plan_summary(result), *describe(retimed)]))
    items: list[tuple[Output, str | bytes]] = []
    if out is not None:
        items.append((out, to_json(plan_to_dict(result))))
    if csv is not None:
        from arm_plan.io.joint_outputs import plan_csv_columns

        items.append((csv, profile_csv(result.profile, extra=plan_csv_columns(result))))
    write_outputs(items)
    wrote(info, out)
    wrote(info, csv)
    return 0


class _Subject(NamedTuple):
    """What ``clearance`` examines."""

    label: str
    #: the executed tip motion, sampled for the profile (a saved plan's path under its time law)
    motion: Trajectory | TimedPath
    #: the path itself, certified (a time law changes when, not where: the same bound)
    path: Trajectory
    scenario: Scenario
    arm: Arm | None
    elbows: list[int | None]
    margin: float
    #: the free directions of links 3..N of a saved plan of an arm of 3 or more joints
    free: FreeDirections | None


def _subject(args: argparse.Namespace) -> _Subject:
    """What ``clearance`` examines: a saved plan (``--plan``) or the waypoints as given."""
    from arm_plan.planner import given_trajectory

    elbow_choice: list[int | None] = [args.elbow] if args.elbow else []
    if args.plan is not None:
        from arm_plan.io.plan_file import load_plan

        saved = load_plan(args.plan)
        elbows = elbow_choice or [saved.elbow]
        label = f"the saved plan {args.plan} (no planning)"
        return _Subject(label, saved.motion, saved.trajectory, saved.scenario, saved.arm, elbows, saved.margin, saved.free)
    scenario = load(args)
    arm = arm_for(scenario, args.robot)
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
    return _Subject("the waypoints as given (no planning)", trajectory, trajectory, scenario, arm, elbows, scenario.margin, None)


def _examine(
    engine: ClearanceEngine, subject: _Subject, elbow: int | None, dt: float
) -> tuple[ClearanceProfile | str, Certification | str | None]:
    """The profile every ``dt`` s of executed time and the certificate of one elbow (or the point);
    a string says why one is missing (unreachable)."""
    from arm_plan.clearance.certify import certify
    from arm_plan.clearance.chain_certify import certify_motion
    from arm_plan.errors import UnreachableError
    from arm_plan.planner.result import with_motion_turns
    from arm_plan.robot.motion import ArmMotion
    from arm_plan.trajectory.time_law import TimedPath

    chain = subject.free is not None and subject.arm is not None and elbow in (1, -1)
    joints: ArmMotion | None = None
    try:
        times = subject.motion.sample_times(dt)
        if not chain:
            profile = engine.profile_at(times, subject.motion.position(times), elbow)
        else:  # the saved plan's free directions, in executed time, and the motion's own whole turns
            assert subject.arm is not None
            joints = ArmMotion(subject.arm, subject.motion, 1 if elbow == 1 else -1, subject.free)
            profile = engine.profile_at(times, subject.motion.position(times), elbow, joints.free_at(times))
            profile = with_motion_turns(profile, joints)
    except UnreachableError as exc:
        return f"unreachable: {exc}", None
    if not subject.scenario.obstacles:
        return profile, None
    try:
        if joints is not None:
            assert subject.arm is not None  # the path's own motion: the same one without a time law
            on_path = joints if subject.motion is subject.path else ArmMotion(subject.arm, subject.path, joints.elbow, subject.free)
            certificate = certify_motion(engine, on_path, subject.margin, tightness=1e-4)
        else:
            certificate = certify(engine, subject.path, elbow, subject.margin, tightness=1e-4)
    except UnreachableError as exc:
        return profile, f"unreachable between samples: {exc}"
    if isinstance(subject.motion, TimedPath):  # the path's times, as the profile's: executed
        certificate = certificate.in_time(subject.motion.law.time_of)
    return profile, certificate


def cmd_clearance(args: argparse.Namespace) -> int:
    from arm_plan.clearance.engine import ClearanceEngine
    from arm_plan.errors import UnreachableError
    from arm_plan.io.plan_outputs import profile_csv, profile_summary
    from arm_plan.output_files import write_outputs

    exclusive_with_plan(args)
    csv = output("--csv", args.csv, stdout=True)
    check_command_outputs(csv, args=args)
    info = info_stream(csv)
    subject = _subject(args)
    check_samples(subject.motion.duration, args.dt, "--dt", dt_given(args))
    engine = ClearanceEngine(subject.scenario.obstacles, subject.arm)
    elbows = [None] if subject.arm is None else subject.elbows
    profiles: dict[str, ClearanceProfile | str] = {}
    certified: dict[str, Certification | str | None] = {}
    for elbow in elbows:
        label = "point end-effector" if elbow is None else f"elbow {elbow:+d}"
        profile, certificate = _examine(engine, subject, elbow, args.dt)
        profiles[label] = profile
        if not isinstance(profile, str):
            certified[label] = certificate
    failures = [p.removeprefix("unreachable: ") for p in profiles.values() if isinstance(p, str)]
    if len(failures) == len(elbows):
        raise UnreachableError(failures[0])
    say(info, f"clearance of {subject.label}, sampled every {args.dt:g} s; certified over the whole continuous trajectory:")
    say(info, profile_summary(profiles, subject.margin, certified))
    if csv is not None:
        usable = {k: v for k, v in profiles.items() if not isinstance(v, str)}
        label, chosen = max(usable.items(), key=lambda item: item[1].min_clearance)
        write_outputs([(csv, profile_csv(chosen))])
        wrote(info, csv, f" ({label})")
    _clear_or_exit_3(profiles, certified, subject.margin)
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
