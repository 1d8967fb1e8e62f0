"""Plan files in: :func:`load_plan` reads a plan JSON back into a :class:`arm_plan.planner.Plan`.

The file is validated against the JSON Schema shipped with the package
(``arm_plan/data/schema/plan.schema.json``, :func:`plan_schema`), then checked for consistency
(as many knots as durations plus one, P + 1 coefficients per segment, ...), then for numbers
(:func:`check_numbers`: every number finite; the coefficients reproduce the file's own
waypoints, knot times, via points and, from order 3 up, its knot velocities and derivatives, to
:data:`REPRODUCE_TOLERANCE` of the size of the terms summed). A text that is not a JSON object a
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
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, cast

import numpy as np

from arm_plan.errors import ArmPlanError, RobotError, ScenarioError, TrajectoryError
from arm_plan.io.plan_outputs import SCHEMA_VERSION
from arm_plan.io.scenario_file import parse_scenario, read_input_text
from arm_plan.planner import Plan, ViaPoint
from arm_plan.planner.orientation import require_orientable
from arm_plan.robot.arm import Arm, bundled_urdfs
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import MAX_SAMPLES, PiecewisePolynomial, Trajectory
from arm_plan.trajectory.time_law import TimedPath, TimeLaw

__all__ = ["PlanFileError", "load_plan", "plan_schema", "read_plan_file", "time_law_from_dict", "validate_plan_dict"]

#: Largest relative difference accepted between saved and loaded link lengths.
LINK_LENGTH_TOLERANCE = 1e-9
#: Largest difference accepted between a value the coefficients give at a knot and the value the
#: file states there, relative to 1 + the sum of the magnitudes of the polynomial's terms (the
#: rounding of a Horner evaluation is about order x 1e-16 of that sum).
REPRODUCE_TOLERANCE = 1e-9


class PlanFileError(ArmPlanError, ValueError):
    """A plan file that is missing, not JSON, of another schema version, or inconsistent (exit 2)."""


@lru_cache(maxsize=1)
def plan_schema() -> dict[str, Any]:
    """The JSON Schema of the plan file (draft 2020-12), as shipped in the package."""
    text = (resources.files("arm_plan") / "data" / "schema" / "plan.schema.json").read_text(encoding="utf-8")
    return cast(dict[str, Any], json.loads(text))


def _field(path: Any) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def validate_plan_dict(data: Any, source: str = "plan") -> None:
    """Check a parsed plan file: schema version, JSON Schema, then consistency between fields.

    Raises:
        PlanFileError: one line naming ``source`` and the offending field.
    """
    import jsonschema

    if not isinstance(data, dict):
        raise PlanFileError(f"{source}: a plan file is a JSON object, got {type(data).__name__}")
    version = data.get("schema_version")
    if version is None:
        raise PlanFileError(
            f"{source}: schema_version is missing: an unversioned plan file is version 1 (numbers rounded to "
            f"12 decimals), which cannot reproduce its plan; plan again to write version {SCHEMA_VERSION}"
        )
    if version == 2 and isinstance(data.get("durations"), list):  # version 2: no time law, velocities never null
        data.update(schema_version=SCHEMA_VERSION, time_law=None)
        data.setdefault("duration", math.fsum(d for d in data["durations"] if isinstance(d, (int, float))) or 1.0)
        data.setdefault(
            "knot_velocities_one_sided",
            {"before": [None] * len(data.get("waypoints") or [0, 0]), "after": [None] * len(data.get("waypoints") or [0, 0])},
        )
    elif version != SCHEMA_VERSION:
        shown = repr(version) if len(repr(version)) <= 40 else repr(version)[:40] + "..."
        raise PlanFileError(f"{source}: schema_version is {shown}; this arm_plan reads version {SCHEMA_VERSION} (and 2)")
    validator = jsonschema.Draft202012Validator(plan_schema())
    error = jsonschema.exceptions.best_match(validator.iter_errors(data))
    if error is not None:
        message = " ".join(error.message.split())
        if len(message) > 200:
            message = message[:200] + "..."
        raise PlanFileError(f"{source}: {_field(error.absolute_path)}: {message}")
    _check_consistency(data, source)
    check_numbers(data, source)


def _non_finite(data: Any) -> str | None:
    """The field of the first non-finite number in a parsed JSON document, or None (iterative:
    no recursion limit)."""
    stack: list[tuple[tuple[str | int, ...], Any]] = [((), data)]
    while stack:
        path, value = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            return f"{_field(path)} is {value!r}"
        if isinstance(value, dict):
            stack.extend(((*path, k), v) for k, v in reversed(list(value.items())))
        elif isinstance(value, list):
            stack.extend(((*path, k), v) for k, v in reversed(list(enumerate(value))))
    return None


def _terms(coefficients: np.ndarray, t: float, derivative: int) -> np.ndarray:
    """The terms of the ``derivative``-th derivative of sum c_i t^i at local time ``t`` (seconds)."""
    out = np.zeros(coefficients.size)
    for i in range(derivative, coefficients.size):
        out[i] = coefficients[i] * math.perm(i, derivative) * t ** (i - derivative)
    return out


def _disagreement(rows: np.ndarray, durations: np.ndarray, knots: np.ndarray, derivative: int) -> tuple[int, float, float] | None:
    """The first knot where a segment's ``derivative`` (0 = position) differs from ``knots``
    (NaN: not stated, skipped): (knot, the coefficients' value, the stated value), or None."""
    for k, duration in enumerate(durations):
        for knot, t in ((k, 0.0), (k + 1, float(duration))):
            if math.isnan(knots[knot]):
                continue
            terms = _terms(rows[k], t, derivative)
            value = float(np.sum(terms))
            scale = 1.0 + float(np.sum(np.abs(terms))) + abs(float(knots[knot]))
            if not abs(value - float(knots[knot])) <= REPRODUCE_TOLERANCE * scale:
                return knot, value, float(knots[knot])
    return None


def check_numbers(data: dict[str, Any], source: str) -> None:
    """Every number is finite, and the coefficients reproduce the file's own knots: waypoints,
    via points, knot times and (order >= 3, where velocities are continuous) velocities and knot
    derivatives. Run after the schema and :func:`_check_consistency` (shapes are right).

    Raises:
        PlanFileError: naming the field and what disagrees.
    """
    bad = _non_finite(data)
    if bad is not None:
        raise PlanFileError(f"{source}: {bad}: a plan file holds finite numbers only (none is written non-finite)")
    durations = np.array(data["durations"], dtype=float)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    stated = np.array(data["knot_times"], dtype=float)
    worst = int(np.argmax(np.abs(times - stated)))
    if abs(times[worst] - stated[worst]) > REPRODUCE_TOLERANCE * (1.0 + abs(times[worst])):
        raise PlanFileError(f"{source}: knot_times[{worst}] is {stated[worst]!r} s, but the durations sum to {times[worst]!r} s there")
    waypoints = np.array(data["waypoints"], dtype=float)
    vias = [k for k, flag in enumerate(data["knot_is_via"]) if flag]
    for j, (k, point) in enumerate(zip(vias, data["via_points"], strict=True)):
        if not np.allclose(point, waypoints[k], rtol=REPRODUCE_TOLERANCE, atol=REPRODUCE_TOLERANCE):
            raise PlanFileError(f"{source}: via_points[{j}] is {point}, but waypoints[{k}] (its knot) is {waypoints[k].tolist()}")
    checks: list[tuple[str, int, np.ndarray]] = [("waypoints", 0, waypoints)]
    if data["order"] >= 3:  # at order 1 the velocity jumps at the knots: no one value to compare
        derivatives = data["knot_derivatives"]
        checks.append(("velocities", 1, np.array([[np.nan, np.nan] if v is None else v for v in data["velocities"]], dtype=float)))
        checks += [(f"knot_derivatives[{j}]", j + 1, np.array(d, dtype=float)) for j, d in enumerate(derivatives)]
    for axis, name in enumerate("xy"):
        rows = np.array(data["coefficients"][name], dtype=float)
        for label, derivative, values in checks:
            found = _disagreement(rows, durations, values[:, axis], derivative)
            if found is not None:
                knot, value, expected = found
                raise PlanFileError(
                    f"{source}: {label}[{knot}] {name} is {expected!r}, but the coefficients give {value!r} there "
                    "(coefficients, durations and knots disagree: the file was edited?)"
                )


def _check_consistency(data: dict[str, Any], source: str) -> None:
    segments = len(data["durations"])
    order = data["order"]
    if order % 2 == 0:
        raise PlanFileError(f"{source}: order must be odd, got {order}")
    for key, count in (
        ("waypoints", segments + 1),
        ("knot_is_via", segments + 1),
        ("velocities", segments + 1),
        ("knot_times", segments + 1),
    ):
        if len(data[key]) != count:
            raise PlanFileError(f"{source}: {key} has {len(data[key])} entries; {segments} durations need {count}")
    for axis in ("x", "y"):
        rows = data["coefficients"][axis]
        if len(rows) != segments:
            raise PlanFileError(f"{source}: coefficients.{axis} has {len(rows)} segments; durations has {segments}")
        for k, row in enumerate(rows):
            if len(row) != order + 1:
                raise PlanFileError(f"{source}: coefficients.{axis}[{k}] has {len(row)} coefficients; order {order} needs {order + 1}")
    derivatives = data["knot_derivatives"]
    if len(derivatives) != (order + 1) // 2 - 1 or any(len(d) != segments + 1 for d in derivatives):
        raise PlanFileError(
            f"{source}: knot_derivatives must hold {(order + 1) // 2 - 1} lists of {segments + 1} [x, y] pairs "
            f"(velocity upwards) for order {order}"
        )
    if sum(data["knot_is_via"]) != len(data["via_points"]) or len(data["via_details"]) != len(data["via_points"]):
        raise PlanFileError(f"{source}: knot_is_via, via_points and via_details disagree on the number of via points")
    _check_arm_keys(data, source)
    if data["scenario"]["order"] != order:
        raise PlanFileError(f"{source}: scenario.order is {data['scenario']['order']} but order is {order}")
    _check_time_law(data, source)
    _check_obstacle_copies(data, source)


def _check_arm_keys(data: dict[str, Any], source: str) -> None:
    """``elbow``, ``robot.joints`` and ``joint_motion`` agree with the robot's joint count N
    (``robot.link_lengths``): a point has none of them, two joints an ``elbow`` and no
    ``joint_motion``, N >= 3 a null ``elbow``, N names and a ``joint_motion`` of N - 2 free links."""
    robot, elbow, motion = data["robot"], data["elbow"], data.get("joint_motion")
    if robot is None:
        if elbow is not None or motion is not None:
            raise PlanFileError(f"{source}: {'elbow' if elbow is not None else 'joint_motion'} must be null without a robot")
        return
    joints = len(robot["link_lengths"])
    names = robot.get("joints")
    if names is not None and len(names) != joints:
        raise PlanFileError(f"{source}: robot.joints has {len(names)} names, but robot.link_lengths gives {joints} joints")
    if joints == 2:
        if elbow is None:
            raise PlanFileError(f"{source}: elbow must be 1 or -1 for a two-joint arm")
        if motion is not None:
            raise PlanFileError(f"{source}: joint_motion is for arms of 3 or more joints; a two-joint arm's motion is its elbow")
        return
    if elbow is not None:
        raise PlanFileError(f"{source}: elbow must be null for an arm of {joints} joints (the sign of links 1-2 is joint_motion.elbow)")
    if motion is None:
        raise PlanFileError(f"{source}: joint_motion is required for an arm of {joints} joints (its executed joint trajectory)")
    free = motion["free"]
    if len(free["coefficients"]) != joints - 2:
        raise PlanFileError(
            f"{source}: joint_motion.free.coefficients has {len(free['coefficients'])} links; an arm of {joints} joints has "
            f"{joints - 2} free links (3..{joints})"
        )
    segments, width = len(free["durations"]), len(free["coefficients"][0][0])
    for i, link in enumerate(free["coefficients"]):
        if len(link) != segments:
            raise PlanFileError(f"{source}: joint_motion.free.coefficients[{i}] has {len(link)} segments; free.durations has {segments}")
        for k, row in enumerate(link):
            if len(row) != width:
                raise PlanFileError(
                    f"{source}: joint_motion.free.coefficients[{i}][{k}] has {len(row)} coefficients; [0][0] has {width} "
                    "(one order for every link and segment)"
                )


def _check_obstacle_copies(data: dict[str, Any], source: str) -> None:
    """The top-level ``obstacles`` (what a reader sees) are the ``scenario`` table's (what is
    loaded): an edit to one copy only is refused instead of being silently ignored."""
    top, table = data["obstacles"], data["scenario"].get("obstacles", [])
    if top != table:
        index = next((i for i, (a, b) in enumerate(zip(top, table, strict=False)) if a != b), min(len(top), len(table)))
        raise PlanFileError(
            f"{source}: obstacles[{index}] is not scenario.obstacles[{index}] ({len(top)} and {len(table)} obstacles): "
            "the two copies must agree (the file was edited?)"
        )


def _check_time_law(data: dict[str, Any], source: str) -> None:
    """``time_law`` rebuilds (its grid, speeds and derived times agree) and ``duration`` matches."""
    law = time_law_from_dict(data["time_law"], source)
    expected = math.fsum(data["durations"]) if law is None else law.duration
    if law is not None:
        knots = np.array(data["knot_times"], dtype=float)
        if law.s[-1] != knots[-1] or np.setdiff1d(knots, law.s).size:
            raise PlanFileError(f"{source}: time_law.s must end at the path's duration and hold every knot_times value")
    if not math.isclose(float(data["duration"]), expected, rel_tol=1e-12, abs_tol=0.0):
        raise PlanFileError(
            f"{source}: duration is {data['duration']!r} s but the {'time law' if law else 'durations'} give {expected!r} s"
        )


def time_law_from_dict(value: dict[str, Any] | None, source: str = "plan") -> TimeLaw | None:
    """The :class:`TimeLaw` of a plan file's ``time_law`` (None for null).

    Raises:
        PlanFileError: the grid or speeds are not a time law, or the written times are not theirs.
    """
    if value is None:
        return None
    try:
        law = TimeLaw.from_grid(value["s"], value["sdot"])
    except TrajectoryError as exc:
        raise PlanFileError(f"{source}: time_law: {exc}") from None
    written = np.array(value["t"], dtype=float)
    if written.shape != law.times.shape or not np.allclose(written, law.times, rtol=1e-12, atol=0.0):
        raise PlanFileError(f"{source}: time_law.t is not the times its s and sdot give (t[i+1] = t[i] + 2 ds / (sdot[i] + sdot[i+1]))")
    return law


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
    (:class:`arm_plan.clearance.engine.Worst`) or four ``min_clearance*`` fields."""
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
