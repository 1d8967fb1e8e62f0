"""Placement: where exactly the via points of one route go, so the trajectory is clear and short.

- ``"seed"``: every via point moves along the ray from its obstacle's centre through where
  routing put it (the bisector of its corner), :math:`v_i(s) = c_i + (t_i - c_i)(1 + s / |t_i - c_i|)`,
  by one common shift :math:`s = n R_{min}/50`, the first clear ``n`` (the report's rule).
- ``"bisect"``: after the first clear seed step, bisect between the last blocked and the first
  clear common shift down to :data:`~arm_plan.planner.options.BISECT_TOLERANCE`. Both step in
  :mod:`.stepping`.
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
from numpy.typing import NDArray

from arm_plan.clearance.engine import Worst
from arm_plan.errors import UnreachableError
from arm_plan.planner.checks import Judge
from arm_plan.planner.common_shift import stepped
from arm_plan.planner.descent import Proposal, propose
from arm_plan.planner.options import BISECT_TOLERANCE, SEED_FRACTION, PlanOptions
from arm_plan.planner.result import ViaPoint
from arm_plan.planner.routing import Route
from arm_plan.planner.surrogate import Model, motion_or_inf
from arm_plan.planner.timing import Candidate, build_candidate
from arm_plan.planner.verdict import Verdict
from arm_plan.scenario import Mode, Scenario

if TYPE_CHECKING:
    from arm_plan.clearance.engine import ClearanceEngine

__all__ = ["Blocked", "Counter", "Placement", "place"]

#: Most trajectories the in-plane descent of ``"optimal"`` checks: the proposal, then placements
#: halfway and a quarter of the way from the start to it.
OPTIMAL_BUDGET = 3
#: ``"optimal"`` stops bisecting the common shift when the bracket is this fraction of it.
OPTIMAL_RELATIVE = 0.05


@dataclass
class Counter:
    """Trajectories checked so far (all candidates)."""

    evaluations: int = 0


@dataclass(frozen=True)
class Placement:
    """A clear placement: the candidate, its verdict, the largest shift (metres) and the steps tried."""

    candidate: Candidate
    verdict: Verdict
    shift: float
    iterations: int


@dataclass(frozen=True)
class Blocked:
    """No clear placement: why, and the smallest clearance of the best attempt (None if unreachable)."""

    reason: str
    worst: Worst | None


def _moved(scenario: Scenario, vias: Sequence[ViaPoint], shifts: Sequence[float]) -> list[ViaPoint]:
    out = []
    for v, s in zip(vias, shifts, strict=True):
        c = np.asarray(scenario.obstacles[v.obstacle].center, dtype=float)
        ray = np.asarray(v.tangent, dtype=float) - c
        distance = float(np.hypot(*ray))
        p = c + ray / distance * (distance + s)
        out.append(ViaPoint((float(p[0]), float(p[1])), v.tangent, v.obstacle, v.segment, v.side))
    return out


class _Trial:
    """Builds and judges placements of one route, remembering the best blocked attempt."""

    def __init__(self, scenario: Scenario, route: Route, mode: Mode, judge: Judge, counter: Counter):
        self.scenario, self.route, self.mode, self.judge, self.counter = scenario, route, mode, judge, counter
        self.best_blocked: Worst | None = None
        self.unreachable: str | None = None
        self._last: tuple[tuple[ViaPoint, ...], Candidate] | None = None  # a screened one, certified next

    def __call__(self, shifts: Sequence[float], judge: Judge | None = None) -> tuple[Candidate, Verdict] | None:
        """Build the placement with these shifts (metres) and judge it (by ``judge`` if given)."""
        return self.vias(_moved(self.scenario, self.route.vias, shifts), judge)

    def vias(self, vias: Sequence[ViaPoint], judge: Judge | None = None) -> tuple[Candidate, Verdict] | None:
        """Build and judge the trajectory through ``vias``; None if the arm cannot follow it. The
        same via points as the last call's are not built again (nor counted as another trajectory)."""
        key = tuple(vias)
        if self._last is not None and self._last[0] == key:
            candidate = self._last[1]
        else:
            self.counter.evaluations += 1
            candidate = build_candidate(self.scenario, vias, self.mode)
            self._last = (key, candidate)
        try:
            verdict = (judge or self.judge)(candidate.trajectory)
        except UnreachableError as exc:
            self.unreachable = str(exc)
            return None
        if not verdict.clear and verdict.worst is not None:
            if self.best_blocked is None or verdict.worst.clearance > self.best_blocked.clearance:
                self.best_blocked = verdict.worst
        return candidate, verdict

    def blocked(self, text: str) -> Blocked:
        worst = self.best_blocked
        detail = Verdict(False, worst).reason() if worst is not None else (self.unreachable or "unreachable")
        return Blocked(f"{text}: {detail}", worst)


