"""Plan files in: :func:`load_plan` reads a plan JSON back into a :class:`arm_plan.planner.Plan`.

The file is validated against the JSON Schema shipped with the package
(``arm_plan/data/schema/plan.schema.json``, :func:`plan_schema`), then checked for consistency
(as many knots as durations plus one, P + 1 coefficients per segment, ...), then for numbers
(every number finite; the coefficients reproduce the file's own waypoints, knot times, via points
and, from order 3 up, its knot velocities and derivatives): :mod:`arm_plan.io.plan_validation`. A text that is not a JSON object a
plan file can be (nested 100,000 deep, an integer of 100,000 digits) is "not a plan file".
Nothing is planned again:

* the trajectory is rebuilt from the saved coefficients and durations, exactly (floats are
  written at full precision, so the loaded polynomial is the saved one bit for bit);
* the scenario from the saved ``scenario`` table (waypoints, durations, obstacles, order, mode,
  margin, robot), validated like a scenario file;
* the arm from ``robot.urdf``: ``urdf/NAME.urdf`` names a bundled URDF, any other relative path is
  taken relative to the plan file's folder; its link lengths must match the saved ones;
* for an arm of 3 or more joints, the executed joint trajectory from ``joint_motion`` (the elbow
  sign of links 1-2 and the free directions of links 3..N, :class:`arm_plan.robot.motion.FreeDirections`),
  exactly; ``robot.joints`` must be the URDF's joint names and every count N's (two-joint and point
  files have no ``joint_motion``, and ``elbow`` is null for N >= 3);
* the time law (``time_law``, ``--retime optimal``) from its grid and speeds, exactly; the plan
  then executes its path under it: ``duration``, ``time_law.t`` and ``min_clearance_time`` are
  executed time, while ``durations``, ``knot_times`` and the coefficients stay the path's own (s);
* the clearance profile is recomputed every ``sample_dt`` seconds (of executed time); the minimum clearances,
  certified bound and search counters are the saved ones.

Errors are one line naming the file and the field (:class:`PlanFileError`, exit code 2).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any, cast

import numpy as np

from arm_plan.errors import RobotError, ScenarioError, TrajectoryError
from arm_plan.io.plan_validation import PlanFileError, plan_schema, time_law_from_dict, validate_plan_dict
from arm_plan.io.scenario_file import parse_scenario, read_input_text
from arm_plan.planner import Plan, ViaPoint
from arm_plan.planner.orientation import require_orientable
from arm_plan.robot.arm import Arm, bundled_urdfs
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import MAX_SAMPLES, PiecewisePolynomial, Trajectory
from arm_plan.trajectory.time_law import TimedPath

__all__ = ["PlanFileError", "load_plan", "plan_schema", "read_plan_file", "time_law_from_dict", "validate_plan_dict"]

#: Largest relative difference accepted between saved and loaded link lengths.
LINK_LENGTH_TOLERANCE = 1e-9


def read_plan_file(path: str | Path) -> dict[str, Any]:
    """Read and validate a plan file; returns the parsed JSON object.

    Raises:
        PlanFileError: missing, unreadable, not JSON, or invalid (see :func:`validate_plan_dict`).
    """
    source = str(path)
    try:
        text = read_input_text(Path(path))
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise PlanFileError(f"cannot read plan file {source}: {reason}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{source}: not JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}") from None
    except (ValueError, RecursionError) as exc:  # nested too deep, an integer of too many digits
        reason = "nested too deep" if isinstance(exc, RecursionError) else " ".join(str(exc).split())[:120]
        raise PlanFileError(f"{source}: not a plan file: {reason}") from None
    validate_plan_dict(data, source)
    return cast(dict[str, Any], data)


def _arm(robot: dict[str, Any] | None, folder: Path, source: str) -> Arm | None:
    if robot is None:
        return None
    reference = str(robot["urdf"])
    name = Path(reference).stem
    if reference == f"urdf/{name}.urdf" and name in bundled_urdfs() and not (folder / reference).is_file():
        where: str | Path = name
    else:
        path = Path(reference).expanduser()
        where = path if path.is_absolute() else folder / path
    try:
        arm = Arm(where)
    except RobotError as exc:
        raise PlanFileError(f"{source}: robot.urdf: {exc}") from None
    saved = tuple(float(v) for v in robot["link_lengths"])
    if arm.dof != len(saved):
        raise PlanFileError(
            f"{source}: robot.urdf {where} has {arm.dof} joints, but the plan was made for {len(saved)} (robot.link_lengths)"
        )
    names = robot.get("joints")
    if names is not None and tuple(names) != arm.joint_names:
        raise PlanFileError(f"{source}: robot.joints is {names}, but robot.urdf {where} names its joints {list(arm.joint_names)}")
    if not np.allclose(arm.link_lengths, saved, rtol=LINK_LENGTH_TOLERANCE, atol=0.0):
        raise PlanFileError(f"{source}: robot.urdf {where} has link lengths {arm.link_lengths} m, but the plan was made for {saved} m")
    return arm


def _free_directions(data: dict[str, Any], path: Trajectory, source: str) -> FreeDirections | None:
    """``joint_motion.free`` rebuilt bit for bit (None without one); its durations must sum to
    the tip's path duration to rounding (1e-12 relative, as :class:`~arm_plan.robot.motion.ArmMotion`
    requires: the planner's free knots are the layer times, whose differences need not sum to the
    tip's durations' sum bit for bit)."""
    motion = data.get("joint_motion")
    if motion is None:
        return None
    free = motion["free"]
    durations = np.array(free["durations"], dtype=float)
    try:
        links = tuple(PiecewisePolynomial(durations, np.array(c, dtype=float)) for c in free["coefficients"])
        directions = FreeDirections(links)
    except TrajectoryError as exc:
        raise PlanFileError(f"{source}: joint_motion.free: {exc}") from None
    if not abs(directions.duration - path.duration) <= 1e-12 * max(1.0, path.duration):  # ArmMotion's rule: rounding
        raise PlanFileError(
            f"{source}: joint_motion.free.durations sum to {directions.duration!r} s, but the tip's durations to {path.duration!r} s"
        )
    return directions


def _profile(engine: Any, motion: Trajectory | TimedPath, dt: float, elbow: int | None, joints: ArmMotion | None, source: str) -> Any:
    """The clearance profile of the executed motion every ``dt`` seconds (refused above MAX_SAMPLES),
    at the free directions of ``joints`` (arms of 3 or more joints)."""
    ratio = motion.duration / dt
    if not (math.isfinite(ratio) and math.ceil(ratio - 1e-9) + 1 <= MAX_SAMPLES):
        raise PlanFileError(f"{source}: sample_dt = {dt!r} s would make more than {MAX_SAMPLES} samples over {motion.duration:g} s")
    times = motion.sample_times(dt)
    return engine.profile_at(times, motion.position(times), elbow, None if joints is None else joints.free_at(times))


def _finite(value: float | None, default: float) -> float:
    return default if value is None else float(value)


def _saved_minimum(data: dict[str, Any], profile: Any) -> tuple[float, float | None, str | None, int | None]:
    """The saved minimum clearance and where; a ``traj`` file has none: the profile's then."""
    if data["kind"] == "trajectory":
        worst = profile.worst
        return (math.inf, None, None, None) if worst is None else (worst.clearance, worst.time, worst.body, worst.obstacle)
    return (
        _finite(data["min_clearance"], math.inf),
        data["min_clearance_time"],
        data["min_clearance_body"],
        data["min_clearance_obstacle"],
    )


