"""The lower bounds of one certification (:mod:`arm_plan.clearance.certify`), interval by interval:
its fixed inputs and samples (:class:`Run`), each (body, obstacle) pair's bound over an interval
from the first-order rule and the second-order one of the confirmed shadows, and the tip's exact
minima (:func:`tip_minima`); clearances in metres, times in seconds, speeds in m/s.

A body's shadow (:mod:`arm_plan.robot.link_shadows`) is used for second-order bounds only when its
analytic clearance to every disc matches the engine's at the starting samples within
``SHADOW_AGREEMENT``; the largest disagreement seen is taken off its bounds.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.bounds import (
    State,
    arm_state,
    body_bounds,
    derivative_bounds,
    interval_kinematics,
    second_order,
    velocity_in_segment,
)
from arm_plan.clearance.certification import Certification, Status, check_elbow
from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.clearance.polygon_bounds import polygon_minima
from arm_plan.clearance.tip_bounds import point_minima
from arm_plan.geometry.obstacles import Obstacle, Polygon, Shape
from arm_plan.robot.link_shadows import Shadow, nearest, shadows_of, world_ends
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = ["SHADOW_AGREEMENT", "Run", "Samples", "speed_bounds", "tip_minima"]

#: A shadow is used only if its analytic clearance matches the engine's within this, metres; the
#: largest disagreement seen (per obstacle: far obstacles change no near bound) is also taken off
#: its second-order bounds.
SHADOW_AGREEMENT = 1e-9


def speed_bounds(trajectory: Trajectory, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Upper bounds in m/s on the tip speed over each interval ``[lo, hi]`` inside ``segment``."""
    return derivative_bounds(trajectory, segment, lo, hi, 1)


def _shadow_clearance(
    shadow: Shadow, base: FloatArray, elbow: FloatArray, tip: FloatArray, centres: FloatArray, radii: FloatArray
) -> FloatArray:
    """``(n, k)`` analytic planar signed clearance of a shadow to every disc."""
    _, distance, inside = nearest(shadow, world_ends(shadow, base, elbow, tip), centres)
    out: FloatArray = np.where(inside, -distance, distance) - shadow.radius - radii[np.newaxis, :]
    return out