def place(
    scenario: Scenario,
    route: Route,
    judge: Judge,
    options: PlanOptions,
    mode: Mode,
    margin: float,
    counter: Counter,
    start: Sequence[float] | None = None,
    probe: bool = False,
    *,
    screen: Judge | None = None,
    engine: ClearanceEngine | None = None,
    elbow: int | None = None,
) -> Placement | Blocked:
    """The via points of ``route`` placed by ``options.shift``, or why no placement is clear.

    ``margin`` (metres) bounds how far inward a via point may go (it stays outside its obstacle
    inflated by the margin); ``judge`` decides "clear". ``start``: per via point, the shift (metres)
    ``"optimal"`` starts from (e.g. where the arm is clear at the via point); zero by default.
    ``probe``: give up at once if the starting placement is blocked (no outward search).
    ``screen``: a cheap judge ``"seed"``/``"bisect"`` try each step with before ``judge``
    (:mod:`.stepping`); ``judge`` itself by default.
    ``engine`` and ``elbow``: the arm's clearance engine and elbow sign, for the in-plane descent
    of ``"optimal"`` (its model measures the links, and the joint motion); without them the model
    measures the tip only (exact for a point end-effector) and the objective is the path length."""
    descent = _Descent(scenario, route, options, margin, engine, elbow)
    trial = _Trial(scenario, route, mode, judge, counter)
    n = len(route.vias)
    radii = [scenario.obstacles[v.obstacle].scale for v in route.vias]
    initial = [0.0] * n if start is None or options.shift != "optimal" else [float(s) for s in start]
    descend = options.shift == "optimal" and n > 0 and (mode == "smooth" or any(initial) or descent.objective != "path")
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
    if options.shift == "optimal":
        return _optimal_outward(trial, options, radii, initial, descent)
    outcome = stepped(trial, options, radii, n, screen or judge, margin, first if not any(initial) else None)
    if isinstance(outcome, str):
        return trial.blocked(outcome)
    return Placement(outcome.candidate, outcome.verdict, outcome.shift, outcome.iterations)


def _optimal_outward(
    trial: _Trial, options: PlanOptions, radii: list[float], initial: list[float], descent: _Descent
) -> Placement | Blocked:
    """The smallest clear common outward shift (doubling, then bisection to
    :data:`OPTIMAL_RELATIVE` of it), then the in-plane descent from there."""

    def at(common: float) -> list[float]:
        return [s + common for s in initial]

    limit = options.max_shift * max(radii)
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
        return trial.blocked(f"still not clear after shifting {limit:.6g} m ({options.max_shift:g} radii)")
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

    start: NDArray[np.float64]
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

    def __init__(
        self, scenario: Scenario, route: Route, options: PlanOptions, margin: float, engine: ClearanceEngine | None, elbow: int | None
    ):
        self.scenario, self.route, self.margin = scenario, route, margin
        self.engine = engine if engine is not None and engine.arm is not None else None
        self.elbow = elbow
        self.objective = options.objective if self.engine is not None else "path"
        self._proposals: dict[tuple[float, ...], _Proposed] = {}

    def value(self, candidate: Candidate) -> float:
        """The objective of a built trajectory: tip path length (m) or joint motion (rad)."""
        if self.objective == "path" or self.engine is None or self.engine.arm is None:
            return candidate.trajectory.arc_length()
        return motion_or_inf(self.engine.arm, candidate.trajectory, int(self.elbow or 1))

    def _proposal(self, mode: Mode, start: Sequence[float], only_if_clear: bool) -> _Proposed | None:
        """The model's proposal from ``start`` (once per start); None when ``only_if_clear`` and
        the model finds the start itself blocked."""
        key = tuple(float(s) for s in start)
        if key not in self._proposals:
            z0 = np.array([v.position for v in _moved(self.scenario, self.route.vias, start)], dtype=float)
            model = Model(self.scenario, self.route.vias, mode, self.engine, self.elbow, motion=self.objective != "path")
            if only_if_clear and not np.min(model.evaluate(z0).minima, initial=np.inf) > self.margin:
                return None
            radii = [self.scenario.obstacles[v.obstacle].scale for v in self.route.vias]
            self._proposals[key] = _Proposed(z0, propose(model, z0, self.objective, self.margin, radii))
        return self._proposals[key]

    def _at(self, trial: _Trial, positions: NDArray[np.float64]) -> tuple[Candidate, Verdict] | None:
        moved = [
            ViaPoint((float(p[0]), float(p[1])), v.tangent, v.obstacle, v.segment, v.side)
            for p, v in zip(positions, self.route.vias, strict=True)
        ]
        return trial.vias(moved)

    def early(self, trial: _Trial, start: Sequence[float]) -> Placement | None:
        """The proposal, if the model finds ``start`` clear and the proposal is clear and better
        than the start; else None (then the start is checked as usual)."""
        proposed = self._proposal(trial.mode, start, only_if_clear=True)
        if proposed is None or proposed.proposal is None:
            return None
        proposed.tried = True
        attempt = self._at(trial, proposed.proposal.positions)
        if attempt is None or not attempt[1].clear:
            return None
        reference = build_candidate(self.scenario, _moved(self.scenario, self.route.vias, start), trial.mode)
        try:
            better = self.value(attempt[0]) < self.value(reference)
        except UnreachableError:  # the unchecked start leaves the arm's reach between the model's samples
            better = False
        if not better:
            return None
        return Placement(attempt[0], attempt[1], self._shift(proposed.proposal.positions), 1)

    def __call__(self, trial: _Trial, placement: Placement, start: Sequence[float]) -> Placement:
        """From the clear ``placement`` at ``start`` (per via point, metres along its ray)."""
        proposed = self._proposal(trial.mode, start, only_if_clear=False)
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

    def _shift(self, positions: NDArray[np.float64]) -> float:
        """The largest outward move of a via point from where routing put it, metres (>= 0)."""
        out = 0.0
        for p, v in zip(positions, self.route.vias, strict=True):
            c = self.scenario.obstacles[v.obstacle].center
            out = max(out, float(np.hypot(p[0] - c[0], p[1] - c[1]) - np.hypot(v.tangent[0] - c[0], v.tangent[1] - c[1])))
        return out
