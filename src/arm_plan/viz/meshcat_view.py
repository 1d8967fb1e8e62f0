"""meshcat: the URDF's visual geometry through Pinocchio's MeshcatVisualizer, the obstacles as
cylinders, the tip path as a line, the via points as spheres and the motion as a meshcat animation.

``show_plan(plan, html=path)`` writes a self-contained page (meshcat's static HTML, no network)
and exits; without ``html`` it serves live until Ctrl-C. The meshcat server is a child process;
it is always stopped on the way out (:func:`viewer_session`).
"""

from __future__ import annotations

import contextlib
import signal
import time
from pathlib import Path
from typing import Any, Iterator, TextIO

import numpy as np

from ..planner import Plan
from ..files import atomic_write

__all__ = ["show_plan", "viewer_session", "OBSTACLE_RGB"]

#: Colour of the obstacles in the 3D scene (the browser test looks for it).
OBSTACLE_RGB = (214, 39, 40)
OBSTACLE_HEIGHT = 2.0


@contextlib.contextmanager
def viewer_session() -> Iterator[Any]:
    """A ``meshcat.Visualizer`` whose server process is stopped when the block ends."""
    import meshcat

    viewer = meshcat.Visualizer()
    try:
        yield viewer
    finally:
        process = getattr(viewer.window, "server_proc", None)
        if process is not None:
            process.kill()
            process.wait(timeout=10)


def _colour(rgb: tuple[int, int, int]) -> int:
    return (rgb[0] << 16) | (rgb[1] << 8) | rgb[2]


def _build_scene(viewer: Any, plan: Plan, fps: float) -> None:
    import meshcat.animation
    import meshcat.geometry as g
    import meshcat.transformations as tf

    viewer.delete()
    for k, o in enumerate(plan.scenario.obstacles):
        # meshcat cylinders stand along their local y axis: turn them upright (z).
        pose = tf.translation_matrix([o.center[0], o.center[1], 0.0]) @ tf.rotation_matrix(np.pi / 2, [1, 0, 0])
        viewer[f"obstacles/{k}"].set_object(g.Cylinder(OBSTACLE_HEIGHT, o.radius), g.MeshLambertMaterial(color=_colour(OBSTACLE_RGB)))
        viewer[f"obstacles/{k}"].set_transform(pose)
    t = plan.trajectory.sample_times(0.02)
    path = np.vstack([plan.trajectory.position(t).T, np.zeros(t.size)])
    viewer["path"].set_object(g.Line(g.PointsGeometry(path.astype(np.float32)), g.LineBasicMaterial(color=0x000000)))
    for k, v in enumerate(plan.via_points):
        viewer[f"via/{k}"].set_object(g.Sphere(0.25), g.MeshLambertMaterial(color=0x2CA02C))
        viewer[f"via/{k}"].set_transform(tf.translation_matrix([v.position[0], v.position[1], 0.0]))

    times = plan.trajectory.sample_times(1.0 / fps)
    points = plan.trajectory.position(times)
    animation = meshcat.animation.Animation(default_framerate=fps)
    if plan.arm is None:
        viewer["tip"].set_object(g.Sphere(0.3), g.MeshLambertMaterial(color=0x9467BD))
        for i, p in enumerate(points):
            with animation.at_frame(viewer, i) as frame:
                frame["tip"].set_transform(tf.translation_matrix([p[0], p[1], 0.0]))
    else:
        import pinocchio as pin
        from pinocchio.visualize import MeshcatVisualizer

        arm = plan.arm
        visualizer = MeshcatVisualizer(arm.model, arm.collision_model, arm.visual_model)
        visualizer.initViewer(viewer=viewer)
        visualizer.loadViewerModel(rootNodeName="arm")
        q = arm.inverse_kinematics(points, plan.elbow, times)
        visualizer.display(q[0])
        for i, qi in enumerate(q):
            pin.forwardKinematics(arm.model, visualizer.data, qi)
            pin.updateGeometryPlacements(arm.model, visualizer.data, arm.visual_model, visualizer.visual_data)
            with animation.at_frame(viewer, i) as frame:
                for k, obj in enumerate(arm.visual_model.geometryObjects):
                    placement = visualizer.visual_data.oMg[k].homogeneous
                    frame[visualizer.getViewerNodeName(obj, pin.GeometryType.VISUAL)].set_transform(placement)
    viewer.set_animation(animation, play=True, repetitions=0)
    _aim_camera(viewer, plan)


def _aim_camera(viewer: Any, plan: Plan) -> None:
    """Look down on the whole scene from above and to the side (meshcat's default suits 1 m robots)."""
    import meshcat.transformations as tf

    points = [plan.trajectory.position(plan.trajectory.knots)]
    points += [np.array([[o.center[0] - o.radius, o.center[1] - o.radius], [o.center[0] + o.radius, o.center[1] + o.radius]])
               for o in plan.scenario.obstacles]
    if plan.arm is not None:
        points.append(plan.arm.base[np.newaxis])
    box = np.vstack(points)
    centre = (box.min(axis=0) + box.max(axis=0)) / 2
    size = float(np.max(box.max(axis=0) - box.min(axis=0))) + 2.0
    viewer["/Cameras/default"].set_transform(tf.translation_matrix([centre[0], centre[1], 0.0]))
    # The camera's own frame is y-up: [sideways, up, back].
    viewer["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 1.1 * size, 0.45 * size])
    viewer["/Grid"].set_property("visible", False)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def show_plan(plan: Plan, html: str | Path | None = None, fps: float = 20.0, out: TextIO | None = None) -> Path | None:
    """Show a plan in meshcat: write a static page to ``html``, or serve live until Ctrl-C."""
    with viewer_session() as viewer:
        _build_scene(viewer, plan, fps)
        if html is not None:
            return atomic_write(html, viewer.static_html())
        previous = signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops it as cleanly as Ctrl-C
        try:
            with contextlib.suppress(KeyboardInterrupt):
                if out is not None:
                    out.write(f"meshcat at {viewer.url()} (Ctrl-C to stop)\n")
                    out.flush()
                while True:
                    time.sleep(1.0)
        finally:
            signal.signal(signal.SIGTERM, previous)
    return None
