"""Exact signed clearances between the arm (or a point) and the obstacles, through coal.

Clearance is the signed distance in metres between a body and an obstacle, negative when they
overlap (the penetration depth). Obstacles are vertical cylinders, so a body's clearance is the
planar signed distance between its shadow (projection on z = 0) and the obstacle's circle.

Bodies are every collision geometry of every link of the URDF, the base link's included, and the
tip (a point). :mod:`arm_plan.robot.shadows` replaces each geometry at load time by a coal shape lying
in z = 0 that measures its shadow exactly; a circular obstacle is a coal **sphere** of the circle's
radius centred in z = 0, a polygon a box or convex prism symmetric about z = 0
(:func:`arm_plan.clearance.shapes.obstacle_shape`). The signed distance between such shapes equals the
planar one, penetration included. (A tall ``coal.Cylinder`` obstacle would go through GJK/EPA
for every shape, whose penetration depths are not exact: ``benchmarks/bodies.py`` measures it
for coal 3.0.3.) Bodies moving with a joint are answered per configuration by
``pin.computeDistances`` over one Pinocchio geometry model; the base's bodies are measured once;
the tip's ``|p - c| - R`` (a polygon's signed distance) is computed in closed form. Viewers still draw the URDF's shapes.

A trajectory is *clear* when its minimum clearance over the sampled times is greater than the
margin (default 0: touching counts as a collision, the report's "within or on" rule).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from arm_plan.clearance.broad_phase import BodyBalls, box_lower
from arm_plan.clearance.pinocchio_pairs import PairModel
from arm_plan.clearance.profile import ClearanceProfile, Worst, assert_clear
from arm_plan.clearance.shapes import obstacle_shape
from arm_plan.errors import ArmPlanError
from arm_plan.geometry.obstacles import Obstacle, Shape
from arm_plan.robot.arm import Arm
from arm_plan.robot.shadows import equivalent_shape
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = ["GJK_TOLERANCE", "TIP", "ClearanceEngine", "ClearanceProfile", "Minimum", "Worst", "assert_clear"]

#: GJK tolerance of every distance request (the default 1e-6 gives errors near 6e-6 m).
GJK_TOLERANCE = 1e-10
#: Name of the end-effector body in profiles and CSV columns.
TIP = "tip"
#: Configurations per ``pin.computeDistances`` call in :meth:`ClearanceEngine.distances`.
BATCH = 16
#: Up to this many obstacles, every obstacle's pairs are read through a batched model of
#: :data:`BATCH` copies. It saves about 1.5 us of call overhead per configuration but costs about
#: 0.35 ms per obstacle to build (coal 3.0.3, pin 4.1.0): with more obstacles each call has enough
#: pairs to amortise its overhead, and the one-copy model answers alone (the same floats).
BATCH_OBSTACLES = 8


class Minimum(NamedTuple):
    """The smallest clearance at each configuration, and of which pair.

    Attributes:
        clearance: ``(n,)`` signed distances in metres (``inf`` without obstacles).
        body: ``(n,)`` body indices into :attr:`ClearanceEngine.bodies`.
        obstacle: ``(n,)`` obstacle indices.
    """

    clearance: FloatArray
    body: NDArray[np.intp]
    obstacle: NDArray[np.intp]


def _enclosing_radius(obstacle: Shape) -> float:
    """Radius in metres of a circle about ``obstacle.center`` that holds the whole obstacle."""
    if isinstance(obstacle, Obstacle):
        return float(obstacle.radius)
    corners = np.asarray(obstacle.ccw, dtype=float)
    return float(np.max(np.hypot(corners[:, 0] - obstacle.center[0], corners[:, 1] - obstacle.center[1])))


class ClearanceEngine:
    """Distance queries of a point or an arm against the obstacles (circles and convex polygons).

    Bodies (see :mod:`arm_plan.robot.shadows` for why each is exact):

    - every collision geometry of the arm's URDF, the base link's included (:attr:`Arm.collision_bodies`),
      replaced at load time by a coal shape in z = 0 that measures its shadow exactly. The bodies
      moving with a joint are paired with every obstacle in one Pinocchio geometry model and
      ``pin.computeDistances`` answers them per configuration; the base's bodies do not move and
      are measured once, when the engine is built;
    - the tip, a point: its clearance ``|p - c| - R`` (a polygon's signed distance) is computed in
      closed form, vectorised.

    Args:
        obstacles: circles and convex polygons in the plane.
        arm: the arm, or None for a point end-effector (the tip alone, as in the report's Task 2).

    Attributes:
        bodies: body names, the URDF's (``<link>`` or ``<link>:<geometry>``, the base's first) then
            ``"tip"``.
        body_joints: per body, 0 fixed to the world, k moves with joint k (the tip: the last joint).
        levers: ``(len(bodies), N)`` metres: every point of body b moves at most
            ``sum_k levers[b, k] |w_k|`` m/s, w_k the absolute angular speed (rad/s) of link k in
            the plane (``[[0, 0]]`` for a point end-effector).
        queries: number of (body, obstacle) distances answered so far.
    """

    def __init__(self, obstacles: Sequence[Shape], arm: Arm | None = None):
        import coal

        self.obstacles = tuple(obstacles)
        self.arm = arm
        # The broad phase's discs: each obstacle's own circle, or a circle enclosing the polygon
        # (a lower bound on the distance to the disc is one on the distance to the polygon).
        self._centres = np.array([o.center for o in self.obstacles], dtype=float).reshape(-1, 2)
        self._radii = np.array([_enclosing_radius(o) for o in self.obstacles], dtype=float)
        self._is_polygon = np.array([not isinstance(o, Obstacle) for o in self.obstacles], dtype=bool)
        bodies = () if arm is None else arm.collision_bodies
        self.bodies: tuple[str, ...] = (*(b.name for b in bodies), TIP)
        dof = 2 if arm is None else arm.dof
        self.body_joints: tuple[int, ...] = (*(b.joint for b in bodies), dof)
        levers = [b.lever for b in bodies] + ([arm.link_lengths] if arm is not None else [(0.0, 0.0)])
        self.levers: FloatArray = np.array(levers, dtype=float).reshape(len(self.bodies), dof)
        self.levers.setflags(write=False)
        self._signs = np.ones(2) if arm is None else np.array(arm.axis_signs, dtype=float)
        # The base's bodies do not move: measured once.
        self._fixed = np.array([b for b, body in enumerate(bodies) if body.joint == 0], dtype=np.intp)
        self._fixed_values = np.empty((self._fixed.size, len(self.obstacles)))
        request = coal.DistanceRequest()
        request.gjk_tolerance = GJK_TOLERANCE
        result = coal.DistanceResult()
        self._shapes = [obstacle_shape(o) for o in self.obstacles]
        for row, b in enumerate(self._fixed):
            shape, rotation, translation = equivalent_shape(bodies[b].shadow)
            for k, (geometry, placement, position) in enumerate(self._shapes):
                result.clear()
                self._fixed_values[row, k] = coal.distance(
                    shape, coal.Transform3s(rotation, translation), geometry, coal.Transform3s(placement, position), request, result
                )
        moving = [(b, body) for b, body in enumerate(bodies) if body.joint != 0]
        self._single: PairModel | None = None
        self._batch: PairModel | None = None  # built when first needed
        self._moving_bodies = moving
        self._moving_index = np.array([b for b, _ in moving], dtype=np.intp)
        self._balls: BodyBalls | None = None  # the broad phase, built when first needed
        self._per_obstacle: dict[int, tuple[PairModel, PairModel | None]] = {}
        if arm is not None and moving and self._shapes:
            self._single = PairModel(arm, moving, self._shapes, GJK_TOLERANCE)
        #: Number of (body, obstacle) distances answered so far.
        self.queries = 0

    @property
    def pair_count(self) -> int:
        """Number of (body, obstacle) pairs answered per configuration."""
        return len(self.bodies) * len(self.obstacles)

    def _tip_clearances(self, tips: FloatArray, obstacles: NDArray[np.intp] | None = None) -> FloatArray:
        """``(n, obstacles)`` the tip's ``|p - c| - R`` (a polygon's signed distance) in metres for
        tip positions ``tips`` (n, 2), against every obstacle or the ``obstacles`` given (indices)."""
        chosen = np.arange(len(self.obstacles)) if obstacles is None else np.asarray(obstacles, dtype=np.intp)
        centres, radii = self._centres[chosen], self._radii[chosen]
        out: FloatArray = np.hypot(tips[:, 0, None] - centres[None, :, 0], tips[:, 1, None] - centres[None, :, 1]) - radii
        for column in np.flatnonzero(self._is_polygon[chosen]):  # their discs only enclose them
            out[:, column] = self.obstacles[int(chosen[column])].signed_distance(tips)
        return out

    def distances(self, q: ArrayLike) -> FloatArray:
        """Signed distances ``(n, len(bodies), n_obstacles)`` in metres for configurations ``q`` (n, N).

        For an arm of N joints, ``q`` holds joint angles in radians; for a point (N = 2), tip positions in metres.
        """
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        return self._distances(configurations, configurations if self.arm is None else self.arm.positions(configurations)[1])

    def _pairs(self, planar: FloatArray, obstacle: int | None = None) -> FloatArray:
        """``(n, pairs)`` exact distances (metres) of the moving pairs at planar configurations
        ``(n, 2)``: every obstacle's, or one ``obstacle``'s (columns: the moving bodies); full
        batches of :data:`BATCH` through the batched model (for every obstacle's only up to
        :data:`BATCH_OBSTACLES` obstacles), the rest one by one."""
        assert self.arm is not None and self._single is not None
        n = planar.shape[0]
        if obstacle is None:
            single, batch = self._single, self._batch
        else:
            single, batch = self._per_obstacle.get(obstacle) or (self._obstacle_model(obstacle), None)
        full = n - n % BATCH if obstacle is not None or len(self._shapes) <= BATCH_OBSTACLES else 0
        pairs = np.empty((n, single.pair_body.size))
        if full:
            if batch is None:
                chosen = self._shapes if obstacle is None else [self._shapes[obstacle]]
                batch = PairModel(self.arm, self._moving_bodies, chosen, GJK_TOLERANCE, copies=BATCH)
                if obstacle is None:
                    self._batch = batch
                else:
                    self._per_obstacle[obstacle] = (single, batch)
            pairs[:full] = batch.all(planar[:full])
        pairs[full:] = single.all(planar[full:])
        return pairs

    def _obstacle_model(self, obstacle: int) -> PairModel:
        """The single-copy model of the moving bodies against one obstacle (built once)."""
        assert self.arm is not None
        single = PairModel(self.arm, self._moving_bodies, [self._shapes[obstacle]], GJK_TOLERANCE)
        self._per_obstacle[obstacle] = (single, None)
        return single

    def _distances(self, configurations: FloatArray, tips: FloatArray, exact_below: float | None = None) -> FloatArray:
        """:meth:`distances` with the tip positions ``tips`` (n, 2) already known (metres); with
        ``exact_below``, the broad phase (:meth:`at_points`)."""
        if exact_below is not None:
            return self._near_distances(configurations, tips, exact_below)
        n = configurations.shape[0]
        out = np.empty((n, len(self.bodies), len(self.obstacles)))
        if self._single is not None and self.arm is not None:
            out[:, self._single.pair_body, self._single.pair_obstacle] = self._pairs(configurations * self._signs)
        if self._fixed.size:
            out[:, self._fixed, :] = self._fixed_values
        out[:, -1, :] = self._tip_clearances(tips)
        self.queries += n * self.pair_count
        return out

    def _near_distances(self, configurations: FloatArray, tips: FloatArray, exact_below: float) -> FloatArray:
        """:meth:`_distances` through the broad phase: first per obstacle over all ``n``
        configurations at once (the box of the tips, and of each moving body's ball centres), then,
        for the obstacles that box does not rule out, per configuration (the balls)."""
        n, count = configurations.shape[0], len(self.obstacles)
        out = np.empty((n, len(self.bodies), count))
        if n == 0:
            return out
        if self._fixed.size:
            out[:, self._fixed, :] = self._fixed_values
        tip_far = box_lower(tips.min(axis=0)[None], tips.max(axis=0)[None], np.zeros(1), np.zeros(1), self._centres, self._radii)[0]
        near_tip = np.flatnonzero(tip_far <= exact_below)
        out[:, -1, :] = tip_far
        out[:, -1, near_tip] = self._tip_clearances(tips, near_tip)
        computed = n * (self._fixed.size * count + near_tip.size)
        if self._single is not None and self.arm is not None:
            planar = configurations * self._signs
            if self._balls is None:
                self._balls = BodyBalls(self.arm, [body for _, body in self._moving_bodies], self._centres, self._radii)
            centres = self._balls.centres(planar)
            far = self._balls.box_lower(centres)  # (moving, obstacles)
            out[:, self._moving_index, :] = far
            near = np.flatnonzero((far <= exact_below).any(axis=0))
            lower = self._balls.bounds(centres, near).lower  # (n, moving, near)
            for k, obstacle in enumerate(near):
                rows = np.flatnonzero((lower[:, :, k] <= exact_below).any(axis=1))
                out[:, self._moving_index, obstacle] = lower[:, :, k]
                out[rows[:, None], self._moving_index[None, :], obstacle] = self._pairs(planar[rows], int(obstacle))
                computed += rows.size * self._moving_index.size
        self.queries += computed
        return out

    def minimum(self, q: ArrayLike) -> Minimum:
        """The smallest clearance at each configuration ``q`` (n, N) and its pair: equal to the
        minimum of :meth:`distances` at a fraction of its cost (``pin.computeDistances`` returns the
        closest pair's index, and only that result is read). Where :meth:`distances` goes through the
        batched model (up to :data:`BATCH_OBSTACLES` obstacles), reading every pair there costs less
        than a call per configuration (``PairModel`` reads a call's distances at once): that is done
        instead."""
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        n, count = configurations.shape[0], len(self.obstacles)
        tip_body = len(self.bodies) - 1
        if count == 0:
            return Minimum(np.full(n, np.inf), np.full(n, tip_body, dtype=np.intp), np.zeros(n, dtype=np.intp))
        if self._single is not None and len(self._shapes) <= BATCH_OBSTACLES and n >= BATCH:
            flat = self.distances(configurations).reshape(n, -1)  # counts the queries
            pair = np.argmin(flat, axis=1)
            return Minimum(flat[np.arange(n), pair], (pair // count).astype(np.intp), (pair % count).astype(np.intp))
        # Each part's first smallest pair, then the smallest of the parts, ties to the first pair in
        # the order of distances() (body-major, the tip last): the same pair as its argmin.
        tip = self._tip_clearances(configurations if self.arm is None else self.arm.positions(configurations)[1])
        obstacle = np.argmin(tip, axis=1).astype(np.intp)
        best = tip[np.arange(n), obstacle]
        body = np.full(n, tip_body, dtype=np.intp)

        def take(values: FloatArray, bodies: NDArray[np.intp], obstacles: NDArray[np.intp]) -> None:
            better = (values < best) | ((values == best) & (bodies * count + obstacles < body * count + obstacle))
            best[better], body[better], obstacle[better] = values[better], bodies[better], obstacles[better]

        if self._fixed.size:
            f = int(np.argmin(self._fixed_values))
            take(np.full(n, self._fixed_values.flat[f]), np.full(n, self._fixed[f // count]), np.full(n, f % count, dtype=np.intp))
        if self._single is not None:
            pairs, values = self._single.smallest(configurations * self._signs)
            take(values, self._single.pair_body[pairs], self._single.pair_obstacle[pairs])
        self.queries += n * self.pair_count
        return Minimum(best, body, obstacle)

    # The Pinocchio objects answering one configuration per call (benchmarks time them bare).
    @property
    def model(self) -> Any:
        """The planar Pinocchio model of the moving bodies' pairs (None without any)."""
        return None if self._single is None else self._single.model

    @property
    def data(self) -> Any:
        """Its data."""
        return None if self._single is None else self._single.data

    @property
    def geometry_model(self) -> Any:
        """Its geometry model: the moving bodies and the obstacles, every pair between them."""
        return None if self._single is None else self._single.geometry_model

    @property
    def geometry_data(self) -> Any:
        """Its geometry data."""
        return None if self._single is None else self._single.geometry_data

    def configurations(
        self, points: ArrayLike, elbow: int | None, times: ArrayLike | None = None, free: ArrayLike | None = None
    ) -> FloatArray | None:
        """Joint angles for tip ``points`` with one elbow sign (None for a point end-effector);
        ``free``: the directions of links 3..N at each point (radians, ``(n, N - 2)``) for an arm
        of 3 or more joints.

        Raises:
            UnreachableError: see :meth:`Arm.inverse_kinematics`.
        """
        if self.arm is None:
            return None
        if elbow is None:
            raise ArmPlanError("an arm needs an elbow sign, +1 or -1")
        # With times, IK unwraps the angles in time order (a continuous joint path); without, each
        # point is solved on its own.
        return self.arm.inverse_kinematics(points, elbow, times, None, free)

    def at_points(
        self,
        points: ArrayLike,
        elbow: int | None = None,
        times: ArrayLike | None = None,
        exact_below: float | None = None,
        free: ArrayLike | None = None,
    ) -> tuple[FloatArray | None, FloatArray]:
        """Joint angles (None for a point) and signed distances ``(n, bodies, obstacles)`` with the
        tip at ``points`` (n, 2), metres; ``times`` (seconds) order the IK and name failures;
        ``free`` (radians, ``(n, N - 2)``) for an arm of 3 or more joints.

        ``exact_below`` (metres) turns on the broad phase (:mod:`arm_plan.clearance.broad_phase`):
        a moving body's distance to an obstacle is computed only at the configurations where its
        bounding ball comes within ``exact_below`` of that obstacle; elsewhere the entry holds a
        lower bound, itself above ``exact_below``. So every entry at or below ``exact_below`` is
        the exact distance (the same float as without the broad phase), and so is each
        configuration's minimum and nearest pair whenever that minimum is at or below it. The tip
        and the fixed bodies are always exact. None: every entry exact.

        Raises:
            UnreachableError: see :meth:`Arm.inverse_kinematics`.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        q = self.configurations(p, elbow, times, free)
        return q, self._distances(p if q is None else q, p, exact_below)  # the tip is at the points (IK residual ~1e-15 m)

    def profile_at(self, times: ArrayLike, points: ArrayLike, elbow: int | None = None, free: ArrayLike | None = None) -> ClearanceProfile:
        """Clearance profile of the tip passing through ``points`` (n, 2) at ``times`` (n,) seconds
        (with the free directions ``free`` (n, N - 2), radians, for an arm of 3 or more joints)."""
        t = np.array(times, dtype=float).reshape(-1)  # copies: the profile freezes its own arrays
        p = np.array(points, dtype=float).reshape(-1, 2)
        q, clearances = self.at_points(p, elbow, t, free=free)
        for array in (t, p, clearances) + (() if q is None else (q,)):
            array.setflags(write=False)
        return ClearanceProfile(t, p, q, self.bodies, clearances, elbow if self.arm is not None else None)

    def profile(self, trajectory: Trajectory, dt: float = 1e-3, elbow: int | None = None) -> ClearanceProfile:
        """Clearance profile of a trajectory sampled every ``dt`` seconds (its end included)."""
        times = trajectory.sample_times(dt)
        return self.profile_at(times, trajectory.position(times), elbow)
