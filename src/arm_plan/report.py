"""Plans and clearance profiles out: the plan JSON, the clearance CSV and text summaries.

File contracts (design.md sections 4.2 and 4.3). Every file is written to a temporary neighbour
and renamed into place, so an output file is either complete or absent. Non-finite numbers (an
infinite clearance when there is no obstacle) are written as JSON ``null``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .clearance import ClearanceProfile
from .dynamics.output import joints_to_dict, limits_lines
from .files import atomic_write
from .planner import Plan, knot_velocities
from .polynomial import Trajectory
from .robot import Arm, bundled_urdfs
from .scenario import Scenario

__all__ = ["plan_to_dict", "trajectory_to_dict", "write_json", "write_csv", "profile_csv", "plan_summary",
           "coefficient_table", "profile_summary"]


def _number(value: float | None, digits: int = 12) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), digits)


def _matrix(values: Iterable[Iterable[float]]) -> list[list[float]]:
    return [[round(float(v), 12) for v in row] for row in values]


def _robot_dict(arm: Arm | None) -> dict[str, Any] | None:
    if arm is None:
        return None
    path = arm.urdf_path
    urdf = f"urdf/{path.name}" if path.stem in bundled_urdfs() and path.parent.name == "urdf" else str(path)
    return {
        "urdf": urdf,
        "link_lengths": [round(v, 12) for v in arm.link_lengths],
        "link_radius": max(arm.link_radii),
        "link_radii": list(arm.link_radii),
        "base": [round(float(v), 12) for v in arm.base],
    }


def _trajectory_keys(trajectory: Trajectory) -> dict[str, Any]:
    x, y = trajectory.coefficient_matrices()
    return {
        "durations": [round(float(d), 12) for d in trajectory.durations],
        "knot_times": [round(float(t), 12) for t in trajectory.knots],
        "coefficients": {"x": _matrix(x.T), "y": _matrix(y.T)},
        "path_length": _number(trajectory.arc_length()),
    }


def trajectory_to_dict(scenario: Scenario, trajectory: Trajectory, derivatives: np.ndarray, mode: str) -> dict[str, Any]:
    """The plan JSON shape for a trajectory through the waypoints as given (``arm-plan traj``)."""
    return {
        "name": scenario.name,
        "order": trajectory.order,
        "mode": mode,
        "margin": scenario.margin,
        "waypoints": _matrix(scenario.positions),
        "via_points": [],
        "velocities": _matrix(knot_velocities(derivatives)),
        **_trajectory_keys(trajectory),
        "obstacles": [{"center": list(o.center), "radius": o.radius} for o in scenario.obstacles],
        "robot": None,
        "elbow": None,
        "min_clearance": None,
        "min_clearance_time": None,
        "shift_iterations": None,
        "joints": None,
    }


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The plan JSON (design.md section 4.2), with a few extra keys."""
    scenario = plan.scenario
    return {
        "name": scenario.name,
        "order": plan.trajectory.order,
        "mode": plan.mode,
        "margin": plan.margin,
        "waypoints": _matrix(plan.knots),
        "via_points": [[round(c, 12) for c in v.position] for v in plan.via_points],
        "velocities": _matrix(plan.velocities),
        **_trajectory_keys(plan.trajectory),
        "obstacles": [{"center": list(o.center), "radius": o.radius} for o in scenario.obstacles],
        "robot": _robot_dict(plan.arm),
        "elbow": plan.elbow,
        "min_clearance": _number(plan.min_clearance),
        "min_clearance_time": _number(plan.min_clearance_time),
        "min_clearance_body": plan.min_clearance_body,
        "min_clearance_obstacle": plan.min_clearance_obstacle,
        "sampled_min_clearance": _number(plan.profile.min_clearance),
        "check": plan.check,
        "certified_min_clearance": _number(plan.certified_min_clearance),
        "sample_dt": _number(float(plan.profile.times[1] - plan.profile.times[0]) if plan.profile.times.size > 1 else None),
        "shift": _number(plan.shift),
        "shift_strategy": plan.shift_strategy,
        "shift_iterations": plan.shift_iterations,
        "evaluations": plan.evaluations,
        "distance_queries": plan.queries,
        "via_details": [
            {"obstacle": v.obstacle, "segment": v.segment, "side": "left" if v.side > 0 else "right",
             "tangent": [round(c, 12) for c in v.tangent]}
            for v in plan.via_points
        ],
        "joints": joints_to_dict(plan),
    }


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Write a JSON document atomically."""
    return atomic_write(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def profile_csv(profile: ClearanceProfile) -> str:
    """The clearance CSV (design.md section 4.3) as text."""
    n_obstacles = profile.clearances.shape[2]
    header = ["t", "x", "y", "q1", "q2"]
    header += [f"clearance_{body}_{k}" for body in profile.bodies for k in range(n_obstacles)]
    header.append("min_clearance")
    lines = [",".join(header)]
    flat = profile.clearances.reshape(profile.times.size, -1)
    minimum = profile.by_time
    for i, t in enumerate(profile.times):
        q = ["", ""] if profile.q is None else [f"{profile.q[i, 0]:.12g}", f"{profile.q[i, 1]:.12g}"]
        row = [f"{t:.9g}", f"{profile.points[i, 0]:.12g}", f"{profile.points[i, 1]:.12g}", *q]
        row += [f"{v:.12g}" for v in flat[i]]
        row.append(f"{minimum[i]:.12g}" if math.isfinite(minimum[i]) else "")
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def write_csv(path: str | Path, profile: ClearanceProfile) -> Path:
    """Write the clearance CSV atomically."""
    return atomic_write(path, profile_csv(profile))


def coefficient_table(trajectory: Trajectory) -> str:
    """xtCoeff and ytCoeff in the report's layout, (P+1) x k_max, 4 decimals."""
    out = []
    for name, matrix in zip(("xtCoeff", "ytCoeff"), trajectory.coefficient_matrices()):
        out.append(f"{name} =")
        for row in matrix:
            out.append("  " + " ".join(f"{v:10.4f}" for v in row))
    return "\n".join(out)


