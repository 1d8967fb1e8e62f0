"""meshcat: the URDF's visual geometry through Pinocchio's MeshcatVisualizer, the obstacles as
cylinders, the tip path as a line, the via points as spheres and the motion as a meshcat animation.

``show_plan(plan, html=path)`` writes a self-contained page (meshcat's static HTML, no network)
and exits; without ``html`` it serves live until Ctrl-C, saying what it does on ``out`` as it
goes (``starting the meshcat server``, ``meshcat server at URL: building the scene``,
``meshcat at URL (Ctrl-C to stop)``).

The meshcat server is a child process started here (:func:`start_server`), in a session of its
own, that **dies with its parent**: it asks the kernel for SIGKILL when arm-plan ends
(``PR_SET_PDEATHSIG`` on Linux; elsewhere it watches its stdin, a pipe from arm-plan, and exits
at its end of file), so even ``kill -9`` of arm-plan leaves no server. One Ctrl-C (or SIGTERM) at
any moment stops everything: the signal is recorded as well as raised, so one that a library
swallows is still acted on at the next step; the session ends with KeyboardInterrupt (exit 130)
and the server is stopped on the way out (:func:`viewer_session`).

The camera looks straight down on the plane (x to the right, y up), framed on the whole tip path,
the obstacles, the base and every joint of the arm along the motion (:func:`scene_box`).
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from arm_plan.errors import ArmPlanError
from arm_plan.geometry.obstacles import Obstacle
from arm_plan.output_files import atomic_write
from arm_plan.planner import Plan
from arm_plan.types import FloatArray

__all__ = [
    "CAMERA_FOV",
    "OBSTACLE_RGB",
    "camera_height",
    "scene_animation",
    "scene_box",
    "show_plan",
    "start_server",
    "viewer_session",
    "visual_placements",
]

#: Colour of the obstacles in the 3D scene (the browser test looks for it).
OBSTACLE_RGB = (214, 39, 40)
OBSTACLE_HEIGHT = 2.0
#: Vertical field of view of the page's camera, degrees (three.js's PerspectiveCamera default in meshcat).
CAMERA_FOV = 75.0

#: Most samples of the drawn path, and most animation frames.
PATH_SAMPLES = 20_000
MAX_FRAMES = 10_000


#: Run in the server's own Python: die with the parent, then meshcat's server. ``{parent}`` is
#: arm-plan's pid (a parent that died before the request was made is noticed at once).
_SERVER_CODE = (
    "import os, signal, sys, threading\n"
    "if sys.platform == 'linux':\n"
    "    import ctypes\n"
    "    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG\n"
    "else:\n"
    "    threading.Thread(target=lambda: (sys.stdin.buffer.read(), os._exit(1)), daemon=True).start()\n"
    "if os.getppid() != {parent}:\n"
    "    os._exit(1)\n"
    "import runpy\n"
    "sys.argv = ['meshcat.servers.zmqserver']\n"
    "runpy.run_module('meshcat.servers.zmqserver', run_name='__main__')\n"
)


def start_server() -> tuple[Any, str, str]:
    """Start meshcat's server as a child that dies with this process; returns (the
    :class:`subprocess.Popen`, the ZMQ URL, the web URL).

    Raises:
        ArmPlanError: the server exited before saying where it listens.
    """
    import subprocess
    import sys
    import tempfile

    from meshcat.servers.zmqserver import match_web_url, match_zmq_url

    errors = tempfile.TemporaryFile()
    process = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_CODE.format(parent=os.getpid())],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=errors,
        start_new_session=True,  # a terminal's Ctrl-C reaches arm-plan only, which stops it
    )
    stdout = process.stdout
    assert stdout is not None  # stdout=PIPE
    try:
        line = ""
        while "zmq_url" not in line:
            raw = stdout.readline()
            if not raw:
                errors.seek(0)
                last = errors.read().decode("utf-8", "replace").strip().splitlines()[-1:] or ["no message"]
                raise ArmPlanError(f"the meshcat server exited at start: {last[0]}")
            line = raw.decode("utf-8", "replace").strip()
        zmq_url = match_zmq_url(line)
        web_url = match_web_url(stdout.readline().decode("utf-8", "replace").strip())
    except BaseException:
        _kill(process)
        raise
    finally:
        errors.close()
    return process, zmq_url, web_url


def _kill(process: Any) -> None:
    if process.poll() is None:
        process.kill()
    process.wait()
    for stream in (process.stdin, process.stdout):
        if stream is not None:
            with contextlib.suppress(OSError):
                stream.close()


def _stop(viewer: Any, process: Any) -> None:
    if process is not None:
        _kill(process)
    socket = getattr(getattr(viewer, "window", None), "zmq_socket", None)
    if socket is not None:  # no message may wait for the dead server: nothing blocks at exit
        socket.close(linger=0)


class _Signals:
    """SIGINT and SIGTERM raise KeyboardInterrupt and are recorded in :attr:`received`, so one
    that library code catches is still seen by :meth:`check`."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: object) -> None:
        self.received.append(signum)
        raise KeyboardInterrupt

    def __enter__(self) -> _Signals:
        with contextlib.suppress(ValueError):  # not the main thread: the caller's handlers stay
            for s in (signal.SIGINT, signal.SIGTERM):
                self._previous[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)

    def check(self) -> None:
        """Raise KeyboardInterrupt if a signal came (even one that was caught on the way)."""
        if self.received:
            raise KeyboardInterrupt


