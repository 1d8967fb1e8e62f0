"""Exact signed clearances between the arm (or a point) and circular obstacles, through coal.

Every body (each link's collision capsule, and the tip as a point) is paired with every obstacle
in one Pinocchio geometry model, and ``pin.computeDistances`` answers all pairs for a
configuration. Clearance is the signed distance in metres, negative when the shapes overlap
(the penetration depth).

Obstacles are circles in the arm's plane z = 0. We give coal each one as a **sphere** of the
circle's radius centred in that plane, not as a tall cylinder: every body lies in z = 0, and the
signed distance from a capsule or a point in that plane to the sphere equals the planar one
exactly, penetration included (coal computes sphere-versus-capsule in closed form). A tall
``coal.Cylinder`` goes through GJK/EPA instead: its penetration depths are off by up to 2e-5 m
with the default EPA tolerance, and with a tolerance tight enough for 1e-8 m, EPA fails outright
on about 1 % of penetrating configurations (errors of metres; measured in
``tests/test_clearance.py::test_cylinder_epa_is_not_exact``). Viewers still draw cylinders.

A trajectory is *clear* when its minimum clearance over the sampled times is greater than the
margin (default 0: touching counts as a collision, the report's "within or on" rule).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ArmPlanError
from .polynomial import Trajectory
from .robot import Arm
from .scenario import Obstacle

__all__ = ["GJK_TOLERANCE", "TIP", "ClearanceEngine", "ClearanceProfile", "Worst", "assert_clear"]

FloatArray = NDArray[np.float64]

#: GJK tolerance of every distance request (the default 1e-6 gives errors near 6e-6 m).
GJK_TOLERANCE = 1e-10
#: Name of the end-effector body in profiles and CSV columns.
TIP = "tip"


class Worst(NamedTuple):
    """Where a clearance is smallest.

    Attributes:
        time: seconds.
        body: a URDF link name or ``"tip"``.
        obstacle: index of the obstacle in the scenario.
        clearance: signed distance in metres.
        point: tip position ``(x, y)`` in metres at that time.
    """

    time: float
    body: str
    obstacle: int
    clearance: float
    point: tuple[float, float]


@dataclass(frozen=True)
class ClearanceProfile:
    """Clearances of every body to every obstacle at sampled times.

    Attributes:
        times: ``(n,)`` seconds.
        points: ``(n, 2)`` tip positions in metres.
        q: ``(n, 2)`` joint angles in radians, or None for a point end-effector.
        bodies: body names, URDF links first, then ``"tip"``.
        clearances: ``(n, len(bodies), n_obstacles)`` signed distances in metres.
        elbow: the elbow sign held throughout, or None for a point.
    """

    times: FloatArray
    points: FloatArray
    q: FloatArray | None
    bodies: tuple[str, ...]
    clearances: FloatArray
    elbow: int | None = None

    @property
    def by_time(self) -> FloatArray:
        """``(n,)`` smallest clearance over all bodies and obstacles at each time, metres."""
        if self.clearances.shape[2] == 0:
            return np.full(self.times.shape, np.inf)
        return self.clearances.min(axis=(1, 2))

    @property
    def min_clearance(self) -> float:
        """Smallest clearance over the whole profile in metres (``inf`` without obstacles)."""
        return float(self.by_time.min())

    def _worst_of(self, values: FloatArray, body_index: NDArray[np.intp] | None = None) -> Worst | None:
        if values.size == 0:
            return None
        i, b, o = np.unravel_index(int(np.argmin(values)), values.shape)
        body = self.bodies[int(b) if body_index is None else int(body_index)]
        return Worst(float(self.times[i]), body, int(o), float(values[i, b, o]),
                     (float(self.points[i, 0]), float(self.points[i, 1])))

    @property
    def worst(self) -> Worst | None:
        """The time, body and obstacle of the smallest clearance; None without obstacles."""
        return self._worst_of(self.clearances)

    def worst_per_body(self) -> dict[str, Worst | None]:
        """The smallest clearance of each body, with its time and obstacle."""
        return {name: self._worst_of(self.clearances[:, b : b + 1, :], np.intp(b)) for b, name in enumerate(self.bodies)}

    def is_clear(self, margin: float = 0.0) -> bool:
        """True when every clearance is greater than ``margin`` metres."""
        return self.min_clearance > margin


def assert_clear(profile: ClearanceProfile, margin: float = 0.0) -> None:
    """Pytest-friendly check that a profile stays more than ``margin`` metres from every obstacle.

    Raises:
        AssertionError: naming the worst time, body, obstacle, clearance and tip point.
    """
    worst = profile.worst
    if worst is not None and not worst.clearance > margin:
        raise AssertionError(
            f"clearance {worst.clearance:.9g} m is not above the margin {margin:g} m: body {worst.body!r} vs "
            f"obstacle {worst.obstacle} at t = {worst.time:.6g} s (tip at ({worst.point[0]:.6g}, {worst.point[1]:.6g}) m)"
        )


def _levers(arm: Arm | None) -> tuple[tuple[int, ...], FloatArray]:
    """Per body: the joint it moves with, and its levers in metres (interfaces.md, "Bodies").

    Every point of body ``b`` moves at most ``levers[b, 0] |w1| + levers[b, 1] |w2|`` m/s, w1 and
    w2 being the absolute angular speeds of link 1 and link 2 (rad/s). A capsule's farthest point
    from a joint axis is an axis end plus the radius (the planar distance is convex along the axis).
    Minimal version for the current engine (one body per link, capsules only).
    """
    import pinocchio as pin

    if arm is None:
        return (2,), np.zeros((1, 2))
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(arm.model.nq))
    axes = {j: data.oMi[j].translation[:2] for j in (1, 2)}
    reach = {1: 0.0, 2: 0.0}
    for obj in arm.collision_model.geometryObjects:
        j = int(obj.parentJoint)
        placement = data.oMi[j] * obj.placement
        half = float(getattr(obj.geometry, "halfLength", 0.0))
        for sign in (-1.0, 1.0):
            end = placement.translation + sign * half * placement.rotation[:, 2]
            reach[j] = max(reach[j], float(np.hypot(*(end[:2] - axes[j]))) + float(obj.geometry.radius))
    l1, l2 = arm.link_lengths
    levers = np.array([[reach[1], 0.0], [l1, reach[2]], [l1, l2]])
    levers.setflags(write=False)
    return (1, 2, 2), levers


class ClearanceEngine:
    """Distance queries of a point or an arm against circular obstacles.

    Args:
        obstacles: circles in the plane.
        arm: the arm, or None for a point end-effector (the tip alone, as in the report's Task 2).
    """

    def __init__(self, obstacles: Sequence[Obstacle], arm: Arm | None = None):
        import coal
        import pinocchio as pin

        self.obstacles = tuple(obstacles)
        self.arm = arm
        if arm is None:
            model = pin.Model()
            jx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
            jy = model.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), "y")
            tip_frame = model.addFrame(pin.Frame(TIP, jy, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
            geometry = pin.GeometryModel()
            links: tuple[str, ...] = ()
        else:
            model = arm.model
            tip_frame = arm.tip_frame_id
            geometry = arm.collision_model.copy()
            links = arm.link_names
        self.model = model
        self.data = model.createData()
        frame = model.frames[tip_frame]
        tip_id = geometry.addGeometryObject(pin.GeometryObject(f"{TIP}_point", frame.parentJoint, tip_frame, frame.placement, coal.Sphere(0.0)))
        body_of_geometry = {}
        for g, obj in enumerate(geometry.geometryObjects):
            if g == tip_id:
                body_of_geometry[g] = len(links)
            elif arm is not None:
                body_of_geometry[g] = links.index(model.frames[obj.parentFrame].name)
        self.bodies: tuple[str, ...] = links + (TIP,)
        self.body_joints, self.levers = _levers(arm)
        obstacle_ids = [
            geometry.addGeometryObject(pin.GeometryObject(
                f"obstacle_{k}", 0, 0, pin.SE3(np.eye(3), np.array([o.center[0], o.center[1], 0.0])), coal.Sphere(o.radius)))
            for k, o in enumerate(self.obstacles)
        ]
        pair_body, pair_obstacle = [], []
        for g, body in sorted(body_of_geometry.items()):
            for k, o in enumerate(obstacle_ids):
                geometry.addCollisionPair(pin.CollisionPair(g, o))
                pair_body.append(body)
                pair_obstacle.append(k)
        self.geometry_model = geometry
        self.geometry_data = pin.GeometryData(geometry)
        for request in self.geometry_data.distanceRequests:
            request.gjk_tolerance = GJK_TOLERANCE
        self._results = list(self.geometry_data.distanceResults)  # keep references: iterating costs ~5 us
        self._pair_body = np.array(pair_body, dtype=np.intp)
        self._pair_obstacle = np.array(pair_obstacle, dtype=np.intp)
        self._one_per_body = len(set(zip(pair_body, pair_obstacle))) == len(pair_body)
        #: Number of single pair distance queries answered so far.
        self.queries = 0

    @property
    def pair_count(self) -> int:
        """Number of (geometry, obstacle) pairs queried per configuration."""
        return len(self._results)

    def distances(self, q: ArrayLike) -> FloatArray:
        """Signed distances ``(n, len(bodies), n_obstacles)`` in metres for configurations ``q`` (n, 2).

        For an arm, ``q`` holds joint angles in radians; for a point, tip positions in metres.
        """
        import pinocchio as pin

        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        n = configurations.shape[0]
        model, data, geometry, geometry_data, results = self.model, self.data, self.geometry_model, self.geometry_data, self._results
        if results:
            # Reading a DistanceResult through the bindings costs more than a sphere-capsule query:
            # keep the loop as lean as Python allows (bound names, one list per row, one array).
            compute, read = pin.computeDistances, type(results[0]).min_distance.fget
            rows: list[list[float]] = []
            append = rows.append
            for configuration in configurations:
                compute(model, data, geometry, geometry_data, configuration)
                append(list(map(read, results)))
            pairs = np.array(rows, dtype=float)
        else:
            pairs = np.empty((n, 0))
        self.queries += n * len(results)
        out = np.full((n, len(self.bodies), len(self.obstacles)), np.inf)
        if self._one_per_body:
            out[:, self._pair_body, self._pair_obstacle] = pairs
        else:
            for p, (b, o) in enumerate(zip(self._pair_body, self._pair_obstacle)):
                out[:, b, o] = np.minimum(out[:, b, o], pairs[:, p])
        return out

    def configurations(self, points: ArrayLike, elbow: int | None, times: ArrayLike | None = None) -> FloatArray | None:
        """Joint angles for tip ``points`` with one elbow sign (None for a point end-effector).

        Raises:
            UnreachableError: see :meth:`Arm.inverse_kinematics`.
        """
        if self.arm is None:
            return None
        if elbow is None:
            raise ArmPlanError("an arm needs an elbow sign, +1 or -1")
        if times is None:
            return self.arm.inverse_kinematics(points, elbow)
        # IK unwraps angles along the sequence: give it the points in time order.
        t = np.asarray(times, dtype=float).reshape(-1)
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        order = np.argsort(t, kind="stable")
        q = np.empty_like(p)
        q[order] = self.arm.inverse_kinematics(p[order], elbow, t[order])
        return q

    def at_points(
        self, points: ArrayLike, elbow: int | None = None, times: ArrayLike | None = None
    ) -> tuple[FloatArray | None, FloatArray]:
        """Joint angles (None for a point) and signed distances ``(n, bodies, obstacles)`` with the
        tip at ``points`` (n, 2), metres; ``times`` (seconds) order the IK and name failures.

        Raises:
            UnreachableError: see :meth:`Arm.inverse_kinematics`.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        q = self.configurations(p, elbow, times)
        return q, self.distances(p if q is None else q)

    def profile_at(self, times: ArrayLike, points: ArrayLike, elbow: int | None = None) -> ClearanceProfile:
        """Clearance profile of the tip passing through ``points`` (n, 2) at ``times`` (n,) seconds."""
        t = np.array(times, dtype=float).reshape(-1)  # copies: the profile freezes its own arrays
        p = np.array(points, dtype=float).reshape(-1, 2)
        q, clearances = self.at_points(p, elbow, t)
        for array in (t, p, clearances) + (() if q is None else (q,)):
            array.setflags(write=False)
        return ClearanceProfile(t, p, q, self.bodies, clearances, elbow if self.arm is not None else None)

    def profile(self, trajectory: Trajectory, dt: float = 1e-3, elbow: int | None = None) -> ClearanceProfile:
        """Clearance profile of a trajectory sampled every ``dt`` seconds (its end included)."""
        times = trajectory.sample_times(dt)
        return self.profile_at(times, trajectory.position(times), elbow)
