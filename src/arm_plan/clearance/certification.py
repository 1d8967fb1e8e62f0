"""What a clearance certificate returns (:class:`Certification`, its :data:`Status`) and the
assumptions it checks before it starts (:class:`CertificationError`; docs/certification.md,
"Assumptions"): the engine's bodies and levers (metres), finite obstacles and trajectory
coefficients, an elbow sign held at every sample, intervals inside one polynomial segment.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.errors import ArmPlanError
from arm_plan.geometry.obstacles import Polygon
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = ["Certification", "CertificationError", "Status"]

Status = Literal["clear", "collision", "uncertain"]


class CertificationError(ArmPlanError):
    """An input breaks an assumption the certificate rests on (docs/certification.md)."""


@dataclass(frozen=True)
class Certification:
    """Outcome of certifying a trajectory.

    Attributes:
        status: ``"clear"`` (every interval's bound is above the margin), ``"collision"`` (a
            sample is at or below it) or ``"uncertain"`` (an interval shorter than the minimum
            could not be certified either way).
        lower_bound: certified lower bound on the clearance over the whole trajectory, metres
            (the smallest interval bound; meaningful when ``status == "clear"``).
        sampled: the smallest clearance evaluated (coal samples, and the tip's exact minima), with
            its time, body, obstacle and tip point; None without obstacles.
        queries: pair distance queries used.
        lo, hi, bounds: the final intervals (seconds) and their lower bounds (metres).
        worst_interval: ``(lo, hi)`` of the interval with the smallest bound.
        tightness: the ``tightness`` it was computed with (metres), or None.
    """

    status: Status
    lower_bound: float
    sampled: Worst | None
    queries: int
    lo: FloatArray
    hi: FloatArray
    bounds: FloatArray
    worst_interval: tuple[float, float]
    tightness: float | None = None

    @property
    def is_clear(self) -> bool:
        """True when certified clear."""
        return self.status == "clear"

    @property
    def sampled_min(self) -> float:
        """Smallest evaluated clearance in metres (``inf`` without obstacles)."""
        return math.inf if self.sampled is None else self.sampled.clearance

    @property
    def sampled_min_time(self) -> float:
        """When the smallest evaluated clearance occurs, seconds."""
        return 0.0 if self.sampled is None else self.sampled.time

    @property
    def sampled_min_body(self) -> str | None:
        """Body of the smallest evaluated clearance."""
        return None if self.sampled is None else self.sampled.body

    @property
    def sampled_min_obstacle(self) -> int | None:
        """Obstacle index of the smallest evaluated clearance."""
        return None if self.sampled is None else self.sampled.obstacle

    def in_time(self, time_of: Callable[[FloatArray], FloatArray]) -> Certification:
        """This certificate with every time (seconds) mapped by ``time_of``: a path's own times to
        the executed times of a time law (:meth:`arm_plan.trajectory.time_law.TimeLaw.time_of`). A
        time law changes when, not where: the bounds stay."""
        sampled = self.sampled
        if sampled is not None:
            sampled = sampled._replace(time=float(time_of(np.array([sampled.time]))[0]))
        worst = time_of(np.array(self.worst_interval, dtype=float))
        return dataclasses.replace(
            self, sampled=sampled, lo=time_of(self.lo), hi=time_of(self.hi), worst_interval=(float(worst[0]), float(worst[1]))
        )


def check_engine(engine: ClearanceEngine, trajectory: Trajectory, elbow: int | None) -> None:
    """Refuse what the certificate does not cover (docs/certification.md, "Assumptions")."""
    bodies = tuple(engine.bodies)
    levers = np.asarray(engine.levers, dtype=float)
    joints = engine.body_joints
    if levers.shape != (len(bodies), 2) or len(joints) != len(bodies):
        raise CertificationError(f"levers have shape {levers.shape} and body_joints {len(joints)} entries for {len(bodies)} bodies")
    if not np.all(np.isfinite(levers)) or np.any(levers < 0):
        raise CertificationError(f"levers must be finite and >= 0 metres, got {levers.tolist()}")
    bad = [bodies[i] for i, j in enumerate(joints) if j not in (0, 1, 2)]
    if bad:
        raise CertificationError(f"body {bad[0]!r} moves with joint {joints[bodies.index(bad[0])]}: only 0 (base), 1 and 2 are covered")
    if not bodies or bodies[-1] != "tip":
        raise CertificationError(f"the last body must be the tip, got {bodies[-1:]}")
    for k, o in enumerate(engine.obstacles):
        if isinstance(o, Polygon):
            if not np.all(np.isfinite(o.ccw)):
                raise CertificationError(f"obstacles[{k}] must be a polygon with finite vertices, got {o}")
        elif not (np.all(np.isfinite(o.center)) and math.isfinite(o.radius) and o.radius >= 0):
            raise CertificationError(f"obstacles[{k}] must be a disc with a finite centre and radius >= 0, got {o}")
    for name, poly in (("x", trajectory.x), ("y", trajectory.y)):
        if not np.all(np.isfinite(poly.coefficients)):
            raise CertificationError(f"trajectory {name} coefficients must be finite")
    if engine.arm is not None:
        if elbow not in (1, -1):
            raise CertificationError(f"an arm's certificate needs the elbow sign held, +1 or -1, got {elbow!r}")
        if min(engine.arm.link_lengths) <= 0:
            raise CertificationError(f"link lengths must be > 0, got {engine.arm.link_lengths}")


def check_intervals(trajectory: Trajectory, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray) -> None:
    """Every interval has positive length and lies inside its own segment (one polynomial)."""
    knots = trajectory.knots
    if np.any(hi <= lo) or np.any(lo < knots[segment]) or np.any(hi > knots[segment + 1]):
        i = int(np.flatnonzero((hi <= lo) | (lo < knots[segment]) | (hi > knots[segment + 1]))[0])
        raise CertificationError(f"interval [{lo[i]!r}, {hi[i]!r}] s is empty or straddles a knot of segment {int(segment[i])}")


def check_elbow(engine: ClearanceEngine, q: FloatArray | None, elbow: int | None, times: FloatArray) -> None:
    """The elbow sign is held at every sample (so the joint path is the IK branch certified)."""
    if engine.arm is None or q is None:
        return
    elbow_point, tip = engine.arm.positions(q)
    u1, u2 = elbow_point - engine.arm.base, tip - elbow_point
    sign = np.sign(u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0])
    if np.any(sign != elbow):
        i = int(np.flatnonzero(sign != elbow)[0])
        raise CertificationError(f"the elbow sign is not held at t = {times[i]:.9g} s (expected {elbow:+d})")