def _say(out: TextIO | None, text: str) -> None:
    if out is not None:
        out.write(text + "\n")
        out.flush()


@contextlib.contextmanager
def viewer_session(out: TextIO | None = None) -> Iterator[Any]:
    """A ``meshcat.Visualizer`` on a server (:func:`start_server`) stopped when the block ends.

    Ctrl-C or SIGTERM at any moment, during the start included, ends the block with
    KeyboardInterrupt after the server is stopped; should the process die first, the server
    dies with it. ``out`` receives the start's progress lines.
    """
    import meshcat
    from meshcat.visualizer import ViewerWindow

    process = None
    viewer = None
    with _Signals() as signals:
        try:
            _say(out, "starting the meshcat server")
            process, zmq_url, web_url = start_server()
            signals.check()
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
                window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
            window.server_proc, window.web_url = process, web_url
            viewer = meshcat.Visualizer(window=window)
            signals.check()
            yield viewer
            signals.check()
        finally:
            _stop(viewer, process)
        signals.check()


def _colour(rgb: tuple[int, int, int]) -> int:
    return (rgb[0] << 16) | (rgb[1] << 8) | rgb[2]


def _build_scene(viewer: Any, plan: Plan, fps: float) -> None:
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
    t = plan.motion.sample_times(max(0.02, plan.motion.duration / PATH_SAMPLES))
    path = np.vstack([plan.motion.position(t).T, np.zeros(t.size)])
    viewer["path"].set_object(g.Line(g.PointsGeometry(path.astype(np.float32)), g.LineBasicMaterial(color=0x000000)))
    for k, v in enumerate(plan.via_points):
        viewer[f"via/{k}"].set_object(g.Sphere(0.25), g.MeshLambertMaterial(color=0x2CA02C))
        viewer[f"via/{k}"].set_transform(tf.translation_matrix([v.position[0], v.position[1], 0.0]))

    viewer.set_animation(scene_animation(viewer, plan, fps), play=True, repetitions=0)
    _aim_camera(viewer, plan)


