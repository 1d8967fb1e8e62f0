"""Random planar arms of N joints with one disc: the family of the chain planner's random tests
and of benchmarks/random_chains.py (one generator, so both draw the same problems from a seed).

The arms are :class:`chain_family.Chain` (hand-written URDFs); the scenarios are arm_plan's.
"""

from __future__ import annotations

import math

import numpy as np

from arm_plan import Arm, Obstacle, Scenario, Waypoint
from chain_family import Chain

__all__ = ["random_problem"]


def random_problem(rng: np.random.Generator, dof: int, folder: str, name: str) -> tuple[Chain, Arm, Scenario]:
    """One random arm of ``dof`` joints written to ``folder`` and its scenario: lengths 1 to 3 m,
    capsule radius 0.02, 0.05 or 0.15 m, base moved and turned, axes mixed; three waypoints in a
    sector of the workspace 0.4 to 0.7 of the reach from the base; a disc of 4 to 8 % of the reach
    beside the middle of the first segment. The draws from ``rng`` are in a fixed order."""
    lengths = tuple(float(v) for v in rng.uniform(1.0, 3.0, dof))
    chain = Chain(
        lengths=lengths,
        radius=float(rng.choice([0.02, 0.05, 0.15])),
        base=(float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), 0.0),
        yaw=float(rng.uniform(-math.pi, math.pi)),
        signs=tuple(int(s) for s in rng.choice([-1, 1], dof)),
        name=name,
    )
    arm = Arm(chain.write(folder))
    reach = sum(lengths)
    heading = rng.uniform(-math.pi, math.pi)
    angles = heading + np.array([-0.9, 0.0, 0.9]) + rng.uniform(-0.2, 0.2, 3)
    radii = rng.uniform(0.4, 0.7, 3) * reach
    points = [(chain.base[0] + r * math.cos(a), chain.base[1] + r * math.sin(a)) for a, r in zip(angles, radii, strict=True)]
    side = rng.choice([-1.0, 1.0])
    a, b = np.array(points[0]), np.array(points[1])
    normal = np.array([-(b - a)[1], (b - a)[0]]) / np.hypot(*(b - a))
    radius = float(rng.uniform(0.04, 0.08) * reach)
    centre = (a + b) / 2 + side * normal * radius * rng.uniform(0.0, 0.8)
    segments = [math.dist(points[0], points[1]), math.dist(points[1], points[2])]
    scenario = Scenario(
        waypoints=tuple(Waypoint(p) for p in points),
        durations=tuple(max(1.0, d) for d in segments),
        obstacles=(Obstacle((float(centre[0]), float(centre[1])), radius),),
    )
    return chain, arm, scenario
