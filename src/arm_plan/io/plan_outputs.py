"""Plans out: the plan JSON (the clearance CSV is :mod:`arm_plan.io.clearance_csv`, the text
summaries :mod:`arm_plan.io.summaries`).

File contracts (design.md sections 4.2 and 4.3). Numbers are written **losslessly**: every float
goes out as Python's shortest repr that round-trips (``float(repr(x)) == x``), so a plan file
reproduces the plan bit for bit (:func:`arm_plan.io.plan_file.load_plan`). Non-finite numbers (an
infinite clearance when there is no obstacle) are JSON ``null``; in the CSV they are ``inf`` and
``nan``, which ``numpy.loadtxt`` reads. Plan files carry ``schema_version`` (:data:`SCHEMA_VERSION`);
the shape is described by the JSON Schema ``arm_plan/data/schema/plan.schema.json``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.io.clearance_csv import profile_csv, write_csv
from arm_plan.io.joint_outputs import joints_to_dict, plan_tip_profile, tip_to_dict
from arm_plan.io.summaries import coefficient_table, metres, plan_summary, profile_summary
from arm_plan.planner import Plan, knot_velocities
from arm_plan.robot.arm import Arm, bundled_urdfs, resolve_urdf
from arm_plan.robot.motion import FreeDirections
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
