"""The per-interval rate bounds of the certificate for arms of N joints (clearance/chain_bounds.py):
the 1-D Taylor bound against the derivative sampled densely (numpy's own polynomial values)."""

from __future__ import annotations

import numpy as np

from arm_plan.clearance.chain_bounds import rate_bounds
from arm_plan.trajectory.polynomial import PiecewisePolynomial


def test_rate_bounds_against_samples():
    """The 1-D Taylor bound on |x'| is at or above the derivative sampled densely, and tight for a line."""
    rng = np.random.default_rng(5)
    for _ in range(30):
        poly = PiecewisePolynomial(np.array([0.7, 0.4]), rng.normal(0, 2, (2, int(rng.integers(2, 10)))))
        segment = np.array([int(rng.integers(0, 2))])
        a = poly.knots[segment] + rng.uniform(0, 0.3)
        b = a + rng.uniform(0.0, poly.knots[segment + 1] - a)
        t = np.linspace(a[0], b[0], 4001)
        bound = rate_bounds(poly, segment, a, b)[0]
        assert np.abs(poly.in_segment(np.full(t.size, segment[0]), t, 1)).max() <= bound * (1 + 1e-12)
    line = PiecewisePolynomial(np.array([1.0]), np.array([[1.0, -3.0]]))
    assert rate_bounds(line, np.array([0]), np.array([0.2]), np.array([0.9]))[0] == 3.0
