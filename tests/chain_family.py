"""Planar serial arms of N joints written here by hand (not by arm_plan's writer), with an
independent forward kinematics and clearance oracle (numpy only).

Use it from any test (``tests/`` is on the path)::

    from chain_family import Chain, chain_urdf, oracle_joint_positions, oracle_clearances

    chain = Chain(lengths=(7.0, 6.0, 5.0), radius=0.05, base=(1.0, -2.0, 0.3), yaw=0.4, signs=(1, -1, 1))
    path = chain.write(tmp_path)
    points = oracle_joint_positions(chain, q)          # (n, N + 1, 2): joint axes, then the tip
    d = oracle_clearances(chain, q, [((6, 7), 1.0)])    # (n, N links + tip, obstacles), metres

Each link k is a capsule of ``radius`` around the segment from joint k's axis to the next (the
tip for the last); the tip is a point. Joints turn about +z (sign +1) or -z (-1); joint 1's
origin is at ``base`` (x, y, z) turned by ``yaw`` about z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Chain", "chain_urdf", "oracle_clearances", "oracle_joint_positions", "segment_distance"]


@dataclass(frozen=True)
class Chain:
    """A hand-written planar serial arm (see the module docstring)."""

    lengths: tuple[float, ...]
    radius: float = 0.05
    base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    signs: tuple[int, ...] | None = None
    limit: float = 2 * math.pi
    name: str = "chain"

    @property
    def dof(self) -> int:
        return len(self.lengths)

    @property
    def axis_signs(self) -> tuple[int, ...]:
        return self.signs or (1,) * self.dof

    def write(self, folder: str | Path) -> Path:
        path = Path(folder) / f"{self.name}_{self.dof}.urdf"
        path.write_text(chain_urdf(self))
        return path


def chain_urdf(c: Chain) -> str:
    """The URDF text of ``c``: 1 kg uniform rods, capsules named in ``<collision_checking>``."""
    out = [f'<robot name="{c.name}">', '<link name="base_link"/>']
    parent = "base_link"
    for k, length in enumerate(c.lengths):
        inertia = length * length / 12
        out.append(
            f'<link name="link{k + 1}"><inertial><origin xyz="{length / 2!r} 0 0"/><mass value="1"/>'
            f'<inertia ixx="0" ixy="0" ixz="0" iyy="{inertia!r}" iyz="0" izz="{inertia!r}"/></inertial>'
            f'<collision name="capsule{k + 1}"><origin xyz="{length / 2!r} 0 0" rpy="0 1.5707963267948966 0"/>'
            f'<geometry><cylinder radius="{c.radius!r}" length="{length!r}"/></geometry></collision>'
            f'<collision_checking><capsule name="capsule{k + 1}"/></collision_checking></link>'
        )
        x, y, z = c.base
        origin = f'xyz="{x!r} {y!r} {z!r}" rpy="0 0 {c.yaw!r}"' if k == 0 else f'xyz="{c.lengths[k - 1]!r} 0 0"'
        out.append(
            f'<joint name="joint{k + 1}" type="revolute"><parent link="{parent}"/><child link="link{k + 1}"/>'
            f'<origin {origin}/><axis xyz="0 0 {c.axis_signs[k]}"/>'
            f'<limit lower="{-c.limit!r}" upper="{c.limit!r}" effort="100" velocity="10"/></joint>'
        )
        parent = f"link{k + 1}"
    out.append('<link name="tip"/>')
    out.append(
        f'<joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/><origin xyz="{c.lengths[-1]!r} 0 0"/></joint>'
    )
    out.append("</robot>")
    return "\n".join(out)


def oracle_joint_positions(c: Chain, q: np.ndarray) -> np.ndarray:
    """``(n, N + 1, 2)`` joint axes and tip, metres: a sum of link vectors, angles accumulated."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.empty((q.shape[0], c.dof + 1, 2))
    for i, row in enumerate(q):
        x, y, angle = c.base[0], c.base[1], c.yaw
        out[i, 0] = (x, y)
        for k, length in enumerate(c.lengths):
            angle += c.axis_signs[k] * row[k]
            x, y = x + length * math.cos(angle), y + length * math.sin(angle)
            out[i, k + 1] = (x, y)
    return out


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from point ``p`` to the segment ``a b``, metres."""
    ab = b - a
    t = min(max(float(np.dot(p - a, ab) / np.dot(ab, ab)), 0.0), 1.0)
    return float(np.hypot(*(a + t * ab - p)))


def oracle_clearances(c: Chain, q: np.ndarray, obstacles: list[tuple[tuple[float, float], float]]) -> np.ndarray:
    """``(n, N + 1, obstacles)`` signed distances of each link's capsule, then of the tip point,
    to each disc ``(centre, radius)``, metres."""
    points = oracle_joint_positions(c, q)
    out = np.empty((points.shape[0], c.dof + 1, len(obstacles)))
    for i in range(points.shape[0]):
        for o, (centre, radius) in enumerate(obstacles):
            centre_ = np.asarray(centre, dtype=float)
            for k in range(c.dof):
                out[i, k, o] = segment_distance(centre_, points[i, k], points[i, k + 1]) - radius - c.radius
            out[i, c.dof, o] = float(np.hypot(*(points[i, -1] - centre_))) - radius
    return out


def vector_clearances(chain: Chain, q: np.ndarray, discs) -> np.ndarray:
    """``(n, N + 1, discs)`` as :func:`oracle_clearances`, vectorised (numpy): the
    links' directions accumulated, capsule-disc and tip-disc distances in closed form."""
    q = np.atleast_2d(q)
    angles = chain.yaw + np.cumsum(q * np.asarray(chain.axis_signs, dtype=float), axis=1)
    steps = np.asarray(chain.lengths) * np.stack([np.cos(angles), np.sin(angles)], axis=-1).transpose(2, 0, 1)  # (2, n, N)
    joints = np.concatenate([np.zeros((2, q.shape[0], 1)), np.cumsum(steps, axis=2)], axis=2) + np.asarray(chain.base[:2])[:, None, None]
    a, b = joints[:, :, :-1, None], joints[:, :, 1:, None]  # (2, n, N, 1)
    out = np.empty((q.shape[0], chain.dof + 1, len(discs)))
    for o, (centre, radius) in enumerate(discs):
        c = np.asarray(centre, dtype=float)[:, None, None, None]
        ab, ac = b - a, c - a
        t = np.clip((ab * ac).sum(axis=0) / (ab * ab).sum(axis=0), 0.0, 1.0)
        nearest = a + t * ab
        out[:, : chain.dof, o] = np.hypot(*(nearest - c))[..., 0] - radius - chain.radius
        out[:, chain.dof, o] = np.hypot(*(joints[:, :, -1] - c[:, :, 0, 0])) - radius
    return out
