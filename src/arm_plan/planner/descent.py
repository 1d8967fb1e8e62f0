"""In-plane descent of ``"optimal"``: where the via points of one route should go, proposed on the
fast model of :mod:`.surrogate`, without certification.

Unknowns: the via points' positions :math:`z \\in \\mathbb{R}^{2n}` (metres, anywhere in the
plane). Problem, from a clear start :math:`z_0`:

.. math::  \\min_z J(z) \\quad \\text{s.t.} \\quad c_p(z) \\ge \\underline{c} \\ \\ \\forall p,
           \\qquad |z - z_0|_\\infty \\le R_i,

with ``J`` the tip path length (metres) or the total joint motion (radians), :math:`c_p` the
model's smallest clearance of pair ``p`` (segment, body, obstacle), and the required clearance
:math:`\\underline{c} = \\min(\\text{margin} + \\text{slack}, \\min_p c_p(z_0))`: a little above the
margin, never more than the start already has. The box (each coordinate within its obstacle's
radius ``R`` of the start) keeps the model's samples meaningful.

Solver: the small SQP of :mod:`.sqp` (SLSQP's method, written here: no 0.5 s import of
``scipy.optimize``, and no float that depends on BLAS threads), at most :data:`DESCENT_ITERATIONS`
iterations, stopped early when a clear iterate improves by less than :data:`STALL_RELATIVE` times
max(1, J(z0)), with forward-difference gradients, each gradient one batched model evaluation of
the :math:`2n + 1` placements :math:`z, z + h e_i`. The iterates sit on the linearised
constraints, so they may violate the curved ones slightly; the last iterate is restored onto them
by one least-norm Newton step, then if needed by regula falsi on the segment from the (clear)
start. The best placement seen that meets every constraint to 10% of the slack (every pair, not
only those the solver saw as active; gradient probes included) is the proposal; the caller certifies it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from arm_plan.planner.options import Objective
from arm_plan.planner.sqp import minimize
from arm_plan.planner.surrogate import Evaluation, Model
from arm_plan.types import FloatArray

__all__ = ["ARM_SLACK", "DESCENT_ITERATIONS", "DESCENT_SLACK", "FD_STEP", "NEAR_BAND", "STALL_RELATIVE", "Proposal", "propose"]

#: Most solver iterations per proposal.
DESCENT_ITERATIONS = 6
#: Clearance above the margin the model is asked to keep for a point end-effector, metres (its
#: model is exact to rounding; as much as the ray descent and the bisection leave).
DESCENT_SLACK = 1e-6
#: The same with an arm, metres: its model's samples of the links may miss about this much.
ARM_SLACK = 1e-5
#: The solver stops when a clear iterate's objective is within this fraction of the previous one's.
STALL_RELATIVE = 1e-6
#: Forward-difference step of the gradients, metres.
FD_STEP = 1e-7
#: The model's pairs are exact where within this of the margin, metres (the engine's broad phase
#: bounds the others, which then stay at least this far above the margin): a via point moves by
#: at most its obstacle's radius, so a pair this far from mattering can only matter after a
#: step the model has seen on the way.
NEAR_BAND = 1.0
#: Values standing for "out of reach" in the constraints and the objective.
_UNREACHABLE = -1e3


@dataclass(frozen=True)
class Proposal:
    """A placement the model finds better than the start.

    Attributes:
        positions: ``(n, 2)`` via point positions, metres.
        value: the objective there (metres or radians).
        start_value: the objective at the start.
        clearance: the model's smallest clearance there, metres.
        evaluations: placements the model evaluated.
    """

    positions: FloatArray
    value: float
    start_value: float
    clearance: float
    evaluations: int


def _objective(evaluation: Evaluation, objective: Objective) -> FloatArray:
    if objective == "path":
        return evaluation.length
    assert evaluation.motion is not None, "the joint-motion objective needs an arm"
    return evaluation.motion


class _Problem:
    """The descent's problem on the model: the objective and the constraints ``c_p - required``
    (metres) of placements ``z`` (flat, metres), cached by value, with finite-difference
    gradients; every placement evaluated (gradient probes included) that meets the constraints
    to ``tolerance`` is a candidate for the best."""

    def __init__(self, model: Model, objective: Objective, exact_below: float, required: float, tolerance: float, size: int):
        self.model, self.objective, self.exact_below = model, objective, exact_below
        self.required, self.tolerance, self.size = required, tolerance, size
        self.cache: dict[bytes, tuple[float, FloatArray]] = {}
        self.gradients: dict[bytes, tuple[FloatArray, FloatArray]] = {}
        self.best: tuple[float, FloatArray, float] | None = None
        self.counted = 1
        self.iterates: list[FloatArray] = []

    def record(self, z: FloatArray, j: float, c: FloatArray) -> None:
        self.cache[z.tobytes()] = (j, c)
        if math.isfinite(j) and np.all(c >= -self.tolerance) and (self.best is None or j < self.best[0]):
            self.best = (j, z.copy(), float(np.min(c)) + self.required)

    def values(self, batch: FloatArray) -> tuple[FloatArray, FloatArray]:
        evaluation = self.model.evaluate(batch.reshape(-1, self.size // 2, 2), self.exact_below)
        self.counted += batch.shape[0]
        raw = _objective(evaluation, self.objective)
        j = np.where(np.isfinite(raw), raw, -_UNREACHABLE)
        c = np.maximum(evaluation.minima - self.required, _UNREACHABLE)
        for k in range(batch.shape[0]):
            self.record(batch[k], float(j[k]), c[k])
        return j, c

    def point(self, z: FloatArray) -> tuple[float, FloatArray]:
        key = z.tobytes()
        if key not in self.cache:
            self.values(z[np.newaxis])
        return self.cache[key]

    def gradient(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        key = z.tobytes()
        if key not in self.gradients:
            j, c = self.values(np.vstack([z, z + FD_STEP * np.eye(self.size)]))
            self.gradients[key] = ((j[1:] - j[0]) / FD_STEP, ((c[1:] - c[0]) / FD_STEP).T)
        return self.gradients[key]

    def stalled(self, z: FloatArray, j0: float) -> bool:
        """Keep the iterate; True when a clear iterate improves by less than the stall fraction."""
        self.iterates.append(z.copy())
        if len(self.iterates) > 1:
            (previous, _), (j, c) = self.point(self.iterates[-2]), self.point(z)
            return abs(previous - j) <= STALL_RELATIVE * max(1.0, abs(j0)) and float(np.min(c)) >= -self.tolerance
        return False

    def restore(self, z: FloatArray, z0: FloatArray, c0: FloatArray) -> None:
        """An SQP iterate may violate the constraints a little (they are curved): one
        least-norm Newton step onto those it violates or nearly meets, then, if still not clear,
        up to two regula falsi steps on the segment from the (clear) start towards it."""
        c = self.point(z)[1]
        worst = float(np.min(c))
        if worst >= -self.tolerance:
            return
        rows = c < -worst
        restored = z + np.linalg.lstsq(self.gradient(z)[1][rows], -c[rows], rcond=None)[0]
        low = float(np.min(self.point(restored)[1]))
        if low < worst:
            restored, low = z, worst
        target = self.tolerance / 2
        a, ca, b, cb = 0.0, float(np.min(c0)) - self.required + target, 1.0, low + target
        for _ in range(2 if cb < 0 < ca else 0):
            lam = a + (b - a) * ca / (ca - cb)
            value = float(np.min(self.point(z0 + lam * (restored - z0))[1])) + target
            if value >= 0:
                break
            b, cb = lam, value


def propose(
    model: Model,
    start: FloatArray,
    objective: Objective,
    margin: float,
    radii: Sequence[float],
    slack: float | None = None,
    iterations: int = DESCENT_ITERATIONS,
) -> Proposal | None:
    """The best placement found from ``start`` ``(n, 2)`` (metres), or None if none is better.

    Args:
        model: the route's fast model.
        start: a clear placement.
        objective: ``"path"`` (tip path length) or ``"joint-motion"`` (needs the model's motion).
        margin: the clearance to exceed, metres.
        radii: per via point, the radius of its obstacle: the box half-width, metres.
        slack: clearance above ``margin`` to keep, metres; None: :data:`DESCENT_SLACK` for a
            point, :data:`ARM_SLACK` with an arm.
        iterations: most solver iterations.
    """
    z0 = np.asarray(start, dtype=float).ravel()
    exact_below = margin + NEAR_BAND
    first = model.evaluate(z0, exact_below)
    j0 = float(_objective(first, objective)[0])
    c0 = first.minima[0]
    if z0.size == 0 or not math.isfinite(j0) or not np.all(np.isfinite(c0)):
        return None
    if slack is None:
        slack = DESCENT_SLACK if model.engine is None else ARM_SLACK
    required = min(margin + slack, float(np.min(c0)))
    tolerance = 0.1 * max(required - margin, 0.0)  # the solver ends on its active constraints, up to rounding
    problem = _Problem(model, objective, exact_below, required, tolerance, z0.size)
    problem.record(z0, j0, np.maximum(c0 - required, _UNREACHABLE))
    half = np.repeat(np.asarray(radii, dtype=float), 2)
    minimize(
        problem.point, problem.gradient, z0, z0 - half, z0 + half, iterations, tolerance=1e-10, callback=lambda z: problem.stalled(z, j0)
    )
    for z in reversed(problem.iterates[-2:]):  # the last iterate, and the one before if that brings nothing
        problem.restore(z, z0, c0)
        assert problem.best is not None
        if problem.best[0] < j0:
            break
    assert problem.best is not None
    j, z, clearance = problem.best
    if not j < j0 - 1e-12 * max(1.0, abs(j0)):
        return None
    return Proposal(z.reshape(-1, 2), j, j0, clearance, problem.counted)
