"""Certified clearance: a lower bound that holds for the whole continuous trajectory.

Sampling can miss a body that dips into an obstacle between two samples. Here every interval
:math:`[t_i, t_{i+1}]` between samples, inside one polynomial segment, gets a lower bound on each
(body, obstacle) clearance that no motion inside the interval can beat; intervals are split until
every bound exceeds the margin, a sample is at or below it (a collision), or an interval is
shorter than ``min_interval`` (uncertain). Each pair's bound is the largest of those that apply
(derivations, and the list of assumptions with how each is enforced: docs/certification.md):

1. **First order (every body).** If every point of body ``b`` moves at most ``V_b`` m/s, then
   :math:`c(t) \\ge \\tfrac12 (c_i + c_{i+1} - V_b \\Delta t)`. ``V_b`` follows the geometry:
   the engine's levers, ``V_b <= levers[b, 0] W1 + levers[b, 1] W2`` with ``W1, W2`` the joint-rate
   bounds, or the tighter link-frame bound of the body's shadow (:mod:`arm_plan.clearance.bounds`).
2. **Exact for the tip** (a point): :mod:`arm_plan.clearance.tip_bounds` for a circle, from the
   polynomial :math:`|p(t) - o|^2`; :mod:`arm_plan.clearance.polygon_bounds` for a polygon, from
   the distances to its edges and corners along the polynomial (computed where the first-order
   bound does not settle the interval already).
3. **Second order for every body with a shadow** (disc, stadium, polygon) against circles: from each end of the interval,
   :math:`c(t_0 + s) \\ge c_0 + \\beta s - K s^2 / 2` (:func:`arm_plan.clearance.bounds.second_order`).
   Against a polygon obstacle a body other than the tip keeps the first-order bound.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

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
from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.clearance.polygon_bounds import polygon_minima
from arm_plan.clearance.tip_bounds import point_minima
from arm_plan.errors import ArmPlanError
from arm_plan.geometry.obstacles import Obstacle, Polygon, Shape
from arm_plan.robot.link_shadows import Shadow, nearest, shadows_of, world_ends
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray, unique_sorted

__all__ = ["Certification", "CertificationError", "Status", "certify", "speed_bounds"]

Status = Literal["clear", "collision", "uncertain"]

#: Most pieces an interval is split into in one round.
MAX_PIECES = 32
#: A shadow is used only if its analytic clearance matches the engine's within this, metres; the
#: largest disagreement seen (per obstacle: far obstacles change no near bound) is also taken off
#: its second-order bounds.
SHADOW_AGREEMENT = 1e-9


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


def speed_bounds(trajectory: Trajectory, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Upper bounds in m/s on the tip speed over each interval ``[lo, hi]`` inside ``segment``."""
    return derivative_bounds(trajectory, segment, lo, hi, 1)


def _check_engine(engine: ClearanceEngine, trajectory: Trajectory, elbow: int | None) -> None:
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


def _check_intervals(trajectory: Trajectory, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray) -> None:
    """Every interval has positive length and lies inside its own segment (one polynomial)."""
    knots = trajectory.knots
    if np.any(hi <= lo) or np.any(lo < knots[segment]) or np.any(hi > knots[segment + 1]):
        i = int(np.flatnonzero((hi <= lo) | (lo < knots[segment]) | (hi > knots[segment + 1]))[0])
        raise CertificationError(f"interval [{lo[i]!r}, {hi[i]!r}] s is empty or straddles a knot of segment {int(segment[i])}")


def _check_elbow(engine: ClearanceEngine, q: FloatArray | None, elbow: int | None, times: FloatArray) -> None:
    """The elbow sign is held at every sample (so the joint path is the IK branch certified)."""
    if engine.arm is None or q is None:
        return
    elbow_point, tip = engine.arm.positions(q)
    u1, u2 = elbow_point - engine.arm.base, tip - elbow_point
    sign = np.sign(u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0])
    if np.any(sign != elbow):
        i = int(np.flatnonzero(sign != elbow)[0])
        raise CertificationError(f"the elbow sign is not held at t = {times[i]:.9g} s (expected {elbow:+d})")


def _shadow_clearance(
    shadow: Shadow, base: FloatArray, elbow: FloatArray, tip: FloatArray, centres: FloatArray, radii: FloatArray
) -> FloatArray:
    """``(n, k)`` analytic planar signed clearance of a shadow to every disc."""
    _, distance, inside = nearest(shadow, world_ends(shadow, base, elbow, tip), centres)
    out: FloatArray = np.where(inside, -distance, distance) - shadow.radius - radii[np.newaxis, :]
    return out


