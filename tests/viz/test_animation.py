"""The GIF of plans for arms of 3 and 4 joints: one line per link, where the arm is at every frame.

Oracles: chain_family's hand-written URDFs (base moved and turned, axes mixed) and its forward
kinematics; the frame count from the frame rate.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from arm_plan import Arm, load_scenario, plan
from arm_plan.viz.animation import GifScene, render_gif
from arm_plan.viz.plots import LINK_COLOURS
from chain_family import Chain, oracle_joint_positions

CHAINS = (
    Chain(lengths=(7.0, 6.0, 5.0), radius=0.05, base=(0.5, -0.5, 0.2), yaw=0.3, signs=(1, -1, 1), name="gif3"),
    Chain(lengths=(5.0, 5.0, 4.0, 4.0), radius=0.05, base=(-0.3, 0.4, 0.0), yaw=-0.2, signs=(1, 1, -1, 1), name="gif4"),
)


@pytest.fixture(scope="module", params=CHAINS, ids=lambda c: f"{c.dof}-joint")
def chain_plan(request, tmp_path_factory):
    chain = request.param
    return chain, plan(load_scenario("report-task3"), Arm(chain.write(tmp_path_factory.mktemp(chain.name))))


@pytest.fixture
def readout(monkeypatch, chain_plan):
    """The GIF's limit readout is the dynamics' (io.joint_outputs.limit_ratio_readout, the
    joint profile). Until the dynamics for N joints are on this tree (the joint profile of a
    3-joint plan raises), the readout is blank here: these tests are about the drawing."""
    import arm_plan.io.joint_outputs as joint_outputs

    try:
        chain_plan[1].joint_profile  # noqa: B018
    except ValueError:
        monkeypatch.setattr(joint_outputs, "limit_ratio_readout", lambda plan, times: [""] * len(times))
        return False
    return True


def test_every_frame_draws_every_link_where_the_arm_is(chain_plan, readout):
    chain, result = chain_plan
    times = result.motion.sample_times(0.25)
    scene = GifScene(result, times)
    assert len(scene.links) == chain.dof
    assert [line.get_color() for line in scene.links] == list(LINK_COLOURS[: chain.dof])
    motion = result.joint_motion
    assert motion is not None
    expected = oracle_joint_positions(chain, motion.configurations(times))  # (n, N + 1, 2)
    np.testing.assert_allclose(expected[:, -1], result.motion.position(times), rtol=0, atol=1e-9)  # on the path
    for i in (0, 7, 22, times.size - 1):
        image = scene.draw(i)
        assert image.size == (480, 400)
        for k, line in enumerate(scene.links):
            np.testing.assert_allclose(np.column_stack(line.get_data()), expected[i, k : k + 2], rtol=0, atol=1e-9)


def test_the_gif_of_an_n_joint_plan(chain_plan, readout):
    _, result = chain_plan
    gif = Image.open(io.BytesIO(render_gif(result, 2.0, progress=None)))
    assert gif.n_frames == 8 * 2 + 1  # 0 s to 8 s every 0.5 s
    gif.seek(0)
    first = np.asarray(gif.convert("RGB"), dtype=float)
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB"), dtype=float)
    assert first.std() > 10 and np.abs(last - first).mean() > 0.5  # the arm moved
