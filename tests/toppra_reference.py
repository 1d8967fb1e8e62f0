"""TOPP-RA the library's way, as an independent reference for ``--retime optimal`` (tests, benchmark).

The same geometric path: q(s) from the arm's own inverse kinematics of the plan's polynomial, its
derivatives by Pinocchio's Jacobian (:func:`arm_plan.dynamics.joint_motion_pinocchio`), torques by
Pinocchio's RNEA (:func:`arm_plan.dynamics.torques_rnea`), limits through toppra's own
``JointVelocityConstraint``, ``JointAccelerationConstraint`` and ``SecondOrderConstraint``
(collocation), toppra's Seidel solver, its two passes (``_passes``: with one round-off guard) and
its ``ParametrizeConstAccel``. Nothing of :mod:`arm_plan.retime.optimal` is used.

An arm of N >= 3 joints: q(s), q'(s) and q''(s) are the plan's own :class:`~arm_plan.robot.motion.ArmMotion`
along the path (its tip and free directions in path time, exact derivatives; ``ArmMotion.state`` at
path time s, right-sided at knots), torques by Pinocchio's RNEA; the grid holds the free
directions' knots as well.

Tip limits (``tip_speed`` v, ``tip_acceleration`` A), which toppra's joint constraints cannot express:
the speed as an x bound ``v^2 / |p'|^2`` (in the same capped ``LinearConstraint`` as the joint
velocities), the acceleration ``p' u + p'' x`` through toppra's canonical ``LinearConstraint`` with
a constant F: the regular polygon of ``tip_sides`` sides inscribed in the disc of radius A
(``F v <= A cos(pi / sides)``, normals at angles 2 pi k / sides), the same polygon as ours. A point
end-effector's path is the tip path itself (2 "joints": x and y).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from arm_plan.dynamics import JointLimits, joint_motion_pinocchio, resolve_limits, torques_rnea
from arm_plan.planner import Plan

#: Cap on the squared path speed x handed to toppra (ds/dt <= 100): 1e6 and more make its Seidel LPs
#: fail where the path rests with vanishing derivatives (orders >= 5). It binds only there, within a
#: few hundredths of a second of path time from a rest, where the arm barely moves; it can only make
#: toppra's duration longer, by the time it costs there.
X_CAP = 1e4


@dataclass(frozen=True)
class Reference:
    duration: float
    seconds: float
    gridpoints: int


def toppra_duration(plan: Plan, gridpoints: int = 2000, tip_sides: int = 16) -> Reference:
    """toppra's optimal duration (s) of ``plan``'s path under its limits, on ``gridpoints`` even points
    of path time plus the knots, and the seconds toppra's own work took (constraints and solve);
    duration NaN when toppra finds no parametrisation. The tip acceleration limit is the inscribed
    ``tip_sides``-gon (module docstring)."""
    import toppra
    import toppra.algorithm
    import toppra.constraint
    import toppra.interpolator

    arm, trajectory, elbow = plan.arm, plan.trajectory, plan.elbow
    limits = (
        resolve_limits(arm, plan.scenario.limits)
        if arm is not None
        else JointLimits(np.full(2, np.nan), np.full(2, np.nan), np.full(2, np.nan))
    )
    tip_limits = plan.scenario.limits
    tip_speed = math.nan if tip_limits is None or tip_limits.tip_speed is None else tip_limits.tip_speed
    tip_acceleration = math.nan if tip_limits is None or tip_limits.tip_acceleration is None else tip_limits.tip_acceleration
    gravity = plan.scenario.gravity
    dof = 2 if arm is None else arm.dof
    chain = None
    if arm is not None and dof > 2:
        from arm_plan.robot.motion import ArmMotion

        chain = ArmMotion(arm, trajectory, elbow, plan.free)

    def tip_path(s_arr, order):
        k = np.clip(np.searchsorted(trajectory.knots, s_arr, side="right") - 1, 0, len(trajectory.durations) - 1)
        return np.stack([a.in_segment(k, s_arr, order) for a in (trajectory.x, trajectory.y)], axis=-1)

    class JointPath(toppra.interpolator.AbstractGeometricPath):  # the plan's own path, in joint space
        def __call__(self, s, order=0):
            s_arr = np.atleast_1d(np.asarray(s, dtype=float))
            p = [tip_path(s_arr, d) for d in range(3)]
            if arm is None:  # a point: the tip path is the path
                return p[order] if np.ndim(s) else p[order][0]
            if chain is not None:  # N >= 3 joints: the plan's own joint motion along the path
                out = chain.state(s_arr)[order]
                return out if np.ndim(s) else out[0]
            q = np.asarray(arm.inverse_kinematics(p[0], elbow, continuous=False)).reshape(-1, 2)
            if order == 0:
                out = q
            else:
                dq, ddq = joint_motion_pinocchio(arm, q, p[1], p[2])
                out = dq if order == 1 else ddq
            return out if np.ndim(s) else out[0]

        @property
        def dof(self):
            return dof

        def __init__(self, interval=(0.0, trajectory.duration)):
            self.interval = np.array(interval, dtype=float)

        @property
        def path_interval(self):
            return self.interval

    def inverse_dynamics(q, qd, qdd):
        return torques_rnea(arm, q, qd, qdd, gravity)[0]

    class CappedVelocity(toppra.constraint.LinearConstraint):
        """toppra's joint velocity bound x <= min_j (v_j / |q_j'|)^2, capped at X_CAP: where the path
        rests q' -> 0 and the uncapped bound (1e10 and more) makes its Seidel LPs return NaN."""

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            bound = np.full(gridpoints.size, np.inf)
            with np.errstate(divide="ignore"):
                if arm is not None:
                    dq = np.abs(path(gridpoints, 1))
                    bound = np.min(np.where(np.isfinite(limits.velocity), limits.velocity**2 / dq**2, np.inf), axis=1)
                if math.isfinite(tip_speed):
                    bound = np.minimum(bound, tip_speed**2 / np.sum(tip_path(gridpoints, 1) ** 2, axis=1))
            xbound = np.stack([np.zeros(gridpoints.size), np.minimum(bound, X_CAP)], axis=1)
            return None, None, None, None, None, None, xbound

    class TipPolygon(toppra.constraint.LinearConstraint):
        """The tip acceleration p' u + p'' x within the inscribed polygon (module docstring)."""

        def __init__(self):
            super().__init__()
            self.identical = True

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            angles = 2 * math.pi * np.arange(tip_sides) / tip_sides
            normals = np.stack([np.cos(angles), np.sin(angles)], axis=1)
            g = np.full(tip_sides, tip_acceleration * math.cos(math.pi / tip_sides))
            dp, ddp = tip_path(gridpoints, 1), tip_path(gridpoints, 2)
            return dp, ddp, np.zeros_like(dp), normals, g, None, None

    constraints = [CappedVelocity()]
    if math.isfinite(tip_acceleration):
        constraints.append(TipPolygon())
    if np.all(np.isfinite(limits.acceleration)):
        constraints.append(toppra.constraint.JointAccelerationConstraint(np.stack([-limits.acceleration, limits.acceleration], axis=1)))
    if np.all(np.isfinite(limits.effort)):
        constraints.append(
            toppra.constraint.SecondOrderConstraint.joint_torque_constraint(
                inverse_dynamics, np.stack([-limits.effort, limits.effort], axis=1), np.zeros(dof)
            )
        )
    knots = trajectory.knots if chain is None else np.union1d(trajectory.knots, plan.free.knots[plan.free.knots < trajectory.duration])
    grid = np.unique(np.concatenate([np.linspace(0.0, trajectory.duration, gridpoints + 1), knots]))
    toppra.setup_logging("CRITICAL")
    from toppra.parametrizer import ParametrizeConstAccel

    # toppra's controllable sets fail where the path stops (zero velocity at an interior knot, straight
    # mode): there it is solved piece by piece, at rest at those knots, as a robot would stop there
    stops = [0.0] + [float(t) for t, v in zip(trajectory.knots[1:-1], plan.velocities[1:-1], strict=True) if not np.any(v)]
    stops.append(trajectory.duration)
    duration = seconds = 0.0
    for a, b in itertools.pairwise(stops):
        piece = grid[(grid >= a) & (grid <= b)].copy()
        # where the path rests, its derivatives vanish and every row of toppra's last stage is 0:
        # its Seidel step fails there, so the piece stops 1e-9 of its length short of each end
        piece[0], piece[-1] = a + 1e-9 * (b - a), b - 1e-9 * (b - a)
        a, b = piece[0], piece[-1]
        start = time.perf_counter()
        algorithm = toppra.algorithm.TOPPRA(constraints, JointPath((a, b)), gridpoints=piece, solver_wrapper="seidel")
        sd = _passes(algorithm, piece)
        seconds += time.perf_counter() - start
        if sd is None:
            return Reference(math.nan, seconds, int(grid.size))
        law = ParametrizeConstAccel(JointPath((a, b)), piece, np.maximum(sd, 0.0))
        duration += float(law.path_interval[1] - law.path_interval[0])
    return Reference(duration, seconds, int(grid.size))


