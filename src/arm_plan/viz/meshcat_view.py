"""meshcat: the URDF's visual geometry through Pinocchio's MeshcatVisualizer, the obstacles as
cylinders, the tip path as a line, the via points as spheres and the motion as a meshcat animation.

``show_plan(plan, html=path)`` writes a self-contained page (meshcat's static HTML, no network)
and exits; without ``html`` it serves live until Ctrl-C. The meshcat server is a child process;
it is always stopped on the way out, even after a Ctrl-C during its start (:func:`viewer_session`).

The camera looks straight down on the plane (x to the right, y up), framed on the whole tip path,
the obstacles, the base and every elbow position of the motion (:func:`scene_box`).
"""

from __future__ import annotations

import contextlib
import io
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from arm_plan.geometry.obstacles import Obstacle
from arm_plan.output_files import atomic_write
from arm_plan.planner import Plan

__all__ = ["CAMERA_FOV", "OBSTACLE_RGB", "camera_height", "scene_box", "show_plan", "viewer_session"]

#: Colour of the obstacles in the 3D scene (the browser test looks for it).
OBSTACLE_RGB = (214, 39, 40)
OBSTACLE_HEIGHT = 2.0
#: Vertical field of view of the page's camera, degrees (three.js's PerspectiveCamera default in meshcat).
CAMERA_FOV = 75.0

#: Most samples of the drawn path, and most animation frames.
PATH_SAMPLES = 20_000
MAX_FRAMES = 10_000

FloatArray = NDArray[np.float64]


def _stop(viewer: Any) -> None:
    process = getattr(viewer.window, "server_proc", None)
    if process is not None and process.poll() is None:
        process.kill()
        process.wait(timeout=10)
    socket = getattr(viewer.window, "zmq_socket", None)
    if socket is not None:  # no message may wait for the dead server: nothing blocks at exit
        socket.close(linger=0)