def _tip_minima(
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


class _Samples:
    """Tip points, joint angles and pair clearances at the two ends of every open interval."""

    def __init__(self, p: FloatArray, q: FloatArray | None, c: FloatArray):
        self.p, self.q, self.c = p, q, c

    def take(self, index: NDArray[np.intp] | NDArray[np.bool_]) -> _Samples:
        return _Samples(self.p[index], None if self.q is None else self.q[index], self.c[index])

    @staticmethod
    def join(first: _Samples, second: _Samples) -> _Samples:
        q = None if first.q is None or second.q is None else np.concatenate([first.q, second.q])
        return _Samples(np.concatenate([first.p, second.p]), q, np.concatenate([first.c, second.c]))


def _split(
    lo: FloatArray,
    hi: FloatArray,
    segment: NDArray[np.intp],
    ends_lo: _Samples,
    ends_hi: _Samples,
    tip_lower: FloatArray,
    tip_hit: NDArray[np.bool_],
    pieces: NDArray[np.int_],
    evaluate: Callable[[FloatArray], _Samples],
) -> tuple[FloatArray, FloatArray, NDArray[np.intp], _Samples, _Samples, FloatArray, NDArray[np.bool_]]:
    """Every interval ``i`` cut into ``pieces[i]`` equal ones; new samples at the inner cuts.
    Split intervals inherit the tip's exact bound of their parent (a subset's minimum is larger)."""
    parent = np.repeat(np.arange(lo.size), pieces)
    first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    j = np.arange(parent.size) - first[parent]  # piece index within its parent
    width = (hi - lo)[parent] / pieces[parent]
    new_lo = np.where(j == 0, lo[parent], lo[parent] + j * width)
    new_hi = np.where(j == pieces[parent] - 1, hi[parent], lo[parent] + (j + 1) * width)
    inner = j > 0
    at_cuts = evaluate(new_lo[inner])
    cut_index = np.cumsum(inner) - 1  # sample index of each piece's lo among the inner cuts
    samples_lo = _Samples.join(ends_lo, at_cuts)
    samples_hi = _Samples.join(ends_hi, at_cuts)
    lo_index = np.where(inner, lo.size + cut_index, parent)
    last = j == pieces[parent] - 1
    hi_index = np.where(last, parent, lo.size + cut_index + 1)  # the next piece's lo cut
    return (new_lo, new_hi, segment[parent], samples_lo.take(lo_index), samples_hi.take(hi_index), tip_lower[parent], tip_hit[parent])


def _state(engine: ClearanceEngine, trajectory: Trajectory, segment: NDArray[np.intp], t: FloatArray, q: FloatArray) -> State:
    arm = engine.arm
    assert arm is not None
    elbow_point, tip = arm.positions(q)
    velocity = velocity_in_segment(trajectory, segment, t)
    return arm_state(arm.base, elbow_point, tip, velocity, arm.two_link[0])


class _Run:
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

    def evaluate(self, times: FloatArray) -> _Samples:
        """Tip points, joint angles and every pair's clearance at ``times`` (seconds)."""
        points = self.trajectory.position(times)
        q, values = self.engine.at_points(points, self.elbow, times)
        _check_elbow(self.engine, q, self.elbow, times)
        values = values.reshape(times.size, -1)
        i, pair = np.unravel_index(int(np.argmin(values)), values.shape)
        self.sampled.append((float(values[i, pair]), float(times[i]), int(pair)))
        return _Samples(points, q, values)

    def target(self) -> float:
        """The bound an interval must reach, metres: the margin, or (with ``tightness``) within
        ``tightness`` of the smallest clearance evaluated so far."""
        if self.tightness is None:
            return self.margin
        return max(self.margin, min(item[0] for item in self.sampled) - self.tightness)

    def confirm_shadows(self, at_unique: _Samples) -> None:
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
        ends: tuple[_Samples, _Samples],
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
        ends: tuple[_Samples, _Samples],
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


def _pieces(ends: tuple[_Samples, _Samples], bound: FloatArray, target: float) -> NDArray[np.int_]:
    """Pieces to split each interval into: about 4 sqrt(deficit / room), the second-order bound's
    deficit falling with the square of the width; the factor 4 trades samples for rounds
    (2 <= m <= MAX_PIECES; any m is sound)."""
    ends_min = np.minimum(ends[0].c, ends[1].c).min(axis=1)
    room = np.maximum(ends_min - target, 1e-300)
    pieces: NDArray[np.int_] = np.clip(np.ceil(4 * np.sqrt(np.maximum(ends_min - bound, 0.0) / room)), 2, MAX_PIECES).astype(int)
    return pieces


def _settle(
    run: _Run,
    lo: FloatArray,
    hi: FloatArray,
    segment: NDArray[np.intp],
    ends: tuple[_Samples, _Samples],
    tip: tuple[FloatArray, NDArray[np.bool_]],
    min_interval: float,
    max_rounds: int,
) -> tuple[Status, list[tuple[FloatArray, FloatArray, FloatArray]]]:
    """Bound every interval, keep the settled ones and split the others, round by round: the
    status and the settled intervals ``(lo, hi, bound)``."""
    margin, tightness = run.margin, run.tightness
    ends_lo, ends_hi = ends
    tip_lower, tip_hit = tip
    done: list[tuple[FloatArray, FloatArray, FloatArray]] = []  # (lo, hi, bound) of settled intervals
    status: Status = "clear"
    for _ in range(max_rounds):
        dt = hi - lo
        target = run.target()
        bound = run.pair_bounds(lo, hi, segment, (ends_lo, ends_hi), tip_lower, target).min(axis=1)
        collided = (np.minimum(ends_lo.c, ends_hi.c).min(axis=1) <= margin) | tip_hit
        certified = bound > margin
        if tightness is not None:
            certified &= (bound >= target) | (dt < min_interval)
        if np.any(collided):
            status = "collision"
            done.append((lo, hi, bound))
            break
        done.append((lo[certified], hi[certified], bound[certified]))
        todo = ~certified
        if not np.any(todo):
            break
        if np.any(todo & (dt < min_interval)):
            status = "uncertain"
            done.append((lo[todo], hi[todo], bound[todo]))
            break
        lo, hi, segment = lo[todo], hi[todo], segment[todo]
        ends_lo, ends_hi = ends_lo.take(todo), ends_hi.take(todo)
        tip_lower, tip_hit = tip_lower[todo], tip_hit[todo]
        pieces = _pieces((ends_lo, ends_hi), bound[todo], target)
        lo, hi, segment, ends_lo, ends_hi, tip_lower, tip_hit = _split(
            lo, hi, segment, ends_lo, ends_hi, tip_lower, tip_hit, pieces, run.evaluate
        )
    else:
        status = "uncertain"
        done.append((lo, hi, np.full(lo.size, -math.inf)))
    return status, done


def certify(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: int | None = None,
    margin: float = 0.0,
    intervals_per_segment: int = 20,
    min_interval: float = 1e-9,
    max_rounds: int = 200,
    tightness: float | None = None,
) -> Certification:
    """Certify that ``trajectory`` stays more than ``margin`` metres from every obstacle.

    Args:
        engine: the distance engine (arm or point, and the obstacles).
        trajectory: the tip trajectory.
        elbow: the elbow sign held throughout (None for a point).
        margin: clearance to exceed, metres.
        intervals_per_segment: intervals each polynomial segment starts with.
        min_interval: intervals shorter than this (seconds) are not split further.
        max_rounds: most splitting rounds.
        tightness: if given (metres), once clear keep splitting intervals whose bound is more than
            this below the smallest sampled clearance, so ``lower_bound`` comes within about
            ``tightness`` of the true minimum. None stops as soon as the margin is certified.

    Raises:
        UnreachableError: a sample is out of the arm's reach (see :meth:`Arm.inverse_kinematics`).
        CertificationError: the engine or trajectory breaks an assumption of the certificate.
    """
    _check_engine(engine, trajectory, elbow)
    queries_before = engine.queries
    if len(engine.bodies) * len(engine.obstacles) == 0:
        empty = np.empty(0)
        return Certification("clear", math.inf, None, 0, empty, empty, empty, (0.0, trajectory.duration))
    run = _Run(engine, trajectory, elbow, margin, tightness)
    edges = [np.linspace(a, b, intervals_per_segment + 1) for a, b in itertools.pairwise(trajectory.knots)]
    lo = np.concatenate([e[:-1] for e in edges])
    hi = np.concatenate([e[1:] for e in edges])
    segment = np.repeat(np.arange(len(edges)), intervals_per_segment)
    _check_intervals(trajectory, segment, lo, hi)
    unique = unique_sorted(np.concatenate([lo, hi]))
    at_unique = run.evaluate(unique)
    ends_lo, ends_hi = at_unique.take(np.searchsorted(unique, lo)), at_unique.take(np.searchsorted(unique, hi))
    # The tip's exact minima on the starting intervals; split intervals inherit their parent's.
    enough = run.target()
    tip_ends = (ends_lo.c[:, run.tip_pairs], ends_hi.c[:, run.tip_pairs])
    tip_lower, tip_hit = _tip_minima(
        trajectory,
        segment,
        lo,
        hi,
        engine.obstacles,
        run.discs,
        enough + 1e-9 * (1 + abs(enough)),
        margin,
        run.sampled,
        run.tip_pairs,
        tip_ends,
    )
    run.confirm_shadows(at_unique)
    status, done = _settle(run, lo, hi, segment, (ends_lo, ends_hi), (tip_lower, tip_hit), min_interval, max_rounds)
    return run.result(status, done, engine.queries - queries_before)
