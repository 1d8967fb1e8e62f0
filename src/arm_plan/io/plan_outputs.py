"""Plans and clearance profiles out: the plan JSON, the clearance CSV and text summaries.

File contracts (design.md sections 4.2 and 4.3). Numbers are written **losslessly**: every float
goes out as Python's shortest repr that round-trips (``float(repr(x)) == x``), so a plan file
reproduces the plan bit for bit (:func:`arm_plan.io.plan_file.load_plan`). Non-finite numbers (an
infinite clearance when there is no obstacle) are JSON ``null``; in the CSV they are ``inf`` and
``nan``, which ``numpy.loadtxt`` reads. Plan files carry ``schema_version`` (:data:`SCHEMA_VERSION`);
the shape is described by the JSON Schema ``arm_plan/data/schema/plan.schema.json``.

Text summaries say how a clearance was obtained: "certified" for a bound valid over the whole
continuous trajectory, "at samples every dt s, not certified" otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.clearance.certify import Certification
from arm_plan.clearance.engine import ClearanceProfile
from arm_plan.io.joint_outputs import joints_to_dict, limits_lines, plan_tip_profile, tip_to_dict
from arm_plan.planner import Plan, knot_velocities
from arm_plan.robot.arm import Arm, bundled_urdfs, resolve_urdf
from arm_plan.robot.motion import FreeDirections
from arm_plan.robot.planar import free_links
from arm_plan.scenario import DERIVATIVE_NAMES, Polygon, Rectangle, Scenario, Shape
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimeLaw

__all__ = [
    "JOINT_MOTION_REPRESENTATION",
    "SCHEMA_VERSION",
    "coefficient_table",
    "joint_motion_to_dict",
    "metres",
    "obstacle_dict",
    "plan_summary",
    "plan_to_dict",
    "profile_csv",
    "profile_summary",
    "scenario_to_dict",
    "time_law_to_dict",
    "to_json",
    "trajectory_to_dict",
    "write_csv",
    "write_json",
]

#: Version of the plan file's shape. 3: ``time_law`` (``--retime optimal``), ``duration``,
#: ``knot_velocities_one_sided``, and null ``velocities`` at order 1 (its velocity jumps at knots).
#: 2: lossless floats, ``schema_version``, ``scenario``, ``knot_derivatives``, ``knot_is_via``
#: (still read: no time law). The unversioned files written before (coefficients rounded to 12
#: decimals) are version 1.
SCHEMA_VERSION = 3
#: ``joint_motion.representation``: q(t) = IK(p(t), f(t), elbow), the tip's polynomials p, the
#: free directions f of links 3..N and one elbow sign (:mod:`arm_plan.robot.motion`). Added in
#: version 3 without a bump: the key is new and absent from two-joint and point files, which stay
#: byte for byte what they were.
JOINT_MOTION_REPRESENTATION = "tip-and-free-directions"


def _number(value: float | None) -> float | None:
    """A float for JSON at full precision; None for None, NaN and infinities."""
    if value is None or not math.isfinite(value):
        return None
    return float(value)


def _vector(values: Iterable[float]) -> list[float]:
    return [float(v) for v in values]


def _matrix(values: Iterable[Iterable[float]]) -> list[list[float]]:
    return [_vector(row) for row in values]


def metres(value: float | None, places: int = 9) -> str:
    """A length for people: fixed point with ``places`` decimals, scientific when that would hide it.

    ``metres(0.1575)`` is ``"0.157500000"``; ``metres(1.3e-13)`` is ``"1.3e-13"``, never ``"0.000000000"``.
    """
    if value is None:
        return "none"
    if value != 0 and math.isfinite(value) and abs(value) < 10.0 ** (2 - places):
        return f"{value:.2g}"
    return f"{value:.{places}f}"


def _urdf_reference(arm: Arm) -> str:
    """``urdf/NAME.urdf`` for a bundled URDF, else the file's absolute path."""
    path = arm.urdf_path
    if path.stem in bundled_urdfs() and path.resolve() == resolve_urdf(path.stem).resolve():
        return f"urdf/{path.name}"
    return str(path.resolve())


def _robot_dict(arm: Arm | None) -> dict[str, Any] | None:
    """The plan JSON's ``robot``; ``joints`` (names in chain order) for arms of 3 or more joints
    only, so that two-joint files stay as they were (their names are in ``joints.names``)."""
    if arm is None:
        return None
    out: dict[str, Any] = {
        "urdf": _urdf_reference(arm),
        "link_lengths": _vector(arm.link_lengths),
        "link_radius": float(max(arm.link_radii)),
        "link_radii": _vector(arm.link_radii),
        "base": _vector(arm.base),
    }
    if arm.dof >= 3:
        out["joints"] = list(arm.joint_names)
    return out


