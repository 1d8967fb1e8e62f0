"""The closed-form clearances of disc and stadium bodies against circles, against an oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, Obstacle
from arm_plan.clearance.planar_bodies import PlanarBodies
from arm_plan.geometry.obstacles import Rectangle
from chain_family import Chain, chain_urdf, oracle_clearances


@pytest.mark.parametrize(
    ("lengths", "radius", "base", "yaw", "signs"),
    [
        ((7.0, 6.0, 5.0), 0.05, (1.0, -2.0, 0.3), 0.4, (1, -1, 1)),
        ((5.0, 5.0, 4.0, 4.0), 0.15, (-0.5, 0.7, 0.0), -1.1, (-1, 1, 1, -1)),
        ((3.0, 2.5, 2.0, 2.0, 1.5, 1.0), 0.02, (0.0, 0.0, 0.0), 2.0, None),
    ],
)
def test_the_closed_form_is_the_oracle_and_the_engine(tmp_path, lengths, radius, base, yaw, signs):
    chain = Chain(lengths, radius, base, yaw, signs)
    arm = Arm(chain.write(tmp_path))
    rng = np.random.default_rng(len(lengths))
    discs = [
        ((float(x), float(y)), float(r))
        for x, y, r in zip(rng.uniform(-10, 10, 4), rng.uniform(-10, 10, 4), rng.uniform(0.3, 2.0, 4), strict=True)
    ]
    bodies = PlanarBodies(arm, [Obstacle(c, r) for c, r in discs])
    assert bodies.covered
    q = rng.uniform(-math.pi, math.pi, (400, arm.dof))
    angles = arm.planar.angles(q)
    tips = arm.joint_positions(q)[:, -1]
    mine = bodies.smallest(angles, tips)
    per_link = oracle_clearances(chain, q, discs)  # (n, links + tip, discs)
    oracle = per_link.reshape(q.shape[0], -1).min(axis=1)
    wrist = arm.joint_positions(q)[:, 2]
    np.testing.assert_allclose(bodies.near_base(angles[:, :2]), per_link[:, :2].min(axis=(1, 2)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(bodies.beyond_wrist(wrist, angles[:, 2:], tips), per_link[:, 2:].min(axis=(1, 2)), rtol=0, atol=1e-12)
    engine = ClearanceEngine([Obstacle(c, r) for c, r in discs], arm).distances(q).reshape(q.shape[0], -1).min(axis=1)
    assert np.count_nonzero(mine < 0) >= 20 and np.count_nonzero(mine > 0) >= 20  # overlaps and clear ones both
    np.testing.assert_allclose(mine, oracle, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mine, engine, rtol=0, atol=1e-12)


def test_polygons_are_not_covered_and_nothing_without_obstacles_is_in_the_way():
    arm = Arm("three_link")
    box = Rectangle((5.0, 5.0), (1.0, 2.0), 0.3)
    bodies = PlanarBodies(arm, [Obstacle((1.0, 1.0), 0.5), box])
    assert not bodies.covered
    with pytest.raises(ValueError, match="circles only"):
        bodies.smallest(np.zeros((1, 3)), np.zeros((1, 2)))
    free = PlanarBodies(arm, [])
    assert free.covered and np.all(np.isinf(free.smallest(np.zeros((3, 3)), np.zeros((3, 2)))))


@pytest.mark.parametrize("name", ["two_link", "three_link", "four_link"])
def test_the_bundled_arms_bodies_base_included_match_the_engine(name):
    arm = Arm(name)
    obstacles = [Obstacle((3.0, 4.0), 1.0), Obstacle((-6.0, 2.0), 2.5), Obstacle((0.5, 0.2), 0.3)]  # the last one at the base
    rng = np.random.default_rng(7)
    q = rng.uniform(-math.pi, math.pi, (300, arm.dof))
    mine = PlanarBodies(arm, obstacles).smallest(arm.planar.angles(q), arm.joint_positions(q)[:, -1])
    engine = ClearanceEngine(obstacles, arm).distances(q).reshape(q.shape[0], -1).min(axis=1)
    np.testing.assert_allclose(mine, engine, rtol=0, atol=1e-12)


def test_a_base_body_counts_once_and_a_box_body_is_not_covered(tmp_path):
    text = chain_urdf(Chain((7.0, 6.0, 5.0)))
    sphere = '<link name="base_link"><collision><origin xyz="0.5 0.2 0.1"/><geometry><sphere radius="0.3"/></geometry></collision></link>'
    (tmp_path / "based.urdf").write_text(text.replace('<link name="base_link"/>', sphere))
    arm = Arm(tmp_path / "based.urdf")
    assert next(b.joint for b in arm.collision_bodies) == 0
    obstacles = [Obstacle((1.5, 0.2), 0.4), Obstacle((9.0, -3.0), 1.0)]
    q = np.random.default_rng(3).uniform(-math.pi, math.pi, (200, 3))
    mine = PlanarBodies(arm, obstacles).smallest(arm.planar.angles(q), arm.joint_positions(q)[:, -1])
    engine = ClearanceEngine(obstacles, arm).distances(q)
    assert np.any(engine[:, 0].min(axis=1) == engine.reshape(200, -1).min(axis=1))  # the base body is the nearest somewhere
    np.testing.assert_allclose(mine, engine.reshape(200, -1).min(axis=1), rtol=0, atol=1e-12)
    box = '<link name="base_link"><collision><geometry><box size="0.2 0.3 0.4"/></geometry></collision></link>'
    (tmp_path / "boxed.urdf").write_text(text.replace('<link name="base_link"/>', box))
    assert not PlanarBodies(Arm(tmp_path / "boxed.urdf"), obstacles).covered
