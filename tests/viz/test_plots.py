"""The figures of plans for arms of 3 and 4 joints: every link drawn where the arm is, q1..qN.

Oracles: chain_family's hand-written URDFs (base moved and turned, axes mixed) and its forward
kinematics (a sum of link vectors), central finite differences of the joint angles.
"""

from __future__ import annotations

import numpy as np
import pytest

from arm_plan import Arm, load_scenario, plan
from arm_plan.viz.figures import new_figure
from arm_plan.viz.plots import LINK_COLOURS, draw_arm, joint_speeds, joints_figure, render_figures
from chain_family import Chain, oracle_joint_positions

CHAINS = (
    Chain(lengths=(7.0, 6.0, 5.0), radius=0.05, base=(0.5, -0.5, 0.2), yaw=0.3, signs=(1, -1, 1), name="viz3"),
    Chain(lengths=(5.0, 5.0, 4.0, 4.0), radius=0.05, base=(-0.3, 0.4, 0.0), yaw=-0.2, signs=(1, 1, -1, 1), name="viz4"),
)


@pytest.fixture(scope="module", params=CHAINS, ids=lambda c: f"{c.dof}-joint")
def chain_plan(request, tmp_path_factory):
    chain = request.param
    return chain, plan(load_scenario("report-task3"), Arm(chain.write(tmp_path_factory.mktemp(chain.name))))


def _link_lines(ax) -> list:
    return [line for line in ax.lines if line.get_color() in LINK_COLOURS]


def test_the_path_figure_draws_every_link_where_the_arm_is(chain_plan):
    chain, result = chain_plan
    assert result.arm is not None and result.arm.dof == chain.dof
    q = result.profile.q
    indices = np.array([0, 1234, 4000, 5602, q.shape[0] - 1])
    ax = new_figure().subplots()
    draw_arm(ax, result, indices)
    lines = _link_lines(ax)
    assert len(lines) == indices.size * chain.dof
    expected = oracle_joint_positions(chain, q[indices])  # (k, N + 1, 2)
    # The arm's tip is on the planned path: the configurations drawn are the plan's.
    np.testing.assert_allclose(expected[:, -1], result.motion.position(result.profile.times[indices]), rtol=0, atol=1e-9)
    for n in range(indices.size):
        for k in range(chain.dof):
            line = lines[n * chain.dof + k]
            assert line.get_color() == LINK_COLOURS[k]
            assert line.get_label() == f"link {k + 1}" if n == 0 else line.get_label().startswith("_")  # one legend entry a link
            np.testing.assert_allclose(np.column_stack(line.get_data()), expected[n, k : k + 2], rtol=0, atol=1e-9)
    labels = [line.get_label() for line in lines if not line.get_label().startswith("_")]
    assert labels == [f"link {k + 1}" for k in range(chain.dof)]


def test_the_joint_figure_shows_every_joint_and_its_speed(chain_plan):
    chain, result = chain_plan
    profile = result.profile
    figure = joints_figure(result)
    top, bottom = figure.axes
    assert [line.get_label() for line in top.lines] == [f"q{j + 1}" for j in range(chain.dof)]
    assert [line.get_label() for line in bottom.lines] == [f"dq{j + 1}/dt" for j in range(chain.dof)]
    for j, line in enumerate(top.lines):
        np.testing.assert_array_equal(line.get_ydata(), profile.q[:, j])
    # The speeds against central differences of q(t) (h = 1e-5 s; away from the knots, where
    # the second derivative may jump).
    motion = result.joint_motion
    assert motion is not None
    h = 1e-5
    samples = np.array([0.37, 1.91, 4.4, 6.83, 7.5])
    speeds = joint_speeds(result, motion.configurations(samples), samples)
    differences = (motion.configurations(samples + h) - motion.configurations(samples - h)) / (2 * h)
    np.testing.assert_allclose(speeds, differences, rtol=0, atol=1e-6)
    plotted = np.array([line.get_ydata() for line in bottom.lines]).T
    at = np.searchsorted(profile.times, samples)
    assert np.allclose(profile.times[at], samples, atol=1e-12)
    np.testing.assert_allclose(plotted[at], speeds, rtol=0, atol=1e-9)


def test_render_figures_of_an_n_joint_plan(chain_plan):
    _, result = chain_plan
    figures = render_figures(result)
    assert sorted(figures) == ["clearance.png", "joints.png", "path.png", "positions.png", "velocities.png"]
    assert all(png.startswith(b"\x89PNG") and len(png) > 20_000 for png in figures.values())
