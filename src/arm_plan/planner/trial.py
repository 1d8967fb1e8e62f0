"""Trials: build and judge the placements of one route, remembering the best blocked one (:class:`Trial`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.clearance.engine import Worst
from arm_plan.errors import UnreachableError
from arm_plan.planner.judges import JudgeFn
from arm_plan.planner.outcome import Rejection
from arm_plan.planner.routing import Route
from arm_plan.planner.timing import Candidate, build_candidate
from arm_plan.planner.verdict import Verdict
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Scenario

if TYPE_CHECKING:
    from arm_plan.planner.context import Context

__all__ = ["Trial", "moved"]


def moved(scenario: Scenario, vias: Sequence[ViaPoint], shifts: Sequence[float]) -> list[ViaPoint]:
    """``vias`` moved outward along the rays from their obstacles' centres through where routing
    put them (``tangent``) by ``shifts`` metres each."""
    out = []
    for v, s in zip(vias, shifts, strict=True):
        c = np.asarray(scenario.obstacles[v.obstacle].center, dtype=float)
        ray = np.asarray(v.tangent, dtype=float) - c
        distance = float(np.hypot(*ray))
        p = c + ray / distance * (distance + s)
        out.append(ViaPoint((float(p[0]), float(p[1])), v.tangent, v.obstacle, v.segment, v.side))
    return out


class Trial:
    """Builds and judges placements of one route, remembering the best blocked attempt."""

    def __init__(self, context: Context, route: Route, judge: JudgeFn) -> None:
        self.context, self.route, self.judge = context, route, judge
        self.best_blocked: Worst | None = None
        self.unreachable: str | None = None
        self._last: tuple[tuple[ViaPoint, ...], Candidate] | None = None  # a screened one, certified next

    def __call__(self, shifts: Sequence[float], judge: JudgeFn | None = None) -> tuple[Candidate, Verdict] | None:
        """Build the placement with these shifts (metres) and judge it (by ``judge`` if given)."""
        return self.vias(moved(self.context.scenario, self.route.vias, shifts), judge)

    def vias(self, vias: Sequence[ViaPoint], judge: JudgeFn | None = None) -> tuple[Candidate, Verdict] | None:
        """Build and judge the trajectory through ``vias``; None if the arm cannot follow it. The
        same via points as the last call's are not built again (nor counted as another trajectory)."""
        key = tuple(vias)
        if self._last is not None and self._last[0] == key:
            candidate = self._last[1]
        else:
            self.context.counter.evaluations += 1
            candidate = build_candidate(self.context.scenario, vias, self.context.mode)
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

    def blocked(self, text: str) -> Rejection:
        """Why no placement is clear: ``text`` and the best blocked attempt's clearance."""
        worst = self.best_blocked
        detail = Verdict(False, worst).reason() if worst is not None else (self.unreachable or "unreachable")
        return Rejection(f"{text}: {detail}", worst)
