"""A plan's joint and tip profiles and how they are reported: JSON ``joints`` and ``tip``, CSV columns
and the ``limits`` lines.

The formatting of design.md 6.1 lives here so that :mod:`arm_plan.io.plan_outputs` and :mod:`arm_plan.cli.commands`
only call it. The joint profile itself is :attr:`arm_plan.planner.Plan.joint_profile` (computed
once per plan).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from arm_plan.dynamics.model import PlanarModel, joint_motion, torques, torques_rnea
from arm_plan.dynamics.peaks import QUANTITIES, UNITS
from arm_plan.dynamics.tip_peaks import TIP_QUANTITIES, TIP_UNITS, TipLimits, TipProfile, tip_profile

if TYPE_CHECKING:
    from arm_plan.planner import Plan
    from arm_plan.robot.arm import Arm
    from arm_plan.robot.motion import FreeDirections
    from arm_plan.trajectory.polynomial import Trajectory
    from arm_plan.trajectory.time_law import TimedPath

__all__ = [
    "JOINT_COLUMNS",
    "csv_columns",
    "insert_joint_columns",
    "joint_column_names",
    "joint_columns",
    "joint_csv",
    "joints_to_dict",
    "limit_ratio_readout",
    "limits_lines",
    "motion_columns",
    "peak_velocity_ratio",
    "plan_csv_columns",
    "plan_tip_profile",
    "tip_line",
    "tip_to_dict",
]

#: CSV columns the joint profile of a two-joint arm adds after ``min_clearance`` (design.md 6.1).
JOINT_COLUMNS: tuple[str, ...] = ("dq1", "dq2", "ddq1", "ddq2", "tau1", "tau2")


def joint_column_names(dof: int) -> tuple[str, ...]:
    """``dq1..dqN, ddq1..ddqN, tau1..tauN``: the joint columns of an arm of ``dof`` joints (design.md 7)."""
    return tuple(f"{prefix}{j + 1}" for prefix in ("dq", "ddq", "tau") for j in range(dof))


_SHORT = {"velocity": "speed", "acceleration": "accel", "effort": "torque"}


def _numbers(values: Any) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def joints_to_dict(plan: Plan) -> dict[str, Any] | None:
    """The plan JSON's ``joints`` (design.md 6.1, extra keys after the contract's); None for a point."""
    profile = plan.joint_profile
    if profile is None:
        return None
    out: dict[str, Any] = {"names": list(profile.names)}
    for c, quantity in enumerate(QUANTITIES):
        out[f"peak_{quantity}"] = _numbers(profile.peaks[c])
        out[f"peak_{quantity}_time"] = _numbers(profile.peak_times[c])
    for quantity, limit in zip(QUANTITIES, profile.limits.matrix(), strict=True):
        out[f"{quantity}_limit"] = _numbers(limit)
    worst = profile.worst
    out.update(
        {
            "within_limits": profile.within_limits,
            "time_scale": profile.time_scale,
            "worst": None
            if worst is None
            else {
                "quantity": worst[0],
                "joint": profile.names[worst[1]],
                "ratio": worst[2] if math.isfinite(worst[2]) else None,
                "time": worst[3],
            },
            "gravity": list(profile.gravity),
            "singular_time": profile.singular_time,
            "min_sin_elbow": profile.min_sin_elbow,
            "min_sin_elbow_time": profile.min_sin_time,
            "has_inertia": profile.has_inertia,
        }
    )
    return out


def plan_tip_profile(plan: Plan) -> TipProfile | None:
    """The tip's speed and acceleration peaks over the executed motion against the scenario's tip
    limits (:mod:`arm_plan.dynamics.tip_peaks`); None when the scenario gives no tip limit."""
    limits = TipLimits.of(plan.scenario.limits)
    return tip_profile(plan.motion, limits) if limits.any else None


def tip_to_dict(profile: TipProfile | None) -> dict[str, Any] | None:
    """The plan JSON's ``tip`` (design.md 9): peaks (m/s, m/s^2), their times (s), the limits, the
    verdict and the worst; None without tip limits."""
    if profile is None:
        return None
    out: dict[str, Any] = {}
    for c, quantity in enumerate(TIP_QUANTITIES):
        out[f"peak_{quantity}"] = _numbers(profile.peaks[c : c + 1])[0]
        out[f"peak_{quantity}_time"] = float(profile.peak_times[c])
    for quantity, limit in zip(TIP_QUANTITIES, profile.limits.vector(), strict=True):
        out[f"{quantity}_limit"] = _numbers([limit])[0]
    worst = profile.worst
    assert worst is not None
    out["within_limits"] = profile.within_limits
    out["worst"] = {"quantity": worst[0], "ratio": worst[1] if math.isfinite(worst[1]) else None, "time": worst[2]}
    return out


def tip_line(profile: TipProfile | None) -> list[str]:
    """The summary's tip ``limits`` line: each tip peak over its limit, the worst named; [] without tip limits."""
    if profile is None:
        return []
    ratios = profile.ratios
    items = [f"{q} {ratios[c]:.4g}" for c, q in enumerate(TIP_QUANTITIES) if not math.isnan(ratios[c])]
    worst = profile.worst
    assert worst is not None
    quantity, _, time = worst
    c = TIP_QUANTITIES.index(quantity)
    verdict = (
        f"worst tip {quantity} {profile.peaks[c]:.6g} {TIP_UNITS[quantity]} over {profile.limits.vector()[c]:.6g} at t = {time:.6f} s: "
        f"{'within limits' if profile.within_limits else 'BEYOND limits'}"
    )
    if profile.jump_time is not None:
        verdict += (
            f" (order 1: the tip velocity jumps, the first time at t = {profile.jump_time:.6f} s: its acceleration is unbounded there)"
        )
    return [f"  limits     tip peak/limit {', '.join(items)}; {verdict}"]


