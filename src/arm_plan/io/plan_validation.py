"""Checks of a parsed plan file (:func:`validate_plan_dict`), before anything is loaded from it.

In order: the schema version (version 2 files are read as version 3 without a time law), the JSON
Schema shipped with the package (``arm_plan/data/schema/plan.schema.json``, :func:`plan_schema`),
consistency between fields (as many knots as durations plus one, P + 1 coefficients per segment,
the arm's keys for its joint count, the two copies of the obstacles, the time law and the
duration in seconds), then the numbers (:func:`check_numbers`: every number finite; the
coefficients reproduce the file's own waypoints, knot times, via points and, from order 3 up, its
knot velocities and derivatives, to :data:`REPRODUCE_TOLERANCE` of the size of the terms summed).
Every failure is one line naming the file and the field (:class:`PlanFileError`, exit code 2).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Any, cast

import numpy as np

from arm_plan.errors import ArmPlanError, TrajectoryError
from arm_plan.io.plan_outputs import SCHEMA_VERSION
from arm_plan.trajectory.time_law import TimeLaw

__all__ = ["REPRODUCE_TOLERANCE", "PlanFileError", "check_numbers", "plan_schema", "time_law_from_dict", "validate_plan_dict"]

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
