"""The free directions of an arm of 3 or more joints, chosen along the whole motion to stay clear.

The tip's trajectory p(t) is planned first (:mod:`.chain_plan`). This module chooses the
directions f(t) = (a_3, ..., a_N) of links 3..N (:mod:`arm_plan.robot.planar`). The goals are:
every body clear of the obstacles, the joints inside their limits, links 1 and 2 away from their
singularity, and f continuous, so that no joint ever jumps.

**Layers.** They sit at the tip trajectory's knots and between them, at most :data:`LAYER_DT` s
apart. Each has its grid of free directions and its nodes' scores (:mod:`.free_grid`: the family,
the orientations, the scores and the rules of :data:`~.free_grid.TRIES`, the strict one first).

**Search.** :func:`arm_plan.planner.free_dp.best_path` finds the path whose worst node is best
(max-min), then, among the paths as good, the one of least squared motion; a step between layers
is small and never crosses a joint limited to one turn. The path's corners are rounded off by a
smoothing filter when the smoothed path keeps the rule and most of its clearance. Its values
become the knots of :class:`arm_plan.robot.motion.FreeDirections`, with the trajectory's order,
velocities by central differences (zero at the ends) and, for order >= 5, accelerations likewise.
For N >= 4, when the grid has no path, the roadmap of :mod:`.free_roadmap` is searched the same
way (its path then goes on as the grid's would).
The caller checks the whole motion: a node's clearance says nothing about what happens between
layers.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.clearance.planar_bodies import PlanarBodies
from arm_plan.planner.free_dp import best_path, crosses
from arm_plan.planner.free_grid import COMFORT, TRIES, Wrists, grid, grid_offsets, grid_size, score_nodes, wrists
from arm_plan.planner.free_roadmap import Roadmap, roadmap, search_roadmap
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import ElbowSign, FloatArray

__all__ = ["COMFORT", "FreeLayers", "FreeSearch", "choose_free_directions", "layer_times"]

#: Passes of the smoothing filter over the grid path, and the share of its worst clearance the
#: smoothed path must keep (else fewer passes).
SMOOTHING = 16
SMOOTH_KEEP = 0.9
#: Largest time between layers, seconds.
LAYER_DT = 0.15


class FreeSearch(NamedTuple):
    """The free directions chosen for one elbow sign.

    Attributes:
        free: the free directions over the trajectory's time; None when no continuous choice keeps
            every layer feasible and above the margin.
        worst: the smallest node clearance along the chosen path (capped at :data:`COMFORT`),
            metres; without a path, the best any path reaches up to ``time`` (-inf: none is
            feasible there).
        time: when that node is, seconds (without a path: the first layer no path reaches above
            the margin).
    """

    free: FreeDirections | None
    worst: float
    time: float


def layer_times(trajectory: Trajectory, density: int = 1) -> FloatArray:
    """The trajectory's knots and, between each pair, times at most ``LAYER_DT / density`` s apart."""
    knots = trajectory.knots
    parts = [np.linspace(a, b, max(2, math.ceil((b - a) * density / LAYER_DT) + 1))[:-1] for a, b in itertools.pairwise(knots)]
    return np.concatenate([*parts, knots[-1:]])