@contextlib.contextmanager
def _deferred_signals() -> Iterator[list[int]]:
    """Within the block, SIGINT and SIGTERM are only recorded (in the yielded list), not raised.

    Python runs signal handlers in the main thread between bytecodes, whichever thread the kernel
    picked, so recording is reliable where blocking the signal in one thread is not.
    """
    received: list[int] = []

    def record(signum: int, frame: object) -> None:
        received.append(signum)

    previous = {s: signal.signal(s, record) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield received
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@contextlib.contextmanager
def viewer_session() -> Iterator[Any]:
    """A ``meshcat.Visualizer`` whose server process is stopped when the block ends.

    meshcat starts its server in a session of its own (a terminal's Ctrl-C never reaches it), so
    arm-plan must stop it. Ctrl-C (SIGINT) and SIGTERM are deferred while the server starts and
    while it is stopped: one that arrives then is raised as KeyboardInterrupt as soon as the
    server's handle is known, so it neither orphans the server nor gets lost. SIGTERM is turned
    into KeyboardInterrupt for the whole session.
    """
    import meshcat

    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        with _deferred_signals() as received, contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
            viewer = meshcat.Visualizer()
        try:
            if received:
                raise KeyboardInterrupt
            yield viewer
        finally:
            with _deferred_signals() as late:
                _stop(viewer)
            if late:
                raise KeyboardInterrupt
    finally:
        signal.signal(signal.SIGTERM, previous)


def _colour(rgb: tuple[int, int, int]) -> int:
    return (rgb[0] << 16) | (rgb[1] << 8) | rgb[2]


def _build_scene(viewer: Any, plan: Plan, fps: float) -> None:
    import meshcat.animation
    import meshcat.geometry as g
    import meshcat.transformations as tf

    viewer.delete()
    for k, o in enumerate(plan.scenario.obstacles):
        material = g.MeshLambertMaterial(color=_colour(OBSTACLE_RGB))
        if isinstance(o, Obstacle):
            # meshcat cylinders stand along their local y axis: turn them upright (z).
            pose = tf.translation_matrix([o.center[0], o.center[1], 0.0]) @ tf.rotation_matrix(np.pi / 2, [1, 0, 0])
            viewer[f"obstacles/{k}"].set_object(g.Cylinder(OBSTACLE_HEIGHT, o.radius), material)
            viewer[f"obstacles/{k}"].set_transform(pose)
        else:
            viewer[f"obstacles/{k}"].set_object(g.TriangularMeshGeometry(*prism_mesh(o.ccw, OBSTACLE_HEIGHT)), material)
    t = plan.trajectory.sample_times(max(0.02, plan.trajectory.duration / PATH_SAMPLES))
    path = np.vstack([plan.trajectory.position(t).T, np.zeros(t.size)])
    viewer["path"].set_object(g.Line(g.PointsGeometry(path.astype(np.float32)), g.LineBasicMaterial(color=0x000000)))
    for k, v in enumerate(plan.via_points):
        viewer[f"via/{k}"].set_object(g.Sphere(0.25), g.MeshLambertMaterial(color=0x2CA02C))
        viewer[f"via/{k}"].set_transform(tf.translation_matrix([v.position[0], v.position[1], 0.0]))

    fps = min(fps, MAX_FRAMES / plan.trajectory.duration)  # long plans: fewer frames per second
    times = plan.trajectory.sample_times(1.0 / fps)
    points = plan.trajectory.position(times)
    animation = meshcat.animation.Animation(default_framerate=fps)
    if plan.arm is None or plan.elbow is None:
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


def prism_mesh(ccw: FloatArray, height: float) -> tuple[FloatArray, NDArray[np.int64]]:
    """Vertices ``(2m, 3)`` (metres) and triangles ``(4m - 4, 3)`` of the vertical prism over the convex
    polygon ``ccw`` (m, 2), counterclockwise, from z = -height/2 to height/2 (outward faces)."""
    m = ccw.shape[0]
    vertices = np.vstack([np.column_stack([ccw, np.full(m, z)]) for z in (-height / 2, height / 2)])
    faces = [(0, i + 1, i) for i in range(1, m - 1)] + [(m, m + i, m + i + 1) for i in range(1, m - 1)]
    for i in range(m):
        j = (i + 1) % m
        faces += [(i, j, m + j), (i, m + j, m + i)]
    return vertices, np.array(faces, dtype=np.int64)


def scene_box(plan: Plan) -> tuple[FloatArray, FloatArray]:
    """``(lower, upper)`` corners in metres of what the page must show: the whole tip path, every
    obstacle, the arm's base and every elbow position along the motion."""
    t = plan.trajectory.sample_times(max(0.02, plan.trajectory.duration / PATH_SAMPLES))
    points = [plan.trajectory.position(t)]
    points += [
        np.array([[o.center[0] - o.radius, o.center[1] - o.radius], [o.center[0] + o.radius, o.center[1] + o.radius]])
        if isinstance(o, Obstacle)
        else np.asarray(o.ccw)
        for o in plan.scenario.obstacles
    ]
    if plan.arm is not None and plan.elbow is not None:
        points.append(plan.arm.base[np.newaxis])
        elbows, _ = plan.arm.positions(plan.arm.inverse_kinematics(points[0], plan.elbow, t))  # t: in time order
        points.append(elbows)
    box = np.vstack(points)
    return box.min(axis=0), box.max(axis=0)


def camera_height(lower: FloatArray, upper: FloatArray, fov: float = CAMERA_FOV, aspect: float = 1.0) -> float:
    """Height in metres above the plane z = 0 from which a camera looking straight down with a
    vertical field of view ``fov`` (degrees) and width/height ``aspect`` sees the whole box, with
    10 % to spare and the obstacles' tops (z = OBSTACLE_HEIGHT / 2) inside the view."""
    half_height = (upper[1] - lower[1]) / 2
    half_width = (upper[0] - lower[0]) / 2 / aspect
    reach = max(half_height, half_width, 0.5) * 1.1
    return float(reach / np.tan(np.radians(fov) / 2) + OBSTACLE_HEIGHT / 2)


def _aim_camera(viewer: Any, plan: Plan) -> None:
    """Look straight down on the plane, x to the right and y up, framed on :func:`scene_box`.

    meshcat's orbit controls always aim at the world origin, so the scene (everything under
    ``/meshcat``) is moved to put the box's centre there, and the camera goes straight above it.
    """
    import meshcat.transformations as tf

    lower, upper = scene_box(plan)
    centre = (lower + upper) / 2
    height = camera_height(lower, upper)
    viewer["/meshcat"].set_transform(tf.translation_matrix([-centre[0], -centre[1], 0.0]))
    camera = viewer["/Cameras/default/rotated/<object>"]
    # The camera's frame under "rotated" is y-up: [x, z (up), -y]; a tiny -y offset fixes the
    # screen's up direction to +y (straight overhead, "up" would be undefined).
    camera.set_property("position", [0.0, height, 1e-3 * height])
    camera.set_property("fov", CAMERA_FOV)
    camera.set_property("near", height / 1000)
    camera.set_property("far", 10 * height)
    viewer["/Grid"].set_property("visible", False)
    viewer["/Axes"].set_property("visible", False)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def show_plan(plan: Plan, html: str | Path | None = None, fps: float = 20.0, out: TextIO | None = None) -> Path | None:
    """Show a plan in meshcat: write a static page to ``html``, or serve live until Ctrl-C."""
    with viewer_session() as viewer:
        _build_scene(viewer, plan, fps)
        if html is not None:
            return atomic_write(html, viewer.static_html(), option="--html")
        url = viewer.url()
        # Ctrl-C (or SIGTERM) from here on is the normal stop (exit 0). The URL line is written
        # inside the block: a reader that signals as soon as it sees the line may interrupt the
        # write's return, and that must not count as an interruption.
        with contextlib.suppress(KeyboardInterrupt):
            if out is not None:
                out.write(f"meshcat at {url} (Ctrl-C to stop)\n")
                out.flush()
            while True:
                time.sleep(1.0)
    return None
