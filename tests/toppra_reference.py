"""TOPP-RA the library's way, as an independent reference for ``--retime optimal`` (tests, benchmark).

The same geometric path: q(s) from the arm's own inverse kinematics of the plan's polynomial, its
derivatives by Pinocchio's Jacobian (:func:`arm_plan.dynamics.joint_motion_pinocchio`), torques by
Pinocchio's RNEA (:func:`arm_plan.dynamics.torques_rnea`), limits through toppra's own
``JointVelocityConstraint``, ``JointAccelerationConstraint`` and ``SecondOrderConstraint``
(collocation), toppra's Seidel solver and its ``ParametrizeConstAccel``. Nothing of
:mod:`arm_plan.retime.optimal` is used.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from arm_plan.dynamics import joint_motion_pinocchio, resolve_limits, torques_rnea
from arm_plan.planner import Plan


@dataclass(frozen=True)
class Reference:
    duration: float
    seconds: float
    gridpoints: int


def toppra_duration(plan: Plan, gridpoints: int = 2000) -> Reference:
    """toppra's optimal duration (s) of ``plan``'s path under its limits, on ``gridpoints`` even points
    of path time plus the knots, and the seconds toppra's own work took (constraints and solve)."""
    import toppra
    import toppra.algorithm
    import toppra.constraint
    import toppra.interpolator

    arm, trajectory, elbow = plan.arm, plan.trajectory, plan.elbow
    assert arm is not None and elbow is not None
    limits = resolve_limits(arm, plan.scenario.limits)
    gravity = plan.scenario.gravity

    class JointPath(toppra.interpolator.AbstractGeometricPath):  # the plan's own path, in joint space
        def __call__(self, s, order=0):
            s_arr = np.atleast_1d(np.asarray(s, dtype=float))
            k = np.clip(np.searchsorted(trajectory.knots, s_arr, side="right") - 1, 0, len(trajectory.durations) - 1)
            p = [np.stack([a.in_segment(k, s_arr, d) for a in (trajectory.x, trajectory.y)], axis=-1) for d in range(3)]
            q = np.asarray(arm.inverse_kinematics(p[0], elbow, continuous=False)).reshape(-1, 2)
            if order == 0:
                out = q
            else:
                dq, ddq = joint_motion_pinocchio(arm, q, p[1], p[2])
                out = dq if order == 1 else ddq
            return out if np.ndim(s) else out[0]

        @property
        def dof(self):
            return 2

        @property
        def path_interval(self):
            return np.array([0.0, trajectory.duration])

    def inverse_dynamics(q, qd, qdd):
        return torques_rnea(arm, q, qd, qdd, gravity)[0]

    constraints = []
    if np.all(np.isfinite(limits.velocity)):
        constraints.append(toppra.constraint.JointVelocityConstraint(np.stack([-limits.velocity, limits.velocity], axis=1)))
    if np.all(np.isfinite(limits.acceleration)):
        constraints.append(toppra.constraint.JointAccelerationConstraint(np.stack([-limits.acceleration, limits.acceleration], axis=1)))
    if np.all(np.isfinite(limits.effort)):
        constraints.append(
            toppra.constraint.SecondOrderConstraint.joint_torque_constraint(
                inverse_dynamics, np.stack([-limits.effort, limits.effort], axis=1), np.zeros(2)
            )
        )
    grid = np.unique(np.concatenate([np.linspace(0.0, trajectory.duration, gridpoints + 1), trajectory.knots]))
    toppra.setup_logging("CRITICAL")
    start = time.perf_counter()
    algorithm = toppra.algorithm.TOPPRA(constraints, JointPath(), gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = algorithm.compute_parameterization(0.0, 0.0)
    seconds = time.perf_counter() - start
    assert sd is not None, "toppra found no parametrisation"
    from toppra.parametrizer import ParametrizeConstAccel

    law = ParametrizeConstAccel(JointPath(), grid, np.maximum(sd, 0.0))
    return Reference(float(law.path_interval[1]), seconds, int(grid.size))