def tip_minima(
    trajectory: Trajectory,
    segment: NDArray[np.intp],
    lo: FloatArray,
    hi: FloatArray,
    obstacles: tuple[Shape, ...],
    discs: NDArray[np.intp],
    enough: float,
    margin: float,
    sampled: list[tuple[float, float, int]],
    tip_pairs: NDArray[np.intp],
    ends: tuple[FloatArray, FloatArray],
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """``(n, k)`` the tip's exact lower bounds per interval and obstacle (discs:
    :func:`~arm_plan.clearance.tip_bounds.point_minima`, polygons:
    :func:`~arm_plan.clearance.polygon_bounds.polygon_minima`), and per interval whether an
    evaluated tip clearance is at or below ``margin``; the smallest evaluated goes to ``sampled``.

    ``ends``: the tip's clearances ``(n, k)`` at the intervals' ends. A polygon's exact bound is
    computed only on the intervals where the first-order bound from them (rule 1) is not above
    ``enough``; elsewhere that bound stands (it is sound, and enough)."""
    lower = np.empty((lo.size, len(obstacles)))
    witness = np.minimum(*ends)
    times = np.where(ends[0] <= ends[1], lo[:, np.newaxis], hi[:, np.newaxis])
    first_order = (ends[0] + ends[1] - (speed_bounds(trajectory, segment, lo, hi) * (hi - lo))[:, np.newaxis]) / 2
    if discs.size:
        centres = np.array([obstacles[k].center for k in discs], dtype=float).reshape(-1, 2)
        radii = np.array([o.radius for o in obstacles if isinstance(o, Obstacle)], dtype=float)
        exact = point_minima(trajectory, segment, lo, hi, centres, radii, enough=enough)
        lower[:, discs] = exact.lower
        times[:, discs] = exact.time
        witness[:, discs] = np.hypot(*(trajectory.position(exact.time) - centres[np.newaxis]).transpose(2, 0, 1)) - radii
    for k, o in enumerate(obstacles):
        if isinstance(o, Polygon):
            lower[:, k] = first_order[:, k]
            rows = np.flatnonzero(first_order[:, k] <= enough)
            if rows.size:
                found = polygon_minima(trajectory, segment[rows], lo[rows], hi[rows], o.ccw, o.depth, enough=enough)
                lower[rows, k] = np.maximum(found.lower, first_order[rows, k])
                better = found.value < witness[rows, k]
                times[rows[better], k], witness[rows[better], k] = found.time[better], found.value[better]
    i, j = np.unravel_index(int(np.argmin(witness)), witness.shape)
    sampled.append((float(witness[i, j]), float(times[i, j]), int(tip_pairs[j])))
    hit: NDArray[np.bool_] = np.asarray((witness <= margin).any(axis=1), dtype=bool)
    return lower, hit


class Samples:
    """Tip points, joint angles and pair clearances at the two ends of every open interval."""

    def __init__(self, p: FloatArray, q: FloatArray | None, c: FloatArray):
        self.p, self.q, self.c = p, q, c

    def take(self, index: NDArray[np.intp] | NDArray[np.bool_]) -> Samples:
        return Samples(self.p[index], None if self.q is None else self.q[index], self.c[index])

    @staticmethod
    def join(first: Samples, second: Samples) -> Samples:
        q = None if first.q is None or second.q is None else np.concatenate([first.q, second.q])
        return Samples(np.concatenate([first.p, second.p]), q, np.concatenate([first.c, second.c]))


def _state(engine: ClearanceEngine, trajectory: Trajectory, segment: NDArray[np.intp], t: FloatArray, q: FloatArray) -> State:
    arm = engine.arm
    assert arm is not None
    elbow_point, tip = arm.positions(q)
    velocity = velocity_in_segment(trajectory, segment, t)
    return arm_state(arm.base, elbow_point, tip, velocity, arm.two_link[0])


class Run:
    """The fixed inputs of one certification and what it has evaluated so far (``sampled``:
    ``(clearance, time, pair)`` of every evaluation's smallest)."""

    def __init__(self, engine: ClearanceEngine, trajectory: Trajectory, elbow: int | None, margin: float, tightness: float | None):
        self.engine, self.trajectory, self.elbow, self.margin, self.tightness = engine, trajectory, elbow, margin, tightness
        obstacles = engine.obstacles
        self.k_count = len(obstacles)
        self.discs = np.array([k for k, o in enumerate(obstacles) if isinstance(o, Obstacle)], dtype=np.intp)
        self.centres = np.array([obstacles[k].center for k in self.discs], dtype=float).reshape(-1, 2)
        self.radii = np.array([o.radius for o in obstacles if isinstance(o, Obstacle)], dtype=float)
        self.levers = np.asarray(engine.levers, dtype=float)
        self.joints = tuple(int(j) for j in engine.body_joints)
        bodies = len(engine.bodies)
        self.body_of_pair = np.repeat(np.arange(bodies), self.k_count)
        self.tip_pairs = np.arange((bodies - 1) * self.k_count, bodies * self.k_count)
        arm = engine.arm
        self.link_lengths = None if arm is None else arm.two_link[0]
        self.base = None if arm is None else arm.base
        self.sampled: list[tuple[float, float, int]] = []
        self.shadows: list[Shadow] = []
        self.disagreement: dict[int, FloatArray] = {}  # per disc, metres

    def evaluate(self, times: FloatArray) -> Samples:
        """Tip points, joint angles and every pair's clearance at ``times`` (seconds)."""
        points = self.trajectory.position(times)
        q, values = self.engine.at_points(points, self.elbow, times)
        check_elbow(self.engine, q, self.elbow, times)
        values = values.reshape(times.size, -1)
        i, pair = np.unravel_index(int(np.argmin(values)), values.shape)
        self.sampled.append((float(values[i, pair]), float(times[i]), int(pair)))
        return Samples(points, q, values)

    def target(self) -> float:
        """The bound an interval must reach, metres: the margin, or (with ``tightness``) within
        ``tightness`` of the smallest clearance evaluated so far."""
        if self.tightness is None:
            return self.margin
        return max(self.margin, min(item[0] for item in self.sampled) - self.tightness)

    def confirm_shadows(self, at_unique: Samples) -> None:
        """Keep the shadows whose analytic clearance to every disc matches the engine's at the
        starting samples within :data:`SHADOW_AGREEMENT` (second-order bounds use only those)."""
        arm = self.engine.arm
        if arm is None or not self.discs.size:
            return
        candidates = shadows_of(self.engine)
        assert at_unique.q is not None
        elbow_all, tip_all = arm.positions(at_unique.q)
        for b in sorted({sh.body for sh in candidates}):
            mine = [sh for sh in candidates if sh.body == b]
            analytic = np.min([_shadow_clearance(sh, arm.base, elbow_all, tip_all, self.centres, self.radii) for sh in mine], axis=0)
            per_disc = np.max(np.abs(analytic - at_unique.c[:, b * self.k_count + self.discs]), axis=0)
            if float(np.max(per_disc)) <= SHADOW_AGREEMENT:
                self.shadows.extend(mine)
                self.disagreement[b] = per_disc

    def pair_bounds(
        self,
        lo: FloatArray,
        hi: FloatArray,
        segment: NDArray[np.intp],
        ends: tuple[Samples, Samples],
        tip_lower: FloatArray,
        target: float,
    ) -> FloatArray:
        """``(n, pairs)`` lower bounds per interval: first order (rule 1), the tip's exact one
        (rule 2), and second order against discs (rule 3) where the first does not settle it."""
        ends_lo, ends_hi = ends
        kin = interval_kinematics(self.trajectory, segment, lo, hi, ends_lo.p, ends_hi.p, self.link_lengths, self.base)
        speed, accel = body_bounds(kin, self.levers, self.joints, self.shadows, self.link_lengths)
        pair_bound = (ends_lo.c + ends_hi.c - speed[:, self.body_of_pair] * (hi - lo)[:, np.newaxis]) / 2
        pair_bound[:, self.tip_pairs] = np.maximum(pair_bound[:, self.tip_pairs], tip_lower)
        # Second order only where the first order does not settle the interval (it never lowers a bound).
        rows = np.flatnonzero(pair_bound.min(axis=1) <= target)
        if self.shadows and rows.size:
            self._second_order(pair_bound, rows, lo, hi, segment, ends, accel, target)
        return pair_bound

    def _second_order(
        self,
        pair_bound: FloatArray,
        rows: NDArray[np.intp],
        lo: FloatArray,
        hi: FloatArray,
        segment: NDArray[np.intp],
        ends: tuple[Samples, Samples],
        accel: FloatArray,
        target: float,
    ) -> None:
        """Raise ``pair_bound``'s rows ``rows`` to the second-order bounds of the confirmed shadows
        against the discs (polygons keep the first order)."""
        ends_lo, ends_hi = ends
        assert ends_lo.q is not None and ends_hi.q is not None and self.base is not None
        both = _state(
            self.engine,
            self.trajectory,
            np.concatenate([segment[rows]] * 2),
            np.concatenate([lo[rows], hi[rows]]),
            np.concatenate([ends_lo.q[rows], ends_hi.q[rows]]),
        )
        state_lo, state_hi = both.half(0), both.half(1)
        second: dict[int, FloatArray] = {}
        for sh in self.shadows:
            if np.all(pair_bound[np.ix_(rows, sh.body * self.k_count + self.discs)] > target):
                continue
            value = second_order(sh, self.base, state_lo, state_hi, self.centres, self.radii, accel[rows, sh.body], lo[rows], hi[rows])
            second[sh.body] = np.minimum(second[sh.body], value) if sh.body in second else value
        for b, value in second.items():
            columns = b * self.k_count + self.discs
            pair_bound[np.ix_(rows, columns)] = np.maximum(pair_bound[np.ix_(rows, columns)], value - self.disagreement[b])

    def result(self, status: Status, done: list[tuple[FloatArray, FloatArray, FloatArray]], queries: int) -> Certification:
        """The certification from the settled intervals ``done`` ((lo, hi, bound) arrays)."""
        all_lo, all_hi, all_bound = (np.concatenate([d[k] for d in done]) for k in range(3))
        order = np.argsort(all_lo, kind="stable")
        all_lo, all_hi, all_bound = all_lo[order], all_hi[order], all_bound[order]
        worst = int(np.argmin(all_bound))
        clearance, time, pair = min(self.sampled, key=lambda item: item[0])
        point = self.trajectory.position(np.array([time]))[0]
        bodies = self.engine.bodies
        return Certification(
            status=status,
            lower_bound=float(all_bound[worst]),
            sampled=Worst(time, bodies[pair // self.k_count], pair % self.k_count, clearance, (float(point[0]), float(point[1]))),
            queries=queries,
            lo=all_lo,
            hi=all_hi,
            bounds=all_bound,
            worst_interval=(float(all_lo[worst]), float(all_hi[worst])),
            tightness=self.tightness,
        )
