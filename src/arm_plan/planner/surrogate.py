"""A fast floating-point model of a placement, for the ``"optimal"`` descent (no certification).

The descent of :mod:`.descent` evaluates many placements of one route's via points; building each
as a :class:`~.timing.Candidate` (exact rational coefficients, an adaptive arc length) costs about
1 ms. :class:`Model` evaluates a whole batch of placements in one pass of array arithmetic: the
knots, time split and knot derivatives follow :func:`.timing.build_candidate` and
:func:`.timing.knot_derivatives` (same rules, vectorised; tested equal), the coefficients are
solved in floating point for all segments at once, and the trajectory is evaluated only at fixed
fractions ``f`` of each segment.

**Coefficients.** With the scaled coefficients :math:`b_i = a_i T^i` a segment of duration ``T``
is :math:`x(fT) = \\sum_{i=0}^{P} b_i f^i`, :math:`f \\in [0, 1]`, and the boundary conditions are
:math:`b_j = x^{(j)}(0)\\, T^j / j!` and :math:`\\sum_{i \\ge j} \\frac{i!}{(i-j)!} b_i = x^{(j)}(T)\\, T^j`
for :math:`j < n = (P + 1)/2`: one constant matrix per order, inverted once.

**What it measures** (SI units: metres, radians), per placement:

- the tip path length :math:`\\sum_k \\int_0^1 |\\sum_i i\\, b_{k,i} f^{i-1}|\\, df` by composite
  Gauss-Legendre (:data:`LENGTH_PANELS` panels of 8 nodes per segment; ~1e-12 relative, ~1e-5
  where the tip stops and turns back inside a segment, a kink of the speed);
- per segment and (body, obstacle) pair, the smallest clearance. For a point, :math:`|p - c| - R`
  at :data:`POINT_SAMPLES` + 1 fractions (ends included); the pairs within :data:`REFINE_BAND` of
  the smallest refined by two Newton steps on :math:`|p(f) - c|^2` between the neighbours of
  their smallest sample (exact to rounding at a simple minimum); for a polygon, its signed
  distance at the same fractions, lowered to its value where :data:`POLYGON_NEWTON_STEPS` Newton
  steps put the minimum of the squared distance to each corner and of the distance to each edge's
  line (every pair; exact to rounding at a simple minimum outside the polygon). With an arm, the
  clearance engine's distance of every body (the numbers the checks use) at
  :data:`CLEARANCE_SAMPLES` + 1 fractions, the smallest lowered to the vertex of the parabola
  through it and its neighbours;
- with an arm and ``motion``, the joint motion :math:`\\sum |\\Delta q_1| + |\\Delta q_2|` in
  radians between consecutive inverse-kinematics samples, :data:`~.joint_travel.MOTION_SAMPLES` per segment
  (each difference wrapped to :math:`(-\\pi, \\pi]`): the total variation of the joint path.

Samples miss what happens between them, so the model only proposes; the checks decide.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from arm_plan.errors import UnreachableError
from arm_plan.planner.joint_travel import MOTION_SAMPLES, wrapped_motion
from arm_plan.planner.result import ViaPoint
from arm_plan.planner.timing import HOLD_TOLERANCE
from arm_plan.scenario import Mode, Obstacle, Polygon, Scenario
from arm_plan.types import FloatArray

if TYPE_CHECKING:
    from arm_plan.clearance.engine import ClearanceEngine

__all__ = [
    "CLEARANCE_SAMPLES",
    "LENGTH_PANELS",
    "POINT_SAMPLES",
    "POLYGON_NEWTON_STEPS",
    "REFINE_BAND",
    "Evaluation",
    "Model",
]

BoolArray = NDArray[np.bool_]

#: Clearance samples per segment with an arm (one more with both ends).
CLEARANCE_SAMPLES = 64
#: Clearance samples per segment for a point end-effector (then refined by Newton steps).
POINT_SAMPLES = 24
#: A point's pairs refined: those whose smallest sample is within this of the smallest, metres.
REFINE_BAND = 0.25
#: Newton steps of a point's polygon minima from the smallest sample (two leave up to 2e-8 m where
#: a quintic runs along an edge; three, rounding).
POLYGON_NEWTON_STEPS = 3
#: Gauss-Legendre panels of 8 nodes per segment for the path length.
LENGTH_PANELS = 4


@lru_cache(maxsize=8)
def _boundary_inverse(order: int) -> FloatArray:
    """Inverse of the ``(P + 1) x (P + 1)`` boundary matrix of the scaled coefficients."""
    n = (order + 1) // 2
    m = np.zeros((order + 1, order + 1))
    for j in range(n):
        m[j, j] = 1.0
        for i in range(j, order + 1):
            m[n + j, i] = math.factorial(i) / math.factorial(i - j)
    out: FloatArray = np.asarray(np.linalg.inv(m), dtype=np.float64)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=8)
def _gauss(panels: int) -> tuple[FloatArray, FloatArray]:
    """Nodes and weights of composite 8-point Gauss-Legendre on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(8)
    edges = np.linspace(0.0, 1.0, panels + 1)
    nodes = ((edges[:-1, None] + edges[1:, None]) / 2 + np.diff(edges)[:, None] / 2 * x).ravel()
    weights = (np.diff(edges)[:, None] / 2 * w).ravel()
    return nodes, weights


