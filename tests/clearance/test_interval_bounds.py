"""The per-interval bounds of a certification: the tip speed bound against dense samples of the
polynomial's own velocity (numpy, not arm_plan's derivative bounds)."""

from __future__ import annotations

import numpy as np

from arm_plan import Trajectory
from arm_plan.clearance.interval_bounds import speed_bounds


def test_speed_bound_holds_on_random_polynomials():
    rng = np.random.default_rng(3)
    for _ in range(50):
        trajectory = Trajectory.through(rng.normal(size=(3, 2)) * 5, rng.uniform(0.2, 2, 2), rng.normal(size=(2, 3, 2)))
        knots = trajectory.knots
        lo = np.array([knots[0], knots[1]])
        hi = np.array([knots[1], knots[2]])
        bound = speed_bounds(trajectory, np.array([0, 1]), lo, hi)
        for k in range(2):
            t = np.linspace(lo[k], hi[k], 2001)
            speed = np.hypot(*trajectory.velocity(t).T)
            assert speed.max() <= bound[k] + 1e-12