def joint_motion_to_dict(elbow: int, free: FreeDirections) -> dict[str, Any]:
    """The plan JSON's ``joint_motion`` for an arm of 3 or more joints (schema: representation
    ``tip-and-free-directions``): the elbow sign of links 1-2 and the free directions of links
    3..N, per link per segment the ascending monomial coefficients in local time (radians,
    seconds), floats lossless. With the tip's coefficients it is q(t) exactly
    (:class:`arm_plan.robot.motion.ArmMotion`)."""
    return {
        "representation": JOINT_MOTION_REPRESENTATION,
        "elbow": int(elbow),
        "free": {
            "durations": _vector(free.links[0].durations),
            "coefficients": [_matrix(link.coefficients) for link in free.links],
        },
    }


def _arm_keys(plan: Plan) -> dict[str, Any]:
    """``robot`` and ``elbow``, and ``joint_motion`` for arms of 3 or more joints (whose ``elbow``
    is null: the sign is ``joint_motion.elbow``); two-joint and point files have no ``joint_motion``."""
    keys: dict[str, Any] = {"robot": _robot_dict(plan.arm), "elbow": plan.elbow}
    if plan.arm is not None and plan.arm.dof >= 3:
        if plan.free is None or plan.elbow is None:
            raise ValueError(f"a plan for an arm of {plan.arm.dof} joints needs its free directions and elbow sign")
        keys["elbow"] = None
        keys["joint_motion"] = joint_motion_to_dict(plan.elbow, plan.free)
    return keys


def obstacle_dict(obstacle: Shape) -> dict[str, Any]:
    """An obstacle in the scenario file's shape: ``center`` and ``radius`` (a circle), ``center``,
    ``size`` and ``angle`` (a rectangle) or ``vertices`` (a convex polygon, as given)."""
    if isinstance(obstacle, Rectangle):
        return {"center": _vector(obstacle.center), "size": _vector(obstacle.size), "angle": float(obstacle.angle)}
    if isinstance(obstacle, Polygon):
        return {"vertices": [_vector(v) for v in obstacle.vertices]}
    return {"center": _vector(obstacle.center), "radius": float(obstacle.radius)}


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The scenario in the TOML file's shape (design.md 4.1), numbers at full precision.

    ``arm_plan.io.scenario_file.parse_scenario`` reads it back into an equal :class:`Scenario`.
    """
    waypoints = []
    for w in scenario.waypoints:
        entry: dict[str, Any] = {"position": _vector(w.position)}
        for name, value in zip(DERIVATIVE_NAMES, w.derivatives, strict=False):
            if value is not None:
                entry[name] = _vector(value)
        if w.orientation is not None:
            entry["orientation"] = float(w.orientation)
        waypoints.append(entry)
    out: dict[str, Any] = {
        "name": scenario.name,
        "description": scenario.description,
        "order": scenario.order,
        "mode": scenario.mode,
        "margin": float(scenario.margin),
        "durations": _vector(scenario.durations),
        "waypoints": waypoints,
        "obstacles": [obstacle_dict(o) for o in scenario.obstacles],
    }
    if scenario.robot is not None:
        out["robot"] = scenario.robot
    out["gravity"] = _vector(scenario.gravity)
    if scenario.limits is not None:
        limits: dict[str, Any] = {
            key: _vector(value) for key in ("velocity", "acceleration", "effort") if (value := getattr(scenario.limits, key)) is not None
        }
        for key in ("tip_speed", "tip_acceleration"):
            if (tip := getattr(scenario.limits, key)) is not None:
                limits[key] = float(tip)
        out["limits"] = limits
    return out


def _trajectory_keys(trajectory: Trajectory) -> dict[str, Any]:
    x, y = trajectory.coefficient_matrices()
    return {
        "durations": _vector(trajectory.durations),
        "knot_times": _vector(trajectory.knots),
        "coefficients": {"x": _matrix(x.T), "y": _matrix(y.T)},
        "path_length": _number(trajectory.arc_length()),
    }


def _one_sided_velocities(trajectory: Trajectory) -> dict[str, list[list[float] | None]]:
    """The tip's velocity at each knot from the segment ending there and the one starting there (m/s)."""
    knots = trajectory.knots
    count = len(trajectory.durations)
    ending, starting = np.arange(count), np.arange(count)
    end = np.stack([a.in_segment(ending, knots[1:], 1) for a in (trajectory.x, trajectory.y)], axis=-1)
    start = np.stack([a.in_segment(starting, knots[:-1], 1) for a in (trajectory.x, trajectory.y)], axis=-1)
    before: list[list[float] | None] = [None, *_matrix(end)]
    after: list[list[float] | None] = [*_matrix(start), None]
    return {"before": before, "after": after}


