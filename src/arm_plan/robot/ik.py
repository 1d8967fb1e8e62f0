"""Inverse kinematics of a planar arm: joint angles for tip points, one elbow sign, within the limits.

The closed forms are in :mod:`arm_plan.robot.planar` (two links to the tip, or to the wrist for N >= 3
joints given the free directions of links 3..N). This module chooses among the whole turns (a
continuous path in time, each point on its own, or the turn nearest a reference path:
:func:`nearest_turns`) and refuses, with one line naming the time and the point, what the arm
cannot do: out of reach, on the singular boundary, outside the joint limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.errors import RobotError, UnreachableError
from arm_plan.robot.planar import Planar, free_links, unwrap
from arm_plan.types import FloatArray

__all__ = ["SINGULAR_TOLERANCE", "InverseKinematics", "nearest_turns"]

#: Points closer than this to the workspace boundary (metres) count as the singularity.
SINGULAR_TOLERANCE = 1e-9


@dataclass(frozen=True)
class InverseKinematics:
    """The inverse kinematics of one arm.

    Attributes:
        planar: its planar constants.
        lower, upper: ``(N,)`` joint limits, radians.
        joint_names: the URDF's joint names, for messages.
    """

    planar: Planar
    lower: FloatArray
    upper: FloatArray
    joint_names: tuple[str, ...]

    @property
    def dof(self) -> int:
        """Number of joints."""
        return self.planar.dof

    def solve(
        self,
        points: ArrayLike,
        elbow: int,
        times: ArrayLike | None = None,
        continuous: bool | None = None,
        free: ArrayLike | None = None,
    ) -> FloatArray:
        """Joint angles ``(n, N)``: :meth:`arm_plan.robot.arm.Arm.inverse_kinematics` (its arguments,
        turns and refusals are documented there)."""
        q = self.angles(points, elbow, times, continuous, free)
        self.check_limits(q, points, elbow, times)
        return q

    def angles(
        self,
        points: ArrayLike,
        elbow: int,
        times: ArrayLike | None = None,
        continuous: bool | None = None,
        free: ArrayLike | None = None,
    ) -> FloatArray:
        """The joint angles of :meth:`solve` ``(n, N)`` (radians), their whole turns chosen the same
        way, before the limit check (:meth:`check_limits`): reach and singularity are refused, the
        limits are not checked."""
        if elbow not in (1, -1):
            raise RobotError(f"elbow must be +1 or -1, got {elbow!r}")
        p = np.atleast_2d(np.asarray(points, dtype=float))
        where = self._where(times)
        t = None if times is None else np.asarray(times, dtype=float).reshape(-1)
        q = self._raw_angles(p, elbow, times, where, self._free(free, p.shape[0]))
        if continuous if continuous is not None else t is not None:
            order = None if t is None or np.all(t[1:] >= t[:-1]) else np.argsort(t, kind="stable")
            if order is None:
                q = self._into_limits_along(unwrap(q))
            else:
                q[order] = self._into_limits_along(unwrap(q[order]))
        else:
            q = self._into_limits_each(q)
        return q

    def check_limits(self, q: FloatArray, points: ArrayLike, elbow: int, times: ArrayLike | None = None) -> None:
        """Refuse joint angles ``q`` ``(n, N)`` (radians) outside the joint limits (1e-12 rad of
        slack), naming the first sample's tip point (metres) and time (seconds) as :meth:`solve` does.

        Raises:
            UnreachableError: a joint angle outside its limits.
        """
        if q.size == 0:
            return
        inside = all(q[:, j].min() >= self.lower[j] - 1e-12 and q[:, j].max() <= self.upper[j] + 1e-12 for j in range(self.dof))
        if not inside:  # (column by column: numpy reduces (n, N) along axis 0 slowly)
            p = np.atleast_2d(np.asarray(points, dtype=float))
            bad = ~((q >= self.lower - 1e-12) & (q <= self.upper + 1e-12))
            i, j = (int(v[0]) for v in np.nonzero(bad))
            raise UnreachableError(
                f"tip point ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m{self._where(times)(i)} needs joint {self.joint_names[j]!r} "
                f"at {q[i, j]:.6g} rad with elbow {elbow:+d}, outside its limits [{self.lower[j]:.6g}, {self.upper[j]:.6g}] rad",
                time=self._time(times, i),
                point=(float(p[i, 0]), float(p[i, 1])),
            )

    def _free(self, free: ArrayLike | None, n: int) -> FloatArray | None:
        """``free`` checked against the number of joints: ``(n, N - 2)``, or None for two joints."""
        if self.dof == 2:
            if free is not None:
                raise RobotError("free directions are for arms of 3 or more joints; this arm has two")
            return None
        if free is None:
            raise RobotError(f"an arm of {self.dof} joints needs the free directions of {free_links(self.dof)} (radians)")
        values = np.asarray(free, dtype=float)
        if values.size != n * (self.dof - 2):
            raise RobotError(f"free directions: need {n} x {self.dof - 2} values, got shape {values.shape}")
        return values.reshape(n, self.dof - 2)

    def _raw_angles(
        self, p: FloatArray, elbow: int, times: ArrayLike | None, where: Callable[[int], str], free: FloatArray | None = None
    ) -> FloatArray:
        """Joint angles wrapped into [-pi, pi), reach and singularity checked."""
        l1, l2 = self.planar.lengths[:2]
        target = p if free is None else self.planar.wrist(p, free)
        dx, dy = target[:, 0] - self.planar.base[0], target[:, 1] - self.planar.base[1]
        r2 = dx * dx + dy * dy
        r = np.sqrt(r2)
        self._check_reach(p, r, times, where, free is not None)
        c2 = np.clip((r2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
        s2 = elbow * np.sqrt((1.0 - c2) * (1.0 + c2))
        theta2 = np.arctan2(s2, c2)
        a1 = np.arctan2(dy, dx) - np.arctan2(l2 * s2, l1 + l2 * c2)
        p1, p2 = self.planar.offsets[:2]
        s1, sign2 = self.planar.signs[:2]
        q = np.empty((p.shape[0], self.dof))
        q[:, 0] = s1 * (a1 - p1)
        q[:, 1] = sign2 * (theta2 - (p2 - p1))
        if free is not None:
            relative = np.concatenate([(a1 + theta2)[:, None], free], axis=1) - np.asarray(self.planar.offsets[1:])  # links 2..N
            q[:, 2:] = np.diff(relative, axis=1) * np.asarray(self.planar.signs[2:], dtype=float)
        return np.asarray(q - 2 * math.pi * np.floor((q + math.pi) / (2 * math.pi)), dtype=float)  # into [-pi, pi)

    def _check_reach(self, p: FloatArray, r: FloatArray, times: ArrayLike | None, where: Callable[[int], str], wrist: bool) -> None:
        """Refuse a point whose distance ``r`` from the base (of its wrist, for N >= 3) links 1 and
        2 cannot reach, or reach only fully stretched or folded."""
        l1, l2 = self.planar.lengths[:2]
        reach, min_reach = l1 + l2, abs(l1 - l2)
        if not np.any((r >= reach - SINGULAR_TOLERANCE) | (r <= min_reach + SINGULAR_TOLERANCE)):
            return
        outside = (r > reach + SINGULAR_TOLERANCE) | (r < min_reach - SINGULAR_TOLERANCE)
        singular = (np.abs(r - reach) <= SINGULAR_TOLERANCE) | (np.abs(r - min_reach) <= SINGULAR_TOLERANCE)
        what = "links 1 and 2 fully stretched or folded" if wrist else "arm fully stretched or folded"
        for mask, why in ((outside, "is out of reach"), (singular, f"is on the singular boundary ({what})")):
            if np.any(mask):
                i = int(np.flatnonzero(mask)[0])
                subject = "its wrist (joint 3's axis)" if wrist else "its distance from the base"
                raise UnreachableError(
                    f"tip point ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m{where(i)} {why}: "
                    + (
                        f"{subject} is {r[i]:.6g} m from the base with these free directions, links 1 and 2 reach "
                        f"{min_reach:.6g} to {reach:.6g} m"
                        if wrist
                        else f"{subject} is {r[i]:.6g} m, the arm reaches {min_reach:.6g} to {reach:.6g} m"
                    ),
                    time=self._time(times, i),
                    point=(float(p[i, 0]), float(p[i, 1])),
                )

    def _into_limits_along(self, q: FloatArray) -> FloatArray:
        """Shift each joint's whole path by the fewest whole turns that bring it into the limits, if any."""
        if q.size == 0:
            return q
        for j in range(self.dof):
            low, high = float(q[:, j].min()), float(q[:, j].max())
            for turns in (0, -1, 1, -2, 2):
                shift = 2 * math.pi * turns
                if low + shift >= self.lower[j] - 1e-12 and high + shift <= self.upper[j] + 1e-12:
                    if turns:
                        q[:, j] += shift
                    break
        return q

    def _into_limits_each(self, q: FloatArray) -> FloatArray:
        """Shift each angle on its own by the fewest whole turns that bring it into the limits, if any."""
        turns = np.array([0.0, -1.0, 1.0, -2.0, 2.0])
        for j in range(self.dof):
            if self.lower[j] <= -math.pi and self.upper[j] >= math.pi:
                continue  # [-pi, pi) is inside the limits: nothing to shift
            candidates = q[:, j, np.newaxis] + 2 * math.pi * turns  # (n, 5)
            inside = (candidates >= self.lower[j] - 1e-12) & (candidates <= self.upper[j] + 1e-12)
            first = np.argmax(inside, axis=1)  # the first candidate inside, 0 (unchanged) if none
            q[:, j] = candidates[np.arange(q.shape[0]), first]
        return q

    @staticmethod
    def _time(times: ArrayLike | None, i: int) -> float | None:
        return None if times is None else float(np.asarray(times, dtype=float).reshape(-1)[i])

    @staticmethod
    def _where(times: ArrayLike | None) -> Callable[[int], str]:
        if times is None:
            return lambda i: ""
        t = np.asarray(times, dtype=float).reshape(-1)
        return lambda i: f" at t = {t[i]:.6g} s"


def nearest_turns(q: FloatArray, reference: FloatArray) -> FloatArray:
    """``q`` ``(n, N)`` radians with whole turns added, each angle the one nearest its ``reference``
    (radians, the same shape); an angle already nearest is kept bit for bit."""
    turns = np.round((reference - q) / (2 * math.pi))
    out: FloatArray = np.where(turns != 0.0, q + 2 * math.pi * turns, q)
    return out
