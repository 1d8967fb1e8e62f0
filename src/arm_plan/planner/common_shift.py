"""The report's shift rules, ``"seed"`` and ``"bisect"``: one common outward shift for every via point.

- ``"seed"``: the shift :math:`s = k R_{min}/50`, the first clear ``k`` (the report's rule).
- ``"bisect"``: after the first clear step ``k``, bisect between :math:`(k-1) R_{min}/50` (blocked)
  and :math:`k R_{min}/50` (clear) down to :data:`~arm_plan.planner.options.BISECT_TOLERANCE`.

Each step is first **screened** (:mod:`.screen`: a sampled minimum, refined; cheap), and only a
step the screen finds clear is **certified**. The bisection does not certify each of its ~16
midpoints: it solves :math:`m(s) = \\text{margin}` for the screened minimum clearance :math:`m`
of the trajectory with common shift :math:`s` by the Illinois method (regula falsi that halves the
stale end's value), a handful of screens, and then replays the bisection's halvings against that
root :math:`s^*` (a midpoint is clear when it lies above :math:`s^*`; one within the root's
uncertainty is screened). This is the bisection's own answer whenever :math:`m` grows with
:math:`s` on the bracket, as it does when the via points move away from the obstacle they go
around. The answer is then certified; if the certificate fails (a non-monotone :math:`m`, or a
clearance too small to certify), the bisection continues upward with the certifying judge at
every step, as it did before the screen.
"""

from __future__ import annotations

from collections.abc import Sequence

from arm_plan.planner.judges import JudgeFn
from arm_plan.planner.options import BISECT_TOLERANCE, SEED_FRACTION
from arm_plan.planner.outcome import Placement, Rejection
from arm_plan.planner.timing import Candidate
from arm_plan.planner.trial import Trial
from arm_plan.planner.verdict import Verdict

__all__ = ["stepped"]

#: Illinois iterations at most.
ROOT_ITERATIONS = 30
#: The root is bracketed to this, metres: below the bisection's last halvings (about
#: ``BISECT_TOLERANCE`` apart), so at most a midpoint or two fall inside and need a screen.
ROOT_TOLERANCE = 0.1 * BISECT_TOLERANCE


def stepped(
    trial: Trial,
    radii: Sequence[float],
    screen: JudgeFn,
    margin: float,
    max_shift: float,
    bisect: bool,
    unshifted: tuple[Candidate, Verdict] | None = None,
) -> Placement | Rejection:
    """``"seed"`` (``bisect`` False) or ``"bisect"`` placement of the route's via points around
    obstacles of ``radii`` (metres), shifted by up to ``max_shift`` radii; ``trial(shifts,
    judge=None)`` builds and judges a candidate (certifying by default), ``screen`` judges cheaply
    against ``margin`` (metres); ``unshifted``: the trial at shift 0 already made, if any.
    Returns the placement, or why none is clear."""
    n = len(radii)
    step = SEED_FRACTION * min(radii)
    max_steps = round(max_shift / SEED_FRACTION)
    for k in range(1, max_steps + 1):
        screened = trial([k * step] * n, screen)
        if screened is None or not screened[1].clear:
            continue
        if not bisect:
            confirmed = trial([k * step] * n)
            if confirmed is not None and confirmed[1].clear:
                return Placement(confirmed[0], confirmed[1], k * step, k)
            continue
        seen = {k * step: screened}
        if k == 1 and unshifted is not None and unshifted[1].sampled is not None:
            seen[0.0] = (unshifted[0], Verdict(False, unshifted[1].sampled))
        found = _bisect(trial, screen, n, margin, (k - 1) * step, k * step, k, seen)
        if found is not None:
            return found
    return trial.blocked(f"still not clear after shifting {max_steps * step:.6g} m ({max_shift:g} radii)")


def _bisect(
    trial: Trial,
    screen: JudgeFn,
    n: int,
    margin: float,
    lo: float,
    hi: float,
    iterations: int,
    seen: dict[float, tuple[Candidate, Verdict]],
) -> Placement | None:
    """Bisect ``[lo, hi]`` (metres; ``lo`` blocked, ``hi`` screened clear); None when not even
    ``hi`` is certified clear (the steps go on, as when a step is blocked)."""
    root = _root(trial, screen, n, margin, lo, hi, seen)
    a, b = lo, hi
    while b - a > BISECT_TOLERANCE:
        mid = (a + b) / 2
        iterations += 1
        if root is not None and abs(mid - root[0]) > root[1]:
            clear = mid > root[0]
        else:
            attempt = trial([mid] * n, screen)
            clear = attempt is not None and attempt[1].clear
        a, b = (a, mid) if clear else (mid, b)
    confirmed = trial([b] * n)
    if confirmed is not None and confirmed[1].clear:
        return Placement(confirmed[0], confirmed[1], b, iterations)
    # Not certified at the screened answer: bisect on upward with the certifying judge.
    a, b, best = b, hi, trial([hi] * n)
    if best is None or not best[1].clear:
        return None
    while b - a > BISECT_TOLERANCE:
        mid = (a + b) / 2
        iterations += 1
        attempt = trial([mid] * n)
        if attempt is not None and attempt[1].clear:
            b, best = mid, attempt
        else:
            a = mid
    return Placement(best[0], best[1], b, iterations)


def _root(
    trial: Trial, screen: JudgeFn, n: int, margin: float, lo: float, hi: float, seen: dict[float, tuple[Candidate, Verdict]]
) -> tuple[float, float] | None:
    """The common shift in ``(lo, hi)`` where the screened minimum clearance crosses the margin,
    and its uncertainty (metres); None when a screen fails or the ends do not bracket a crossing.
    ``seen``: screened trials by shift already made."""

    def excess(shift: float) -> float | None:
        attempt = seen.get(shift) or trial([shift] * n, screen)
        if attempt is None or attempt[1].worst is None:
            return None
        return attempt[1].worst.clearance - margin

    fa, fb = excess(lo), excess(hi)
    if fa is None or fb is None or not (fa <= 0 < fb):
        return None
    a, b, side = lo, hi, 0
    for _ in range(ROOT_ITERATIONS):
        # Regula falsi, kept ROOT_TOLERANCE / 2 inside the bracket: a root at an end (a tangent
        # at zero shift has excess ~0 there) is then bracketed in one more step.
        x = min(max((a * fb - b * fa) / (fb - fa), a + ROOT_TOLERANCE / 2), b - ROOT_TOLERANCE / 2)
        fx = excess(x)
        if fx is None:
            return None
        if fx > 0:
            b, fb = x, fx
            if side == 1:
                fa /= 2
            side = 1
        else:
            a, fa = x, fx
            if side == -1:
                fb /= 2
            side = -1
        if b - a <= ROOT_TOLERANCE:
            break
    return (a + b) / 2, (b - a) + ROOT_TOLERANCE
