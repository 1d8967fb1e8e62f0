"""The text summaries of plans and clearance profiles (for reading, not parsing): the ``plan``
summary, the ``clearance`` table per body, the certification line and the report's coefficient
table. Clearances in metres (:func:`metres`), times in seconds.

A summary says how a clearance was obtained: "certified" for a bound valid over the whole
continuous trajectory, "at samples every dt s, not certified" otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from arm_plan.clearance.certify import Certification
from arm_plan.clearance.engine import ClearanceProfile
from arm_plan.io.joint_outputs import limits_lines
from arm_plan.planner import Plan
from arm_plan.robot.planar import free_links
from arm_plan.trajectory.polynomial import Trajectory

__all__ = ["certification_line", "coefficient_table", "metres", "plan_summary", "profile_summary"]


def metres(value: float | None, places: int = 9) -> str:
    """A length for people: fixed point with ``places`` decimals, scientific when that would hide it.

    ``metres(0.1575)`` is ``"0.157500000"``; ``metres(1.3e-13)`` is ``"1.3e-13"``, never ``"0.000000000"``.
    """
    if value is None:
        return "none"
    if value != 0 and math.isfinite(value) and abs(value) < 10.0 ** (2 - places):
        return f"{value:.2g}"
    return f"{value:.{places}f}"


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
