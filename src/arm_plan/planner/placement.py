"""Placement: where exactly the via points of one route go, so the trajectory is clear and short.

- ``"seed"``: every via point moves along the ray from its obstacle's centre through where
  routing put it (the bisector of its corner), :math:`v_i(s) = c_i + (t_i - c_i)(1 + s / |t_i - c_i|)`,
  by one common shift :math:`s = n R_{min}/50`, the first clear ``n`` (the report's rule).
- ``"bisect"``: after the first clear seed step, bisect between the last blocked and the first
  clear common shift down to :data:`~arm_plan.planner.options.BISECT_TOLERANCE`. Both step in
  :mod:`.common_shift`; this module places ``"optimal"`` (:func:`place_optimal`).
- ``"optimal"``: routing already put the via points on the tangents of the discs inflated by the
  margin plus a slack, so in straight mode a point's tip path is the shortest polyline of its
  homotopy class with that clearance and nothing moves. Otherwise (smooth mode's curves, a link,
  or the joint-motion objective):

  1. if the start is blocked, the smallest clear common outward shift along the rays (doubling,
     then bisection to :data:`OPTIMAL_RELATIVE` of it) gives a clear start;
  2. **in-plane descent** (:mod:`.descent`): from the clear start, every via point moves in the
     plane, :math:`z \\in \\mathbb{R}^{2n}`, to minimise the objective (tip path length, metres,
     or total joint motion, radians) subject to the model's clearance staying a slack above the
     margin. The model (:mod:`.surrogate`) is a floating-point copy of the trajectory evaluated
     in batches, about 0.1-1 ms per placement instead of a 10-30 ms certification, so SLSQP with
     finite differences can afford a few dozen placements. Only its proposal is certified; if it
     is blocked or no better, the placements halfway and a quarter of the way back to the start
     are (at most :data:`OPTIMAL_BUDGET` checks). A move is kept only when the check says clear and the real
     trajectory's objective is smaller, so the result is never worse than its start. When the
     model finds the start clear, the proposal is checked first and the start only if the
     proposal fails: usually one certification per placement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.errors import UnreachableError
from arm_plan.planner.descent import Proposal, propose
from arm_plan.planner.joint_travel import motion_or_inf
from arm_plan.planner.judges import Judges
from arm_plan.planner.options import BISECT_TOLERANCE, SEED_FRACTION
from arm_plan.planner.outcome import Placement, Rejection
from arm_plan.planner.routing import Route
from arm_plan.planner.surrogate import Model
from arm_plan.planner.timing import Candidate, build_candidate
from arm_plan.planner.trial import Trial, moved
from arm_plan.planner.verdict import Verdict
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Mode
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.planner.context import Context

__all__ = ["place_optimal"]

#: Most trajectories the in-plane descent of ``"optimal"`` checks: the proposal, then placements
#: halfway and a quarter of the way from the start to it.
OPTIMAL_BUDGET = 3
#: ``"optimal"`` stops bisecting the common shift when the bracket is this fraction of it.
OPTIMAL_RELATIVE = 0.05


def place_optimal(
    context: Context, route: Route, elbow: ElbowSign | None, judges: Judges, start: Sequence[float] | None, probe: bool
) -> Placement | Rejection:
    """The via points of ``route`` placed by ``"optimal"``, or why no placement is clear.

    ``judges.search`` decides "clear". ``start``: per via point, the outward shift (metres) to
    start from (where the arm is clear at the via point); zero by default. ``probe``: give up at
    once if the starting placement is blocked (no outward search). With an arm, the descent's
    model measures the links and the joint motion; without, the tip only (exact for a point
    end-effector) and the objective is the path length."""
    descent = _Descent(context, route, elbow)
    trial = Trial(context, route, judges.search)
    n = len(route.vias)
    radii = [context.scenario.obstacles[v.obstacle].scale for v in route.vias]
    initial = [0.0] * n if start is None else [float(s) for s in start]
    descend = n > 0 and (context.mode == "smooth" or any(initial) or descent.objective != "path")
    if descend:
        early = descent.early(trial, initial)
        if early is not None:
            return early
    first = trial(initial)
    if first is not None and first[1].clear:
        placement = Placement(first[0], first[1], max(initial, default=0.0), 0)
        return descent(trial, placement, initial) if descend else placement
    if not n:
        return trial.blocked("no obstacle blocks the tip's straight path, yet it is not clear; no via point to move")
    if probe:
        return trial.blocked("blocked where routing put the via points")
    return _optimal_outward(trial, context.options.max_shift, radii, initial, descent)


def _optimal_outward(trial: Trial, max_shift: float, radii: list[float], initial: list[float], descent: _Descent) -> Placement | Rejection:
    """The smallest clear common outward shift (doubling, then bisection to
    :data:`OPTIMAL_RELATIVE` of it), then the in-plane descent from there."""

    def at(common: float) -> list[float]:
        return [s + common for s in initial]

    limit = max_shift * max(radii)
    step = SEED_FRACTION * min(radii)
    lo, hi, found = 0.0, step, None
    iterations = 0
    while hi <= limit * (1 + 1e-12):
        iterations += 1
        attempt = trial(at(hi))
        if attempt is not None and attempt[1].clear:
            found = attempt
            break
        lo, hi = hi, min(2 * hi, limit) if hi < limit else 2 * hi
    if found is None:
        return trial.blocked(f"still not clear after shifting {limit:.6g} m ({max_shift:g} radii)")
    while hi - lo > max(BISECT_TOLERANCE, OPTIMAL_RELATIVE * hi):
        mid = (lo + hi) / 2
        iterations += 1
        attempt = trial(at(mid))
        if attempt is not None and attempt[1].clear:
            hi, found = mid, attempt
        else:
            lo = mid
    placement = Placement(found[0], found[1], max(at(hi)), iterations)
    return descent(trial, placement, at(hi))


@dataclass
class _Proposed:
    """A start (``(n, 2)`` via positions, metres), the model's proposal from it, and whether the
    proposal itself has been checked."""

    start: FloatArray
    proposal: Proposal | None
    tried: bool = False


class _Descent:
    """The in-plane descent of ``"optimal"`` (:mod:`.descent`): from a clear placement, the fast
    model proposes where the via points should go; the judge checks the proposal, then points
    halfway and a quarter of the way back to the start, and the first that is clear and better
    (by the real trajectory's objective) is kept: the result is never worse than its start.

    :meth:`early` runs before the start itself is checked: when the model finds the start clear,
    the proposal is checked first, and if it is clear and better the start is never checked (one
    certification instead of two)."""

    def __init__(self, context: Context, route: Route, elbow: ElbowSign | None) -> None:
        self.scenario, self.route, self.margin = context.scenario, route, context.margin
        self.engine = context.engine if context.engine.arm is not None else None
        self.elbow = elbow
        self.objective = context.options.objective if self.engine is not None else "path"
        self._proposals: dict[tuple[float, ...], _Proposed] = {}

    def value(self, candidate: Candidate) -> float:
        """The objective of a built trajectory: tip path length (m) or joint motion (rad)."""
        if self.objective == "path" or self.engine is None or self.engine.arm is None:
            return candidate.trajectory.arc_length()
        return motion_or_inf(self.engine.arm, candidate.trajectory, self.elbow or 1)

    def _proposal(self, mode: Mode, start: Sequence[float], only_if_clear: bool) -> _Proposed | None:
        """The model's proposal from ``start`` (once per start); None when ``only_if_clear`` and
        the model finds the start itself blocked."""
        key = tuple(float(s) for s in start)
        if key not in self._proposals:
            z0 = np.array([v.position for v in moved(self.scenario, self.route.vias, start)], dtype=float)
            model = Model(self.scenario, self.route.vias, mode, self.engine, self.elbow, motion=self.objective != "path")
            # The broad phase at the margin: a minimum at or below it is exact, one above stays above.
            if only_if_clear and not np.min(model.evaluate(z0, self.margin).minima, initial=np.inf) > self.margin:
                return None
            radii = [self.scenario.obstacles[v.obstacle].scale for v in self.route.vias]
            self._proposals[key] = _Proposed(z0, propose(model, z0, self.objective, self.margin, radii))
        return self._proposals[key]

    def _at(self, trial: Trial, positions: FloatArray) -> tuple[Candidate, Verdict] | None:
        moved = [
            ViaPoint((float(p[0]), float(p[1])), v.tangent, v.obstacle, v.segment, v.side)
            for p, v in zip(positions, self.route.vias, strict=True)
        ]
        return trial.vias(moved)

    def early(self, trial: Trial, start: Sequence[float]) -> Placement | None:
        """The proposal, if the model finds ``start`` clear and the proposal is clear and better
        than the start; else None (then the start is checked as usual)."""
        proposed = self._proposal(trial.context.mode, start, only_if_clear=True)
        if proposed is None or proposed.proposal is None:
            return None
        proposed.tried = True
        attempt = self._at(trial, proposed.proposal.positions)
        if attempt is None or not attempt[1].clear:
            return None
        reference = build_candidate(self.scenario, moved(self.scenario, self.route.vias, start), trial.context.mode)
        try:
            better = self.value(attempt[0]) < self.value(reference)
        except UnreachableError:  # the unchecked start leaves the arm's reach between the model's samples
            better = False
        if not better:
            return None
        return Placement(attempt[0], attempt[1], self._shift(proposed.proposal.positions), 1)

    def __call__(self, trial: Trial, placement: Placement, start: Sequence[float]) -> Placement:
        """From the clear ``placement`` at ``start`` (per via point, metres along its ray)."""
        proposed = self._proposal(trial.context.mode, start, only_if_clear=False)
        iterations = placement.iterations
        if proposed is None or proposed.proposal is None:
            return placement
        z0, target = proposed.start, proposed.proposal.positions
        start_value = self.value(placement.candidate)
        fractions = (0.5, 0.25) if proposed.tried else (1.0, 0.5, 0.25)
        for fraction in fractions[:OPTIMAL_BUDGET]:
            z = z0 + fraction * (target - z0)
            iterations += 1
            attempt = self._at(trial, z)
            if attempt is not None and attempt[1].clear and self.value(attempt[0]) < start_value:
                return Placement(attempt[0], attempt[1], self._shift(z), iterations)
        return Placement(placement.candidate, placement.verdict, placement.shift, iterations)

    def _shift(self, positions: FloatArray) -> float:
        """The largest outward move of a via point from where routing put it, metres (>= 0)."""
        out = 0.0
        for p, v in zip(positions, self.route.vias, strict=True):
            c = self.scenario.obstacles[v.obstacle].center
            out = max(out, float(np.hypot(p[0] - c[0], p[1] - c[1]) - np.hypot(v.tangent[0] - c[0], v.tangent[1] - c[1])))
        return out
