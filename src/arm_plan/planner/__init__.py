"""The planner: via points around obstacles, velocity modes, time split and placement (Tasks 2 and 3).

:func:`plan` returns the shortest clear trajectory it finds. The package, one job per module:

- :mod:`.options`: :class:`PlanOptions` and tolerances;
- :mod:`.routing`: a tangent visibility graph around the (inflated) obstacles, the shortest
  routes of distinct homotopy, via points at tangent intersections;
- :mod:`.placement`: where the via points go (``"optimal"``, ``"bisect"``, ``"seed"``);
- :mod:`.timing`: time split, knot velocities (holds included), the trajectory through the knots;
- :mod:`.checks`: waypoint, base and elbow checks, the sampled and certified checks;
- :mod:`.links`: via points where a link, not the tip, sweeps into an obstacle;
- :mod:`.search`: :func:`plan`, routes times elbows, the shortest clear one;
- :mod:`.result`: :class:`Plan`, :class:`ViaPoint`, :class:`Verdict`.

"Clear" is decided by certification by default (:mod:`arm_plan.clearance.certify`: a lower bound on the
clearance valid for the whole continuous trajectory, not only at samples). With
``check="sampled"``, clearance is sampled every ``dt`` seconds (1 ms by default) and every local
minimum that could be the worst is refined by a golden-section search. Either way the plan carries
the profile sampled every ``dt`` for reports and plots.
"""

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
from arm_plan.planner.result import Plan, ViaPoint, knot_velocities
from arm_plan.planner.search import plan
from arm_plan.planner.timing import given_trajectory, knot_derivatives
from arm_plan.planner.verdict import Verdict

__all__ = [
    "BISECT_TOLERANCE",
    "CHECKS",
    "PLACEMENT_SLACK",
    "SEED_FRACTION",
    "SHIFTS",
    "TANGENT_TOLERANCE",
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
    "plan",
]
