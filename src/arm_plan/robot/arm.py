"""The planar arm: a URDF of 2 to 8 revolute joints loaded into Pinocchio; its bodies, FK, Jacobian, IK.

The arm is whatever the URDF says: the base's place and heading (joint1's origin: any x, y, yaw and
height), link lengths, joint limits, inertias and every collision geometry of every link, the base
link included, are read from the Pinocchio model, never hard-coded. What the planar model needs is
enforced, one line naming the element (:mod:`arm_plan.robot.urdf_files` checks the XML first): a
serial chain of 2 to :data:`MAX_JOINTS` revolute joints (each joint a child of the one before; no
prismatic, continuous or floating joint, no second branch), all turning about a vertical axis (+z
or -z: heights are free, a tilted axis is refused because the arm would leave the plane), links of
non-zero length in the plane, a tip frame moving with the last joint, and collision shapes whose
shadow on z = 0 is measured exactly (:mod:`arm_plan.robot.shadows`).

Geometry (world frame, the plane z = 0, angles counterclockwise about +z, metres and radians):
:mod:`arm_plan.robot.planar`. For two joints, with :math:`b` the first joint's axis,
:math:`\\varphi_1, \\varphi_2` the directions of the two links at :math:`q = 0`, :math:`s_1, s_2 = \\pm 1`
the joints' axis directions (+1 for +z) and :math:`u(\\theta) = (\\cos\\theta, \\sin\\theta)`:

.. math::

    a_1 = s_1 q_1 + \\varphi_1, \\quad a_2 = s_1 q_1 + s_2 q_2 + \\varphi_2, \\qquad
    e(q) = b + L_1 u(a_1), \\quad p(q) = e(q) + L_2 u(a_2).

The relative elbow angle is :math:`\\theta_2 = a_2 - a_1`; the *elbow sign* is the sign of
:math:`\\theta_2` (for an arm straight along x at q = 0 with joints about +z, the sign of
:math:`q_2`). Inverse kinematics, for the distance :math:`r = |p - b|`:

.. math::

    \\cos\\theta_2 = \\frac{r^2 - L_1^2 - L_2^2}{2 L_1 L_2}, \\quad
    \\theta_2 = s \\arccos(\\cdot), \\quad
    a_1 = \\operatorname{atan2}(p - b) - \\operatorname{atan2}(L_2 \\sin\\theta_2, L_1 + L_2\\cos\\theta_2).

The tip Jacobian's determinant is :math:`\\pm L_1 L_2 \\sin\\theta_2`: zero when the arm is fully
stretched (:math:`r = L_1 + L_2`) or folded (:math:`r = |L_1 - L_2|`).

For N >= 3 joints the same two-link solve places links 1 and 2 on the *wrist* (joint 3's axis),
given the absolute directions of links 3..N (the free directions,
:func:`arm_plan.robot.planar.two_link`); the elbow sign is then that of links 1 and 2.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from arm_plan.errors import RobotError
from arm_plan.robot.bodies import Body, link_of, read_bodies
from arm_plan.robot.ik import SINGULAR_TOLERANCE, InverseKinematics
from arm_plan.robot.planar import Planar, joint_rates
from arm_plan.robot.urdf_files import MAX_REVOLUTE, bundled_urdfs, check_urdf, load_models, resolve_urdf
from arm_plan.types import ElbowSign, FloatArray

__all__ = ["MAX_JOINTS", "SINGULAR_TOLERANCE", "Arm", "Body", "ElbowSign", "bundled_urdfs", "resolve_urdf"]


#: Joint axes within this angle (radians) of +z or -z count as vertical: the planar model then
#: differs from Pinocchio's URDF kinematics by at most about L * angle**2 / 2 (4.5e-10 m for 9 m).
JOINT_AXIS_TOLERANCE = 1e-5
#: Links shorter than this in the plane (metres) are refused.
MIN_LINK_LENGTH = 1e-9
#: The most joints an arm may have.
MAX_JOINTS = MAX_REVOLUTE
_REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
_KIND = {"JointModelRUBX": "continuous", "JointModelRUBY": "continuous", "JointModelRUBZ": "continuous"}


class Arm:
    """A planar serial arm of 2 to 8 revolute joints about vertical axes, loaded from a URDF.

    Args:
        urdf: path to a URDF file, or the name of a bundled one (see :func:`bundled_urdfs`).
        tip_frame: name of the end-effector frame.

    Raises:
        RobotError: missing file, not XML, not a chain of 2 to 8 revolute joints about a vertical
            axis, a zero length link, no tip frame on the last link, or a collision shape that is
            not measured exactly. The message is one line naming the element.
    """

    def __init__(self, urdf: str | Path = "two_link", tip_frame: str = "tip"):
        import pinocchio as pin

        path = resolve_urdf(urdf)
        self.urdf_path = path
        summary = check_urdf(path)
        model, collision_model, visual_model = load_models(path)
        self.model = model
        self.data = model.createData()
        self.collision_model = collision_model
        self.visual_model = visual_model
        self._check_joints()
        n = model.nq
        if not model.existFrame(tip_frame):
            frames = ", ".join(f.name for f in model.frames if f.name != "universe")
            raise RobotError(f"{path}: no frame {tip_frame!r}; the frames are {frames}")
        self.tip_frame = tip_frame
        self.tip_frame_id = model.getFrameId(tip_frame)
        if model.frames[self.tip_frame_id].parentJoint != n:
            raise RobotError(f"{path}: the tip frame {tip_frame!r} must move with the last joint, {model.names[n]!r}")
        pin.framesForwardKinematics(model, self.data, np.zeros(n))
        self._planar = self._read_planar()
        axes = [self._planar.axes[k] for k in range(n)]
        self.collision_bodies: tuple[Body, ...] = read_bodies(model, collision_model, summary.collision_names, axes, self._label())
        self.link_names: tuple[str, ...] = tuple(self._link_of(j) for j in range(1, n + 1))
        self.link_radii: tuple[float, ...] = tuple(self._radius_of(j) for j in range(1, n + 1))
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        for j in range(n):
            if not (np.isfinite(self.lower[j]) and np.isfinite(self.upper[j]) and self.lower[j] < self.upper[j]):
                raise RobotError(
                    f"{path}: joint {model.names[j + 1]!r} limits [{self.lower[j]:g}, {self.upper[j]:g}] rad must be finite "
                    "with lower < upper"
                )

        def positive(values: Any) -> FloatArray:
            array = np.array(values, dtype=float)
            return np.where(np.isfinite(array) & (array > 0), array, np.nan)

        self._ik = InverseKinematics(self._planar, self.lower, self.upper, self.joint_names)

        #: Joint speed limits in rad/s from the URDF's ``<limit velocity>`` (NaN when absent or 0).
        self.velocity_limit = positive(model.velocityLimit)
        #: Joint torque limits in N m from the URDF's ``<limit effort>`` (NaN when absent or 0).
        self.effort_limit = positive(model.effortLimit)

    # -- loading checks -------------------------------------------------------------------------
    def _check_joints(self) -> None:
        model = self.model
        names = [model.names[j] for j in range(1, model.njoints)]
        kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
        revolute = (*_REVOLUTE, "JointModelRevoluteUnaligned")
        count = model.njoints - 1
        if not 2 <= count <= MAX_JOINTS or model.nq != count or any(k not in revolute for k in kinds):
            found = ", ".join(f"{n} ({_KIND.get(k, k)})" for n, k in zip(names, kinds, strict=True)) or "none"
            raise RobotError(f"{self._label()}: need a chain of 2 to {MAX_JOINTS} revolute joints about z; found {found}")
        for j in range(2, model.njoints):
            if model.parents[j] != j - 1:
                raise RobotError(
                    f"{self._label()}: joint {names[j - 1]!r} must be a child of joint {names[j - 2]!r}: the arm must be one serial "
                    f"chain, not a tree (it is a child of {model.names[model.parents[j]]!r})"
                )

    def _label(self) -> str:
        return str(self.urdf_path)

    def _joint_axis(self, j: int) -> FloatArray:
        joint = self.model.joints[j]
        if joint.shortname() in _REVOLUTE:
            return np.array(_REVOLUTE[joint.shortname()])
        return np.asarray(joint.extract().axis, dtype=float)

    def _read_planar(self) -> Planar:
        n = self.model.nq
        signs = []
        for j in range(1, n + 1):
            axis = self.data.oMi[j].rotation @ self._joint_axis(j)
            axis = axis / np.linalg.norm(axis)
            if math.hypot(axis[0], axis[1]) > math.sin(JOINT_AXIS_TOLERANCE):
                raise RobotError(
                    f"{self._label()}: joint {self.model.names[j]!r} turns about {np.round(axis, 6).tolist()} in the world at "
                    "q = 0, not about +z or -z: the arm would leave the plane"
                )
            signs.append(1 if axis[2] > 0 else -1)
        points = [self.data.oMi[j].translation[:2].copy() for j in range(1, n + 1)]
        points.append(self.data.oMf[self.tip_frame_id].translation[:2].copy())
        lengths = [float(np.hypot(*(points[k + 1] - points[k]))) for k in range(n)]
        names = self.model.names
        for k, length in enumerate(lengths):
            if length > MIN_LINK_LENGTH:
                continue
            if k + 1 < n:
                raise RobotError(
                    f"{self._label()}: joint {names[k + 2]!r} lies on joint {names[k + 1]!r}'s axis: link {self._link_of(k + 1)!r} "
                    f"has length {length:g} m in the plane, it must be > 0"
                )
            raise RobotError(
                f"{self._label()}: the tip frame {self.tip_frame!r} lies on joint {names[n]!r}'s axis: link "
                f"{self._link_of(n)!r} has length {length:g} m in the plane, it must be > 0"
            )
        offsets = tuple(math.atan2(points[k + 1][1] - points[k][1], points[k + 1][0] - points[k][0]) for k in range(n))
        return Planar(axes=np.array(points[:n]), lengths=tuple(lengths), offsets=offsets, signs=tuple(signs))

    def _link_of(self, joint: int) -> str:
        return link_of(self.model, joint)

    def _radius_of(self, joint: int) -> float:
        radii = [b.shadow.radius for b in self.collision_bodies if b.joint == joint and b.link == self._link_of(joint)]
        return max(radii, default=0.0)

    # -- constants -------------------------------------------------------------------------------
    @property
    def dof(self) -> int:
        """Number of joints N (2 to :data:`MAX_JOINTS`)."""
        return self._planar.dof

    @property
    def planar(self) -> Planar:
        """The planar constants (:class:`arm_plan.robot.planar.Planar`)."""
        return self._planar

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF's joint names in chain order."""
        return tuple(str(self.model.names[j]) for j in range(1, self.dof + 1))

    @property
    def base(self) -> FloatArray:
        """World position ``(x, y)`` of the first joint's axis, metres."""
        return self._planar.base.copy()

    @property
    def link_lengths(self) -> tuple[float, ...]:
        """``(L1, ..., LN)`` in metres: each joint axis to the next, the last to the tip (in the plane)."""
        return self._planar.lengths

    @property
    def two_link(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((L1, L2), (phi1, phi2))`` of a two-joint arm, for the closed forms that hold for two
        joints only (the two-joint certificate's bounds, the configuration-space grid, the
        closed-form dynamics).

        Raises:
            RobotError: the arm has more than two joints.
        """
        if self.dof != 2:
            raise RobotError(f"{self._label()}: this closed form is for two joints, the arm has {self.dof}")
        (l1, l2), (p1, p2) = self._planar.lengths, self._planar.offsets
        return (l1, l2), (p1, p2)

    @property
    def link_offsets(self) -> tuple[float, ...]:
        """``(phi1, ..., phiN)`` radians: the directions of the links in the world at q = 0."""
        return self._planar.offsets

    @property
    def axis_signs(self) -> tuple[int, ...]:
        """``(s1, ..., sN)``: +1 for a joint turning about +z, -1 about -z."""
        return self._planar.signs

    @property
    def reach(self) -> float:
        """Largest distance from the base the tip can reach, ``L1 + ... + LN`` metres."""
        return sum(self._planar.lengths)

    @property
    def min_reach(self) -> float:
        """Smallest distance from the base the tip can reach: ``|L1 - L2|`` for two joints, else
        ``max(0, 2 max L - sum L)`` metres (joint limits ignored)."""
        lengths = self._planar.lengths
        if self.dof == 2:
            return abs(lengths[0] - lengths[1])
        return max(0.0, 2 * max(lengths) - sum(lengths))

    def __repr__(self) -> str:
        lengths = ", ".join(f"L{k + 1}={v:g} m" for k, v in enumerate(self.link_lengths))
        return f"Arm({str(self.urdf_path)!r}, {lengths}, bodies={[b.name for b in self.collision_bodies]})"

    # -- kinematics ------------------------------------------------------------------------------
    def _angles(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Absolute directions of link 1 and link 2 in radians."""
        p1, p2 = self._planar.offsets[:2]
        s1, s2 = self._planar.signs[:2]
        return s1 * q[..., 0] + p1, s1 * q[..., 0] + s2 * q[..., 1] + p2

    def elbow_sign_of(self, q: ArrayLike) -> NDArray[np.int_]:
        """Elbow sign (+1, -1; 0 when straight) of links 1 and 2 in configurations ``q`` (..., N)."""
        a1, a2 = self._angles(np.asarray(q, dtype=float))
        return np.sign(np.sin(a2 - a1)).astype(int)

    def positions(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Joint 2's axis (the elbow) and the tip in metres, each ``(..., 2)``, for joint angles ``q``
        (..., N) in radians. Vectorised closed form; :meth:`forward_kinematics` gives the same
        through Pinocchio; :meth:`joint_positions` gives every joint."""
        q = np.asarray(q, dtype=float)
        if self.dof != 2:
            points = self._planar.joint_positions(q)
            return points[..., 1, :], points[..., -1, :]
        a1, a2 = self._angles(q)
        l1, l2 = self._planar.lengths
        elbow = self._planar.base + l1 * np.stack([np.cos(a1), np.sin(a1)], axis=-1)
        tip = elbow + l2 * np.stack([np.cos(a2), np.sin(a2)], axis=-1)
        return elbow, tip

    def joint_positions(self, q: ArrayLike) -> FloatArray:
        """``(..., N + 1, 2)``: the axes of joints 1..N, then the tip, metres, for ``q`` (..., N)."""
        q = np.asarray(q, dtype=float)
        if self.dof == 2:
            elbow, tip = self.positions(q)
            return np.stack([np.broadcast_to(self._planar.base, elbow.shape), elbow, tip], axis=-2)
        return self._planar.joint_positions(q)

    def link_angles(self, q: ArrayLike) -> FloatArray:
        """``(..., N)`` absolute link directions in the world plane, radians (the last is the
        ``orientation`` of a waypoint)."""
        return self._planar.angles(np.asarray(q, dtype=float))

    def free_directions(self, q: ArrayLike) -> FloatArray:
        """``(..., N - 2)`` the free directions (links 3..N, radians) of configurations ``q``."""
        return self.link_angles(q)[..., 2:]

    def forward_kinematics(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Joint 2's axis and the tip ``(x, y)`` in metres for one configuration, through Pinocchio."""
        import pinocchio as pin

        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMi[2].translation[:2].copy(), self.data.oMf[self.tip_frame_id].translation[:2].copy()

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """The 2 x N tip Jacobian ``d(x, y)/dq`` (metres per radian) from Pinocchio, world-aligned."""
        import pinocchio as pin

        frame_jacobian = pin.computeFrameJacobian(
            self.model, self.data, np.asarray(q, dtype=float), self.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.array(frame_jacobian[:2, :], dtype=float)

    def jacobians(self, q: ArrayLike) -> FloatArray:
        """Tip Jacobians ``(..., 2, N)`` for many configurations, closed form (equal to :meth:`jacobian`)."""
        if self.dof != 2:
            return self._planar.jacobians(np.asarray(q, dtype=float))
        a1, a2 = self._angles(np.asarray(q, dtype=float))
        l1, l2 = self._planar.lengths
        s1, s2 = self._planar.signs
        j = np.empty((*a1.shape, 2, 2))
        d2x, d2y = -l2 * np.sin(a2), l2 * np.cos(a2)
        j[..., 0, 1], j[..., 1, 1] = s2 * d2x, s2 * d2y
        j[..., 0, 0] = s1 * (-l1 * np.sin(a1) + d2x)
        j[..., 1, 0] = s1 * (l1 * np.cos(a1) + d2y)
        return j

    def joint_velocities(self, q: ArrayLike, tip_velocity: ArrayLike) -> FloatArray:
        """Joint speeds ``q̇ = J⁻¹ ẋ`` in rad/s for tip velocities ``ẋ`` in m/s, both ``(..., 2)``
        (two joints; see :meth:`joint_motion` for more)."""
        if self.dof != 2:
            raise RobotError(f"joint_velocities needs two joints, this arm has {self.dof}: use joint_motion (free directions' rates)")
        return np.linalg.solve(self.jacobians(q), np.asarray(tip_velocity, dtype=float)[..., np.newaxis])[..., 0]

    def joint_motion(
        self, q: ArrayLike, velocity: ArrayLike, acceleration: ArrayLike, free_rate: ArrayLike, free_acceleration: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Joint speeds (rad/s) and accelerations (rad/s²), each ``(n, N)``, at configurations ``q``
        (n, N) of a motion whose tip has ``velocity`` (m/s) and ``acceleration`` (m/s²), ``(n, 2)``,
        and whose free directions (links 3..N) have rates ``free_rate`` (rad/s) and
        ``free_acceleration`` (rad/s²), ``(n, N - 2)`` (:func:`arm_plan.robot.planar.joint_rates`)."""
        n = self.dof - 2
        count = np.asarray(q, dtype=float).reshape(-1, self.dof).shape[0]

        def rows(value: ArrayLike, width: int) -> FloatArray:
            return np.asarray(value, dtype=float).reshape(count, width)  # (count: a width of 0 for two joints)

        return joint_rates(
            self._planar,
            rows(q, self.dof),
            rows(velocity, 2),
            rows(acceleration, 2),
            rows(free_rate, n),
            rows(free_acceleration, n),
        )

    def inverse_kinematics(
        self,
        points: ArrayLike,
        elbow: int,
        times: ArrayLike | None = None,
        continuous: bool | None = None,
        free: ArrayLike | None = None,
    ) -> FloatArray:
        """Joint angles ``(n, N)`` in radians putting the tip at ``points`` ``(n, 2)`` (metres).

        One elbow sign (of links 1 and 2) is held for every point. For N >= 3 joints ``free``
        gives the absolute directions of links 3..N at each point (radians, ``(n, N - 2)``);
        links 1 and 2 then reach the wrist (:mod:`arm_plan.robot.planar`). Two ways to choose among the whole turns:

        - a time series (``continuous=True``; the default when ``times`` are given): the angles
          are unwrapped along the points in time order (``times`` sorted, or the given order), so
          the joint path is continuous, then the whole path is shifted by the fewest whole turns
          into the joint limits;
        - unordered points (the default without ``times``): each point on its own, its angles in
          [-pi, pi) if the limits allow, else shifted by the fewest whole turns into them.

        Args:
            points: tip positions in metres, ``(n, 2)`` or ``(2,)``.
            elbow: +1 or -1, the sign of the relative elbow angle.
            times: optional times in seconds of the points: the time order, and error messages.
            continuous: whether the points are a time series; None = ``times is not None``.
            free: ``(n, N - 2)`` free directions, radians; required for N >= 3, refused for 2.

        Raises:
            RobotError: ``free`` missing, given for two joints, or of the wrong shape.
            UnreachableError: a point (for N >= 3: its wrist) out of reach, within 1e-9 m of the singular boundary
                (fully stretched or folded), or whose angles leave the URDF's joint limits. The
                message names the time (or index) and the point.
        """
        return self._ik.solve(points, elbow, times, continuous, free)
