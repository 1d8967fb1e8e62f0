"""PairModel reads every distance through one view of coal's result vector: the same floats as the
bindings one by one, batched or not, and the analytic capsule-disc distances of N-joint arms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, Obstacle
from arm_plan.clearance.engine import BATCH, GJK_TOLERANCE
from arm_plan.clearance.pinocchio_pairs import PairModel, _min_distance_view
from arm_plan.clearance.shapes import obstacle_shape
from chain_family import Chain


def _chain(rng: np.random.Generator, dof: int) -> Chain:
    return Chain(
        lengths=tuple(float(v) for v in rng.uniform(1.0, 3.0, dof)),
        radius=float(rng.uniform(0.02, 0.4)),
        base=(float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), 0.3),
        yaw=float(rng.uniform(-math.pi, math.pi)),
        signs=tuple(int(s) for s in rng.choice([-1, 1], dof)),
    )


def _capsule_disc(chain: Chain, q: np.ndarray, centre: tuple[float, float], radius: float) -> np.ndarray:
    """``(n, N)`` |c - segment_k| - r - R of each link's capsule to the disc, vectorised here."""
    angles = chain.yaw + np.cumsum(q * np.array(chain.axis_signs, dtype=float), axis=1)
    steps = np.stack([np.cos(angles), np.sin(angles)], axis=2) * np.array(chain.lengths)[None, :, None]
    joints = np.concatenate([np.broadcast_to(np.array(chain.base[:2]), (q.shape[0], 1, 2)), steps], axis=1).cumsum(axis=1)
    a, b = joints[:, :-1], joints[:, 1:]
    c = np.array(centre)
    t = np.clip(np.einsum("nkd,nkd->nk", c - a, b - a) / np.einsum("nkd,nkd->nk", b - a, b - a), 0.0, 1.0)
    closest = a + t[:, :, None] * (b - a)
    return np.asarray(np.hypot(*(closest - c).transpose(2, 0, 1)) - chain.radius - radius)


@pytest.mark.parametrize("dof", [3, 4, 6])
def test_every_distance_of_n_joint_arms_matches_the_capsule_disc_formula_and_both_read_paths(tmp_path, dof):
    rng = np.random.default_rng(700 + dof)
    chain = _chain(rng, dof)
    arm = Arm(chain.write(tmp_path))
    discs = [((float(x), float(y)), float(r)) for x, y, r in zip(*rng.uniform(-4, 4, (2, 3)), rng.uniform(0.5, 2.5, 3), strict=True)]
    engine = ClearanceEngine([Obstacle(c, r) for c, r in discs], arm)
    n = 40 * BATCH + 7  # full batches and a remainder through the one-copy model
    q = rng.uniform(-math.pi, math.pi, (n, dof))
    got = engine.distances(q)
    assert engine._batch is not None and engine._batch._view is not None and engine._single is not None
    assert engine._single._view is not None  # the fast read really ran, in both models
    overlapping = 0
    for k, (centre, radius) in enumerate(discs):
        expected = _capsule_disc(chain, q, centre, radius)
        np.testing.assert_allclose(got[:, :dof, k], expected, rtol=0, atol=1e-9)
        overlapping += int((expected < 0).sum())
    assert overlapping >= 400 and (got[:, :dof] > 0).sum() >= 1000  # penetrations and clear pairs both met
    # The same floats as the bindings read one result at a time, batched or not.
    planar = q * np.array(arm.axis_signs, dtype=float)
    shapes = [obstacle_shape(Obstacle(c, r)) for c, r in discs]
    for copies in (1, BATCH):
        model = PairModel(arm, engine._moving_bodies, shapes, GJK_TOLERANCE, copies=copies)
        m = n - n % copies
        fast = model.all(planar[:m])
        model._view = None
        slow = model.all(planar[:m])
        assert fast.view(np.uint64).tolist() == slow.view(np.uint64).tolist()  # bit for bit
        assert np.array_equal(fast, got[:m, model.pair_body, model.pair_obstacle])


def test_the_view_reads_every_result_after_each_call_and_restores_their_values():
    arm = Arm("four_link")
    model = PairModel(arm, list(enumerate(arm.collision_bodies)), [obstacle_shape(Obstacle((5.0, 3.0), 1.0))], GJK_TOLERANCE, copies=2)
    assert model._view is not None and not model._view.flags.writeable
    assert [r.min_distance for r in model._results] == [r.min_distance for r in model.geometry_data.distanceResults]
    rng = np.random.default_rng(4)
    for configuration in rng.uniform(-3, 3, (5, 8)):
        row = model.all(configuration.reshape(2, 4)).reshape(-1)
        assert row.tolist() == [r.min_distance for r in model.geometry_data.distanceResults]  # fresh after every call


class _Result:
    """A stand-in for a coal DistanceResult whose normal lives in ``memory`` at ``start`` (a view);
    ``min_distance`` is stored at ``start - 1`` when ``in_memory``, else on the object."""

    def __init__(self, memory: np.ndarray, start: int, in_memory: bool, copy: bool = False):
        self._memory, self._start, self._in_memory, self._copy = memory, start, in_memory, copy
        self._own = 0.0

    @property
    def normal(self) -> np.ndarray:
        view = self._memory[self._start : self._start + 3]
        return view.copy() if self._copy else view

    @property
    def min_distance(self) -> float:
        return float(self._memory[self._start - 1]) if self._in_memory else self._own

    @min_distance.setter
    def min_distance(self, value: float) -> None:
        if self._in_memory:
            self._memory[self._start - 1] = value
        else:
            self._own = value


@pytest.mark.parametrize(
    ("starts", "in_memory", "copy", "found"),
    [
        ((1, 21, 41, 61), True, False, True),  # evenly spaced, min_distance just before the normal
        ((1, 21, 41, 61), False, False, False),  # the value is elsewhere: the sentinels do not come back
        ((1, 21, 45, 61), True, False, False),  # uneven spacing: not one vector
        ((1, 21, 41, 61), True, True, False),  # normals handed out as copies
        ((1,), True, False, False),  # one result: no spacing to check
    ],
)
def test_the_view_is_kept_only_where_every_sentinel_reads_back(starts, in_memory, copy, found):
    memory = np.zeros(100)
    results = [_Result(memory, s, in_memory, copy) for s in starts]
    for k, result in enumerate(results):
        result.min_distance = 10.0 + k
    view = _min_distance_view(results)
    assert (view is not None) is found
    assert [r.min_distance for r in results] == [10.0 + k for k in range(len(starts))]  # restored
    if view is not None:
        memory[np.array(starts) - 1] = [-1.5, 2.25, 3.0, 0.125]
        assert view.tolist() == [-1.5, 2.25, 3.0, 0.125]


def test_a_model_cannot_be_copied_away_from_its_vector():
    """A pickled or deep-copied model would carry a view into the old vector (stale distances):
    both are refused today (GeometryData); if a Pinocchio allows them, the view must be rebuilt."""
    import copy
    import pickle

    model = PairModel(
        Arm("three_link"), list(enumerate(Arm("three_link").collision_bodies)), [obstacle_shape(Obstacle((5.0, 3.0), 1.0))], GJK_TOLERANCE
    )
    assert model._view is not None
    with pytest.raises(RuntimeError, match="Pickling"):
        pickle.dumps(model)
    with pytest.raises(RuntimeError, match="Pickling"):
        copy.deepcopy(model)
