"""The exact solve behind :func:`arm_plan.trajectory.polynomial.traj_gen`: one segment's coefficients from its
boundary derivatives, computed in integer arithmetic and rounded to floats once.

In normalised time :math:`\\tau = (t - t_k)/T` the coefficients :math:`b_i = a_i T^i` meet the end
data's Taylor coefficients :math:`c_j = x^{(j)} T^j / j!` through an integer matrix of determinant
1 that depends on the order :math:`P` alone; its inverse :math:`K` is an integer matrix too
(:func:`_taylor_inverse`, computed once per order with :class:`fractions.Fraction`). Floats are
ratios of integers with power-of-two denominators, so :math:`a_i = (K c)_i / T^i` is exact before
its single rounding. Units: seconds, and whatever :math:`x` is in (metres, radians).
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import lru_cache

__all__ = ["segment_coefficients"]


@lru_cache(maxsize=32)
def _taylor_inverse(order: int) -> tuple[tuple[int, ...], ...]:
    """Exact inverse ``K`` of the Taylor-form boundary matrix of odd ``order`` (cached per order).

    Rows ``0 .. n-1`` of the matrix pick ``b_j`` (the start's Taylor coefficients); rows ``n + j``
    hold ``binomial(i, j)`` (the end's). Its determinant is 1, so ``K`` has integer entries.
    """
    n = (order + 1) // 2
    size = order + 1
    rows = [[Fraction(0)] * size + [Fraction(int(r == c)) for c in range(size)] for r in range(size)]
    for j in range(n):
        rows[j][j] = Fraction(1)
        for i in range(j, size):
            rows[n + j][i] = Fraction(math.comb(i, j))
    for col in range(size):  # Gauss-Jordan, exact
        pivot = next(r for r in range(col, size) if rows[r][col] != 0)
        rows[col], rows[pivot] = rows[pivot], rows[col]
        head = rows[col][col]
        rows[col] = [value / head for value in rows[col]]
        for r in range(size):
            factor = rows[r][col]
            if r != col and factor != 0:
                rows[r] = [a - factor * b for a, b in zip(rows[r], rows[col], strict=True)]
    inverse = [row[size:] for row in rows]
    if any(value.denominator != 1 for row in inverse for value in row):  # pragma: no cover - maths
        raise AssertionError(f"the Taylor boundary matrix of order {order} has a non-integer inverse")
    return tuple(tuple(int(value) for value in row) for row in inverse)


def segment_coefficients(order: int, start: list[float], end: list[float], duration: float) -> list[float]:
    """Correctly rounded ascending local-time coefficients of one segment (exact solve, one rounding).

    Args:
        order: odd P.
        start: the ``n`` derivatives of order ``0 .. n-1`` at the segment's start (m, m/s, ...).
        end: the same at its end.
        duration: T in seconds, finite and > 0.
    """
    n = (order + 1) // 2
    # The first n coefficients are a_j = x^(j)(t_k) / j!: one float division, correctly rounded.
    out = [value / math.factorial(j) for j, value in enumerate(start)]
    t_num, t_den = duration.as_integer_ratio()  # t_den is a power of two
    ratios = [value.as_integer_ratio() for value in (*start, *end)]
    value_den = max(den for _, den in ratios)  # powers of two: the largest is a common multiple
    # Taylor coefficients c_j = x^(j) T^j / j!, times the common denominator D: integers.
    common = value_den * t_den ** (n - 1) * math.factorial(n - 1)
    num_powers = [t_num**j for j in range(order + 1)]
    den_powers = [t_den**j for j in range(order + 1)]
    weights = [num_powers[j] * den_powers[n - 1 - j] * (math.factorial(n - 1) // math.factorial(j)) for j in range(n)]
    scaled = [num * (value_den // den) * weights[index % n] for index, (num, den) in enumerate(ratios)]
    for i, row in enumerate(_taylor_inverse(order)[n:], start=n):
        b = sum(k * c for k, c in zip(row, scaled, strict=True))  # D * T^i * a_i, exactly
        out.append(b * den_powers[i] / (common * num_powers[i]))  # int / int: correctly rounded
    return out
