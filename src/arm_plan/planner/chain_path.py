"""From a joint path of an arm of 3 or more joints to the plan's tip trajectory and free directions.

The joint-space search (:mod:`.chain_search`) returns, per scenario segment, nodes q_0..q_m of a
joint path whose straight edges are certified clear. The nodes become tip knots p(q_i) (the
waypoints' exact positions at the waypoints; interior nodes are via points of their segment) and
free-direction knots f(q_i) = (a_3..a_N)(q_i) at the same times. **Each segment keeps its duration,
split in proportion to the joint path's lengths (Euclidean in q)**, not the tip's: the tip may
stand still while links move. Tip velocities by the scenario's mode rule
(:func:`~.timing.knot_derivatives`); free-direction velocities by central differences, zero at the
ends and wherever the tip's knot velocity is zero (the arm at rest there); higher derivatives zero.
The motion between nodes is not the straight edge: the search judges it and, when it is not clear,
halves every edge (:func:`halved`: the midpoints lie on certified edges) and tries again.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.planner.joint_space import _via
from arm_plan.planner.orientation import direction
from arm_plan.planner.timing import Candidate, knot_derivatives
from arm_plan.planner.via import ViaPoint
from arm_plan.robot.motion import FreeDirections
from arm_plan.scenario import Mode, Scenario
from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory, traj_gen
from arm_plan.types import FloatArray

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["halved", "joint_path_motion"]


def _free_derivatives(times: FloatArray, values: FloatArray, tip: FloatArray) -> FloatArray:
    """``(d, m, N - 2)``: velocities by central differences (zero at the ends and where the tip's
    knot velocity ``tip[0]`` is zero), higher derivatives zero."""
    out = np.zeros((tip.shape[0], *values.shape))
    if tip.shape[0] == 0:
        return out
    velocity = np.zeros_like(values)
    velocity[1:-1] = (values[2:] - values[:-2]) / (times[2:] - times[:-2])[:, None]
    velocity[np.all(tip[0] == 0.0, axis=1)] = 0.0
    out[0] = velocity
    return out


def joint_path_motion(scenario: Scenario, arm: Arm, mode: Mode, segments: list[list[FloatArray]]) -> tuple[Candidate, FreeDirections]:
    """The tip's trajectory and the free directions through the joint path's nodes (step 4)."""
    knots: list[FloatArray] = []
    configurations: list[FloatArray] = []
    fixed: list[tuple[tuple[float, float] | None, ...]] = []
    is_via: list[bool] = []
    durations: list[float] = []
    vias: list[ViaPoint] = []
    orientations: dict[int, float] = {}
    for k, w in enumerate(scenario.waypoints):
        if w.orientation is not None:
            orientations[len(knots)] = direction(w.orientation)
        knots.append(np.asarray(w.position, dtype=float))
        configurations.append(segments[k][0] if k < len(segments) else segments[-1][-1])
        fixed.append(w.derivatives)
        is_via.append(False)
        if k == len(segments):
            break
        qs = np.array(segments[k])
        qs = qs[np.concatenate([[True], np.linalg.norm(np.diff(qs, axis=0), axis=1) > 0.0])]  # no repeated node
        lengths = np.linalg.norm(np.diff(qs, axis=0), axis=1)
        durations.extend((scenario.durations[k] * lengths / lengths.sum()).tolist() if lengths.size else [scenario.durations[k]])
        tips = arm.joint_positions(qs)[:, -1, :]
        for q, tip in zip(qs[1:-1], tips[1:-1], strict=True):
            knots.append(tip)
            configurations.append(q)
            fixed.append(())
            is_via.append(True)
            vias.append(_via(tip, k, scenario))
    points, t = np.array(knots), np.array(durations)
    derivatives = knot_derivatives(points, t, fixed, scenario.matched_derivatives, mode)
    trajectory = Trajectory.through(points, t, derivatives)
    values = arm.link_angles(np.array(configurations))[:, 2:]
    for i, angle in orientations.items():  # exactly the orientation (the configuration holds it to rounding)
        values[i, -1] = angle + 2 * math.pi * round((values[i, -1] - angle) / (2 * math.pi))
    stack = np.concatenate([values[np.newaxis], _free_derivatives(trajectory.knots, values, derivatives)], axis=0)
    links = tuple(PiecewisePolynomial(t, traj_gen(stack[:, :-1, j], stack[:, 1:, j], t).T) for j in range(values.shape[1]))
    return Candidate(points, np.array(is_via), t, derivatives, trajectory, tuple(vias)), FreeDirections(links)


def halved(segments: list[list[FloatArray]]) -> list[list[FloatArray]]:
    """Every edge split at its midpoint (on the certified edge: still certified)."""
    out = []
    for nodes in segments:
        split = [nodes[0]]
        for qa, qb in itertools.pairwise(nodes):
            split += [(qa + qb) / 2, qb]
        out.append(split)
    return out
