"""The (moving body, obstacle) pairs of a clearance engine as a Pinocchio geometry model.

The model is the arm's *planar* kinematics, not the URDF's: N joints about +z placed in z = 0 at
the arm's joint axes (base, elbow, ...), turning by ``s_j q_j`` (``s_j`` = +1 or -1, the URDF joint's axis
direction), so the bodies' coal shapes (:func:`arm_plan.robot.shadows.equivalent_shape`) stay in z = 0
whatever heights and frames the URDF uses. Obstacles are the coal shapes of
:func:`arm_plan.clearance.shapes.obstacle_shape` (spheres centred in z = 0, prisms symmetric about it).

A call from Python costs more than the distances themselves, so a model may hold ``copies``
independent copies of the chain and its bodies: one ``pin.computeDistances`` call then answers
``copies`` configurations (the configuration vector is theirs, concatenated).

Reading the answers back costs as much again through the bindings (about 0.15 us per
``DistanceResult.min_distance``, coal 3.0.3), and neither Pinocchio nor coal returns every distance
at once. But ``GeometryData.distanceResults`` is one C++ vector, and coal hands out each result's
``normal`` as a NumPy view into it: the model reads every ``min_distance`` through one strided view
of that vector (:func:`_min_distance_view`), found and checked when the model is built (each
result's own value written through the bindings is read back through the view, bit for bit).
Where that check fails (another coal's layout) the model reads the results one by one, the same
floats.
"""

from __future__ import annotations

import ctypes
import itertools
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


def _min_distance_view(results: Sequence[Any]) -> FloatArray | None:
    """A read-only view of every result's ``min_distance`` (metres) in place, or None.

    coal 3.0 lays a ``DistanceResult`` out as ``..., min_distance, normal, ...`` (one double, then
    the normal's three), and ``results`` are the elements of one ``std::vector``: the view starts
    one double before the first result's normal and steps by the distance between two results'
    normals. It is kept only if the results are evenly spaced and sentinel values written into each
    ``min_distance`` through the bindings read back through the view exactly (every element's
    address is checked, not assumed); the results' values are restored afterwards.
    """
    if len(results) < 2:
        return None  # one result: no stride to check it by (reading it costs one call anyway)
    normals = [result.normal for result in results]
    if any(normal.flags.owndata for normal in normals):
        return None  # copies, not views into the vector
    addresses = [int(normal.__array_interface__["data"][0]) for normal in normals]
    stride = addresses[1] - addresses[0]
    if stride <= 0 or any(b - a != stride for a, b in itertools.pairwise(addresses)):
        return None
    size = ctypes.sizeof(ctypes.c_double)
    memory = (ctypes.c_char * (stride * (len(results) - 1) + size)).from_address(addresses[0] - size)
    view: FloatArray = np.ndarray((len(results),), dtype=float, buffer=memoryview(memory), strides=(stride,))
    saved = [result.min_distance for result in results]
    sentinels = 1.0 + np.arange(len(results)) / 3.0  # distinct values
    for result, value in zip(results, sentinels, strict=True):
        result.min_distance = float(value)
    matches = bool(np.array_equal(view, sentinels))
    for result, value in zip(results, saved, strict=True):
        result.min_distance = value
    if not matches:
        return None
    view.setflags(write=False)
    return view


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
        #: Every result's ``min_distance`` in place (None: read one by one); valid while
        #: ``geometry_data`` lives, which this model holds (and neither pickles nor deep-copies:
        #: pin 4.1's GeometryData refuses both, so the view never comes apart from its vector).
        self._view = _min_distance_view(self._results)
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
        compute = pin.computeDistances
        model, data, geometry, geometry_data = self.model, self.data, self.geometry_model, self.geometry_data
        batches = np.ascontiguousarray(configurations).reshape(m // self.copies, self.dof * self.copies)
        view = self._view
        if view is not None:  # one copy of the vector's distances per call
            out = np.empty((batches.shape[0], len(results)))
            for row, batch in zip(out, batches, strict=True):
                compute(model, data, geometry, geometry_data, batch)
                row[:] = view
            return out.reshape(m, self.pair_body.size)
        # Reading a DistanceResult through the bindings costs more than a sphere-capsule query:
        # one flat list for every call, bound names, one array at the end.
        read = type(results[0]).min_distance.fget
        flat: list[float] = []
        extend = flat.extend
        for batch in batches:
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
