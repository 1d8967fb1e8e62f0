"""Accuracy of traj_gen's monomial coefficients by polynomial order: the table behind MAX_ORDER.

For each odd order P, solve segments of durations 1e-3 .. 1e3 s, evaluate derivatives 0 .. n-1 at
both ends from the stored coefficients (local time, Horner, as the planner and the plan JSON use
them) and print the worst error relative to each derivative's size over the segment (from scipy's
BPoly, an independent Bernstein-basis solve). Two kinds of data: random (derivative j scaled by
1/T^j so every term matters) and adversarial (shifted Chebyshev polynomials and their integrals,
the extremal case of the monomial basis's conditioning). "old" is the previous solve: a float
inverse of the normalised boundary matrix. Orders above MAX_ORDER are measured by lifting the
limit in this process only.

Usage: python scripts/order_accuracy.py [MAX_P] [DRAWS]   (default 15 and 100; a few minutes)
"""

from __future__ import annotations

import sys
from math import factorial

import numpy as np
from numpy.polynomial import chebyshev, polynomial
from scipy.interpolate import BPoly

from arm_plan.trajectory import polynomial as poly

DURATIONS = np.logspace(-3, 3, 13)


def old_solve(order: int, start: np.ndarray, end: np.ndarray, duration: float) -> np.ndarray:
    n = (order + 1) // 2
    m = np.zeros((order + 1, order + 1))
    for j in range(n):
        m[j, j] = factorial(j)
        for i in range(j, order + 1):
            m[n + j, i] = factorial(i) / factorial(i - j)
    scale = duration ** np.arange(n)
    b = np.linalg.inv(m) @ np.concatenate([start * scale, end * scale])
    return b / duration ** np.arange(order + 1)


def new_solve(order: int, start: np.ndarray, end: np.ndarray, duration: float) -> np.ndarray:
    return poly.traj_gen(start[:, None], end[:, None], [duration])[:, 0]


def error(order: int, data: np.ndarray, duration: float, solve) -> float:
    """Worst relative end-point error over derivatives 0 .. n-1 (data: 2 x n, start and end)."""
    n = (order + 1) // 2
    segment = poly.PiecewisePolynomial(np.array([duration]), solve(order, data[0], data[1], duration)[None, :])
    oracle = BPoly.from_derivatives([0.0, duration], [list(data[0]), list(data[1])])
    dense = np.linspace(0.0, duration, 2001)
    worst = 0.0
    for j in range(n):
        size = max(np.max(np.abs(oracle(dense, j))), np.max(np.abs(data[:, j])))
        values = segment.in_segment(np.array([0, 0]), np.array([0.0, duration]), j)
        worst = max(worst, float(np.max(np.abs(values - data[:, j]))) / size)
    return worst


def random_data(order: int, duration: float, rng: np.random.Generator) -> np.ndarray:
    n = (order + 1) // 2
    return rng.normal(size=(2, n)) / duration ** np.arange(n)


def adversarial_data(order: int, duration: float, rng: np.random.Generator) -> np.ndarray:
    """The j-fold integral of a (slightly perturbed) shifted Chebyshev polynomial of degree P - j."""
    n = (order + 1) // 2
    j = int(rng.integers(0, n))
    c = np.zeros(order - j + 1)
    c[-1] = 1.0
    c[:-1] += rng.normal(size=order - j) * rng.choice([0.0, 0.01, 0.3])
    p = polynomial.Polynomial(chebyshev.cheb2poly(c))
    if j:
        p = p.integ(j, k=list(rng.normal(size=j) * rng.choice([0.0, 1.0, 100.0])))
    p = p(polynomial.Polynomial([-1.0, 2.0 / duration]))
    return np.array([[p.deriv(d)(t) for d in range(n)] for t in (0.0, duration)])


def main() -> None:
    max_p = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    draws = int(sys.argv[2]) if len(sys.argv) > 2 else 100
    poly.MAX_ORDER = max_p  # measure above the limit, in this process only
    print(f"worst relative error of derivatives 0..n-1 at both ends, durations 1e-3..1e3 s, {draws} draws each")
    print(f"{'P':>3} {'random':>9} {'adversarial':>12} {'adv. old':>9}")
    for order in range(1, max_p + 1, 2):
        rng = np.random.default_rng(order)
        rand = max(error(order, random_data(order, t, rng), t, new_solve) for t in rng.choice(DURATIONS, draws))
        adv_new = adv_old = 0.0
        for t in rng.choice(DURATIONS, draws) * rng.uniform(0.5, 2.0, draws):
            data = adversarial_data(order, t, rng)
            adv_new = max(adv_new, error(order, data, t, new_solve))
            adv_old = max(adv_old, error(order, data, t, old_solve))
        print(f"{order:>3} {rand:9.1e} {adv_new:12.1e} {adv_old:9.1e}", flush=True)


if __name__ == "__main__":
    main()
