"""The free directions' search grid and its node scores (planner/free_grid.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine, load_scenario, plan
from arm_plan.clearance.planar_bodies import PlanarBodies
from arm_plan.planner import free_grid, redundancy
from chain_family import Chain


def test_offsets_put_a_grid_line_on_every_orientation_and_interpolate_between():
    times = np.linspace(0.0, 4.0, 9)
    fixed = {0: 0.3, 4: -2.0, 8: 3.0}
    for count in (1, 2, 4):
        cell = 2 * math.pi / free_grid.grid_size(count)
        offsets = free_grid.grid_offsets(times, fixed, cell)
        for i, angle in fixed.items():
            grid = free_grid.grid(count, float(offsets[i]))[:, :, -1]  # a_N of every cell
            assert np.min(np.abs(np.angle(np.exp(1j * (grid - angle))))) < 1e-12
        assert np.all(np.abs(np.diff(offsets)) <= cell / 2 / 4 + 1e-12)  # a half cell over 4 layers at most


def _layers(name: str) -> tuple[ClearanceEngine, redundancy.FreeLayers]:
    scenario = load_scenario("report-task3")
    engine = ClearanceEngine(scenario.obstacles, Arm(name))
    result = plan(scenario, Arm("two_link"))
    return engine, redundancy.FreeLayers.build(engine, result.trajectory, {}, 1)


@pytest.mark.parametrize("name", ["three_link", "four_link"])
def test_node_scores_in_closed_form_are_the_engines(name):
    engine, layers = _layers(name)
    for elbow in (1, -1):
        closed = free_grid.score_nodes(engine, layers.points, layers.grids, elbow, layers.bodies, layers.common)
        coal = free_grid.score_nodes(engine, layers.points, layers.grids, elbow)  # no bodies: the engine
        feasible = np.isfinite(coal.clearance)
        near = feasible & (coal.clearance < free_grid.COMFORT)
        assert np.count_nonzero(near) >= 100 and np.count_nonzero(coal.clearance < 0) >= 10  # close calls and overlaps
        np.testing.assert_array_equal(np.isfinite(closed.clearance), feasible)
        np.testing.assert_allclose(closed.clearance[feasible], coal.clearance[feasible], rtol=0, atol=free_grid.QUANTUM)
        assert np.count_nonzero(closed.clearance[feasible] != coal.clearance[feasible]) <= 2  # rounding only at a boundary


def test_the_plan_does_not_depend_on_which_formula_scores_the_nodes(monkeypatch):
    """Before the scores were rounded to QUANTUM, the 1e-15 m between coal and the closed form
    changed four_link's Task 3 plan (another elbow, 9.2 instead of 10.2 rad of joint travel)."""
    scenario = load_scenario("report-task3")
    closed = plan(scenario, Arm("four_link"))

    def engine_only(arm: Arm, obstacles: object) -> PlanarBodies:
        bodies = PlanarBodies(arm, [])
        bodies.covered = False
        return bodies

    monkeypatch.setattr(redundancy, "PlanarBodies", engine_only)
    coal = plan(scenario, Arm("four_link"))
    assert closed.joint_motion is not None and coal.joint_motion is not None
    assert closed.elbow == coal.elbow and closed.rejected == coal.rejected
    for mine, theirs in zip(closed.joint_motion.free.links, coal.joint_motion.free.links, strict=True):  # type: ignore[union-attr]
        np.testing.assert_array_equal(mine.coefficients, theirs.coefficients)


def test_joint_room_is_the_room_after_the_best_turn_capped_at_the_rules(tmp_path):
    arm = Arm(Chain((7.0, 6.0, 5.0)).write(tmp_path))
    cap = max(rule[1] for rule in free_grid.TRIES)
    q = np.random.default_rng(0).uniform(-math.pi, math.pi, (500, 3))
    assert np.all(free_grid.joint_room(arm, q) == cap)  # limits of +-2 pi: room everywhere
    narrow = Arm("three_link")
    narrow.lower, narrow.upper = np.array([-1.0, -2.0, -7.0]), np.array([1.5, 2.0, 7.0])
    room = free_grid.joint_room(narrow, q)
    turns = 2 * math.pi * np.arange(-3, 4)  # every representative of each angle within 3 turns

    def best(column: np.ndarray, low: float, high: float) -> np.ndarray:
        value = column[:, None] + turns
        return np.minimum(value - low, high - value).max(axis=1)

    oracle = np.minimum(best(q[:, 0], -1.0, 1.5), best(q[:, 1], -2.0, 2.0))  # the third has room everywhere
    np.testing.assert_allclose(room, np.minimum(oracle, cap), rtol=0, atol=1e-15)
    assert np.count_nonzero(oracle < 0) >= 50 and np.count_nonzero(oracle > cap) >= 50
