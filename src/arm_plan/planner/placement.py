"""Placement: where exactly the via points of one route go, so the trajectory is clear and short.

Every via point moves along the ray from its obstacle's centre through where routing put it
(the bisector of its corner): :math:`v_i(s_i) = c_i + (t_i - c_i)(1 + s_i / |t_i - c_i|)`.

- ``"seed"``: one common shift :math:`s = n R_{min}/50`, the first clear ``n`` (the report's rule).
- ``"bisect"``: after the first clear seed step, bisect between the last blocked and the first
  clear common shift down to :data:`~arm_plan.planner.options.BISECT_TOLERANCE`.
- ``"optimal"``: routing already put the via points on the tangents of the discs inflated by the
  margin plus a slack, so in straight mode a point's tip path is the shortest polyline of its
  homotopy class with that clearance. When the check still finds it blocked (smooth mode's
  curves, a link), the common shift is found by doubling and a few bisections, then each via
  point's own shift is reduced by a 1D bracketing search (coordinate descent) while the check
  passes. When it is clear with room to spare (smooth mode), each via point is moved inward the
  same way while the tip path gets shorter. The check decides feasibility at every step; a move
  is kept only when the result is clear and shorter, so the optimum is never longer than its
  starting point.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..clearance import Worst
from ..errors import UnreachableError
from ..scenario import Mode, Scenario
from .checks import Judge
from .options import BISECT_TOLERANCE, SEED_FRACTION, PlanOptions
from .result import Verdict, ViaPoint
from .routing import Route
from .stepping import stepped
from .timing import Candidate, build_candidate

__all__ = ["Blocked", "Counter", "Placement", "place"]

#: Most trajectories one ``"optimal"`` placement checks after its first clear one.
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

    def __call__(self, shifts: Sequence[float], judge: Judge | None = None) -> tuple[Candidate, Verdict] | None:
        """Build the placement with these shifts (metres) and judge it (by ``judge`` if given)."""
        self.counter.evaluations += 1
        candidate = build_candidate(self.scenario, _moved(self.scenario, self.route.vias, shifts), self.mode)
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


def place(scenario: Scenario, route: Route, judge: Judge, options: PlanOptions, mode: Mode, margin: float,
          counter: Counter, start: Sequence[float] | None = None, probe: bool = False, *,
          screen: Judge | None = None) -> Placement | Blocked:
    """The via points of ``route`` placed by ``options.shift``, or why no placement is clear.

    ``margin`` (metres) bounds how far inward a via point may go (it stays outside its obstacle
    inflated by the margin); ``judge`` decides "clear". ``start``: per via point, the shift (metres)
    ``"optimal"`` starts from (e.g. where the arm is clear at the via point); zero by default.
    ``probe``: give up at once if the starting placement is blocked (no outward search).
    ``screen``: a cheap judge ``"seed"``/``"bisect"`` try each step with before ``judge``
    (:mod:`.stepping`); ``judge`` itself by default."""
    trial = _Trial(scenario, route, mode, judge, counter)
    n = len(route.vias)
    radii = [scenario.obstacles[v.obstacle].radius for v in route.vias]
    initial = [0.0] * n if start is None or options.shift != "optimal" else [float(s) for s in start]
    first = trial(initial)
    if first is not None and first[1].clear:
        placement = Placement(first[0], first[1], max(initial, default=0.0), 0)
        if options.shift == "optimal" and n and (mode == "smooth" or any(initial)):
            return _descend(trial, placement, scenario, route, margin, inward=mode == "smooth", start=initial)
        return placement
    if not n:
        return trial.blocked("no obstacle blocks the tip's straight path, yet it is not clear; no via point to move")
    if probe:
        return trial.blocked("blocked where routing put the via points")
    if options.shift == "optimal":
        return _optimal_outward(trial, scenario, route, options, margin, radii, initial)
    outcome = stepped(trial, options, radii, n, screen or judge, margin, first if not any(initial) else None)
    if isinstance(outcome, str):
        return trial.blocked(outcome)
    return Placement(outcome.candidate, outcome.verdict, outcome.shift, outcome.iterations)


def _optimal_outward(trial: _Trial, scenario: Scenario, route: Route, options: PlanOptions, margin: float,
                     radii: list[float], initial: list[float]) -> Placement | Blocked:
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
    return _descend(trial, placement, scenario, route, margin, inward=False, start=at(hi))


def _descend(trial: _Trial, placement: Placement, scenario: Scenario, route: Route, margin: float,
             inward: bool, start: Sequence[float] | None = None) -> Placement:
    """Coordinate descent: move one via point at a time along its ray while the result is clear
    and shorter; bracketed steps halve on failure. Stops after :data:`OPTIMAL_BUDGET` trials."""
    n = len(route.vias)
    shifts = list(start) if start is not None else [0.0] * n
    best = placement
    best_length = best.candidate.trajectory.arc_length()
    budget = OPTIMAL_BUDGET
    iterations = placement.iterations
    # Inward, a via point may go down to its obstacle's surface plus the margin (it is on the path).
    floor = []
    for v in route.vias:
        o = scenario.obstacles[v.obstacle]
        room = float(np.hypot(v.tangent[0] - o.center[0], v.tangent[1] - o.center[1])) - o.radius - margin
        floor.append(-max(room - BISECT_TOLERANCE, 0.0))
    steps = [(shifts[i] - floor[i]) / 2 if inward else max(shifts[i], 0.0) / 2 for i in range(n)]
    order = sorted(range(n), key=lambda i: -steps[i])
    for _ in range(2):
        for i in order:
            tries = 0
            while budget > 0 and steps[i] > max(BISECT_TOLERANCE, 1e-3 * abs(shifts[i])) and tries < 3:
                candidate = list(shifts)
                candidate[i] = max(shifts[i] - steps[i], floor[i] if inward else 0.0)
                budget -= 1
                tries += 1
                iterations += 1
                attempt = trial(candidate)
                if attempt is not None and attempt[1].clear:
                    length = attempt[0].trajectory.arc_length()
                    if length < best_length:
                        shifts, best_length = candidate, length
                        best = Placement(attempt[0], attempt[1], max(max(candidate), 0.0), iterations)
                        continue
                steps[i] /= 2
            if budget <= 0:
                break
    if best is placement:
        return Placement(placement.candidate, placement.verdict, placement.shift, iterations)
    return Placement(best.candidate, best.verdict, best.shift, iterations)
