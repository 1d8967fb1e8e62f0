"""Judges: the two ways of deciding whether a trajectory is clear, chosen once per plan.

- **Sampled**: :func:`.checks.check_trajectory` (clearances every ``dt`` seconds, local minima
  refined) above the margin (:func:`sampled_judge`, :class:`SampledJudge`).
- **Certified**: :func:`arm_plan.clearance.certify.certify`, a lower bound valid between samples,
  after a screen (:mod:`.screen`) that rejects at once what a sample already shows blocked
  (:func:`certified_judge`, :class:`CertifiedJudge`).

The :class:`Judge` protocol, chosen from ``PlanOptions.check`` (:data:`JUDGES`, :func:`make_judge`),
gives per elbow sign the function that decides during the search, a cheap screen for the report's
shift steps, an optional finer verification (:class:`Judges`), and the final check of the winner
(:class:`FinalCheck`). Metres and seconds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol

from arm_plan.clearance.certify import certify
from arm_plan.clearance.engine import ClearanceEngine, ClearanceProfile, Worst
from arm_plan.planner.checks import check_trajectory
from arm_plan.planner.options import CERTIFIED_TIGHTNESS, COARSE_FACTOR, SEARCH_MIN_INTERVAL, Check
from arm_plan.planner.screen import Screener, screen
from arm_plan.planner.verdict import Verdict
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import ElbowSign

__all__ = [
    "JUDGES",
    "CertifiedJudge",
    "FinalCheck",
    "Judge",
    "JudgeFn",
    "Judges",
    "SampledJudge",
    "certified_judge",
    "final_check",
    "make_judge",
    "sampled_judge",
    "screen_judge",
]

#: Decides whether one trajectory is clear.
JudgeFn = Callable[[Trajectory], Verdict]


def sampled_judge(engine: ClearanceEngine, elbow: ElbowSign | None, dt: float, margin: float) -> JudgeFn:
    """Clear when the refined sampled minimum (samples every ``dt`` seconds) exceeds ``margin`` metres."""

    def judge(trajectory: Trajectory) -> Verdict:
        worst = check_trajectory(engine, trajectory, elbow, dt)[1]
        return Verdict(worst is None or worst.clearance > margin, worst)

    return judge


def screen_judge(engine: ClearanceEngine, elbow: ElbowSign | None, margin: float, screener: Screener | None = None) -> JudgeFn:
    """Clear when a screen (:func:`.screen.screen`: samples and refined local minima) stays above
    ``margin``: not a proof of "clear", but a value at or below the margin proves "blocked"."""
    screened = screener or Screener(engine)

    def judge(trajectory: Trajectory) -> Verdict:
        worst = screened(trajectory, elbow)
        return Verdict(worst is None or worst.clearance > margin, worst)

    return judge


def certified_judge(engine: ClearanceEngine, elbow: ElbowSign | None, margin: float, screener: Screener | None = None) -> JudgeFn:
    """Clear when certification proves the clearance exceeds ``margin`` everywhere; an interval
    still undecided at ``SEARCH_MIN_INTERVAL`` counts as not clear. A screen runs first: when it
    finds a clearance at or below the margin the trajectory is blocked and no certificate is
    computed. The certificate is tight (``CERTIFIED_TIGHTNESS``), so the winner's serves as the
    final check; the verdict keeps the smallest clearance evaluated by either."""
    screened = screener or Screener(engine)

    def judge(trajectory: Trajectory) -> Verdict:
        first = screened(trajectory, elbow)
        if first is not None and first.clearance <= margin:
            return Verdict(False, first, sampled=first)
        result = certify(engine, trajectory, elbow, margin, min_interval=SEARCH_MIN_INTERVAL, tightness=CERTIFIED_TIGHTNESS)
        worst = _smaller(result.sampled, first)
        if result.is_clear:
            deciding = None if worst is None else worst._replace(clearance=float(result.lower_bound))
            return Verdict(True, deciding, result, worst, trajectory)
        return Verdict(False, worst, result, worst, trajectory)

    return judge


def _smaller(first: Worst | None, second: Worst | None) -> Worst | None:
    if first is None or (second is not None and second.clearance < first.clearance):
        return second
    return first


def final_check(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: ElbowSign | None,
    margin: float,
    verdict: Verdict | None = None,
    screener: Screener | None = None,
) -> tuple[Worst | None, float]:
    """The smallest clearance found (the smaller of the certification's own samples, dense where
    the clearance is smallest, and a screen's refined minima) and the tight certified bound in
    metres. ``verdict``: a certified judge's verdict on ``trajectory``, whose certificate (when
    computed with ``tightness=CERTIFIED_TIGHTNESS``) and samples are used instead of new ones.
    ``screener``: the plan's screener (its last answer is reused), else a plain screen."""
    certified = None if verdict is None or verdict.trajectory is not trajectory else verdict.certification
    if verdict is not None and certified is not None and certified.tightness == CERTIFIED_TIGHTNESS:
        return verdict.sampled, float(certified.lower_bound)
    certified = certify(engine, trajectory, elbow, margin, tightness=CERTIFIED_TIGHTNESS)
    screened = screener(trajectory, elbow) if screener is not None else screen(engine, trajectory, elbow)
    return _smaller(certified.sampled, screened), float(certified.lower_bound)


