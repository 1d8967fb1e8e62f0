"""The planner: via points around obstacles, velocity modes, time split and placement (Tasks 2 and 3).

:func:`plan` returns the shortest clear trajectory it finds. The package, one job per module
(low to high):

- :mod:`.options`: :class:`PlanOptions` and tolerances; :mod:`.messages`: names in messages;
- :mod:`.via`, :mod:`.verdict`: a :class:`ViaPoint`, a check's :class:`Verdict`;
- :mod:`.graph`, :mod:`.routing`: a tangent visibility graph around the (inflated) obstacles, the
  shortest routes of distinct homotopy, via points at tangent intersections;
- :mod:`.timing`: time split, knot velocities (holds included), the trajectory through the knots;
- :mod:`.outcome`: a clear :class:`~.outcome.Placement` or a :class:`~.outcome.Rejection`, and the
  :class:`~.outcome.Attempt` pairing one with its route and elbow;
- :mod:`.screen`, :mod:`.checks`, :mod:`.judges`: the screen; waypoint, base and elbow checks; the judges
  (certified, sampled) and the final check;
- :mod:`.context`: :class:`~.context.Context`, what every step of one plan needs (scenario,
  engine, margin, mode, options, judge, strategy, counters);
- :mod:`.trial`, :mod:`.common_shift`, :mod:`.placement` (with :mod:`.surrogate`, :mod:`.descent`):
  where the via points go (``"seed"``/``"bisect"``: one common shift; ``"optimal"``: the descent);
- :mod:`.refinements`, :mod:`.link_detours`: retry tactics, each mapping a failed attempt to a new
  route (re-cornering, pinning, tangent segments; via points where a link, not the tip, was blocked);
- :mod:`.strategies`: one placement strategy per ``shift``, chosen once;
- :mod:`.result`: :class:`Plan`; :mod:`.search`: :func:`plan`, checks -> routes -> place -> refine
  -> choose.

"Clear" is decided by certification by default (:mod:`arm_plan.clearance.certify`: a lower bound on the
clearance valid for the whole continuous trajectory, not only at samples). With
``check="sampled"``, clearance is sampled every ``dt`` seconds (1 ms by default) and every local
minimum that could be the worst is refined by a golden-section search. Either way the plan carries
the profile sampled every ``dt`` for reports and plots."""

from __future__ import annotations

from arm_plan.planner.checks import check_trajectory, clear_elbows
from arm_plan.planner.options import (
    BISECT_TOLERANCE,
    CHECKS,
    PLACEMENT_SLACK,
    SEED_FRACTION,
    SHIFTS,
    TANGENT_TOLERANCE,
    Check,
    PlanOptions,
    Shift,
)
from arm_plan.planner.result import Plan, knot_velocities
from arm_plan.planner.search import plan
from arm_plan.planner.strategies import make_context
from arm_plan.planner.timing import Candidate, given_trajectory, knot_derivatives
from arm_plan.planner.verdict import Verdict
from arm_plan.planner.via import ViaPoint

__all__ = [
    "BISECT_TOLERANCE",
    "CHECKS",
    "PLACEMENT_SLACK",
    "SEED_FRACTION",
    "SHIFTS",
    "TANGENT_TOLERANCE",
    "Candidate",
    "Check",
    "Plan",
    "PlanOptions",
    "Shift",
    "Verdict",
    "ViaPoint",
    "check_trajectory",
    "clear_elbows",
    "given_trajectory",
    "knot_derivatives",
    "knot_velocities",
    "make_context",
    "plan",
]