def _knot_keys(knots: ArrayLike, derivatives: np.ndarray, is_via: Sequence[bool], trajectory: Trajectory) -> dict[str, Any]:
    """Knot keys; at order 1 (no derivative matched) ``velocities`` are null: they jump at the knots."""
    positions = np.asarray(knots, dtype=float)
    velocities: list[list[float] | None] = (
        [None] * positions.shape[0] if derivatives.shape[0] == 0 else list(_matrix(knot_velocities(derivatives)))
    )
    return {
        "waypoints": _matrix(positions),
        "knot_is_via": [bool(v) for v in is_via],
        "velocities": velocities,
        "knot_velocities_one_sided": _one_sided_velocities(trajectory),
        "knot_derivatives": [_matrix(d) for d in derivatives],
    }


def time_law_to_dict(law: TimeLaw | None) -> dict[str, Any] | None:
    """The plan JSON's ``time_law`` (schema: grid ``s``, speeds ``sdot``, derived times ``t``); None stays None."""
    if law is None:
        return None
    return {"kind": "piecewise-constant-acceleration", "s": _vector(law.s), "sdot": _vector(law.sdot), "t": _vector(law.times)}


def trajectory_to_dict(
    scenario: Scenario, trajectory: Trajectory, derivatives: np.ndarray, mode: str, extra: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The plan JSON shape for a trajectory through the waypoints as given (``arm-plan traj``).

    No robot and no clearance: ``robot``, ``elbow``, ``check`` and the clearances are null.
    ``extra`` adds (or overrides) top-level keys.
    """
    data: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "kind": "trajectory",
        "name": scenario.name,
        "order": trajectory.order,
        "mode": mode,
        "margin": float(scenario.margin),
        **_knot_keys(scenario.positions, derivatives, [False] * len(scenario.positions), trajectory),
        "via_points": [],
        **_trajectory_keys(trajectory),
        "duration": float(trajectory.duration),
        "time_law": None,
        "obstacles": [obstacle_dict(o) for o in scenario.obstacles],
        "robot": None,
        "elbow": None,
        "min_clearance": None,
        "min_clearance_time": None,
        "min_clearance_body": None,
        "min_clearance_obstacle": None,
        "check": None,
        "certified_min_clearance": None,
        "sample_dt": None,
        "shift": 0.0,
        "shift_strategy": None,
        "shift_iterations": None,
        "objective": None,
        "via_details": [],
        "scenario": scenario_to_dict(scenario),
        "joints": None,
    }
    data.update(extra or {})
    return data


def plan_to_dict(plan: Plan, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The plan JSON (design.md section 4.2), with more keys; ``extra`` adds top-level keys."""
    scenario = plan.scenario
    times = plan.profile.times
    data: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "kind": "plan",
        "name": scenario.name,
        "order": plan.trajectory.order,
        "mode": plan.mode,
        "margin": float(plan.margin),
        **_knot_keys(plan.knots, plan.derivatives, plan.knot_is_via.tolist(), plan.trajectory),
        "via_points": [_vector(v.position) for v in plan.via_points],
        **_trajectory_keys(plan.trajectory),
        "duration": float(plan.duration),
        "time_law": time_law_to_dict(plan.time_law),
        "obstacles": [obstacle_dict(o) for o in scenario.obstacles],
        **_arm_keys(plan),
        "min_clearance": _number(plan.min_clearance),
        "min_clearance_time": _number(plan.min_clearance_time),
        "min_clearance_body": plan.min_clearance_body,
        "min_clearance_obstacle": plan.min_clearance_obstacle,
        "sampled_min_clearance": _number(plan.profile.min_clearance),
        "check": plan.check,
        "certified_min_clearance": _number(plan.certified_min_clearance),
        "sample_dt": float(times[1] - times[0]) if times.size > 1 else None,
        "shift": float(plan.shift),
        "shift_strategy": plan.shift_strategy,
        "shift_iterations": plan.shift_iterations,
        "objective": plan.objective,
        "evaluations": plan.evaluations,
        "distance_queries": plan.queries,
        "via_details": [
            {"obstacle": v.obstacle, "segment": v.segment, "side": "left" if v.side > 0 else "right", "tangent": _vector(v.tangent)}
            for v in plan.via_points
        ],
        "rejected": list(plan.rejected),
        "scenario": scenario_to_dict(scenario),
        "joints": joints_to_dict(plan),
        "tip": tip_to_dict(plan_tip_profile(plan)),
    }
    data.update(extra or {})
    return data