def _via_points(data: dict[str, Any], obstacles: int, source: str) -> tuple[ViaPoint, ...]:
    """The saved via points; each names one of the scenario's ``obstacles``."""
    vias = tuple(
        ViaPoint(
            (float(p[0]), float(p[1])),
            (float(d["tangent"][0]), float(d["tangent"][1])),
            int(d["obstacle"]),
            int(d["segment"]),
            1 if d["side"] == "left" else -1,
        )
        for p, d in zip(data["via_points"], data["via_details"], strict=True)
    )
    for k, o in enumerate(d.obstacle for d in vias):
        if o >= obstacles:
            raise PlanFileError(f"{source}: via_details[{k}].obstacle is {o}, but there are {obstacles} obstacles")
    return vias


def load_plan(path: str | Path) -> Plan:
    """Read a plan file (``arm-plan plan --out`` or ``arm-plan traj --out``) back into a Plan.

    Args:
        path: the JSON file.

    Returns:
        A :class:`Plan` whose trajectory is the saved one exactly and whose profile is recomputed
        every ``sample_dt`` seconds (1 ms for a ``traj`` file).

    Raises:
        PlanFileError: the file is missing, not JSON, of another schema version, inconsistent, or
            its robot's URDF is missing or differs from the saved link lengths.
        UnreachableError: the recomputed profile leaves the arm's reach.
    """
    from arm_plan.clearance.engine import ClearanceEngine

    source = str(path)
    data = read_plan_file(path)
    folder = Path(path).resolve().parent
    try:
        scenario = parse_scenario(data["scenario"], base_dir=folder, source=source)
    except ScenarioError as exc:
        raise PlanFileError(f"{source}: scenario: {exc}") from None
    durations = np.array(data["durations"], dtype=float)
    trajectory = Trajectory.from_coefficients(
        durations, np.array(data["coefficients"]["x"], dtype=float).T, np.array(data["coefficients"]["y"], dtype=float).T
    )
    arm = _arm(data["robot"], folder, source)
    try:
        require_orientable(scenario, arm)
    except ScenarioError as exc:
        raise PlanFileError(f"{source}: scenario: {exc}") from None
    free = _free_directions(data, trajectory, source)
    elbow = data["elbow"] if free is None else data["joint_motion"]["elbow"]
    dt = _finite(data["sample_dt"], 1e-3)
    law = time_law_from_dict(data["time_law"], source)
    motion = trajectory if law is None else TimedPath.of(trajectory, law)
    joints = None if arm is None or free is None else ArmMotion(arm, motion, elbow, free)
    profile = _profile(ClearanceEngine(scenario.obstacles, arm), motion, dt, elbow, joints, source)
    knots = np.array(data["waypoints"], dtype=float)
    order = int(data["order"])
    derivatives = np.array(data["knot_derivatives"], dtype=float).reshape((order + 1) // 2 - 1, knots.shape[0], 2)
    vias = _via_points(data, len(scenario.obstacles), source)
    for array in (knots, derivatives):
        array.setflags(write=False)
    minimum = _saved_minimum(data, profile)
    is_via = np.array(data["knot_is_via"], dtype=bool)
    is_via.setflags(write=False)
    fields: dict[str, Any] = {
        "scenario": scenario,
        "mode": data["mode"],
        "margin": float(data["margin"]),
        "shift_strategy": data["shift_strategy"] or "bisect",
        "knots": knots,
        "knot_is_via": is_via,
        "derivatives": derivatives,
        "trajectory": trajectory,
        "via_points": vias,
        "arm": arm,
        "elbow": elbow,
        "free": free,
        "profile_dt": dt,
        "check": data["check"] or "sampled",
        "certified_min_clearance": None if data["certified_min_clearance"] is None else float(data["certified_min_clearance"]),
        "shift": float(data["shift"]),
        "shift_iterations": int(data["shift_iterations"] or 0),
        "evaluations": int(data.get("evaluations", 0)),
        "queries": int(data.get("distance_queries", 0)),
        "rejected": tuple(data.get("rejected", ())),
        "objective": data.get("objective") or "path",  # files before the key: the path length
        "time_law": law,
    }
    plan = _construct(fields, minimum, motion)
    plan.keep_profile(profile)
    return plan


def _construct(
    fields: dict[str, Any], minimum: tuple[float, float | None, str | None, int | None], trajectory: Trajectory | TimedPath
) -> Plan:
    """``Plan(**fields)`` plus the minimum clearance in the shape Plan takes: one ``worst``
    (:class:`arm_plan.clearance.profile.Worst`) or four ``min_clearance*`` fields."""
    from arm_plan.clearance.engine import Worst

    clearance, time, body, obstacle = minimum
    if "worst" in {f.name for f in dataclasses.fields(Plan)}:
        if time is None or body is None or obstacle is None:
            fields["worst"] = None
        else:
            tip = trajectory.position(np.array([time]))[0]
            fields["worst"] = Worst(time, body, obstacle, clearance, (float(tip[0]), float(tip[1])))
    else:
        fields.update(min_clearance=clearance, min_clearance_time=time, min_clearance_body=body, min_clearance_obstacle=obstacle)
    return Plan(**fields)