class FinalCheck(NamedTuple):
    """The winner's final check: the smallest clearance found and where (None without obstacles),
    the certified lower bound in metres (None for the sampled check), and the clearance profile
    when the check sampled it anyway (the sampled check), else None (computed on first use)."""

    worst: Worst | None
    bound: float | None
    profile: ClearanceProfile | None


class Judges(NamedTuple):
    """One elbow's judges: ``search`` decides "clear" while placing, ``screen`` tries the report's
    shift steps cheaply first (None: ``search`` itself), ``verify`` re-judges a placement found
    (None: no second look)."""

    search: JudgeFn
    screen: JudgeFn | None
    verify: JudgeFn | None


class Judge(Protocol):
    """How "clear" is decided, chosen once per plan (``PlanOptions.check``)."""

    check: Check

    def judges(self, elbow: ElbowSign | None) -> Judges:
        """The judges of one elbow sign (None: a point end-effector)."""
        ...

    def final(self, trajectory: Trajectory, elbow: ElbowSign | None, verdict: Verdict | None) -> FinalCheck:
        """The final check of the chosen trajectory; ``verdict``: its search verdict, if any."""
        ...


class CertifiedJudge:
    """Certification (:func:`certified_judge`) decides; a screen first (:func:`screen_judge`),
    sharing the plan's :class:`~.screen.Screener` so a trajectory screened is not screened again."""

    check: Check = "certified"

    def __init__(self, engine: ClearanceEngine, margin: float, screener: Screener) -> None:
        self.engine, self.margin, self.screener = engine, margin, screener

    def search(self, elbow: ElbowSign | None) -> JudgeFn:
        """The certifying judge."""
        return certified_judge(self.engine, elbow, self.margin, self.screener)

    def screen(self, elbow: ElbowSign | None) -> JudgeFn | None:
        """The screen that the report's shift steps try first."""
        return screen_judge(self.engine, elbow, self.margin, self.screener)

    def judges(self, elbow: ElbowSign | None) -> Judges:
        """Certify while placing, screen the shift steps first, no second look."""
        return Judges(self.search(elbow), self.screen(elbow), None)

    def final(self, trajectory: Trajectory, elbow: ElbowSign | None, verdict: Verdict | None) -> FinalCheck:
        """:func:`final_check`, reusing the winner's certificate."""
        worst, bound = final_check(self.engine, trajectory, elbow, self.margin, verdict=verdict, screener=self.screener)
        return FinalCheck(worst, bound, None)


class SampledJudge:
    """Samples decide (:func:`sampled_judge`): the search samples :data:`~.options.COARSE_FACTOR` times more
    coarsely than ``dt`` seconds, a placement found is verified at ``dt``."""

    check: Check = "sampled"

    def __init__(self, engine: ClearanceEngine, margin: float, dt: float) -> None:
        self.engine, self.margin, self.dt = engine, margin, dt

    def judges(self, elbow: ElbowSign | None) -> Judges:
        """The coarse judge, no separate screen, the fine verification."""
        coarse = sampled_judge(self.engine, elbow, COARSE_FACTOR * self.dt, self.margin)
        return Judges(coarse, None, sampled_judge(self.engine, elbow, self.dt, self.margin))

    def final(self, trajectory: Trajectory, elbow: ElbowSign | None, verdict: Verdict | None) -> FinalCheck:
        """The profile every ``dt`` and its refined minimum (:func:`.checks.check_trajectory`)."""
        profile, worst = check_trajectory(self.engine, trajectory, elbow, self.dt)
        return FinalCheck(worst, None, profile)


#: The judge of every ``PlanOptions.check``, from the engine, the margin (metres), the sampling
#: period ``dt`` (seconds) and the plan's screener.
JUDGES: dict[Check, Callable[[ClearanceEngine, float, float, Screener], Judge]] = {
    "certified": lambda engine, margin, dt, screener: CertifiedJudge(engine, margin, screener),
    "sampled": lambda engine, margin, dt, screener: SampledJudge(engine, margin, dt),
}


def make_judge(check: Check, engine: ClearanceEngine, margin: float, dt: float, screener: Screener) -> Judge:
    """The judge for ``check`` (``"certified"`` or ``"sampled"``, :data:`JUDGES`)."""
    return JUDGES[check](engine, margin, dt, screener)