def scene_animation(viewer: Any, plan: Plan, fps: float) -> Any:
    """The motion as a ``meshcat.animation.Animation`` at ``fps`` frames per second (fewer for
    long plans): the tip's sphere for a point; for an arm, its URDF's visual geometry loaded into
    ``viewer`` under ``arm`` and placed at every frame by :func:`visual_placements`."""
    import meshcat.animation
    import meshcat.geometry as g
    import meshcat.transformations as tf

    fps = min(fps, MAX_FRAMES / plan.motion.duration)  # long plans: fewer frames per second
    times = plan.motion.sample_times(1.0 / fps)
    points = plan.motion.position(times)
    animation = meshcat.animation.Animation(default_framerate=fps)
    joints = plan.joint_motion
    if plan.arm is None or plan.elbow is None or joints is None:
        viewer["tip"].set_object(g.Sphere(0.3), g.MeshLambertMaterial(color=0x9467BD))
        for i, p in enumerate(points):
            with animation.at_frame(viewer, i) as frame:
                frame["tip"].set_transform(tf.translation_matrix([p[0], p[1], 0.0]))
        return animation
    import pinocchio as pin
    from pinocchio.visualize import MeshcatVisualizer

    arm = plan.arm
    visualizer = MeshcatVisualizer(arm.model, arm.collision_model, arm.visual_model)
    visualizer.initViewer(viewer=viewer)
    visualizer.loadViewerModel(rootNodeName="arm")
    # two joints: the frames' own IK, as always; more: the motion's q(t), its own whole turns
    q = arm.inverse_kinematics(points, plan.elbow, times) if plan.free is None else joints.configurations(times)
    visualizer.display(q[0])
    nodes = [visualizer.getViewerNodeName(obj, pin.GeometryType.VISUAL) for obj in arm.visual_model.geometryObjects]
    placements = visual_placements(arm, q)
    for i in range(q.shape[0]):
        with animation.at_frame(viewer, i) as frame:
            for k, node in enumerate(nodes):
                frame[node].set_transform(placements[i, k])
    return animation


def visual_placements(arm: Any, q: FloatArray) -> FloatArray:
    """``(n, G, 4, 4)`` world placements (metres) of the arm's G visual geometries
    (``arm.visual_model.geometryObjects`` order) at configurations ``q`` ``(n, N)`` radians, by
    Pinocchio's forward kinematics of the URDF model."""
    import pinocchio as pin

    data = arm.model.createData()
    geometry = pin.GeometryData(arm.visual_model)
    count = len(arm.visual_model.geometryObjects)
    out = np.empty((q.shape[0], count, 4, 4))
    for i, qi in enumerate(q):
        pin.forwardKinematics(arm.model, data, qi)
        pin.updateGeometryPlacements(arm.model, data, arm.visual_model, geometry)
        for k in range(count):
            out[i, k] = geometry.oMg[k].homogeneous
    return out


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
    obstacle, the arm's base and every joint between the base and the tip along the motion."""
    t = plan.motion.sample_times(max(0.02, plan.motion.duration / PATH_SAMPLES))
    points = [plan.motion.position(t)]
    points += [
        np.array([[o.center[0] - o.radius, o.center[1] - o.radius], [o.center[0] + o.radius, o.center[1] + o.radius]])
        if isinstance(o, Obstacle)
        else np.asarray(o.ccw)
        for o in plan.scenario.obstacles
    ]
    joints = plan.joint_motion
    if plan.arm is not None and plan.elbow is not None and joints is not None:
        points.append(plan.arm.base[np.newaxis])
        q = plan.arm.inverse_kinematics(points[0], plan.elbow, t) if plan.free is None else joints.configurations(t)  # t: in time order
        points.append(plan.arm.joint_positions(q)[:, 1:-1].reshape(-1, 2))  # every joint between the base and the tip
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


def _wait_for_a_signal() -> None:
    """Sleep until a signal's handler raises (no polling where ``signal.pause`` exists)."""
    while True:
        if hasattr(signal, "pause"):
            signal.pause()
        else:  # pragma: no cover - Windows
            time.sleep(1.0)


def show_plan(plan: Plan, html: str | Path | None = None, fps: float = 20.0, out: TextIO | None = None) -> Path | None:
    """Show a plan in meshcat: write a static page to ``html``, or serve live until Ctrl-C (which
    ends it with KeyboardInterrupt: ``arm-plan show`` exits 130); ``out`` receives the live
    session's progress lines and URL."""
    live = out if html is None else None
    with viewer_session(live) as viewer:
        if html is None:
            _say(live, f"meshcat server at {viewer.url()}: building the scene")
        _build_scene(viewer, plan, fps)
        if html is not None:
            return atomic_write(html, viewer.static_html(), option="--html")
        _say(live, f"meshcat at {viewer.url()} (Ctrl-C to stop)")
        _wait_for_a_signal()
    return None