def limits_lines(plan: Plan) -> list[str]:
    """The summary's ``limits`` lines: each joint's peak over its limit, the worst named ([] for a
    point); then the tip's, when the scenario gives tip limits."""
    return _joint_line(plan) + tip_line(plan_tip_profile(plan))


def _joint_line(plan: Plan) -> list[str]:
    profile = plan.joint_profile
    if profile is None:
        return []
    ratios = profile.ratios
    parts = []
    for j, name in enumerate(profile.names):
        items = [f"{_SHORT[q]} {ratios[c, j]:.4g}" for c, q in enumerate(QUANTITIES) if not math.isnan(ratios[c, j])]
        parts.append(f"{name} " + (", ".join(items) if items else "no limits"))
    worst = profile.worst
    if profile.singular_time is not None:
        verdict = f"SINGULAR at t = {profile.singular_time:.6f} s (arm stretched or folded): joint speeds are unbounded"
    elif worst is None:
        verdict = "no limits given (URDF <limit velocity effort> or the scenario's [limits])"
    else:
        quantity, j, _, time = worst
        c = QUANTITIES.index(quantity)
        verdict = (
            f"worst {profile.names[j]} {_SHORT[quantity]} {profile.peaks[c, j]:.6g} {UNITS[quantity]} over "
            f"{profile.limits.matrix()[c, j]:.6g} at t = {time:.6f} s: "
            f"{'within limits' if profile.within_limits else 'BEYOND limits'}"
        )
    if profile.jumps:
        count = len(profile.jumps)
        verdict += (
            f" (order 1: the joint velocities jump at {count} instant{'s' if count > 1 else ''}, the first at "
            f"t = {profile.jumps[0].time:.6f} s: acceleration and torque are unbounded there)"
        )
    # The planned timing's scale is 1 up to the rounding of its split durations' sum: not a retime.
    scale = "" if abs(profile.time_scale - 1.0) <= 1e-12 else f", time scale {profile.time_scale:.6f}"
    massless = "" if profile.has_inertia else " (the URDF has no <inertial>: every torque is 0)"
    return [f"  limits     peak/limit {'; '.join(parts)}; {verdict}{scale}{massless}"]


def motion_columns(
    arm: Arm | None,
    trajectory: Trajectory | TimedPath,
    elbow: int | None,
    gravity: Sequence[float],
    times: np.ndarray,
    free: FreeDirections | None = None,
) -> np.ndarray | None:
    """``(n, 3 N)`` dq1..dqN (rad/s), ddq1..ddqN (rad/s^2), tau1..tauN (N m) at ``times`` (s); None for a point.

    ``trajectory`` may be a path under a time law (the executed motion, times executed). At a knot
    the segment starting there is used (as everywhere in the profiles). Two joints: the closed
    forms, NaN at a singular sample. Three or more: ``free`` (the directions of links 3..N) is
    required; the speeds and accelerations are :meth:`arm_plan.robot.motion.ArmMotion.state`'s,
    the torques Pinocchio's RNEA at that state.

    Raises:
        UnreachableError: (3 or more joints) the arm cannot follow the motion at some sample.
    """
    if arm is None or elbow is None:
        return None
    if arm.dof > 2:
        from arm_plan.robot.motion import ArmMotion

        state = ArmMotion(arm, trajectory, 1 if elbow > 0 else -1, free).state(times)
        tau = torques_rnea(arm, state.q, state.dq, state.ddq, gravity) if state.q.shape[0] else np.empty_like(state.q)
        return np.concatenate([state.dq, state.ddq, tau], axis=1)
    planar = PlanarModel.from_arm(arm)
    motion = joint_motion(planar, elbow, trajectory.position(times), trajectory.velocity(times), trajectory.acceleration(times))
    finite: np.ndarray = np.all(np.isfinite(motion.qdot), axis=1) & np.all(np.isfinite(motion.qddot), axis=1)
    tau = torques(planar, motion.q, np.where(finite[:, None], motion.qdot, 0.0), np.where(finite[:, None], motion.qddot, 0.0), gravity)
    tau[~finite] = np.nan
    return np.concatenate([motion.qdot, motion.qddot, tau], axis=1)


