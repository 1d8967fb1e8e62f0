"""Knots, time split and velocities: the trajectory through the waypoints and via points.

- **Time split.** A scenario segment with via points keeps its duration, split in proportion to
  the straight lengths of its pieces. A segment of zero length (a repeated waypoint: a *hold*)
  gets no via point and keeps its whole duration.
- **Velocities.** Adjustable velocities (interior waypoints without one, and every via point) are
  zero in ``"straight"`` mode. In ``"smooth"`` mode each axis is the mean of the average velocities
  :math:`(p_i - p_{i-1})/T_{i-1}` and :math:`(p_{i+1} - p_i)/T_i` of the two adjacent segments,
  each with its own duration, except next to a hold: a knot adjacent to a zero-length segment is
  at rest (velocity zero), so with its higher derivatives zero the tip stays put for the hold.
  First and last knots default to rest; missing higher derivatives are zero everywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Mode, Scenario, Vec2
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = ["HOLD_TOLERANCE", "Candidate", "build_candidate", "given_trajectory", "knot_derivatives"]

#: Consecutive knots closer than this (metres) make a zero-length segment: a hold.
HOLD_TOLERANCE = 1e-12


def _holds(positions: FloatArray) -> NDArray[np.bool_]:
    """``(m - 1,)`` True for every segment of (near) zero length."""
    steps = np.diff(positions, axis=0)
    out: NDArray[np.bool_] = np.hypot(steps[:, 0], steps[:, 1]) <= HOLD_TOLERANCE
    return out


def knot_derivatives(
    positions: FloatArray,
    durations: FloatArray,
    fixed: Sequence[Sequence[Vec2 | None]],
    matched: int,
    mode: Mode,
) -> FloatArray:
    """Derivatives ``(matched - 1, m, 2)`` at the knots, velocity first (m/s, m/s², ...).

    Args:
        positions: ``(m, 2)`` knot positions, metres.
        durations: ``(m - 1,)`` segment durations, seconds (> 0).
        fixed: per knot, the prescribed derivatives (velocity first); None where not given.
        matched: derivatives matched per knot, position included, ``(P + 1) / 2``.
        mode: ``"straight"`` sets adjustable velocities to zero; ``"smooth"`` to the mean of the
            average velocities of the adjacent segments (zero next to a hold).
    """
    p = np.asarray(positions, dtype=float)
    m = p.shape[0]
    out = np.zeros((matched - 1, m, 2))
    if matched < 2:
        return out
    average = np.diff(p, axis=0) / np.asarray(durations, dtype=float)[:, np.newaxis]
    hold = _holds(p)
    for i in range(m):
        given = list(fixed[i]) if i < len(fixed) else []
        for order in range(matched - 1):
            value = given[order] if order < len(given) else None
            if value is not None:
                out[order, i] = value
            elif order == 0 and 0 < i < m - 1 and mode == "smooth" and not (hold[i - 1] or hold[i]):
                out[order, i] = (average[i - 1] + average[i]) / 2
    return out


def given_trajectory(scenario: Scenario, mode: Mode | None = None) -> tuple[Trajectory, FloatArray]:
    """The trajectory through the scenario's waypoints as given (no via points), and its derivatives."""
    positions = np.array(scenario.positions, dtype=float)
    durations = np.array(scenario.durations, dtype=float)
    derivatives = knot_derivatives(
        positions, durations, [w.derivatives for w in scenario.waypoints], scenario.matched_derivatives, mode or scenario.mode
    )
    return Trajectory.through(positions, durations, derivatives), derivatives


@dataclass(frozen=True)
class Candidate:
    """One trajectory the planner may return.

    Attributes:
        knots: ``(m, 2)`` knot positions, metres.
        is_via: ``(m,)`` True at inserted via points.
        durations: ``(m - 1,)`` seconds.
        derivatives: ``(n - 1, m, 2)`` knot derivatives from velocity up.
        trajectory: the piecewise polynomial through the knots.
        vias: the via points, in time order.
    """

    knots: FloatArray
    is_via: NDArray[np.bool_]
    durations: FloatArray
    derivatives: FloatArray
    trajectory: Trajectory
    vias: tuple[ViaPoint, ...]

    @property
    def polyline_length(self) -> float:
        """Length of the straight lines through the knots, metres."""
        return float(np.sum(np.hypot(*np.diff(self.knots, axis=0).T)))


def build_candidate(scenario: Scenario, vias: Sequence[ViaPoint], mode: Mode) -> Candidate:
    """The trajectory through the waypoints and ``vias`` (in time order, each naming its segment)."""
    positions: list[Vec2] = []
    fixed: list[tuple[Vec2 | None, ...]] = []
    is_via: list[bool] = []
    durations: list[float] = []
    by_segment: dict[int, list[ViaPoint]] = {}
    for v in vias:
        by_segment.setdefault(v.segment, []).append(v)
    for k, w in enumerate(scenario.waypoints):
        positions.append(w.position)
        fixed.append(w.derivatives)
        is_via.append(False)
        if k == len(scenario.waypoints) - 1:
            break
        inserted = [v.position for v in by_segment.get(k, [])]
        if inserted:
            chain = np.asarray([w.position, *inserted, scenario.waypoints[k + 1].position])
            lengths = np.hypot(*np.diff(chain, axis=0).T)
            durations.extend((scenario.durations[k] * lengths / lengths.sum()).tolist())
        else:
            durations.append(scenario.durations[k])
        for p in inserted:
            positions.append(p)
            fixed.append(())
            is_via.append(True)
    knots = np.asarray(positions, dtype=float)
    t = np.asarray(durations, dtype=float)
    derivatives = knot_derivatives(knots, t, fixed, scenario.matched_derivatives, mode)
    return Candidate(knots, np.asarray(is_via), t, derivatives, Trajectory.through(knots, t, derivatives), tuple(vias))
