"""Per-joint limits (:class:`JointLimits`: rad/s, rad/s^2, N m) and the joint profile measured
against them (:class:`JointProfile`, its :class:`VelocityJump` s), as found by
:func:`arm_plan.dynamics.peaks.joint_profile`.

**Limits** (design.md 6.1): the URDF's ``<limit velocity effort>`` (0 or absent = none), overridden
per quantity by the scenario's ``[limits]`` table (one number per joint); acceleration limits
come only from the scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from arm_plan.errors import ScenarioError
from arm_plan.robot.arm import Arm
from arm_plan.scenario import Limits
from arm_plan.types import FloatArray

__all__ = ["LIMIT_TOLERANCE", "QUANTITIES", "UNITS", "JointLimits", "JointProfile", "VelocityJump", "resolve_limits"]

QUANTITIES: tuple[str, str, str] = ("velocity", "acceleration", "effort")
UNITS: dict[str, str] = {"velocity": "rad/s", "acceleration": "rad/s^2", "effort": "N m"}
#: A peak this little (relative) above its limit still counts as within it: the peaks themselves are
#: accurate to about 1e-12, so a retimed plan that meets its limit exactly is not called beyond it.
LIMIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, NaN where there is none.

    Attributes:
        velocity: ``(N,)`` rad/s.
        acceleration: ``(N,)`` rad/s^2.
        effort: ``(N,)`` N m.
    """

    velocity: FloatArray
    acceleration: FloatArray
    effort: FloatArray

    def matrix(self) -> FloatArray:
        """``(3, N)``: rows velocity, acceleration, effort (QUANTITIES order)."""
        return np.stack([self.velocity, self.acceleration, self.effort])

    @property
    def any(self) -> bool:
        """True when at least one limit is given."""
        return bool(np.any(np.isfinite(self.matrix())))


def _urdf_limit(arm: Arm, attribute: str, model_attribute: str) -> FloatArray:
    values = getattr(arm, attribute, None)
    if values is None:
        values = getattr(arm.model, model_attribute)
    out = np.array(values, dtype=float).reshape(-1)[: arm.dof].copy()
    out[~(np.isfinite(out) & (out > 0))] = np.nan
    return out


def resolve_limits(arm: Arm, limits: Limits | None = None) -> JointLimits:
    """The URDF's velocity and effort limits, completed or overridden by the scenario's ``[limits]``.

    Raises:
        ScenarioError: a ``[limits]`` array does not give one number per joint of ``arm`` (exit 2).
    """
    given = {"velocity": _urdf_limit(arm, "velocity_limit", "velocityLimit"), "acceleration": np.full(arm.dof, np.nan)}
    given["effort"] = _urdf_limit(arm, "effort_limit", "effortLimit")
    for key in QUANTITIES:
        value = None if limits is None else getattr(limits, key)
        if value is None:
            continue
        if len(value) != arm.dof:
            raise ScenarioError(f"limits.{key} gives {len(value)} numbers but the arm has {arm.dof} joints: give one per joint")
        given[key] = np.array(value, dtype=float)
    return JointLimits(given["velocity"], given["acceleration"], given["effort"])


class VelocityJump(NamedTuple):
    """A jump of the joint velocities (order 1 only): at ``time`` (s) they go from ``before`` to
    ``after`` (rad/s; zeros outside the motion, where the arm is at rest). ``loaded[j]``: the jump's
    torque impulse M(q)Δq̇ is not 0 in joint j, so its torque is unbounded there (with inertia)."""

    time: float
    before: tuple[float, ...]
    after: tuple[float, ...]
    loaded: tuple[bool, ...]


@dataclass(frozen=True)
class JointProfile:
    """Peaks of |q̇|, |q̈| and |τ| per joint over a whole trajectory, against the limits.

    Attributes:
        names: the joint names in chain order (N of them).
        peaks: ``(3, N)`` largest absolute value per quantity (QUANTITIES order) and joint: rad/s,
            rad/s^2, N m; ``inf`` when the trajectory meets the singularity.
        peak_times: ``(3, N)`` when each peak occurs, seconds.
        segment_peaks: ``(k_max, 3, N)`` the same per polynomial segment.
        limits: the limits in force.
        gravity: world gravity used for the torques, m/s^2.
        min_sin_elbow: smallest |sin(a2 - a1)| seen (links 1 and 2), and ``min_sin_time`` when (seconds).
        singular_time: a time at which the arm is singular (joint rates unbounded), or None.
        time_scale: the plan's total duration over the scenario's (1 unless retimed).
        has_inertia: False when the URDF gives no mass or inertia (every torque is then 0).
        jumps: where the joint velocities jump (order 1): the acceleration there is unbounded,
            and so is the torque of every joint the jump loads (with inertia); empty otherwise.
        piece_peaks: ``(K, 3, N)`` the peaks per piece searched: the polynomial segments, or a
            time law's intervals, cut at the free directions' knots for N >= 3 (0 for pieces
            not searched); None when not recorded.
    """

    names: tuple[str, ...]
    peaks: FloatArray
    peak_times: FloatArray
    segment_peaks: FloatArray
    limits: JointLimits
    gravity: tuple[float, float, float]
    min_sin_elbow: float
    min_sin_time: float
    singular_time: float | None
    time_scale: float = 1.0
    has_inertia: bool = True
    jumps: tuple[VelocityJump, ...] = ()
    piece_peaks: FloatArray | None = None

    @property
    def ratios(self) -> FloatArray:
        """``(3, N)`` peak over limit; NaN where there is no limit."""
        with np.errstate(invalid="ignore"):
            return self.peaks / self.limits.matrix()

    @property
    def worst(self) -> tuple[str, int, float, float] | None:
        """``(quantity, joint index, ratio, time)`` of the largest peak over its limit; None without limits."""
        ratios = self.ratios
        if not np.any(np.isfinite(self.limits.matrix())):
            return None
        filled = np.where(np.isnan(ratios), -np.inf, ratios)
        c, j = np.unravel_index(int(np.argmax(filled)), filled.shape)
        return QUANTITIES[int(c)], int(j), float(ratios[c, j]), float(self.peak_times[c, j])

    @property
    def worst_ratio(self) -> float:
        """The largest peak over its limit (NaN without limits)."""
        worst = self.worst
        return math.nan if worst is None else worst[2]

    @property
    def within_limits(self) -> bool:
        """True when no peak exceeds its limit (by more than ``LIMIT_TOLERANCE``) and the arm never
        meets the singularity. A peak that is not a number where a limit applies is not within it."""
        ratios = self.ratios
        unlimited = np.isnan(self.limits.matrix())
        return self.singular_time is None and bool(np.all(unlimited | (ratios <= 1.0 + LIMIT_TOLERANCE)))
