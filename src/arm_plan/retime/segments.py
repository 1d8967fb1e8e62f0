"""``--retime segments`` (deprecated): one duration per segment, each as short as its own peaks allow.

Start from the uniform durations (feasible, :mod:`arm_plan.retime.uniform`) and, sweeping over the
segments, shrink each duration to the smallest value (bisection to 1e-9 relative) at which every
segment its change touches stays within the limits; repeat the sweep while the total shrinks
(smooth-mode knot velocities depend on the neighbouring durations). Every accepted step is
feasible, so the result is never slower than uniform. The trajectory is re-planned through the
same knots (:func:`arm_plan.planner.knot_derivatives`, :meth:`Trajectory.through`) and re-certified
(:func:`arm_plan.clearance.certify.certify`). If it is no longer clear, the durations (seconds)
back off along the straight line towards the uniform ones,
:math:`T(\\lambda) = T_u + \\lambda (T_s - T_u)`, to the largest :math:`\\lambda \\in [0, 1]`
(bisection, 16 steps) that is clear and within the limits.
"""

from __future__ import annotations

import math

import numpy as np

from arm_plan.clearance.certify import certify
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.errors import UnreachableError
from arm_plan.planner import Plan
from arm_plan.retime.problem import Problem, RetimeError
from arm_plan.retime.uniform import certified_plan, scale_guess, smallest_feasible
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = ["BACKOFF_STEPS", "MAX_SWEEPS", "SEGMENT_TOLERANCE", "segments_plan"]

#: Relative width at which each segment's bisection stops.
SEGMENT_TOLERANCE = 1e-9
MAX_SWEEPS = 12
BACKOFF_STEPS = 16


def _changed_segments(a: Trajectory, b: Trajectory) -> list[int]:
    same = np.all(a.x.coefficients == b.x.coefficients, axis=1) & np.all(a.y.coefficients == b.y.coefficients, axis=1)
    return [int(k) for k in np.flatnonzero(~same)]


def _shrink_segments(problem: Problem, durations: FloatArray) -> FloatArray:
    """Per-segment durations no longer than ``durations`` (feasible), each as short as its own peaks allow."""
    durations = durations.copy()
    current = problem.trajectory(durations)[0]
    for _ in range(MAX_SWEEPS):
        before = math.fsum(durations)
        for i in range(durations.size):

            def ratio(value: float, i: int = i, current: Trajectory = current) -> float:
                trial = durations.copy()
                trial[i] = value
                touched = _changed_segments(current, problem.trajectory(trial)[0])
                return problem.ratio(trial, touched) if touched else 0.0

            hi = durations[i]
            lo = hi * (1 - SEGMENT_TOLERANCE)
            r_lo = ratio(lo)
            if r_lo > 1.0:
                continue  # already as short as it can be
            guess = hi * max(scale_guess(*problem.ratios(current, [i])), 1e-3)  # from the segment's own peaks
            hi, r_hi = lo, r_lo
            lo = min(guess, hi * (1 - 1e-6))
            while (r_lo := ratio(lo)) <= 1.0:
                hi, r_hi = lo, r_lo
                lo = hi / 2
                if lo < durations[i] * 1e-9:
                    break
            if r_lo > 1.0:
                hi = smallest_feasible(ratio, lo, r_lo, hi, r_hi, SEGMENT_TOLERANCE)
            durations[i] = hi
            current = problem.trajectory(durations)[0]
        if math.fsum(durations) > before * (1 - 1e-12):
            break
    return durations


def _clear(problem: Problem, durations: FloatArray) -> bool:
    """Whether the trajectory with ``durations`` is certified clear (the quick certification)."""
    plan = problem.plan
    try:
        return certify(
            ClearanceEngine(plan.scenario.obstacles, plan.arm), problem.trajectory(durations)[0], plan.elbow, plan.margin
        ).is_clear
    except UnreachableError:
        return False


def segments_plan(problem: Problem, uniform: FloatArray) -> tuple[Plan, float]:
    """``--retime segments`` from the ``uniform`` durations: the plan, and the back-off lambda (module docstring)."""
    backoff = 1.0
    shrunk = _shrink_segments(problem, uniform)
    outcome = certified_plan(problem, shrunk)
    if isinstance(outcome, str):
        fallback = certified_plan(problem, uniform)
        if isinstance(fallback, str):
            raise RetimeError(f"segment retiming: neither the segment nor the uniform durations stay clear: {fallback}")
        lo, hi = 0.0, 1.0
        for _ in range(BACKOFF_STEPS):
            mid = (lo + hi) / 2
            durations = uniform + mid * (shrunk - uniform)
            if problem.ratio(durations) <= 1.0 and _clear(problem, durations):
                lo = mid
            else:
                hi = mid
        backoff = lo
        new = fallback  # lambda = 0: the uniform durations, clear
        if lo > 0:
            final = certified_plan(problem, uniform + lo * (shrunk - uniform))
            new, backoff = (fallback, 0.0) if isinstance(final, str) else (final, lo)
    else:
        new = outcome
    return new, backoff