def _passes(algorithm, grid):
    """toppra's two passes (its ``_one_step`` and ``_forward_step``, Seidel LPs) from rest to rest, as
    ``compute_parameterization(0, 0)`` runs them, except that a controllable set's lower end below
    1e-9 of its upper end is taken as 0: toppra's own loop keeps such round-off (2.8e-14 where the
    path starts at rest with vanishing derivatives, orders >= 5) and then finds the next stage
    uncontrollable. None when a set is empty."""
    n = grid.size - 1
    sets = np.zeros((n + 1, 2))
    algorithm.solver_wrapper.setup_solver()
    for i in range(n - 1, -1, -1):
        sets[i] = algorithm._one_step(i, sets[i + 1])
        if np.isnan(sets[i]).any() or sets[i, 0] > sets[i, 1]:
            return None
        if sets[i, 0] < 1e-9 * max(sets[i, 1], 1.0):
            sets[i, 0] = 0.0
    from toppra.constants import TINY

    xs = np.zeros(n + 1)
    i = tries = 0
    while i < n:  # toppra's forward loop, its round-off handling included
        result = algorithm._forward_step(i, xs[i], sets[i + 1])
        if np.isnan(result[0]):
            if tries == 100:
                return None
            xs[i], tries = max(xs[i] - TINY, 0.999 * xs[i]), tries + 1
            continue
        x_next = xs[i] + 2 * (grid[i + 1] - grid[i]) * result[0]
        x_next = max(x_next - TINY, 0.9999 * x_next)
        xs[i + 1] = min(sets[i + 1, 1], max(sets[i + 1, 0], x_next))
        i, tries = i + 1, 0
    algorithm.solver_wrapper.close_solver()
    return np.sqrt(np.maximum(xs, 0.0))