def to_json(data: Mapping[str, Any]) -> str:
    """The JSON text of a plan dictionary (strict JSON: no NaN, floats at full precision)."""
    import json  # only with --out: not on the default path

    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Write a JSON document by the output rules of :mod:`arm_plan.output_files`."""
    from arm_plan.output_files import atomic_write

    return atomic_write(path, to_json(data), option="--out")


def _cell(value: float) -> str:
    """One CSV number at full precision; ``nan``/``inf``/``-inf`` for non-finite values."""
    return repr(float(value)) if math.isfinite(value) else str(float(value))


def profile_csv(profile: ClearanceProfile, extra: Mapping[str, ArrayLike] | None = None) -> str:
    """The clearance CSV (design.md section 4.3) as text.

    Columns ``t,x,y,q1..qN``, one ``clearance_<body>_<obstacle>`` per pair, ``min_clearance``, then
    one column per ``extra`` entry (name -> ``(n,)`` values, in the mapping's order). A point
    end-effector has ``nan`` joint angles ``q1,q2``; ``min_clearance`` is ``inf`` without obstacles.
    """
    n = profile.times.size
    n_obstacles = profile.clearances.shape[2]
    q = np.full((n, 2), np.nan) if profile.q is None else profile.q
    header = ["t", "x", "y", *(f"q{j + 1}" for j in range(q.shape[1]))]
    header += [f"clearance_{body}_{k}" for body in profile.bodies for k in range(n_obstacles)]
    header.append("min_clearance")
    columns = [profile.times[:, None], profile.points, q, profile.clearances.reshape(n, -1), profile.by_time[:, None]]
    for name, values in (extra or {}).items():
        column = np.asarray(values, dtype=float).reshape(-1)
        if column.size != n:
            raise ValueError(f"extra CSV column {name!r} has {column.size} values for {n} rows")
        header.append(name)
        columns.append(column[:, None])
    table = np.hstack(columns)
    lines = [",".join(header)]
    lines += [",".join(map(_cell, row)) for row in table.tolist()]
    return "\n".join(lines) + "\n"


def write_csv(path: str | Path, profile: ClearanceProfile) -> Path:
    """Write the clearance CSV by the output rules of :mod:`arm_plan.output_files`."""
    from arm_plan.output_files import atomic_write

    return atomic_write(path, profile_csv(profile), option="--csv")


def coefficient_table(trajectory: Trajectory) -> str:
    """xtCoeff and ytCoeff in the report's layout, (P+1) x k_max, 4 decimals (for reading only)."""
    out = []
    for name, matrix in zip(("xtCoeff", "ytCoeff"), trajectory.coefficient_matrices(), strict=True):
        out.append(f"{name} =")
        for row in matrix:
            out.append("  " + " ".join(f"{v:10.4f}" for v in row))
    return "\n".join(out)


def _point(p: Iterable[float]) -> str:
    x, y = p
    return f"({x:.6f}, {y:.6f})"


def _sample_dt(profile: ClearanceProfile) -> float | None:
    return float(profile.times[1] - profile.times[0]) if profile.times.size > 1 else None


def plan_summary(plan: Plan) -> str:
    """A short human summary of a plan; it says whether "clear" is certified or only sampled."""
    lines = [f"plan: {plan.scenario.name or plan.scenario.source or 'scenario'}"]
    if plan.arm is not None:
        lengths = ", ".join(f"L{k + 1} = {length:g} m" for k, length in enumerate(plan.arm.link_lengths))
        along = "its planned direction" if plan.arm.dof == 3 else "their planned directions"
        chain = "" if plan.arm.dof == 2 else f" of links 1-2, {free_links(plan.arm.dof)} along {along}"
        lines.append(f"  robot      {plan.arm.urdf_path.name} ({lengths}), elbow {plan.elbow:+d}{chain}")
    else:
        lines.append("  robot      none (point end-effector)")
    objective = "" if plan.objective == "path" else f", objective {plan.objective}"
    lines.append(f"  order {plan.trajectory.order}, mode {plan.mode}, margin {plan.margin:g} m, shift {plan.shift_strategy}{objective}")
    if plan.via_points:
        for v in plan.via_points:
            side = "left" if v.side > 0 else "right"
            lines.append(f"  via point  {_point(v.position)} m, {side} of obstacle {v.obstacle} (tangent {_point(v.tangent)})")
    else:
        lines.append("  via point  none needed")
    durations = "  durations  " + ", ".join(f"{d:.4f}" for d in plan.trajectory.durations) + " s"
    if plan.time_law is not None:
        durations += f" along the path, executed under a time law in {plan.duration:.6f} s (times below are executed)"
    lines.append(durations)
    checked = f"{plan.evaluations} {'trajectory' if plan.evaluations == 1 else 'trajectories'} checked"
    lines.append(
        f"  shift      {metres(plan.shift, 7)} m after {plan.shift_iterations} iterations ({checked}, {plan.queries} distance queries)"
    )
    if math.isfinite(plan.min_clearance):
        where = (
            f"min {metres(plan.min_clearance)} m at t = {plan.min_clearance_time:.6f} s, "
            f"{plan.min_clearance_body} vs obstacle {plan.min_clearance_obstacle}"
        )
        if plan.certified_min_clearance is not None:
            lines.append(f"  clearance  {where}")
            verdict = "clear" if plan.is_clear else "NOT certified clear"
            lines.append(
                f"  certified  clearance >= {metres(plan.certified_min_clearance)} m over the whole continuous trajectory: {verdict}"
            )
        else:
            dt = _sample_dt(plan.profile)
            every = "" if dt is None else f" every {dt:g} s"
            verdict = f"clear at samples{every} (local minima refined), not certified" if plan.is_clear else "NOT clear"
            lines.append(f"  clearance  {where}: {verdict}")
    else:
        lines.append("  clearance  no obstacles")
    lines.append(f"  path       {plan.path_length:.6f} m over {plan.duration:g} s")
    lines.extend(limits_lines(plan))
    return "\n".join(lines)


def certification_line(result: Certification | str | None, margin: float) -> str:
    """One line on a certification: certified clear with its bound, a collision, or undecided."""
    if result is None:
        return "certified  no obstacles"
    if isinstance(result, str):
        return f"certified  not checked: {result}"
    if result.status == "clear":
        return f"certified  clear: clearance >= {metres(result.lower_bound)} m over the whole continuous trajectory (margin {margin:g} m)"
    if result.status == "collision":
        return (
            f"certified  NOT clear: {result.sampled_min_body} is {metres(result.sampled_min)} m from obstacle "
            f"{result.sampled_min_obstacle} at t = {result.sampled_min_time:.6f} s (margin {margin:g} m)"
        )
    return (
        f"certified  undecided: the bound could not be raised above the margin {margin:g} m "
        f"(smallest sample {metres(result.sampled_min)} m at t = {result.sampled_min_time:.6f} s)"
    )


def profile_summary(
    profiles: Mapping[str, ClearanceProfile | str], margin: float, certifications: Mapping[str, Certification | str | None] | None = None
) -> str:
    """Per-body minimum clearance table for one or more profiles (a string entry is an error).

    The sampled verdict says it is only sampled; ``certifications`` (same labels) adds a line per
    profile with the certified status over the whole continuous trajectory.
    """
    lines = []
    for label, profile in profiles.items():
        lines.append(f"{label}:")
        if isinstance(profile, str):
            lines.append(f"  {profile}")
            continue
        for body, worst in profile.worst_per_body().items():
            if worst is None:
                lines.append(f"  {body:<8} no obstacles")
                continue
            lines.append(
                f"  {body:<8} min {worst.clearance:+.6g} m at t = {worst.time:.3f} s vs obstacle {worst.obstacle}, "
                f"tip at {_point(worst.point)} m"
            )
        overall = profile.worst
        if overall is not None:
            dt = _sample_dt(profile)
            every = "" if dt is None else f" every {dt:g} s"
            verdict = f"clear at samples{every}, not certified" if overall.clearance > margin else "NOT clear"
            lines.append(
                f"  overall  min {overall.clearance:+.6g} m ({overall.body}, t = {overall.time:.3f} s): {verdict} (margin {margin:g} m)"
            )
        if certifications is not None and label in certifications:
            lines.append("  " + certification_line(certifications[label], margin))
    return "\n".join(lines)
