"""The planar two-link arm: a URDF loaded into Pinocchio, its bodies, forward kinematics, Jacobian, IK.

The arm is whatever the URDF says: the base's place and heading (joint1's origin: any x, y, yaw and
height), link lengths, joint limits, inertias and every collision geometry of every link, the base
link included, are read from the Pinocchio model, never hard-coded. What the planar model needs is
enforced, one line naming the element (:mod:`arm_plan.robot.urdf_files` checks the XML first): exactly two
revolute joints, joint2 a child of joint1, both turning about a vertical axis (+z or -z: heights
are free, a tilted axis is refused because the arm would leave the plane), links of non-zero
length in the plane, a tip frame moving with joint2, and collision shapes whose shadow on z = 0 is
measured exactly (:mod:`arm_plan.robot.shadows`).

Geometry (world frame, the plane z = 0, angles counterclockwise about +z, metres and radians). With
:math:`b` the first joint's axis, :math:`\\varphi_1, \\varphi_2` the directions of the two links at
:math:`q = 0`, :math:`s_1, s_2 = \\pm 1` the joints' axis directions (+1 for +z) and
:math:`u(\\theta) = (\\cos\\theta, \\sin\\theta)`:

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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from arm_plan.errors import RobotError, UnreachableError
from arm_plan.robot.bodies import Body, link_of, read_bodies
from arm_plan.robot.urdf_files import bundled_urdfs, check_urdf, load_models, resolve_urdf
from arm_plan.types import ElbowSign, FloatArray

__all__ = ["Arm", "Body", "ElbowSign", "bundled_urdfs", "resolve_urdf"]


#: Points closer than this to the workspace boundary (metres) count as the singularity.
SINGULAR_TOLERANCE = 1e-9
#: Joint axes within this angle (radians) of +z or -z count as vertical: the planar model then
#: differs from Pinocchio's URDF kinematics by at most about L * angle**2 / 2 (4.5e-10 m for 9 m).
JOINT_AXIS_TOLERANCE = 1e-5
#: Links shorter than this in the plane (metres) are refused.
MIN_LINK_LENGTH = 1e-9
_REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class _Planar:
    """Planar kinematic constants read off the model at q = 0."""

    base: FloatArray
    elbow: FloatArray
    lengths: tuple[float, float]
    offsets: tuple[float, float]  # link directions at q = 0, radians
    signs: tuple[int, int]  # +1: the joint turns about +z, -1: about -z


def _unwrap(q: FloatArray) -> FloatArray:
    """``q`` (n, 2) with whole turns added along axis 0 so that no step exceeds pi (like
    ``numpy.unwrap``, but only multiples of 2 pi are added to the given values)."""
    if q.shape[0] < 2:
        return q
    turns = np.zeros_like(q)
    np.cumsum(np.round(np.diff(q, axis=0) / (2 * math.pi)), axis=0, out=turns[1:])
    return np.asarray(q - 2 * math.pi * turns, dtype=float)


class Arm:
    """A planar arm with two revolute joints about vertical axes, loaded from a URDF.

    Args:
        urdf: path to a URDF file, or the name of a bundled one (see :func:`bundled_urdfs`).
        tip_frame: name of the end-effector frame.

    Raises:
        RobotError: missing file, not XML, not two revolute joints about a vertical axis, a zero
            length link, no tip frame on the second link, or a collision shape that is not
            measured exactly. The message is one line naming the element.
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
        if not model.existFrame(tip_frame):
            frames = ", ".join(f.name for f in model.frames if f.name != "universe")
            raise RobotError(f"{path}: no frame {tip_frame!r}; the frames are {frames}")
        self.tip_frame = tip_frame
        self.tip_frame_id = model.getFrameId(tip_frame)
        if model.frames[self.tip_frame_id].parentJoint != 2:
            raise RobotError(f"{path}: the tip frame {tip_frame!r} must move with joint {model.names[2]!r}")
        pin.framesForwardKinematics(model, self.data, np.zeros(2))
        self._planar = self._read_planar()
        self.collision_bodies: tuple[Body, ...] = read_bodies(
            model, collision_model, summary.collision_names, self._planar.base, self._planar.elbow, self._label()
        )
        self.link_names: tuple[str, str] = (self._link_of(1), self._link_of(2))
        self.link_radii: tuple[float, float] = (self._radius_of(1), self._radius_of(2))
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        for j in range(2):
            if not (np.isfinite(self.lower[j]) and np.isfinite(self.upper[j]) and self.lower[j] < self.upper[j]):
                raise RobotError(
                    f"{path}: joint {model.names[j + 1]!r} limits [{self.lower[j]:g}, {self.upper[j]:g}] rad must be finite "
                    "with lower < upper"
                )

        def positive(values: Any) -> FloatArray:
            array = np.array(values, dtype=float)
            return np.where(np.isfinite(array) & (array > 0), array, np.nan)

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
        if model.njoints - 1 != 2 or model.nq != 2 or any(k not in revolute for k in kinds):
            found = ", ".join(f"{n} ({k})" for n, k in zip(names, kinds, strict=True)) or "none"
            raise RobotError(f"{self._label()}: need exactly two revolute joints about z; found {found}")
        if model.parents[2] != 1:
            raise RobotError(f"{self._label()}: joint {names[1]!r} must be a child of joint {names[0]!r}")

    def _label(self) -> str:
        return str(self.urdf_path)

    def _joint_axis(self, j: int) -> FloatArray:
        joint = self.model.joints[j]
        if joint.shortname() in _REVOLUTE:
            return np.array(_REVOLUTE[joint.shortname()])
        return np.asarray(joint.extract().axis, dtype=float)

    def _read_planar(self) -> _Planar:
        signs = []
        for j in (1, 2):
            axis = self.data.oMi[j].rotation @ self._joint_axis(j)
            axis = axis / np.linalg.norm(axis)
            if math.hypot(axis[0], axis[1]) > math.sin(JOINT_AXIS_TOLERANCE):
                raise RobotError(
                    f"{self._label()}: joint {self.model.names[j]!r} turns about {np.round(axis, 6).tolist()} in the world at "
                    "q = 0, not about +z or -z: the arm would leave the plane"
                )
            signs.append(1 if axis[2] > 0 else -1)
        base = self.data.oMi[1].translation[:2].copy()
        elbow = self.data.oMi[2].translation[:2].copy()
        tip = self.data.oMf[self.tip_frame_id].translation[:2].copy()
        l1, l2 = float(np.hypot(*(elbow - base))), float(np.hypot(*(tip - elbow)))
        names = self.model.names
        if l1 <= MIN_LINK_LENGTH:
            raise RobotError(
                f"{self._label()}: joint {names[2]!r} lies on joint {names[1]!r}'s axis: link {self._link_of(1)!r} has length "
                f"{l1:g} m in the plane, it must be > 0"
            )
        if l2 <= MIN_LINK_LENGTH:
            raise RobotError(
                f"{self._label()}: the tip frame {self.tip_frame!r} lies on joint {names[2]!r}'s axis: link "
                f"{self._link_of(2)!r} has length {l2:g} m in the plane, it must be > 0"
            )
        offsets = (math.atan2(elbow[1] - base[1], elbow[0] - base[0]), math.atan2(tip[1] - elbow[1], tip[0] - elbow[0]))
        return _Planar(base=base, elbow=elbow, lengths=(l1, l2), offsets=offsets, signs=(signs[0], signs[1]))

    def _link_of(self, joint: int) -> str:
        return link_of(self.model, joint)

    def _radius_of(self, joint: int) -> float:
        radii = [b.shadow.radius for b in self.collision_bodies if b.joint == joint and b.link == self._link_of(joint)]
        return max(radii, default=0.0)

    # -- constants -------------------------------------------------------------------------------
    @property
    def base(self) -> FloatArray:
        """World position ``(x, y)`` of the first joint's axis, metres."""
        return self._planar.base.copy()

    @property
    def link_lengths(self) -> tuple[float, float]:
        """``(L1, L2)`` in metres: first joint axis to second joint axis, second joint axis to tip (in the plane)."""
        return self._planar.lengths

    @property
    def link_offsets(self) -> tuple[float, float]:
        """``(phi1, phi2)`` radians: the directions of link 1 and link 2 in the world at q = 0."""
        return self._planar.offsets

    @property
    def axis_signs(self) -> tuple[int, int]:
        """``(s1, s2)``: +1 for a joint turning about +z, -1 about -z."""
        return self._planar.signs

    @property
    def reach(self) -> float:
        """Largest distance from the base the tip can reach, ``L1 + L2`` metres."""
        return sum(self._planar.lengths)

    @property
    def min_reach(self) -> float:
        """Smallest distance from the base the tip can reach, ``|L1 - L2|`` metres."""
        l1, l2 = self._planar.lengths
        return abs(l1 - l2)

    def __repr__(self) -> str:
        l1, l2 = self.link_lengths
        return f"Arm({str(self.urdf_path)!r}, L1={l1:g} m, L2={l2:g} m, bodies={[b.name for b in self.collision_bodies]})"

    # -- kinematics ------------------------------------------------------------------------------
    def _angles(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Absolute directions of link 1 and link 2 in radians."""
        p1, p2 = self._planar.offsets
        s1, s2 = self._planar.signs
        return s1 * q[..., 0] + p1, s1 * q[..., 0] + s2 * q[..., 1] + p2

    def elbow_sign_of(self, q: ArrayLike) -> NDArray[np.int_]:
        """Elbow sign (+1, -1; 0 when straight) of configurations ``q`` (..., 2)."""
        a1, a2 = self._angles(np.asarray(q, dtype=float))
        return np.sign(np.sin(a2 - a1)).astype(int)

    def positions(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Elbow and tip positions in metres, each ``(..., 2)``, for joint angles ``q`` (..., 2) in radians.

        Vectorised closed form; :meth:`forward_kinematics` gives the same through Pinocchio.
        """
        a1, a2 = self._angles(np.asarray(q, dtype=float))
        l1, l2 = self._planar.lengths
        elbow = self._planar.base + l1 * np.stack([np.cos(a1), np.sin(a1)], axis=-1)
        tip = elbow + l2 * np.stack([np.cos(a2), np.sin(a2)], axis=-1)
        return elbow, tip

    def forward_kinematics(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Elbow and tip positions ``(x, y)`` in metres for one configuration, through Pinocchio."""
        import pinocchio as pin

        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMi[2].translation[:2].copy(), self.data.oMf[self.tip_frame_id].translation[:2].copy()

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """The 2 x 2 tip Jacobian ``d(x, y)/dq`` (metres per radian) from Pinocchio, world-aligned."""
        import pinocchio as pin

        frame_jacobian = pin.computeFrameJacobian(
            self.model, self.data, np.asarray(q, dtype=float), self.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.array(frame_jacobian[:2, :], dtype=float)

    def jacobians(self, q: ArrayLike) -> FloatArray:
        """Tip Jacobians ``(..., 2, 2)`` for many configurations, closed form (equal to :meth:`jacobian`)."""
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
        """Joint speeds ``q̇ = J⁻¹ ẋ`` in rad/s for tip velocities ``ẋ`` in m/s, both ``(..., 2)``."""
        return np.linalg.solve(self.jacobians(q), np.asarray(tip_velocity, dtype=float)[..., np.newaxis])[..., 0]

    def inverse_kinematics(
        self,
        points: ArrayLike,
        elbow: int,
        times: ArrayLike | None = None,
        continuous: bool | None = None,
    ) -> FloatArray:
        """Joint angles ``(n, 2)`` in radians putting the tip at ``points`` ``(n, 2)`` (metres).

        One elbow sign is held for every point. Two ways to choose among the whole turns:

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

        Raises:
            UnreachableError: a point out of reach, within 1e-9 m of the singular boundary
                (fully stretched or folded), or whose angles leave the URDF's joint limits. The
                message names the time (or index) and the point.
        """
        if elbow not in (1, -1):
            raise RobotError(f"elbow must be +1 or -1, got {elbow!r}")
        p = np.atleast_2d(np.asarray(points, dtype=float))
        where = self._where(times)
        t = None if times is None else np.asarray(times, dtype=float).reshape(-1)
        q = self._raw_angles(p, elbow, times, where)
        if continuous if continuous is not None else t is not None:
            order = None if t is None or np.all(t[1:] >= t[:-1]) else np.argsort(t, kind="stable")
            if order is None:
                q = self._into_limits_along(_unwrap(q))
            else:
                q[order] = self._into_limits_along(_unwrap(q[order]))
        else:
            q = self._into_limits_each(q)
        inside = all(q[:, j].min() >= self.lower[j] - 1e-12 and q[:, j].max() <= self.upper[j] + 1e-12 for j in range(2))
        if q.size and not inside:  # (column by column: numpy reduces (n, 2) along axis 0 slowly)
            bad = ~((q >= self.lower - 1e-12) & (q <= self.upper + 1e-12))
            i, j = (int(v[0]) for v in np.nonzero(bad))
            raise UnreachableError(
                f"tip point ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m{where(i)} needs joint {self.model.names[j + 1]!r} "
                f"at {q[i, j]:.6g} rad with elbow {elbow:+d}, outside its limits [{self.lower[j]:.6g}, {self.upper[j]:.6g}] rad",
                time=self._time(times, i),
                point=(float(p[i, 0]), float(p[i, 1])),
            )
        return q

    def _raw_angles(self, p: FloatArray, elbow: int, times: ArrayLike | None, where: Callable[[int], str]) -> FloatArray:
        """Joint angles wrapped into [-pi, pi), reach and singularity checked."""
        l1, l2 = self._planar.lengths
        dx, dy = p[:, 0] - self._planar.base[0], p[:, 1] - self._planar.base[1]
        r2 = dx * dx + dy * dy
        r = np.sqrt(r2)
        if np.any((r >= self.reach - SINGULAR_TOLERANCE) | (r <= self.min_reach + SINGULAR_TOLERANCE)):
            outside = (r > self.reach + SINGULAR_TOLERANCE) | (r < self.min_reach - SINGULAR_TOLERANCE)
            singular = (np.abs(r - self.reach) <= SINGULAR_TOLERANCE) | (np.abs(r - self.min_reach) <= SINGULAR_TOLERANCE)
            for mask, why in ((outside, "is out of reach"), (singular, "is on the singular boundary (arm fully stretched or folded)")):
                if np.any(mask):
                    i = int(np.flatnonzero(mask)[0])
                    raise UnreachableError(
                        f"tip point ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m{where(i)} {why}: its distance from the base is "
                        f"{r[i]:.6g} m, the arm reaches {self.min_reach:.6g} to {self.reach:.6g} m",
                        time=self._time(times, i),
                        point=(float(p[i, 0]), float(p[i, 1])),
                    )
        c2 = np.clip((r2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
        s2 = elbow * np.sqrt((1.0 - c2) * (1.0 + c2))
        theta2 = np.arctan2(s2, c2)
        a1 = np.arctan2(dy, dx) - np.arctan2(l2 * s2, l1 + l2 * c2)
        p1, p2 = self._planar.offsets
        s1, sign2 = self._planar.signs
        q = np.empty((p.shape[0], 2))
        q[:, 0] = s1 * (a1 - p1)
        q[:, 1] = sign2 * (theta2 - (p2 - p1))
        return np.asarray(q - 2 * math.pi * np.floor((q + math.pi) / (2 * math.pi)), dtype=float)  # into [-pi, pi)

    def _into_limits_along(self, q: FloatArray) -> FloatArray:
        """Shift each joint's whole path by the fewest whole turns that bring it into the limits, if any."""
        if q.size == 0:
            return q
        for j in range(2):
            low, high = float(q[:, j].min()), float(q[:, j].max())
            for turns in (0, -1, 1, -2, 2):
                shift = 2 * math.pi * turns
                if low + shift >= self.lower[j] - 1e-12 and high + shift <= self.upper[j] + 1e-12:
                    if turns:
                        q[:, j] += shift
                    break
        return q

    def _into_limits_each(self, q: FloatArray) -> FloatArray:
        """Shift each angle on its own by the fewest whole turns that bring it into the limits, if any."""
        turns = np.array([0.0, -1.0, 1.0, -2.0, 2.0])
        for j in range(2):
            if self.lower[j] <= -math.pi and self.upper[j] >= math.pi:
                continue  # [-pi, pi) is inside the limits: nothing to shift
            candidates = q[:, j, np.newaxis] + 2 * math.pi * turns  # (n, 5)
            inside = (candidates >= self.lower[j] - 1e-12) & (candidates <= self.upper[j] + 1e-12)
            first = np.argmax(inside, axis=1)  # the first candidate inside, 0 (unchanged) if none
            q[:, j] = candidates[np.arange(q.shape[0]), first]
        return q

    @staticmethod
    def _time(times: ArrayLike | None, i: int) -> float | None:
        return None if times is None else float(np.asarray(times, dtype=float).reshape(-1)[i])

    @staticmethod
    def _where(times: ArrayLike | None) -> Callable[[int], str]:
        if times is None:
            return lambda i: ""
        t = np.asarray(times, dtype=float).reshape(-1)
        return lambda i: f" at t = {t[i]:.6g} s"
