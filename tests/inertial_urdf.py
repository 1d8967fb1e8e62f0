"""Test URDFs with <inertial> elements and <limit> values, written here (not by arm_plan).

Each link's mass, centre of mass (in the link frame, metres), inertia tensor about the centre of
mass (in a frame rotated by ``rpy`` from the link frame, kg m^2) are parameters, so tests can derive
the dynamics from the same numbers independently of Pinocchio.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class LinkInertial:
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # ixx ixy ixz iyy iyz izz
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def tensor(self) -> np.ndarray:
        """The inertia tensor about the centre of mass in link-frame axes."""
        ixx, ixy, ixz, iyy, iyz, izz = self.inertia
        local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        r = rpy_matrix(*self.rpy)
        return r @ local @ r.T


@dataclass(frozen=True)
class ArmSpec:
    l1: float = 9.0
    l2: float = 9.0
    base_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_yaw: float = 0.0
    elbow_yaw: float = 0.0  # joint2's frame turned about z relative to link1's
    links: tuple[LinkInertial, LinkInertial] = field(
        default=(
            LinkInertial(3.0, (4.0, 0.3, 0.05), (0.4, 0.01, 0.02, 20.0, 0.03, 21.5), (0.1, -0.2, 0.3)),
            LinkInertial(2.0, (5.5, -0.4, -0.1), (0.2, -0.02, 0.01, 12.0, 0.02, 13.0), (-0.3, 0.2, 0.7)),
        )
    )
    inertial: bool = True  # False: no <inertial> elements at all (a massless arm)
    velocity: tuple[float, float] | None = (2.0, 3.0)
    effort: tuple[float, float] | None = (500.0, 200.0)
    lower: tuple[float, float] = (-2 * np.pi, -np.pi)
    upper: tuple[float, float] = (2 * np.pi, np.pi)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _f(v: float) -> str:
    return repr(float(v))


def _inertial(link: LinkInertial) -> str:
    ixx, ixy, ixz, iyy, iyz, izz = link.inertia
    return (
        f'    <inertial><origin xyz="{" ".join(map(_f, link.com))}" rpy="{" ".join(map(_f, link.rpy))}"/>'
        f'<mass value="{_f(link.mass)}"/>'
        f'<inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" iyy="{_f(iyy)}" iyz="{_f(iyz)}" izz="{_f(izz)}"/></inertial>\n'
    )


def _limit(spec: ArmSpec, j: int) -> str:
    # urdfdom requires both attributes; 0 means "no limit" (as in the URDF spec for effort/velocity)
    velocity = 0.0 if spec.velocity is None else spec.velocity[j]
    effort = 0.0 if spec.effort is None else spec.effort[j]
    extra = f' velocity="{_f(velocity)}" effort="{_f(effort)}"'
    return f'<limit lower="{_f(spec.lower[j])}" upper="{_f(spec.upper[j])}"{extra}/>'


def _link(name: str, length: float, inertial: LinkInertial | None) -> str:
    half = length / 2
    return (
        f'  <link name="{name}">\n'
        + (_inertial(inertial) if inertial else "")
        + f'    <collision name="{name}_capsule"><origin xyz="{_f(half)} 0 0" rpy="0 1.5707963267948966 0"/>'
        f'<geometry><cylinder radius="0.0" length="{_f(length)}"/></geometry></collision>\n'
        f'    <collision_checking><capsule name="{name}_capsule"/></collision_checking>\n  </link>\n'
    )


def urdf_text(spec: ArmSpec) -> str:
    """The URDF document of the arm described by ``spec``."""
    return (
        '<?xml version="1.0"?>\n<robot name="inertial_two_link">\n  <link name="base_link"/>\n'
        + _link("link1", spec.l1, spec.links[0] if spec.inertial else None)
        + _link("link2", spec.l2, spec.links[1] if spec.inertial else None)
        + '  <link name="tip"/>\n'
        f'  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>'
        f'<origin xyz="{" ".join(map(_f, spec.base_xyz))}" rpy="0 0 {_f(spec.base_yaw)}"/><axis xyz="0 0 1"/>{_limit(spec, 0)}</joint>\n'
        f'  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>'
        f'<origin xyz="{_f(spec.l1)} 0 0" rpy="0 0 {_f(spec.elbow_yaw)}"/><axis xyz="0 0 1"/>{_limit(spec, 1)}</joint>\n'
        f'  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>'
        f'<origin xyz="{_f(spec.l2)} 0 0" rpy="0 0 0"/></joint>\n</robot>\n'
    )


def write_urdf(path: Path, spec: ArmSpec | None = None) -> Path:
    path = Path(path)
    path.write_text(urdf_text(spec or ArmSpec()), encoding="utf-8")
    return path
