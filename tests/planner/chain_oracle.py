"""The check of a plan of an arm of 3 or more joints by the test's own kinematics and distances,
shared by the planner's chain tests (``from chain_oracle import check_plan``; this folder is on the
path of its test modules).

Every ``DT`` = 1e-4 s of the executed motion (its end included) the plan must be clear by the
oracle, follow its tip path (1e-6 m), keep its joint limits and speed limits; its evaluated worst
clearance must be the oracle's at that time (1e-9 m: an evaluated minimum may lie between the
oracle's samples, so it is not compared with their minimum); a certified bound must be at or below
both; every waypoint is passed at its time (1e-9 m), at its orientation when given (1e-9 rad).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from chain_family import Chain, oracle_clearances, oracle_joint_positions

__all__ = ["DT", "check_plan"]

#: The oracle's sample step, seconds.
DT = 1e-4

Discs = Sequence[tuple[tuple[float, float], float]]


def check_plan(
    result, chain: Chain, discs: Discs, clearances: Callable[[Chain, np.ndarray, Discs], np.ndarray] = oracle_clearances
) -> float:
    """Check ``result`` (a :class:`arm_plan.Plan` of ``chain`` among the obstacle ``discs``, each
    ``((x, y), radius)`` in metres) as the module docstring says, the distances by ``clearances``
    (``(n, N + 1, discs)`` metres, like :func:`chain_family.oracle_clearances`); returns the true
    (dense) minimum clearance, metres."""
    arm = result.arm
    t = np.append(np.arange(0.0, result.duration, DT), result.duration)
    q = result.joint_motion.configurations(t)
    points = oracle_joint_positions(chain, q)
    np.testing.assert_allclose(points[:, -1], result.trajectory.position(t), rtol=0, atol=1e-6)
    assert np.all(q >= arm.lower - 1e-12) and np.all(q <= arm.upper + 1e-12)
    steps = np.abs(np.diff(q, axis=0)).max(axis=0)
    assert np.all(steps <= arm.velocity_limit * DT * (1 + 1e-9)), steps / DT
    true = float(clearances(chain, q, discs).min())
    assert true > result.margin
    worst = result.worst  # an evaluated clearance: the oracle's at that time
    at = clearances(chain, result.joint_motion.configurations([worst.time]), discs)
    assert abs(float(at.min()) - worst.clearance) <= 1e-9
    if result.check == "certified":  # a lower bound of the true minimum, so of the dense one
        assert result.certified_min_clearance is not None and result.certified_min_clearance <= min(true, worst.clearance)
    for w, time in zip(result.scenario.waypoints, np.concatenate([[0.0], np.cumsum(result.scenario.durations)]), strict=True):
        at = result.joint_motion.configurations([time])
        points = oracle_joint_positions(chain, at)[0]
        np.testing.assert_allclose(points[-1], w.position, rtol=0, atol=1e-9)
        if w.orientation is not None:  # the last link's vector against (cos o, sin o): exact for any o
            link, want = points[-1] - points[-2], (math.cos(w.orientation), math.sin(w.orientation))
            off = math.atan2(link[0] * want[1] - link[1] * want[0], link[0] * want[0] + link[1] * want[1])
            assert abs(off) <= 1e-9, (w, off)
    return true
