"""How to plan: :class:`PlanOptions` and the planner's tolerances (SI units: metres, seconds).

Three ways to place via points (``shift``):

- ``"optimal"`` (default): via points start on the tangents of the obstacles inflated by the
  margin plus :data:`PLACEMENT_SLACK`; wide wraps get several via points (at most
  :data:`OPTIMAL_WRAP` radians of arc each). If the check finds the start blocked (smooth mode,
  or a link), the via points are first pushed out together by the smallest certified amount.
  Then (smooth mode, a link, or ``objective="joint-motion"``) each via point moves anywhere in
  the plane - along its ray and along its obstacle's tangent at once - to lower the
  ``objective`` while a fast model's clearance stays a slack above the margin (a local descent;
  only its proposal is certified, and kept only if clear and better:
  :mod:`arm_plan.planner.placement`, :mod:`arm_plan.planner.descent`).
- ``"bisect"``: every via point moves outward along the ray from its obstacle's centre by one
  common shift, bisected down to :data:`BISECT_TOLERANCE` (kept for reproduction).
- ``"seed"``: the common shift in steps of R/50, the report's rule (kept for reproduction).

Two objectives (``objective``): ``"path"`` (default), the tip path length in metres;
``"joint-motion"`` (an arm only), the total joint motion :math:`\\sum |\\Delta q_1| + |\\Delta q_2|`
in radians. It is what ``"optimal"`` placement minimises and how the planner chooses among the
clear routes it found (``"seed"`` and ``"bisect"`` place by their rules whatever it is).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from arm_plan.errors import ScenarioError
from arm_plan.scenario import Mode

__all__ = [
    "BISECT_TOLERANCE",
    "CERTIFIED_TIGHTNESS",
    "CHECKS",
    "COARSE_FACTOR",
    "LEGACY_WRAP",
    "OBJECTIVES",
    "OPTIMAL_WRAP",
    "PLACEMENT_SLACK",
    "SEARCH_MIN_INTERVAL",
    "SEED_FRACTION",
    "SHIFTS",
    "TANGENT_TOLERANCE",
    "Check",
    "Objective",
    "PlanOptions",
    "Shift",
]

Shift = Literal["optimal", "bisect", "seed"]
SHIFTS: tuple[str, ...] = ("optimal", "bisect", "seed")
Check = Literal["certified", "sampled"]
CHECKS: tuple[str, ...] = ("certified", "sampled")
Objective = Literal["path", "joint-motion"]
OBJECTIVES: tuple[str, ...] = ("path", "joint-motion")

#: Seed strategy step, as a fraction of the obstacle radius (the report's R/50).
SEED_FRACTION = 1.0 / 50.0
#: Bisection stops when the bracket is this narrow, metres.
BISECT_TOLERANCE = 1e-6
#: The certified shift search stops splitting intervals shorter than this, seconds.
SEARCH_MIN_INTERVAL = 1e-7
#: The reported certified bound comes within about this of the sampled minimum, metres.
CERTIFIED_TIGHTNESS = 1e-4
#: The sampled shift search samples this many times more coarsely than the final check.
COARSE_FACTOR = 10
#: ``"optimal"`` routes around obstacles inflated by the margin plus this, metres: the clearance
#: the straight-mode tip path keeps, small enough to stay below what a bisected shift leaves.
PLACEMENT_SLACK = 1e-7
#: Largest arc, radians, one via point of ``"optimal"`` stands for (a wider wrap gets more).
OPTIMAL_WRAP = math.radians(30.0)
#: Largest arc per via point for ``"seed"`` and ``"bisect"``: one via point per obstacle, as in
#: the report, unless the wrap is wider than this.
LEGACY_WRAP = math.radians(120.0)
#: A straight segment passing within this of an (inflated) circle counts as tangent, not blocked:
#: tangent lines built by construction touch their circle up to rounding, metres.
TANGENT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class PlanOptions:
    """How to plan.

    Attributes:
        mode: velocity mode for adjustable velocities; None keeps the scenario's.
        margin: clearance to exceed in metres; None keeps the scenario's.
        shift: ``"optimal"`` (default; the via points moved in the plane by a local descent of
            ``objective``, the result certified clear), ``"bisect"`` (smallest common outward shift along the
            rays to 1e-6 m) or ``"seed"`` (multiples of R/50).
        check: ``"certified"`` (default) decides "clear" with a lower bound valid between samples;
            ``"sampled"`` with samples every ``dt`` and their local minima refined.
        dt: sampling period in seconds of the sampled check and of the plan's clearance profile.
        max_shift: largest outward shift tried, in obstacle radii.
        alternatives: most routes (distinct homotopy: which side of each obstacle) tried per plan,
            shortest first.
        objective: ``"path"`` (default; tip path length, metres) or ``"joint-motion"`` (total
            joint motion sum |dq1| + |dq2|, radians; needs an arm, else :func:`plan` raises
            ScenarioError): what ``"optimal"`` placement minimises and which clear route wins.
    """

    mode: Mode | None = None
    margin: float | None = None
    shift: Shift = "optimal"
    check: Check = "certified"
    dt: float = 1e-3
    max_shift: float = 2.0
    alternatives: int = 8
    objective: Objective = "path"

    def __post_init__(self) -> None:
        if self.mode is not None and self.mode not in ("straight", "smooth"):
            raise ScenarioError(f"mode must be 'straight' or 'smooth', got {self.mode!r}")
        if self.margin is not None and not (math.isfinite(self.margin) and self.margin >= 0):
            raise ScenarioError(f"margin must be finite and >= 0 metres, got {self.margin!r}")
        if self.shift not in SHIFTS:
            raise ScenarioError(f"shift must be one of {', '.join(SHIFTS)}, got {self.shift!r}")
        if self.objective not in OBJECTIVES:
            raise ScenarioError(f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        if self.check not in CHECKS:
            raise ScenarioError(f"check must be one of {', '.join(CHECKS)}, got {self.check!r}")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ScenarioError(f"dt must be finite and > 0 seconds, got {self.dt!r}")
        if not (math.isfinite(self.max_shift) and self.max_shift >= 0):
            raise ScenarioError(f"max_shift must be finite and >= 0 radii, got {self.max_shift!r}")
        if isinstance(self.alternatives, bool) or not isinstance(self.alternatives, int) or self.alternatives < 1:
            raise ScenarioError(f"alternatives must be an integer >= 1, got {self.alternatives!r}")
