"""The planar two-link arm: a URDF loaded into Pinocchio, forward kinematics, Jacobian and IK.

The arm is whatever the URDF says: link lengths, capsule radii, joint limits and the base position
are read from the Pinocchio model, never hard-coded. Swapping the URDF changes nothing else.

Geometry (world frame, the plane z = 0, angles counterclockwise about +z, metres and radians). With
:math:`b` the first joint's position, :math:`\\varphi_1, \\varphi_2` the directions of the two links
at :math:`q = 0` and :math:`u(\\theta) = (\\cos\\theta, \\sin\\theta)`:

.. math::

    e(q) = b + L_1 u(q_1 + \\varphi_1), \\qquad
    p(q) = e(q) + L_2 u(q_1 + q_2 + \\varphi_2).

The relative elbow angle is :math:`\\theta_2 = q_2 + \\varphi_2 - \\varphi_1`; the *elbow sign* is
the sign of :math:`\\theta_2` (for an arm straight along x at q = 0, the sign of :math:`q_2`).
Inverse kinematics, for the distance :math:`r = |p - b|`:

.. math::

    \\cos\\theta_2 = \\frac{r^2 - L_1^2 - L_2^2}{2 L_1 L_2}, \\quad
    \\theta_2 = s \\arccos(\\cdot), \\quad
    \\theta_1 = \\operatorname{atan2}(p - b) - \\operatorname{atan2}(L_2 \\sin\\theta_2, L_1 + L_2\\cos\\theta_2).

The tip Jacobian's determinant is :math:`L_1 L_2 \\sin\\theta_2`: zero when the arm is fully
stretched (:math:`r = L_1 + L_2`) or folded (:math:`r = |L_1 - L_2|`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import RobotError, UnreachableError

__all__ = ["Arm", "bundled_urdfs", "resolve_urdf", "ElbowSign"]

FloatArray = NDArray[np.float64]
ElbowSign = int  # +1 or -1

#: Points closer than this to the workspace boundary (metres) count as the singularity.
SINGULAR_TOLERANCE = 1e-9


def _urdf_dir() -> Any:
    return resources.files("arm_plan") / "data" / "urdf"


def bundled_urdfs() -> tuple[str, ...]:
    """Names of the URDFs shipped with the package (file stems), sorted."""
    return tuple(sorted(e.name[: -len(".urdf")] for e in _urdf_dir().iterdir() if e.name.endswith(".urdf")))


def resolve_urdf(reference: str | Path) -> Path:
    """Path of a bundled URDF by name, or the given path if it is a file.

    Raises:
        RobotError: neither a file nor a bundled name; the message lists the bundled names.
    """
    text = str(reference)
    path = Path(text).expanduser()
    if path.is_file():
        return path
    bundled = _urdf_dir() / f"{text}.urdf"
    if "/" not in text and bundled.is_file():
        return Path(str(bundled))
    raise RobotError(f"URDF {text!r} not found: not a file, nor a bundled URDF ({', '.join(bundled_urdfs())})")


def _check_xml(path: Path) -> None:
    """Fail early, with the link named, on what Pinocchio would misread silently."""
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise RobotError(f"{path} is not XML: {exc}") from None
    except OSError as exc:
        raise RobotError(f"cannot read URDF {path}: {exc}") from None
    if root.tag != "robot":
        raise RobotError(f"{path}: the root element is <{root.tag}>, a URDF's is <robot>")
    for link in root.iter("link"):
        for geometry in link.iter("geometry"):
            if geometry.find("capsule") is not None:
                raise RobotError(
                    f"{path}: link {link.get('name')!r} has a <capsule> inside <geometry>, which URDF parsers drop; "
                    "use a <cylinder> and name its collision in <collision_checking><capsule name=\"...\"/>"
                )


@dataclass(frozen=True)
class _Planar:
    """Planar kinematic constants read off the model at q = 0."""

    base: FloatArray
    lengths: tuple[float, float]
    offsets: tuple[float, float]  # link directions at q = 0, radians


class Arm:
    """A planar arm with two revolute joints about +z, loaded from a URDF.

    Args:
        urdf: path to a URDF file, or the name of a bundled one (see :func:`bundled_urdfs`).
        tip_frame: name of the end-effector frame.

    Raises:
        RobotError: missing file, not XML, not two revolute joints about z in the plane z = 0, no
            tip frame, or a link whose collision geometry is not a capsule.
    """

    def __init__(self, urdf: str | Path = "two_link", tip_frame: str = "tip"):
        import pinocchio as pin

        path = resolve_urdf(urdf)
        _check_xml(path)
        try:
            model, collision_model, visual_model = pin.buildModelsFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise RobotError(f"{path}: Pinocchio cannot load it: {first}") from None
        self.urdf_path = path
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
        self._planar = self._read_planar()
        self.link_names, self.link_radii = self._check_capsules()
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)

    # -- loading checks -------------------------------------------------------------------------
    def _check_joints(self) -> None:
        model = self.model
        names = [model.names[j] for j in range(1, model.njoints)]
        kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
        if model.njoints - 1 != 2 or model.nq != 2 or any(k not in ("JointModelRZ", "JointModelRevoluteUnaligned") for k in kinds):
            found = ", ".join(f"{n} ({k})" for n, k in zip(names, kinds)) or "none"
            raise RobotError(
                f"{self._label()}: need exactly two revolute joints about z; found {found}"
                " (continuous joints are not supported: give revolute joints limits)"
            )
        if model.parents[2] != 1:
            raise RobotError(f"{self._label()}: joint {names[1]!r} must be a child of joint {names[0]!r}")

    def _label(self) -> str:
        return str(self.urdf_path)

    def _read_planar(self) -> _Planar:
        import pinocchio as pin

        q0 = np.zeros(2)
        pin.framesForwardKinematics(self.model, self.data, q0)
        for j in (1, 2):
            placement = self.data.oMi[j]
            axis = placement.rotation @ self._joint_axis(j)
            if abs(placement.translation[2]) > 1e-9 or not np.allclose(axis, [0.0, 0.0, 1.0], atol=1e-9):
                raise RobotError(
                    f"{self._label()}: joint {self.model.names[j]!r} must lie in the plane z = 0 and turn about +z "
                    f"(its axis is {np.round(axis, 6).tolist()}, its height {placement.translation[2]:g} m)"
                )
        base = self.data.oMi[1].translation.copy()
        elbow = self.data.oMi[2].translation.copy()
        tip = self.data.oMf[self.tip_frame_id].translation.copy()
        if abs(tip[2]) > 1e-9:
            raise RobotError(f"{self._label()}: the tip frame must lie in the plane z = 0")
        l1, l2 = float(np.linalg.norm(elbow - base)), float(np.linalg.norm(tip - elbow))
        if l1 <= 0 or l2 <= 0:
            raise RobotError(f"{self._label()}: link lengths must be > 0, got {l1:g} m and {l2:g} m")
        offsets = (math.atan2(elbow[1] - base[1], elbow[0] - base[0]), math.atan2(tip[1] - elbow[1], tip[0] - elbow[0]))
        return _Planar(base=base[:2], lengths=(l1, l2), offsets=offsets)

    def _joint_axis(self, j: int) -> FloatArray:
        joint = self.model.joints[j]
        if joint.shortname() == "JointModelRZ":
            return np.array([0.0, 0.0, 1.0])
        return np.asarray(joint.extract().axis, dtype=float)

    def _check_capsules(self) -> tuple[tuple[str, str], tuple[float, float]]:
        import coal

        names: list[str] = []
        radii: list[float] = []
        for j in (1, 2):
            body = next(f.name for f in self.model.frames if f.parentJoint == j and f.type.name == "BODY")
            geometries = [g for g in self.collision_model.geometryObjects if g.parentJoint == j]
            if not geometries:
                raise RobotError(
                    f"{self._label()}: link {body!r} loaded with 0 collision geometries; it needs a <collision> "
                    "cylinder named in <collision_checking><capsule name=\"...\"/>"
                )
            for g in geometries:
                if not isinstance(g.geometry, coal.Capsule):
                    raise RobotError(
                        f"{self._label()}: link {body!r} collision {g.name!r} loaded as a flat-ended "
                        f"{type(g.geometry).__name__}, not a capsule; name it in <collision_checking><capsule name=\"...\"/>"
                    )
            names.append(body)
            radii.append(max(float(g.geometry.radius) for g in geometries))
        return (names[0], names[1]), (radii[0], radii[1])

    # -- constants -------------------------------------------------------------------------------
    @property
    def base(self) -> FloatArray:
        """World position ``(x, y)`` of the first joint, metres."""
        return self._planar.base.copy()

    @property
    def link_lengths(self) -> tuple[float, float]:
        """``(L1, L2)`` in metres: first joint to second joint, second joint to tip."""
        return self._planar.lengths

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
        return f"Arm({str(self.urdf_path)!r}, L1={l1:g} m, L2={l2:g} m, radii={self.link_radii})"

    # -- kinematics ------------------------------------------------------------------------------
    def _angles(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Absolute directions of link 1 and link 2 in radians."""
        p1, p2 = self._planar.offsets
        return q[..., 0] + p1, q[..., 0] + q[..., 1] + p2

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
        j = np.empty(a1.shape + (2, 2))
        j[..., 0, 1] = -l2 * np.sin(a2)
        j[..., 1, 1] = l2 * np.cos(a2)
        j[..., 0, 0] = -l1 * np.sin(a1) + j[..., 0, 1]
        j[..., 1, 0] = l1 * np.cos(a1) + j[..., 1, 1]
        return j

    def joint_velocities(self, q: ArrayLike, tip_velocity: ArrayLike) -> FloatArray:
        """Joint speeds ``q̇ = J⁻¹ ẋ`` in rad/s for tip velocities ``ẋ`` in m/s, both ``(..., 2)``."""
        return np.linalg.solve(self.jacobians(q), np.asarray(tip_velocity, dtype=float)[..., np.newaxis])[..., 0]

    def inverse_kinematics(
        self,
        points: ArrayLike,
        elbow: ElbowSign,
        times: ArrayLike | None = None,
    ) -> FloatArray:
        """Joint angles ``(n, 2)`` in radians putting the tip at ``points`` ``(n, 2)`` (metres).

        One elbow sign is held for every point; angles are unwrapped along the sequence, so a
        trajectory's joint path is continuous, then shifted by whole turns into the joint limits.

        Args:
            points: tip positions in metres, ``(n, 2)`` or ``(2,)``.
            elbow: +1 or -1, the sign of the relative elbow angle.
            times: optional times in seconds of the points, used in error messages.

        Raises:
            UnreachableError: a point out of reach, within 1e-9 m of the singular boundary
                (fully stretched or folded), or whose angles leave the URDF's joint limits. The
                message names the time (or index) and the point.
        """
        if elbow not in (1, -1):
            raise RobotError(f"elbow must be +1 or -1, got {elbow!r}")
        p = np.atleast_2d(np.asarray(points, dtype=float))
        l1, l2 = self._planar.lengths
        d = p - self._planar.base
        r = np.hypot(d[:, 0], d[:, 1])
        where = self._where(times)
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
        c2 = np.clip((r**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
        theta2 = elbow * np.arccos(c2)
        theta1 = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(l2 * np.sin(theta2), l1 + l2 * np.cos(theta2))
        p1, p2 = self._planar.offsets
        q = np.stack([theta1 - p1, theta2 - (p2 - p1)], axis=-1)
        q = np.unwrap(np.angle(np.exp(1j * q)), axis=0)  # wrap the first into (-pi, pi], then continuous
        for j in range(2):  # fewest whole turns that bring the whole sequence into the limits, if any
            for turns in (0, -1, 1, -2, 2):
                shifted = q[:, j] + 2 * math.pi * turns
                if np.all((shifted >= self.lower[j] - 1e-12) & (shifted <= self.upper[j] + 1e-12)):
                    q[:, j] = shifted
                    break
        bad = (q < self.lower - 1e-12) | (q > self.upper + 1e-12)
        if np.any(bad):
            i, j = (int(v[0]) for v in np.nonzero(bad))
            raise UnreachableError(
                f"tip point ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m{where(i)} needs joint {self.model.names[j + 1]!r} "
                f"at {q[i, j]:.6g} rad with elbow {elbow:+d}, outside its limits [{self.lower[j]:.6g}, {self.upper[j]:.6g}] rad",
                time=self._time(times, i),
                point=(float(p[i, 0]), float(p[i, 1])),
            )
        return q

    @staticmethod
    def _time(times: ArrayLike | None, i: int) -> float | None:
        return None if times is None else float(np.asarray(times, dtype=float).reshape(-1)[i])

    @staticmethod
    def _where(times: ArrayLike | None) -> Any:
        if times is None:
            return lambda i: ""
        t = np.asarray(times, dtype=float).reshape(-1)
        return lambda i: f" at t = {t[i]:.6g} s"