def joint_columns(plan: Plan, times: np.ndarray) -> np.ndarray | None:
    """:func:`motion_columns` of a plan (its arm, executed motion, elbow, free directions, scenario gravity)."""
    return motion_columns(plan.arm, plan.motion, plan.elbow, plan.scenario.gravity, times, plan.free)


def insert_joint_columns(text: str, columns: np.ndarray | None) -> str:
    """The clearance CSV ``text`` with ``dq1..dqN,ddq1..ddqN,tau1..tauN`` inserted after ``min_clearance``.

    ``columns`` holds one row per CSV row, ``(n, 3 N)`` (None: two joints' empty cells, for a point
    end-effector).
    """
    lines = text.rstrip("\n").split("\n")
    header = lines[0].split(",")
    at = header.index("min_clearance") + 1 if "min_clearance" in header else len(header)
    if columns is not None and len(lines) - 1 != columns.shape[0]:
        raise ValueError(f"the CSV has {len(lines) - 1} rows but there are {columns.shape[0]} timesteps")
    names = JOINT_COLUMNS if columns is None else joint_column_names(columns.shape[1] // 3)
    out = [",".join(header[:at] + list(names) + header[at:])]
    for i, line in enumerate(lines[1:]):
        cells = line.split(",")
        extra = [""] * len(names) if columns is None else [f"{v:.12g}" if math.isfinite(v) else "" for v in columns[i]]
        out.append(",".join(cells[:at] + extra + cells[at:]))
    return "\n".join(out) + "\n"


def joint_csv(plan: Plan, text: str) -> str:
    """The plan's clearance CSV ``text`` (one row per ``plan.profile`` timestep) with the joint columns."""
    return insert_joint_columns(text, joint_columns(plan, plan.profile.times))


def limit_ratio_readout(plan: Plan, times: np.ndarray) -> list[str]:
    """Per time, a readout line ``"\\nlimit 0.83 joint2 torque"``: the largest |value| over its limit
    at that instant; empty strings for a point end-effector or an arm without limits."""
    profile = plan.joint_profile
    columns = joint_columns(plan, times)
    if profile is None or columns is None or not profile.limits.any:
        return [""] * len(times)
    limits = profile.limits.matrix().reshape(-1)  # dq1..dqN, ddq1..ddqN, tau1..tauN order
    dof = len(profile.names)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratios = np.abs(columns) / limits
    ratios = np.where(np.isnan(ratios), -np.inf, ratios)
    out = []
    for row in ratios:
        k = int(np.argmax(row))
        quantity = QUANTITIES[k // dof]
        out.append(f"\nlimit {row[k]:.2f} {profile.names[k % dof]} {_SHORT[quantity]}" if np.isfinite(row[k]) else "\nlimit singular")
    return out


def csv_columns(
    arm: Arm | None,
    trajectory: Trajectory | TimedPath,
    elbow: int | None,
    gravity: Sequence[float],
    times: np.ndarray,
    free: FreeDirections | None = None,
) -> dict[str, np.ndarray]:
    """The joint columns by name (``dq1`` .. ``tauN``, :func:`motion_columns`), two joints' NaN for a
    point end-effector, for a CSV writer that takes extra columns (``profile_csv(profile, extra=...)``)."""
    columns = motion_columns(arm, trajectory, elbow, gravity, times, free)
    if columns is None:
        columns = np.full((np.size(times), 6), np.nan)
    return {name: columns[:, k] for k, name in enumerate(joint_column_names(columns.shape[1] // 3))}


def plan_csv_columns(plan: Plan) -> dict[str, np.ndarray]:
    """:func:`csv_columns` of a plan at its profile's times."""
    return csv_columns(plan.arm, plan.motion, plan.elbow, plan.scenario.gravity, plan.profile.times, plan.free)


def peak_velocity_ratio(plan: Plan) -> float | None:
    """Largest joint-speed peak over its velocity limit (dimensionless; ``inf`` at a singularity),
    None for a point end-effector or an arm without velocity limits (the sweep's column)."""
    profile = plan.joint_profile
    if profile is None:
        return None
    velocity = profile.ratios[0]
    limited = velocity[~np.isnan(velocity)]
    return float(limited.max()) if limited.size else None