def _point(p: Iterable[float]) -> str:
    x, y = p
    return f"({x:.6f}, {y:.6f})"


def plan_summary(plan: Plan) -> str:
    """A short human summary of a plan."""
    lines = [f"plan: {plan.scenario.name or plan.scenario.source or 'scenario'}"]
    if plan.arm is not None:
        l1, l2 = plan.arm.link_lengths
        lines.append(f"  robot      {plan.arm.urdf_path.name} (L1 = {l1:g} m, L2 = {l2:g} m), elbow {plan.elbow:+d}")
    else:
        lines.append("  robot      none (point end-effector)")
    lines.append(f"  order {plan.trajectory.order}, mode {plan.mode}, margin {plan.margin:g} m, shift {plan.shift_strategy}")
    if plan.via_points:
        for v in plan.via_points:
            side = "left" if v.side > 0 else "right"
            lines.append(f"  via point  {_point(v.position)} m, {side} of obstacle {v.obstacle} (tangent {_point(v.tangent)})")
    else:
        lines.append("  via point  none needed")
    lines.append("  durations  " + ", ".join(f"{d:.4f}" for d in plan.trajectory.durations) + " s")
    checked = f"{plan.evaluations} {'trajectory' if plan.evaluations == 1 else 'trajectories'} checked"
    lines.append(f"  shift      {plan.shift:.7f} m after {plan.shift_iterations} iterations "
                 f"({checked}, {plan.queries} distance queries)")
    if math.isfinite(plan.min_clearance):
        lines.append(f"  clearance  min {plan.min_clearance:.9f} m at t = {plan.min_clearance_time:.6f} s, "
                     f"{plan.min_clearance_body} vs obstacle {plan.min_clearance_obstacle}: "
                     f"{'clear' if plan.is_clear else 'NOT clear'}")
        if plan.certified_min_clearance is not None:
            lines.append(f"  certified  clearance >= {plan.certified_min_clearance:.9f} m over the whole continuous trajectory")
    else:
        lines.append("  clearance  no obstacles")
    lines.append(f"  path       {plan.path_length:.6f} m over {plan.trajectory.duration:g} s")
    lines.extend(limits_lines(plan))
    return "\n".join(lines)


def profile_summary(profiles: dict[str, ClearanceProfile | str], margin: float) -> str:
    """Per-body minimum clearance table for one or more profiles (a string entry is an error)."""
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
            lines.append(f"  {body:<8} min {worst.clearance:+.6f} m at t = {worst.time:.3f} s vs obstacle {worst.obstacle}, "
                         f"tip at {_point(worst.point)} m")
        overall = profile.worst
        if overall is not None:
            verdict = "clear" if overall.clearance > margin else "NOT clear"
            lines.append(f"  overall  min {overall.clearance:+.6f} m ({overall.body}, t = {overall.time:.3f} s): {verdict}"
                         f" (margin {margin:g} m)")
    return "\n".join(lines)
