"""The free directions' search: the dynamic programme against brute force, the orientation kept."""

from __future__ import annotations

import itertools
import math

import numpy as np

from arm_plan.planner import free_dp


def _brute(scores: np.ndarray) -> tuple[float, float]:
    """Max-min, then least squared motion, by explicit neighbours (the module's rule, written again):
    :func:`_brute_seams` with one seam that never moves (no step is refused)."""
    return _brute_seams(scores, np.zeros((*scores.shape, 1)))


def test_the_dynamic_programme_finds_the_best_bottleneck_and_the_least_motion():
    rng = np.random.default_rng(7)
    checked = infeasible = 0
    for _ in range(40):
        bends = int(rng.choice([1, 5]))
        scores = rng.uniform(-1, 1, (int(rng.integers(2, 7)), 12, bends))
        scores[rng.uniform(size=scores.shape) < 0.25] = -np.inf
        if rng.uniform() < 0.15:  # a layer with no feasible node
            scores[int(rng.integers(0, scores.shape[0]))] = -np.inf
        bottleneck, cost = _brute(scores)
        path, found, _ = free_dp.best_path(scores)
        if not math.isfinite(bottleneck):
            assert path == [] and found == -math.inf
            infeasible += 1
            continue
        assert found == bottleneck
        motion = 0
        for (a0, b0), (a1, b1) in itertools.pairwise(path):
            da, db = (a1 - a0 + 6) % 12 - 6, b1 - b0
            assert abs(da) <= free_dp.STEP and abs(db) <= (1 if bends > 1 else 0)
            motion += da * da + db * db
        assert min(scores[i, a, b] for i, (a, b) in enumerate(path)) >= bottleneck
        assert motion == cost
        checked += 1
    assert checked >= 25 and infeasible >= 1


def test_no_path_names_the_first_layer_without_a_feasible_node():
    """Review 19: a first layer without a feasible node was reported as the second (t of layer 1)."""
    for dead in range(4):
        scores = np.zeros((4, 12, 5))
        scores[dead] = -np.inf
        path, found, layer = free_dp.best_path(scores)
        assert path == [] and found == -math.inf and layer == dead


def _brute_seams(scores: np.ndarray, seams: np.ndarray) -> tuple[float, float]:
    """:func:`_brute` where a step may not change a seam angle by more than pi."""
    layers, directions, bends = scores.shape
    steps = [(da, db) for da in range(-free_dp.STEP, free_dp.STEP + 1) for db in ((-1, 0, 1) if bends > 1 else (0,))]

    def ok(i: int, a: int, b: int, da: int, db: int) -> bool:
        return bool(np.all(np.abs(seams[i, a, b] - seams[i - 1, (a - da) % directions, b - db]) <= math.pi))

    best = scores[0].copy()
    for i in range(1, layers):
        new = np.full((directions, bends), -np.inf)
        for a, b in itertools.product(range(directions), range(bends)):
            for da, db in steps:
                if 0 <= b - db < bends and ok(i, a, b, da, db):
                    new[a, b] = max(new[a, b], min(best[(a - da) % directions, b - db], scores[i, a, b]))
        best = new
    bottleneck = float(best.max())
    cost = np.where(scores[0] >= bottleneck, 0.0, np.inf)
    for i in range(1, layers):
        new = np.full((directions, bends), np.inf)
        for a, b in itertools.product(range(directions), range(bends)):
            if scores[i, a, b] < bottleneck:
                continue
            for da, db in steps:
                if 0 <= b - db < bends and ok(i, a, b, da, db):
                    new[a, b] = min(new[a, b], cost[(a - da) % directions, b - db] + da * da + db * db)
        cost = new
    return bottleneck, float(cost.min())


def test_the_seam_aware_programme_never_steps_across_a_joint_limit():
    rng = np.random.default_rng(11)
    checked = differs = 0
    for _ in range(30):
        bends = int(rng.choice([1, 3]))
        scores = rng.uniform(0, 1, (int(rng.integers(3, 6)), 10, bends))
        seams = rng.uniform(-math.pi, math.pi, (*scores.shape, 2))  # two limited joints, angles in [-pi, pi)
        bottleneck, cost = _brute_seams(scores, seams)
        path, found, _ = free_dp.best_path(scores, -math.inf, seams)
        if not math.isfinite(bottleneck):
            assert path == []
            continue
        assert found == bottleneck
        values = np.array([seams[i, a, b] for i, (a, b) in enumerate(path)])
        assert np.all(np.abs(np.diff(values, axis=0)) <= math.pi) and not free_dp.crosses(path, seams)
        motion = sum(((a1 - a0 + 5) % 10 - 5) ** 2 + (b1 - b0) ** 2 for (a0, b0), (a1, b1) in itertools.pairwise(path))
        assert motion == cost
        checked += 1
        differs += free_dp.crosses(free_dp.best_path(scores)[0], seams)
    assert checked >= 20 and differs >= 5  # the plain programme would have crossed in these