def _interpolate(times: FloatArray, values: FloatArray, order: int) -> FreeDirections:
    """Piecewise polynomials of ``order`` through ``values`` (m, N - 2) at ``times``: central
    differences for velocity (zero at the ends), likewise acceleration for order >= 5."""
    if order < 3:
        return FreeDirections.through(times, values, np.zeros((0, *values.shape)))
    velocity = np.zeros_like(values)
    velocity[1:-1] = (values[2:] - values[:-2]) / (times[2:] - times[:-2])[:, None]
    derivatives = [velocity]
    if order >= 5:
        acceleration = np.zeros_like(values)
        acceleration[1:-1] = (velocity[2:] - velocity[:-2]) / (times[2:] - times[:-2])[:, None]
        derivatives.append(acceleration)
    derivatives += [np.zeros_like(values)] * ((order + 1) // 2 - 1 - len(derivatives))
    return FreeDirections.through(times, values, np.array(derivatives))


@dataclass(frozen=True)
class FreeLayers:
    """One tip trajectory's layers at one density, and what their nodes share for both elbows.

    Attributes:
        trajectory: the tip's trajectory (seconds, metres).
        times: ``(layers,)`` the layers' times, seconds (:func:`layer_times`).
        fixed: layer index -> the last link's direction there (radians), at the oriented waypoints.
        offsets: ``(layers,)`` each layer's grid turn, radians (:func:`~.free_grid.grid_offsets`).
        grids: ``(layers, directions, bends, N - 2)`` the free directions of every node, radians.
        bodies: the arm's bodies in closed form.
        common: the nodes' wrists, and the clearances beyond them (:func:`~.free_grid.wrists`).
        arm: the arm.
    """

    trajectory: Trajectory
    times: FloatArray
    fixed: dict[int, float]
    offsets: FloatArray
    grids: FloatArray
    bodies: PlanarBodies
    common: Wrists
    arm: Arm

    @classmethod
    def build(cls, engine: ClearanceEngine, trajectory: Trajectory, orientations: dict[float, float], density: int = 1) -> FreeLayers:
        """The layers of ``trajectory`` at ``density`` layers per :data:`LAYER_DT` seconds, with the
        ``orientations`` (waypoint time in seconds, a knot -> the last link's direction, radians)."""
        assert engine.arm is not None and engine.arm.dof >= 3
        times = layer_times(trajectory, density)
        fixed = {int(np.argmin(np.abs(times - t))): angle for t, angle in orientations.items()}
        count = engine.arm.dof - 2
        offsets = grid_offsets(times, fixed, 2 * math.pi / grid_size(count))
        grids = np.stack([grid(count, float(offset)) for offset in offsets])
        bodies = PlanarBodies(engine.arm, engine.obstacles)
        common = wrists(engine.arm, trajectory.position(times), grids, bodies)
        return cls(trajectory, times, fixed, offsets, grids, bodies, common, engine.arm)

    @property
    def points(self) -> FloatArray:
        """``(layers, 2)`` the tip at each layer, metres."""
        return self.common.tips[:: self.grids.shape[1] * self.grids.shape[2]]

    @functools.cached_property
    def road(self) -> Roadmap:
        """The roadmap of these layers (N >= 4, :func:`~.free_roadmap.roadmap`), built once for
        both elbows."""
        return roadmap(self.arm.planar, self.points, self.offsets, self.fixed, 2 * math.pi / self.grids.shape[1])

    @functools.cached_property
    def road_wrists(self) -> Wrists:
        """The roadmap's nodes' :func:`~.free_grid.wrists` at every layer, computed once for both elbows."""
        grids = self.road.nodes[None, :, :] + self.offsets[:, None, None]
        return wrists(self.arm, self.points, grids[:, :, None, :], self.bodies)


def choose_free_directions(
    engine: ClearanceEngine, layers: FreeLayers, elbow: ElbowSign, margin: float = 0.0, fallback: bool = True
) -> FreeSearch:
    """The free directions along ``layers.trajectory`` (the tip's, seconds and metres) for ``elbow``.

    Args:
        engine: the arm's clearance engine (its arm has 3 or more joints).
        layers: the trajectory's layers (:meth:`FreeLayers.build`; one for both elbows).
        elbow: the elbow sign of links 1 and 2.
        margin: the clearance to exceed, metres: the first of :data:`TRIES` whose best path
            exceeds it is kept (else the best of them).
        fallback: for N >= 4, when the grid has no path, search the roadmap of
            :mod:`.free_roadmap` (slower; False: the grid alone).
    """
    grids, fixed, points = layers.grids, layers.fixed, layers.points
    directions = grids.shape[1]
    cell = 2 * math.pi / directions
    tries = []
    nodes = score_nodes(engine, points, grids, elbow, layers.bodies, layers.common)
    for rule in TRIES:
        scores = nodes.scores(rule)
        for i, angle in fixed.items():  # only the column on the orientation
            column = round(float(angle + math.pi - layers.offsets[i]) / cell) % directions
            keep = scores[i, column].copy()
            scores[i] = -np.inf
            scores[i, column] = keep
        found = best_path(scores, margin)
        if found[0] and crosses(found[0], nodes.seams):  # rare: only then the slower, seam-aware pass
            found = best_path(scores, margin, nodes.seams)
        tries.append((*found, rule))
        if tries[-1][0]:
            break
    path, worst, layer, rule = max(tries, key=lambda t: t[1])
    values = np.array([grids[i, a, b] for i, (a, b) in enumerate(path)]) if path else None
    if values is None and grids.shape[-1] >= 2 and fallback:  # N >= 4: the arc grid is not complete; the roadmap (free_roadmap.py)
        shared = layers.road, lambda: layers.road_wrists  # both built once per layers, for both elbows
        road = search_roadmap(engine, layers.bodies, points, layers.offsets, fixed, elbow, margin, layer, *shared)
        if road.values is not None or road.worst > worst:
            values, worst, layer, rule = road
    if values is None:
        return FreeSearch(None, worst, float(layers.times[layer]))
    values = np.unwrap(values, axis=0)
    for i, angle in fixed.items():  # exactly the orientation (the grid line holds it to rounding)
        values[i, -1] = angle + 2 * math.pi * round((values[i, -1] - angle) / (2 * math.pi))
    values = _smoothed(engine, layers.bodies, points, values, elbow, set(fixed), rule, min(worst, COMFORT))
    return FreeSearch(_interpolate(layers.times, values, layers.trajectory.order), worst, float(layers.times[layer]))


def _smoothed(
    engine: ClearanceEngine,
    bodies: PlanarBodies,
    points: FloatArray,
    values: FloatArray,
    elbow: ElbowSign,
    fixed: set[int],
    rule: tuple[float, float],
    worst: float,
) -> FloatArray:
    """The grid path ``values`` (layers, N - 2) with its corners rounded off: :data:`SMOOTHING`
    passes of ``(v[i-1] + 2 v[i] + v[i+1]) / 4`` on every layer but the ends and the oriented
    ones, kept only if every layer still keeps ``rule`` and a clearance of at least
    ``SMOOTH_KEEP * worst``; else half as many passes, down to none (the grid path itself)."""
    inner = np.array([i for i in range(1, values.shape[0] - 1) if i not in fixed], dtype=np.intp)
    passes = SMOOTHING
    while passes and inner.size:
        smooth = values.copy()
        for _ in range(passes):
            smooth[inner] = (smooth[inner - 1] + 2 * smooth[inner] + smooth[inner + 1]) / 4
        scores = score_nodes(engine, points, smooth[:, None, None, :], elbow, bodies).scores(rule)
        if float(scores.min()) >= SMOOTH_KEEP * worst:
            return smooth
        passes //= 2
    return values
