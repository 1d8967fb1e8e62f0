"""Joint travel: how far an arm's joints move along a tip trajectory, for ``--objective joint-motion``.

The joint motion of a two-joint arm following a trajectory with one elbow sign is the total
variation of its joint path, :math:`\\sum |\\Delta q_1| + |\\Delta q_2|` in radians between
consecutive inverse-kinematics samples, :data:`MOTION_SAMPLES` + 1 per segment, each difference
wrapped to :math:`(-\\pi, \\pi]` (:func:`joint_motion`). The surrogate model
(:mod:`.surrogate`) measures the same on its own samples (:func:`wrapped_motion`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.errors import UnreachableError
from arm_plan.robot.planar import wrap
from arm_plan.types import FloatArray

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm
    from arm_plan.trajectory.polynomial import Trajectory

__all__ = ["MOTION_SAMPLES", "joint_motion", "motion_or_inf", "wrapped_motion"]

#: Inverse-kinematics samples per segment for the joint motion (one more with both ends).
MOTION_SAMPLES = 400


def wrapped_motion(q: FloatArray) -> FloatArray:
    """``sum |dq|`` along axis -2 of ``(..., samples, joints)`` radians, differences wrapped."""
    dq = np.diff(q, axis=-2)
    dq = wrap(dq)
    out: FloatArray = np.sum(np.abs(dq), axis=(-2, -1))
    return out


def joint_motion(arm: Arm, trajectory: Trajectory, elbow: int, samples: int = MOTION_SAMPLES) -> float:
    """Total joint motion :math:`\\sum |\\Delta q_1| + |\\Delta q_2|` (radians) of ``arm`` following
    ``trajectory`` with ``elbow``: inverse kinematics at ``samples`` + 1 times per segment.

    Raises:
        UnreachableError: a sample is out of reach.
    """
    knots = trajectory.knots
    f = np.linspace(0.0, 1.0, samples + 1)
    times = (knots[:-1, None] + f[None, :] * np.diff(knots)[:, None]).ravel()
    q = arm.inverse_kinematics(trajectory.position(times), elbow, times)
    return float(wrapped_motion(q))


def motion_or_inf(arm: Arm, trajectory: Trajectory, elbow: int) -> float:
    """:func:`joint_motion` in radians, ``inf`` when a sample is out of reach (between a judge's
    samples): such a trajectory never counts as less motion."""
    try:
        return joint_motion(arm, trajectory, elbow)
    except UnreachableError:
        return math.inf
