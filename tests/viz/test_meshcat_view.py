"""The meshcat scene of arms of 3 and 4 joints: every visual geometry placed by the URDF's forward
kinematics at every frame, and the scene framed on every joint.

Oracle: the planar forward kinematics of the bundled make-urdf arms written here (joint k's
frame at the sum of the previous links' vectors, turned by the sum of the joint angles about z),
composed with each geometry's placement on its link; and each link's cylinder centred on the
segment between its joint and the next.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, load_scenario, plan
from arm_plan.viz.meshcat_view import scene_animation, scene_box, viewer_session, visual_placements


def _frames(arm: Arm, q: np.ndarray) -> np.ndarray:
    """``(n, N + 1, 4, 4)``: the world (index 0) and joint k's frame (index k) at ``q`` (n, N)."""
    assert tuple(arm.base) == (0.0, 0.0) and set(arm.axis_signs) == {1} and not any(arm.link_offsets)  # the oracle's arms
    out = np.tile(np.eye(4), (q.shape[0], arm.dof + 1, 1, 1))
    for i, row in enumerate(q):
        x = y = angle = 0.0
        for k in range(arm.dof):
            angle += row[k]
            c, s = math.cos(angle), math.sin(angle)
            out[i, k + 1, :2, :2] = [[c, -s], [s, c]]
            out[i, k + 1, :2, 3] = (x, y)
            x, y = x + arm.link_lengths[k] * c, y + arm.link_lengths[k] * s
    return out


def _expected(arm: Arm, q: np.ndarray) -> np.ndarray:
    frames = _frames(arm, q)
    objects = arm.visual_model.geometryObjects
    return np.stack([frames[:, g.parentJoint] @ g.placement.homogeneous for g in objects], axis=1)


@pytest.mark.parametrize("name", ["three_link", "four_link"])
def test_visual_placements_are_the_forward_kinematics(name):
    arm = Arm(name)
    q = np.random.default_rng(7).uniform(-math.pi, math.pi, (25, arm.dof))
    placements = visual_placements(arm, q)
    assert placements.shape == (25, len(arm.visual_model.geometryObjects), 4, 4)
    np.testing.assert_allclose(placements, _expected(arm, q), rtol=0, atol=1e-12)
    joints = arm.joint_positions(q)
    angles = np.cumsum(q, axis=1)
    for k in range(arm.dof):  # each link's cylinder is centred on its link
        g = next(i for i, o in enumerate(arm.visual_model.geometryObjects) if o.name == f"link{k + 1}_0")
        middle = joints[:, k] + arm.link_lengths[k] / 2 * np.column_stack([np.cos(angles[:, k]), np.sin(angles[:, k])])
        np.testing.assert_allclose(placements[:, g, :2, 3], middle, rtol=0, atol=1e-12)


def _quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@pytest.mark.parametrize("name", ["three_link", "four_link"])
def test_the_animation_places_every_link_by_the_forward_kinematics(name):
    arm = Arm(name)
    result = plan(load_scenario("report-task3"), arm)
    with viewer_session() as viewer:
        animation = scene_animation(viewer, result, 4.0)
    times = result.motion.sample_times(0.25)
    motion = result.joint_motion
    assert motion is not None
    expected = _expected(arm, motion.configurations(times))  # (n, G, 4, 4)
    clips = {path.lower(): clip for path, clip in animation.clips.items()}
    objects = arm.visual_model.geometryObjects
    assert sorted(clips) == sorted(f"/meshcat/arm/visuals/{g.name}" for g in objects)
    for k, g in enumerate(objects):
        clip = clips[f"/meshcat/arm/visuals/{g.name}"]
        position, quaternion = clip.tracks["position"], clip.tracks["quaternion"]
        assert position.frames == quaternion.frames == list(range(times.size))
        np.testing.assert_allclose(np.array(position.values), expected[:, k, :3, 3], rtol=0, atol=1e-9)
        rotations = np.array([_quaternion_matrix(*v) for v in quaternion.values])
        np.testing.assert_allclose(rotations, expected[:, k, :3, :3], rtol=0, atol=1e-9)


def test_the_scene_box_holds_every_joint():
    arm = Arm("four_link")
    result = plan(load_scenario("report-task3"), arm)
    lower, upper = scene_box(result)
    motion = result.joint_motion
    assert motion is not None
    joints = arm.joint_positions(motion.configurations(result.motion.sample_times(0.02)))
    assert np.all(joints.reshape(-1, 2) >= lower - 1e-9) and np.all(joints.reshape(-1, 2) <= upper + 1e-9)
    # ... and it is no bigger than the joints, path and obstacles need (the disc's box included).
    disc = load_scenario("report-task3").obstacles[0]
    needed = np.vstack([joints.reshape(-1, 2), np.add(disc.center, [[-disc.radius] * 2, [disc.radius] * 2])])
    np.testing.assert_allclose(lower, needed.min(axis=0), rtol=0, atol=1e-6)
    np.testing.assert_allclose(upper, needed.max(axis=0), rtol=0, atol=1e-6)
