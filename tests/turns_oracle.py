"""Arms whose joints turn more than once round, and their joint paths computed by the test (numpy
only), for the tests of the whole turns of q(t) (:class:`arm_plan.robot.motion.ArmMotion`).

Use it from any test (``tests/`` is on the path)::

    from turns_oracle import DENSE, circling, oracle_q

    chain, arm, motion = circling(tmp_path, dof=3, turns=2, limit=5 * np.pi)
    t = np.linspace(0.0, motion.duration, DENSE)
    q = oracle_q(chain, motion.tip.position(t), motion.free_at(t), motion.elbow)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from chain_family import Chain

__all__ = ["DENSE", "circling", "oracle_q"]

DENSE = 100_001  # the oracle's samples over the whole motion


def oracle_q(chain: Chain, points: np.ndarray, free: np.ndarray | None, elbow: int) -> np.ndarray:
    """``(n, N)`` the chain's joint angles along a dense time series, computed here: the wrist (the
    tip minus links 3..N along ``free``), the two-link triangle by the law of cosines, relative
    angles from the absolute ones; then numpy.unwrap along the series, the first sample's angles in
    [-pi, pi), the whole path shifted by the fewest whole turns (0, -1, 1, -2, 2) into the limits."""
    lengths, signs = chain.lengths, chain.axis_signs
    wrist = points.copy()
    for k in range(2, chain.dof):
        assert free is not None
        wrist -= lengths[k] * np.stack([np.cos(free[:, k - 2]), np.sin(free[:, k - 2])], axis=-1)
    d = wrist - np.array(chain.base[:2])
    cosine = (np.sum(d * d, axis=1) - lengths[0] ** 2 - lengths[1] ** 2) / (2 * lengths[0] * lengths[1])
    assert np.all(np.abs(cosine) < 0.99)  # far from stretched or folded: arccos is accurate here
    elbow_angle = elbow * np.arccos(cosine)
    a1 = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(lengths[1] * np.sin(elbow_angle), lengths[0] + lengths[1] * np.cos(elbow_angle))
    absolute = np.column_stack([a1, a1 + elbow_angle, *([] if free is None else [free])])
    relative = np.diff(np.column_stack([np.full(len(a1), chain.yaw), absolute]), axis=1) * np.array(signs, dtype=float)
    q = np.unwrap(relative, axis=0)
    q -= 2 * np.pi * np.floor((q[0] + np.pi) / (2 * np.pi))
    for j in range(chain.dof):
        for turns in (0, -1, 1, -2, 2):
            if q[:, j].min() + 2 * np.pi * turns >= -chain.limit and q[:, j].max() + 2 * np.pi * turns <= chain.limit:
                q[:, j] += 2 * np.pi * turns
                break
    return q


def circling(folder: str | Path, dof: int, turns: int, limit: float, elbow: int = 1) -> tuple[Chain, Arm, ArmMotion]:
    """An arm of ``dof`` joints whose tip circles its base ``turns`` times at 5 m (a quarter turn
    every 0.5 s, quintic through the circle's points, velocities and accelerations), links 3..N
    pointing along the tip's polar angle (offsets 0.3, -0.2, ...): joint 1 turns 2 pi ``turns``."""
    chain = Chain(lengths=(4.0, 3.0, *[1.0] * (dof - 2)), base=(0.5, -0.5, 0.0), yaw=0.3, signs=(1, -1, *[1] * (dof - 2)), limit=limit)
    arm = Arm(chain.write(folder))
    phi = np.arange(4 * turns + 1) * np.pi / 2
    w, r = np.pi, 5.0  # rad/s, metres
    radial = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    tangent = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
    tip = Trajectory.through(np.array(chain.base[:2]) + r * radial, [0.5] * (4 * turns), np.stack([r * w * tangent, -r * w * w * radial]))
    offsets = np.array([0.3, -0.2, 0.1, -0.1, 0.2, 0.0][: dof - 2])
    free = None
    if dof > 2:
        knots = 0.5 * np.arange(phi.size)
        free = FreeDirections.through(
            knots, phi[:, None] + offsets, np.stack([np.full((phi.size, dof - 2), w), np.zeros((phi.size, dof - 2))])
        )
    return chain, arm, ArmMotion(arm, tip, elbow, free)
