"""The (moving body, obstacle) pairs of a clearance engine as a Pinocchio geometry model.

The model is the arm's *planar* kinematics, not the URDF's: N joints about +z placed in z = 0 at
the arm's joint axes (base, elbow, ...), turning by ``s_j q_j`` (``s_j`` = +1 or -1, the URDF joint's axis
direction), so the bodies' coal shapes (:func:`arm_plan.robot.shadows.equivalent_shape`) stay in z = 0
whatever heights and frames the URDF uses. Obstacles are the coal shapes of
:func:`arm_plan.clearance.shapes.obstacle_shape` (spheres centred in z = 0, prisms symmetric about it).

A call from Python costs more than the distances themselves, so a model may hold ``copies``
independent copies of the chain and its bodies: one ``pin.computeDistances`` call then answers
``copies`` configurations (the configuration vector is theirs, concatenated).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from arm_plan.robot.arm import Arm, Body
from arm_plan.robot.shadows import equivalent_shape
from arm_plan.types import FloatArray

__all__ = ["PairModel"]


def _pose(angle: float, x: float, y: float) -> Any:
    import pinocchio as pin

    c, s = math.cos(angle), math.sin(angle)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, 0.0]))


class PairModel:
    """Moving bodies x obstacles, ``copies`` configurations per ``pin.computeDistances`` call.

    Args:
        arm: the arm (its planar constants place the joints).
        bodies: ``(index, body)`` of every body moving with a joint; ``index`` is the engine's.
        obstacles: ``(geometry, rotation, translation)`` of every obstacle: a coal shape and its
            world placement (3 x 3, (3,) metres), see :func:`arm_plan.clearance.shapes.obstacle_shape`.
        gjk_tolerance: of every distance request.
        copies: configurations per call.

    Attributes:
        pair_body, pair_obstacle: ``(pairs,)`` the engine's body index and the obstacle index of
            each pair of one copy, in the order of :meth:`all`'s columns.
    """

    def __init__(
        self,
        arm: Arm,
        bodies: Sequence[tuple[int, Body]],
        obstacles: Sequence[tuple[Any, FloatArray, FloatArray]],
        gjk_tolerance: float,
        copies: int = 1,
    ):
        import pinocchio as pin

        phi, lengths, base = arm.link_offsets, arm.link_lengths, arm.base
        axes = [np.asarray(base, dtype=float)]
        for k in range(1, arm.dof):  # the axes at q = 0, as the two-joint model always placed them
            axes.append(axes[-1] + lengths[k - 1] * np.array([math.cos(phi[k - 1]), math.sin(phi[k - 1])]))
        at_zero = {k + 1: _pose(phi[k], axes[k][0], axes[k][1]) for k in range(arm.dof)}  # joint poses at q = 0
        model = pin.Model()
        geometry = pin.GeometryModel()
        shapes = [(equivalent_shape(body.shadow), body) for _, body in bodies]
        for copy in range(copies):
            joints = [model.addJoint(0, pin.JointModelRZ(), _pose(phi[0], base[0], base[1]), f"joint1_{copy}")]
            for k in range(1, arm.dof):
                joints.append(
                    model.addJoint(joints[-1], pin.JointModelRZ(), _pose(phi[k] - phi[k - 1], lengths[k - 1], 0.0), f"joint{k + 1}_{copy}")
                )
            for (shape, rotation, translation), body in shapes:
                placement = at_zero[body.joint].actInv(pin.SE3(rotation, translation))
                geometry.addGeometryObject(pin.GeometryObject(f"{body.name}_{copy}", joints[body.joint - 1], placement, shape))
        moving = geometry.ngeoms
        spheres = [
            geometry.addGeometryObject(pin.GeometryObject(f"obstacle_{k}", 0, pin.SE3(rotation, translation), shape))
            for k, (shape, rotation, translation) in enumerate(obstacles)
        ]
        for g in range(moving):
            for o in spheres:
                geometry.addCollisionPair(pin.CollisionPair(g, o))
        self.copies = copies
        self.dof = arm.dof
        self.model = model
        self.data = model.createData()
        self.geometry_model = geometry
        self.geometry_data = pin.GeometryData(geometry)
        for request in self.geometry_data.distanceRequests:
            request.gjk_tolerance = gjk_tolerance
        self._results = list(self.geometry_data.distanceResults)  # keep references: iterating costs ~5 us
        self.pair_body = np.repeat(np.array([index for index, _ in bodies], dtype=np.intp), len(obstacles))
        self.pair_obstacle = np.tile(np.arange(len(obstacles), dtype=np.intp), len(bodies))

    def all(self, configurations: FloatArray) -> FloatArray:
        """``(m, pairs)`` signed distances, metres, for planar configurations ``(m, N)`` (``s_j q_j``,
        radians), ``m`` a multiple of ``copies``."""
        import pinocchio as pin

        results = self._results
        m = configurations.shape[0]
        if not results or m == 0:
            return np.empty((m, self.pair_body.size))
        # Reading a DistanceResult through the bindings costs more than a sphere-capsule query:
        # one flat list for every call, bound names, one array at the end.
        compute, read = pin.computeDistances, type(results[0]).min_distance.fget
        model, data, geometry, geometry_data = self.model, self.data, self.geometry_model, self.geometry_data
        flat: list[float] = []
        extend = flat.extend
        for batch in np.ascontiguousarray(configurations).reshape(m // self.copies, self.dof * self.copies):
            compute(model, data, geometry, geometry_data, batch)
            extend(map(read, results))
        return np.array(flat, dtype=float).reshape(m, self.pair_body.size)

    def smallest(self, configurations: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        """The closest pair's index and signed distance (metres) at each planar configuration
        ``(m, N)``: ``pin.computeDistances`` returns the index, one result is read (one copy only)."""
        import pinocchio as pin

        if self.copies != 1:
            raise ValueError("smallest() needs a model with one copy")
        results = self._results
        compute, read = pin.computeDistances, type(results[0]).min_distance.fget
        model, data, geometry, geometry_data = self.model, self.data, self.geometry_model, self.geometry_data
        index: list[int] = []
        values: list[float] = []
        for configuration in configurations:
            pair = compute(model, data, geometry, geometry_data, configuration)
            index.append(pair)
            values.append(read(results[pair]))
        return np.array(index, dtype=np.intp), np.array(values, dtype=float)
