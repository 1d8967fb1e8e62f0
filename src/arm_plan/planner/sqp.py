"""A small sequential quadratic programming solver for the in-plane descent (:mod:`.descent`).

It solves

.. math::  \\min_x f(x) \\quad \\text{s.t.} \\quad c(x) \\ge 0, \\qquad l \\le x \\le u

for a few variables (:math:`n \\le` a dozen: two per via point) and any number of inequality
constraints, as SLSQP does (Kraft 1988): a quadratic model with a BFGS Hessian (started at the
identity, Powell-damped), one QP per iteration, a line search on the L1 merit function
:math:`f + \\sum_i \\rho_i \\max(0, -c_i)` with Powell's penalty update. Each QP
:math:`\\min \\tfrac12 d^T B d + g^T d` s.t. :math:`A d \\ge -c`, :math:`l - x \\le d \\le u - x` is
turned into a least-distance problem :math:`\\min \\tfrac12 |y|^2` s.t. :math:`E^T y \\ge h` with
:math:`B = L L^T`, :math:`y = L^T (d + B^{-1} g)`, and solved by the dual active-set method of
Goldfarb and Idnani (1983): start from the unconstrained minimum, add the most violated constraint,
drop those whose multiplier would turn negative. Inactive constraints enter only through the sign
of their slack: adding constraints that are never violated changes no float of the result.

**Why not** :func:`scipy.optimize.minimize`: importing ``scipy.optimize`` costs 0.5-0.8 s, more than
the whole plan; and its SLSQP calls BLAS, whose results depend on the number of BLAS threads
(``OPENBLAS_NUM_THREADS``), so the same plan came out different on a Dask worker. Here every float
is computed by elementwise numpy operations over the constraints and plain Python arithmetic
over the variables, in a fixed order: the result depends on no thread count, BLAS build or CPU.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Literal, NamedTuple

import numpy as np

from arm_plan.types import FloatArray

__all__ = ["Gradients", "SQPResult", "Values", "minimize"]

Matrix = list[list[float]]
Status = Literal["converged", "iterations", "stopped", "infeasible", "line search"]

#: Values of f and c at x: ``(f, c (m,))``.
Values = Callable[[FloatArray], tuple[float, FloatArray]]
#: Gradients at x: ``(grad f (n,), Jacobian of c (m, n))``.
Gradients = Callable[[FloatArray], tuple[FloatArray, FloatArray]]

#: Armijo fraction of the merit's predicted decrease a step must achieve.
ARMIJO = 0.1
#: Most trial steps of one line search.
LINE_SEARCH_STEPS = 8
#: Smallest step fraction of one line search reduction (as SLSQP's ``alfmin``).
MIN_REDUCTION = 0.1


class SQPResult(NamedTuple):
    """Outcome of :func:`minimize`.

    Attributes:
        x: the last accepted iterate.
        value: f there.
        iterations: accepted iterations.
        status: ``"converged"`` (f changed by less than the tolerance at a point violating no
            constraint by more than it), ``"iterations"`` (the limit), ``"stopped"`` (the callback
            asked), ``"infeasible"`` (a QP had no solution) or ``"line search"`` (no step decreased
            the merit function).
    """

    x: FloatArray
    value: float
    iterations: int
    status: Status


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    total = 0.0
    for u, v in zip(a, b, strict=True):
        total += u * v
    return total


def _cholesky(b: Matrix) -> Matrix | None:
    """Lower triangular L with ``b = L L^T``, or None when ``b`` is not positive definite."""
    n = len(b)
    low = [[0.0] * n for _ in range(n)]
    for j in range(n):
        pivot = b[j][j] - _dot(low[j][:j], low[j][:j])
        if not pivot > 0.0:
            return None
        low[j][j] = math.sqrt(pivot)
        for i in range(j + 1, n):
            low[i][j] = (b[i][j] - _dot(low[i][:j], low[j][:j])) / low[j][j]
    return low


def _forward(low: Matrix, v: Sequence[float]) -> list[float]:
    """``L^{-1} v``."""
    out: list[float] = []
    for i, row in enumerate(low):
        out.append((v[i] - _dot(row[:i], out)) / row[i])
    return out


def _backward(low: Matrix, v: Sequence[float]) -> list[float]:
    """``L^{-T} v``."""
    n = len(low)
    out = [0.0] * n
    for i in range(n - 1, -1, -1):
        total = v[i]
        for k in range(i + 1, n):
            total -= low[k][i] * out[k]
        out[i] = total / low[i][i]
    return out


class _Basis:
    """An orthonormal basis ``Q`` of the active normals and ``R`` with ``N = Q R`` (modified
    Gram-Schmidt applied twice), recomputed whenever the active set changes."""

    def __init__(self, normals: Sequence[Sequence[float]]):
        self.q: list[list[float]] = []
        self.r: Matrix = [[0.0] * len(normals) for _ in normals]
        for j, normal in enumerate(normals):
            v = list(normal)
            for _ in range(2):
                for k, qk in enumerate(self.q):
                    projection = _dot(qk, v)
                    self.r[k][j] += projection
                    v = [a - projection * b for a, b in zip(v, qk, strict=True)]
            norm = math.sqrt(_dot(v, v))
            self.r[j][j] = norm
            self.q.append([a / norm for a in v])

    def split(self, normal: Sequence[float]) -> tuple[list[float], list[float]]:
        """The part ``z`` of ``normal`` orthogonal to the active normals, and ``r`` with
        ``normal - z = N r``."""
        d = [_dot(qk, normal) for qk in self.q]
        z = list(normal)
        for _ in range(2):
            for qk in self.q:
                projection = _dot(qk, z)
                z = [a - projection * b for a, b in zip(z, qk, strict=True)]
        r = [0.0] * len(d)
        for i in range(len(d) - 1, -1, -1):
            total = d[i]
            for k in range(i + 1, len(d)):
                total -= self.r[i][k] * r[k]
            r[i] = total / self.r[i][i]
        return z, r


def _least_distance(rows: Sequence[FloatArray], h: FloatArray) -> tuple[list[float], dict[int, float]] | None:
    """``argmin |y|^2 / 2`` s.t. ``E^T y >= h`` (``rows``: the n rows of E, each over the M
    constraints) by Goldfarb-Idnani's dual method, with the multipliers of the active constraints;
    None when infeasible."""
    n = len(rows)
    y = [0.0] * n
    active: list[int] = []
    multipliers: list[float] = []
    tolerance = 1e-11 * (1.0 + np.abs(h))
    budget = 50 * (n + 1)  # additions and drops; each addition makes |y| grow, so it ends
    while budget > 0:
        slack = -h
        for i in range(n):
            slack = slack + rows[i] * y[i]
        violated = slack < -tolerance
        if not np.any(violated):
            return y, dict(zip(active, multipliers, strict=True))
        p = int(np.argmin(np.where(violated, slack, np.inf)))
        normal = [float(row[p]) for row in rows]
        added = 0.0
        while budget > 0:  # add p, dropping the active constraints in its way
            budget -= 1
            basis = _Basis([[float(row[j]) for row in rows] for j in active])
            z, r = basis.split(normal)
            step, drop = math.inf, -1
            for k, (u, rk) in enumerate(zip(multipliers, r, strict=True)):
                if rk > 0.0 and u / rk < step:
                    step, drop = u / rk, k
            zz = _dot(z, normal)
            full = -(_dot(normal, y) - float(h[p])) / zz if zz > 1e-24 * max(_dot(normal, normal), 1e-300) else math.inf
            if not math.isfinite(min(step, full)):
                return None
            t = min(step, full)
            if math.isfinite(full):
                y = [a + t * b for a, b in zip(y, z, strict=True)]
            multipliers = [u - t * rk for u, rk in zip(multipliers, r, strict=True)]
            added += t
            if t == full:
                active.append(p)
                multipliers.append(added)
                break
            del active[drop], multipliers[drop]
    return None


def _qp(b: Matrix, g: FloatArray, a: FloatArray, c: FloatArray, low: FloatArray, high: FloatArray) -> tuple[list[float], FloatArray] | None:
    """``argmin d^T B d / 2 + g^T d`` s.t. ``A d >= -c``, ``low <= d <= high``, and the
    multipliers of the ``A`` rows (m,); None when infeasible."""
    n, m = len(b), c.size
    factor = _cholesky(b)
    if factor is None:  # rounding broke B's positive definiteness: the identity, SLSQP's restart
        factor = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    w = _backward(factor, _forward(factor, [float(v) for v in g]))  # B^{-1} g
    columns: list[FloatArray] = []  # C (n rows over m + 2n constraints): C^T d >= rhs
    for i in range(n):
        unit = np.zeros(2 * n)
        unit[i], unit[n + i] = 1.0, -1.0
        columns.append(np.concatenate([a[:, i], unit]))
    rhs = np.concatenate([-c, low, -high])
    h = rhs
    for i in range(n):
        h = h + columns[i] * w[i]
    rows: list[FloatArray] = []  # E = L^{-1} C, row by row
    for i in range(n):
        row = columns[i]
        for k in range(i):
            row = row - rows[k] * factor[i][k]
        rows.append(row / factor[i][i])
    solved = _least_distance(rows, h)
    if solved is None:
        return None
    y, active = solved
    d = [yi - wi for yi, wi in zip(_backward(factor, y), w, strict=True)]
    multipliers = np.zeros(m)
    for j, u in active.items():
        if j < m:
            multipliers[j] = u
    return d, multipliers


def _bfgs(b: Matrix, s: list[float], y: list[float]) -> Matrix:
    """Powell-damped BFGS update of ``b`` with step ``s`` and gradient change ``y``."""
    bs = [_dot(row, s) for row in b]
    sbs = _dot(s, bs)
    sy = _dot(s, y)
    if not sbs > 0.0:
        return b
    if sy < 0.2 * sbs:
        theta = 0.8 * sbs / (sbs - sy)
        y = [theta * yi + (1.0 - theta) * bi for yi, bi in zip(y, bs, strict=True)]
        sy = _dot(s, y)
    if not sy > 0.0:
        return b
    return [[b[i][j] - bs[i] * bs[j] / sbs + y[i] * y[j] / sy for j in range(len(s))] for i in range(len(s))]


def _violation(c: FloatArray, weights: FloatArray | None = None) -> float:
    """``sum_i w_i max(0, -c_i)`` over the violated constraints only, in index order: satisfied
    constraints, however many, change nothing."""
    total = 0.0
    for j in np.flatnonzero(c < 0.0):
        total += (1.0 if weights is None else float(weights[j])) * -float(c[j])
    return total


def _lagrangian_gradient(g: FloatArray, a: FloatArray, multipliers: FloatArray) -> list[float]:
    out = [float(v) for v in g]
    for j in np.flatnonzero(multipliers):
        u = float(multipliers[j])
        out = [o - u * float(aj) for o, aj in zip(out, a[j], strict=True)]
    return out


def minimize(
    values: Values,
    gradients: Gradients,
    x0: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    iterations: int,
    tolerance: float = 1e-10,
    callback: Callable[[FloatArray], bool] | None = None,
) -> SQPResult:
    """Minimise f subject to ``c(x) >= 0`` and ``lower <= x <= upper`` from ``x0`` (clipped into
    the box).

    Args:
        values: x -> (f, c).
        gradients: x -> (grad f, Jacobian of c ``(m, n)``).
        x0: ``(n,)`` start.
        lower, upper: ``(n,)`` bounds.
        iterations: most iterations (QPs solved and steps accepted).
        tolerance: converged when f changes by less than this at a point whose constraints are
            violated by less than it in total.
        callback: called with each accepted iterate; returning True stops.
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    n = x.size
    f, c = values(x)
    g, a = gradients(x)
    b: Matrix = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    penalty = np.zeros(c.size)
    for done in range(iterations):
        solved = _qp(b, g, a, c, lower - x, upper - x)
        if solved is None:
            return SQPResult(x, f, done, "infeasible")
        d, multipliers = solved
        penalty = np.maximum(np.abs(multipliers), (penalty + np.abs(multipliers)) / 2)
        violation = _violation(c, penalty)
        merit, slope = f + violation, _dot([float(v) for v in g], d) - violation
        if -slope <= tolerance and _violation(c) < tolerance:  # the QP predicts no decrease worth a step
            return SQPResult(x, f, done, "converged")
        step = 1.0
        for _ in range(LINE_SEARCH_STEPS):
            trial = np.clip(x + step * np.asarray(d), lower, upper)
            ft, ct = values(trial)
            change = ft + _violation(ct, penalty) - merit
            if change <= ARMIJO * step * slope:
                break
            denominator = 2.0 * (change - step * slope)
            guess = -slope * step * step / denominator if denominator > 0.0 else MIN_REDUCTION * step
            step = min(max(guess, MIN_REDUCTION * step), 0.5 * step)
        else:
            rounding = 1e-13 * (1.0 + abs(merit))  # no step decreases the merit beyond rounding: done
            return SQPResult(x, f, done, "converged" if -slope <= rounding else "line search")
        gt, at = gradients(trial)
        s = [float(v) for v in trial - x]
        change_of_gradient = [
            p - q for p, q in zip(_lagrangian_gradient(gt, at, multipliers), _lagrangian_gradient(g, a, multipliers), strict=True)
        ]
        b = _bfgs(b, s, change_of_gradient)
        previous = f
        x, f, c, g, a = trial, ft, ct, gt, at
        if callback is not None and callback(x):
            return SQPResult(x, f, done + 1, "stopped")
        if step == 1.0 and abs(f - previous) < tolerance and _violation(c) < tolerance:
            return SQPResult(x, f, done + 1, "converged")
    return SQPResult(x, f, iterations, "iterations")