@dataclass(frozen=True)
class Evaluation:
    """A batch of ``B`` placements as the model sees them.

    Attributes:
        length: ``(B,)`` tip path lengths, metres.
        minima: ``(B, pairs)`` smallest clearance per segment and (body, obstacle) pair, metres
            (``-inf`` for a placement with a sample out of the arm's reach).
        motion: ``(B,)`` joint motion in radians, or None (no arm, or not asked for); ``inf``
            out of reach.
    """

    length: FloatArray
    minima: FloatArray
    motion: FloatArray | None


class Model:
    """The trajectory through the waypoints and a route's via points, as a function of where the
    via points are (``(n, 2)`` metres, in the order of ``vias``).

    Args:
        scenario: waypoints, durations, order, obstacles.
        vias: the route's via points (in time order, each naming its segment); their positions
            fix which segments hold no via point (holds), :meth:`evaluate` moves them.
        mode: velocity mode.
        engine: the clearance engine with an arm; None (or an engine without arm) measures the
            tip against the scenario's obstacles.
        elbow: the elbow sign held, with an arm.
        motion: compute the joint motion too (with an arm).

    Attributes (read-only by convention): ``engine`` (None for a point), ``elbow`` (+1 or -1),
    ``motion`` (whether joint motion is computed), ``order`` (polynomial order P) and ``count``
    (via points).
    """

    def __init__(
        self,
        scenario: Scenario,
        vias: Sequence[ViaPoint],
        mode: Mode,
        engine: ClearanceEngine | None = None,
        elbow: int | None = None,
        motion: bool = False,
    ) -> None:
        self.engine = engine if engine is not None and engine.arm is not None else None
        self.elbow = 1 if elbow is None else int(elbow)
        self.motion = motion and self.engine is not None
        self.order = scenario.order
        self.count = len(vias)
        matched = scenario.matched_derivatives
        circles = [(k, o) for k, o in enumerate(scenario.obstacles) if isinstance(o, Obstacle)]
        self._circles = np.asarray([k for k, _ in circles], dtype=np.intp)
        self._polygons = [(k, o) for k, o in enumerate(scenario.obstacles) if not isinstance(o, Obstacle)]
        self._obstacle_count = len(scenario.obstacles)
        self._centres = np.asarray([o.center for _, o in circles], dtype=float).reshape(-1, 2)
        self._radii = np.asarray([o.radius for _, o in circles], dtype=float)
        # Knot layout of build_candidate: waypoint k, then the via points of segment k, ...
        knots: list[tuple[float, float]] = []
        via_rows, via_order, wp_rows = [], [], []
        given_rows: list[list[bool]] = [[] for _ in range(matched - 1)]
        values: list[list[tuple[float, float]]] = [[] for _ in range(matched - 1)]
        for k, w in enumerate(scenario.waypoints):
            wp_rows.append(len(knots))
            knots.append(w.position)
            for j in range(matched - 1):
                value = w.derivatives[j] if j < len(w.derivatives) else None
                given_rows[j].append(value is not None)
                values[j].append((0.0, 0.0) if value is None else value)
            if k == len(scenario.waypoints) - 1:
                break
            for i, v in enumerate(vias):
                if v.segment == k:
                    via_rows.append(len(knots))
                    via_order.append(i)
                    knots.append(v.position)
                    for j in range(matched - 1):
                        given_rows[j].append(False)
                        values[j].append((0.0, 0.0))
        self._template = np.asarray(knots, dtype=float)
        m = len(knots)
        self._via_rows = np.asarray(via_rows, dtype=np.intp)
        self._via_order = np.asarray(via_order, dtype=np.intp)
        self._wp_rows = np.asarray(wp_rows, dtype=np.intp)
        self._durations = np.asarray(scenario.durations, dtype=float)
        self._given = np.asarray(given_rows, dtype=bool).reshape(matched - 1, m)
        self._values = np.asarray(values, dtype=float).reshape(matched - 1, m, 2)
        hold = np.hypot(*np.diff(self._template, axis=0).T) <= HOLD_TOLERANCE
        smooth = np.zeros(m, dtype=bool)
        if mode == "smooth" and m > 2:
            smooth[1:-1] = ~(hold[:-1] | hold[1:])
        if matched > 1:
            smooth &= ~self._given[0]
        self._smooth = smooth
        self._matched = matched
        self._minv = _boundary_inverse(self.order)
        self._start_scale = np.array([1.0 / math.factorial(j) for j in range(matched)])
        powers = np.arange(self.order + 1)
        fc = np.linspace(0.0, 1.0, (CLEARANCE_SAMPLES if self.engine is not None else POINT_SAMPLES) + 1)
        self._fc, self._vc = fc, fc[None, :] ** powers[:, None]
        nodes, self._wl = _gauss(LENGTH_PANELS)
        self._dl = powers[:, None] * nodes[None, :] ** np.maximum(powers[:, None] - 1, 0)
        fm = np.linspace(0.0, 1.0, MOTION_SAMPLES + 1)
        self._vm = fm[None, :] ** powers[:, None]

    def knots(self, positions: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Knot positions ``(B, m, 2)`` (metres) and segment durations ``(B, m - 1)`` (seconds) of
        placements ``(B, n, 2)``."""
        z = np.asarray(positions, dtype=float).reshape(-1, self.count, 2)
        knots = np.repeat(self._template[None], z.shape[0], axis=0)
        if self.count:
            knots[:, self._via_rows] = z[:, self._via_order]
        lengths = np.hypot(*np.moveaxis(np.diff(knots, axis=1), -1, 0))
        durations = np.empty(lengths.shape)
        for k in range(self._wp_rows.size - 1):
            lo, hi = int(self._wp_rows[k]), int(self._wp_rows[k + 1])
            if hi - lo == 1:
                durations[:, lo] = self._durations[k]
            else:
                piece = lengths[:, lo:hi]
                durations[:, lo:hi] = self._durations[k] * piece / piece.sum(axis=1, keepdims=True)
        return knots, durations

    def derivatives(self, knots: FloatArray, durations: FloatArray) -> FloatArray:
        """Knot derivatives ``(B, n - 1, m, 2)``, velocity first (the rules of
        :func:`.timing.knot_derivatives`)."""
        out = np.repeat(self._values[None], knots.shape[0], axis=0)
        if self._matched > 1 and knots.shape[1] > 2:
            average = np.diff(knots, axis=1) / durations[..., None]
            mean = (average[:, :-1] + average[:, 1:]) / 2
            out[:, 0, 1:-1] = np.where(self._smooth[1:-1, None], mean, out[:, 0, 1:-1])
        return out

    def coefficients(self, positions: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Scaled coefficients ``(B, segments, P + 1, 2)`` (metres) and durations ``(B, segments)``."""
        knots, durations = self.knots(positions)
        stack = np.concatenate([knots[:, None], self.derivatives(knots, durations)], axis=1)  # (B, n, m, 2)
        powers = durations[:, None, :, None] ** np.arange(self._matched)[None, :, None, None]
        start = stack[:, :, :-1] * powers * self._start_scale[None, :, None, None]
        end = stack[:, :, 1:] * powers
        rhs = np.concatenate([start, end], axis=1)  # (B, P + 1, segments, 2)
        return np.einsum("ij,bjsd->bsid", self._minv, rhs), durations

    def _point_minima(self, b: FloatArray, points: FloatArray) -> FloatArray:
        """``(B, segments, obstacles)`` smallest tip clearance: discs by :meth:`_disc_minima`,
        polygons by :meth:`_polygon_minima`."""
        out = np.empty((*points.shape[:2], self._obstacle_count))
        if self._circles.size:
            out[..., self._circles] = self._disc_minima(b, points)
        for k, polygon in self._polygons:
            out[..., k] = self._polygon_minima(b, points, polygon)
        return out

    def _polygon_minima(self, b: FloatArray, points: FloatArray, polygon: Polygon) -> FloatArray:
        """``(B, segments)`` smallest tip clearance to a convex polygon: the smallest sample of
        its signed distance, lowered to the signed distance where Newton steps
        (:data:`POLYGON_NEWTON_STEPS`) from that sample, kept between its neighbours, put the
        minimum of the squared distance to each corner and of the distance to each edge's line.
        Outside the polygon the nearest point is a corner or inside an edge, so at a simple
        minimum one of these is the segment's exact minimum (to rounding); each is the signed
        distance of a point of the segment, so never below the segment's true minimum. (The
        parabola through the samples, used before, was off by up to 1 cm near a corner and jumped
        whenever the smallest sample moved.)"""
        sampled = polygon.signed_distance(points)  # (B, S, samples)
        i = np.argmin(sampled, axis=2)[..., None]  # (B, S, 1)
        corners, m = polygon.ccw, polygon.ccw.shape[0]
        edges = np.roll(corners, -1, axis=0) - corners
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.hypot(edges[:, 0], edges[:, 1])[:, None]
        shape = (*i.shape[:2], 2 * m)  # per segment: the m corners, then the m edges
        lo, hi = self._fc[np.maximum(i - 1, 0)], self._fc[np.minimum(i + 1, self._fc.size - 1)]
        f = np.broadcast_to(self._fc[i], shape)
        powers = np.arange(self.order + 1)
        zero = np.zeros((*shape, 1))
        for _ in range(POLYGON_NEWTON_STEPS):
            value = f[..., None] ** powers  # (B, S, 2m, P + 1)
            first = powers * np.concatenate([zero, value[..., :-1]], axis=-1)
            second = powers * np.concatenate([zero, first[..., :-1]], axis=-1)
            r = np.einsum("bski,bsid->bskd", value[..., :m, :], b) - corners
            v = np.einsum("bski,bsid->bskd", first, b)
            a = np.einsum("bski,bsid->bskd", second, b)
            (vx, vy), (ax, ay), (nx, ny) = np.moveaxis(v, -1, 0), np.moveaxis(a, -1, 0), normals.T
            rx, ry = r[..., 0], r[..., 1]
            g1 = np.concatenate([rx * vx[..., :m] + ry * vy[..., :m], vx[..., m:] * nx + vy[..., m:] * ny], axis=-1)
            corner_curvature = vx[..., :m] ** 2 + vy[..., :m] ** 2 + rx * ax[..., :m] + ry * ay[..., :m]
            g2 = np.concatenate([corner_curvature, ax[..., m:] * nx + ay[..., m:] * ny], axis=-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                f = np.clip(np.where(g2 > 0, f - g1 / g2, f), lo, hi)
        refined = polygon.signed_distance(np.einsum("bski,bsid->bskd", f[..., None] ** powers, b))  # (B, S, 2m)
        out: FloatArray = np.minimum(np.min(sampled, axis=2), np.min(refined, axis=2))
        return out

    def _disc_minima(self, b: FloatArray, points: FloatArray) -> FloatArray:
        """``(B, segments, discs)`` smallest tip clearance: the smallest sample; for the pairs
        within :data:`REFINE_BAND` of a placement's smallest (in any placement of the batch, so
        all are treated alike), two Newton steps on :math:`|p(f) - c|^2` between the neighbours
        of the smallest sample (exact to rounding at a simple minimum)."""
        d = points[:, :, :, None, :] - self._centres  # (B, segments, samples, obstacles, 2)
        squared = d[..., 0] ** 2 + d[..., 1] ** 2
        i = np.argmin(squared, axis=2)  # (B, segments, obstacles)
        out: FloatArray = np.sqrt(np.min(squared, axis=2)) - self._radii
        near = out <= np.min(out, axis=(1, 2), keepdims=True) + REFINE_BAND
        segment, obstacle = np.nonzero(np.any(near, axis=0))
        i = i[:, segment, obstacle]  # (B, K)
        last = self._fc.size - 1
        lo, hi, f = self._fc[np.maximum(i - 1, 0)], self._fc[np.minimum(i + 1, last)], self._fc[i]
        coefficients = b[:, segment]  # (B, K, P + 1, 2)
        centres = self._centres[obstacle]  # (K, 2)
        powers = np.arange(self.order + 1)
        for _ in range(2):
            value = f[..., None] ** powers  # (B, K, P + 1)
            first = powers * np.concatenate([np.zeros((*value.shape[:-1], 1)), value[..., :-1]], axis=-1)
            second = powers * np.concatenate([np.zeros((*value.shape[:-1], 1)), first[..., :-1]], axis=-1)
            r = np.einsum("bki,bkid->bkd", value, coefficients) - centres
            v = np.einsum("bki,bkid->bkd", first, coefficients)
            a = np.einsum("bki,bkid->bkd", second, coefficients)
            g1 = np.sum(r * v, axis=-1)
            g2 = np.sum(v * v + r * a, axis=-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                f = np.clip(np.where(g2 > 0, f - g1 / g2, f), lo, hi)
        r = np.einsum("bki,bkid->bkd", f[..., None] ** powers, coefficients) - centres
        refined = np.hypot(r[..., 0], r[..., 1]) - self._radii[obstacle]
        out[:, segment, obstacle] = np.minimum(out[:, segment, obstacle], refined)
        return out

    def evaluate(self, positions: FloatArray, exact_below: float | None = None) -> Evaluation:
        """Lengths, per-pair smallest clearances and (with ``motion``) joint motion of a batch
        ``(B, n, 2)`` of placements (or one ``(n, 2)``).

        ``exact_below`` (metres, with an arm): the engine's broad phase
        (:meth:`~arm_plan.clearance.engine.ClearanceEngine.at_points`): a pair's samples farther
        than that from its obstacle by the broad phase's bound hold the bound, so a pair's
        minimum at or below ``exact_below`` is the one computed without it, and one above is
        above it. None: every sample exact."""
        b, durations = self.coefficients(positions)
        batch, segments = durations.shape
        velocity = np.einsum("bsid,in->bsnd", b, self._dl)
        length = np.einsum("bsn,n->b", np.hypot(velocity[..., 0], velocity[..., 1]), self._wl)
        points = np.einsum("bsid,if->bsfd", b, self._vc)  # (B, segments, samples, 2)
        motion: FloatArray | None = None
        if self.engine is None:
            return Evaluation(length, self._point_minima(b, points).reshape(batch, -1), None)
        try:
            values = self.engine.at_points(points.reshape(-1, 2), self.elbow, exact_below=exact_below)[1]
            values = values.reshape(batch, segments, points.shape[2], -1)
            if self.motion:
                assert self.engine.arm is not None
                fine = np.einsum("bsid,if->bsfd", b, self._vm).reshape(-1, 2)
                q = self.engine.arm.inverse_kinematics(fine, self.elbow).reshape(batch, -1, 2)
                motion = wrapped_motion(q)
        except UnreachableError:
            if batch == 1:
                pairs = segments * len(self.engine.bodies) * self._obstacle_count
                return Evaluation(length, np.full((1, pairs), -np.inf), np.full(1, np.inf) if self.motion else None)
            parts = [self.evaluate(z, exact_below) for z in np.asarray(positions, dtype=float).reshape(batch, self.count, 2)]
            return Evaluation(
                np.concatenate([p.length for p in parts]),
                np.concatenate([p.minima for p in parts]),
                np.concatenate([p.motion for p in parts if p.motion is not None]) if self.motion else None,
            )
        return Evaluation(length, _minima(values, exact_below).reshape(batch, -1), motion)


def _minima(values: FloatArray, exact_below: float | None) -> FloatArray:
    """:func:`_refined_minima` of ``values (batch, segments, samples, pairs)``; with
    ``exact_below``, only for the pairs with an entry at or below it somewhere in the batch (the
    others hold the broad phase's bounds: their smallest sample is kept, a bound above
    ``exact_below``)."""
    if exact_below is None:
        return _refined_minima(values)
    near = np.flatnonzero(np.any(values <= exact_below, axis=(0, 1, 2)))
    out: FloatArray = values.min(axis=2) if near.size < values.shape[-1] else np.empty(values.shape[:2] + values.shape[3:])
    out[..., near] = _refined_minima(values[..., near])
    return out


def _refined_minima(values: FloatArray) -> FloatArray:
    """Per ``(..., pair)`` the smallest of ``values (..., samples, pair)`` along the samples,
    lowered to the vertex of the parabola through the smallest sample and its neighbours when
    that vertex lies between them."""
    moved = np.moveaxis(values, -2, -1)
    shape, samples = moved.shape[:-1], moved.shape[-1]
    rows = moved.reshape(-1, samples)
    index = np.arange(rows.shape[0])
    i = np.argmin(rows, axis=1)
    low = rows[index, i]
    c = np.clip(i, 1, samples - 2)
    v0, v1, v2 = rows[index, c - 1], rows[index, c], rows[index, c + 1]
    curvature = v0 - 2 * v1 + v2
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = (v0 - v2) / (2 * curvature)
        vertex = v1 - curvature * offset**2 / 2
    ok = (curvature > 0) & (np.abs(offset) <= 1)
    out: FloatArray = np.where(ok, np.minimum(low, vertex), low).reshape(shape)
    return out
