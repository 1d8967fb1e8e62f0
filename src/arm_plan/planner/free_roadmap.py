"""A roadmap of an arm's free directions, searched when the grid of :mod:`.free_grid` has no path.

The grid of :mod:`.free_grid` is complete for N = 3 only: for N >= 4 it is an arc family (links
3..N bent by one constant angle). This module searches a *roadmap* instead: one set of K nodes,
free-direction vectors f = (a_3, ..., a_N) in radians, the same at every layer, turned by the
layer's grid offset like the grid (:func:`~.free_grid.grid_offsets`: node f sits at f + offset
(1, ..., 1); the nodes whose a_N is on the grid's line for an orientation sit exactly on it), and
a neighbour graph: an edge joins two nodes whose every component differs by at most a step, on
the torus (a whole turn wraps).

**Node sets.**

- N = 4: the whole torus (a_3, a_4) on a lattice of :data:`TORUS_CELLS` x :data:`TORUS_CELLS`
  (10 degrees apart), a step of :data:`TORUS_STEP` cells in each component. Complete at that
  resolution: link 4 may fold back over link 3.
- N >= 5: a tree grown from roots (a batched RRT on the (N - 2)-torus, seeded): the nodes of the
  arc family of :func:`~.free_grid.grid` and :data:`SEEDS` uniform samples, each where links 1 and
  2 reach the wrist :math:`w = p - \\sum_{k \\ge 3} L_k u(a_k)` at one of :data:`REACH_LAYERS`
  layers at least, plus :data:`SLICE` such samples with a_N on each oriented layer's grid line,
  reachable there. Each round moves the nearest node of each of :data:`GROW` uniform targets
  towards it and keeps the moves that reach (uniform samples alone are wasted: most put the wrist
  out of links 1-2's annulus, and in 3 to 6 dimensions they are too sparse to have neighbours
  within a step). The components left are then bridged: a straight chain of nodes joins each to
  the rest, so the graph is connected. Edges within :data:`SAMPLE_STEP` rad per component.
  Sampled: not complete.

**Search.** :func:`graph_path` is :func:`.free_dp.best_path` on the graph: max-min over the
layers, then, among the paths as good, the least squared motion (the sum over steps of the
squared component changes, radians squared; the offsets' own change between layers, the same
for every node, is left out as in the grid); a step may not change a joint limited to one turn
by more than pi (``seams`` of :class:`~.free_grid.Nodes`; that pass runs only when the plain
path crosses one). Both passes run over a padded ``(K, degree)`` neighbour index array, one
layer at a time. :func:`search_roadmap` first searches the layers just before the grid's failing
one alone (a necessary condition, cheap), so a problem that no path can do costs little more
than the grid.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.clearance.planar_bodies import PlanarBodies
from arm_plan.planner.free_grid import TRIES, Wrists, grid, score_nodes
from arm_plan.robot.planar import Planar, wrap
from arm_plan.types import ElbowSign, FloatArray

__all__ = [
    "SAMPLES",
    "SAMPLE_STEP",
    "SLICE",
    "TORUS_CELLS",
    "TORUS_STEP",
    "Roadmap",
    "RoadmapFound",
    "components",
    "graph_path",
    "roadmap",
    "search_roadmap",
    "torus_roadmap",
]

IntArray = NDArray[np.intp]

#: N = 4: the lattice of (a_3, a_4), this many values per component (10 degrees apart) ...
TORUS_CELLS = 36
#: ... and the largest step between layers, in cells per component.
TORUS_STEP = 2
#: N >= 5: the nodes of the grown tree at most, its seed, the uniform samples drawn for its roots
#: and the roots kept of them, the targets drawn per round, the rounds at most, and how far a
#: node moves towards its target (a share of SAMPLE_STEP).
SAMPLES = 3000
SEED = 19
BATCH = 20000
SEEDS = 20
GROW = 100
ROUNDS = 200
GROW_STEP = 0.95
#: N >= 5: samples per oriented layer with a_N on its orientation.
SLICE = 300
#: N >= 5: the largest step between layers per component, radians.
SAMPLE_STEP = 0.35
#: Layers before the grid's failing one searched first (:func:`search_roadmap`).
WINDOW = 12
#: Rows per block of the pairwise distances.
CHUNK = 256
#: Layers on which a sample's reach is tested (evenly spread).
REACH_LAYERS = 16


class Roadmap(NamedTuple):
    """Nodes and their neighbour graph.

    Attributes:
        nodes: ``(K, N - 2)`` free directions before the layer's offset, radians.
        neighbours: ``(K, degree)`` the nodes a path may come from at the layer before (every node
            is its own neighbour; rows are padded with the node itself).
        costs: ``(K, degree)`` the squared motion of each such step, radians squared (on the torus).
    """

    nodes: FloatArray
    neighbours: IntArray
    costs: FloatArray


class RoadmapFound(NamedTuple):
    """The roadmap's best path: ``values`` (layers, N - 2) the free directions per layer (not
    unwrapped; None without a path), ``worst`` and ``layer`` as :func:`graph_path`'s, and the
    rule of :data:`~.free_grid.TRIES` it keeps."""

    values: FloatArray | None
    worst: float
    layer: int
    rule: tuple[float, float]


def _chebyshev(a: FloatArray, b: FloatArray) -> FloatArray:
    """``(len(a), len(b))`` the largest component difference between every pair, on the torus
    (radians; the components are in [-pi, pi), so a difference d wraps to min(|d|, 2 pi - |d|))."""
    out = np.zeros((a.shape[0], b.shape[0]))
    for k in range(a.shape[1]):
        change = np.abs(b[None, :, k] - a[:, None, k])
        np.maximum(out, np.minimum(change, 2 * math.pi - change), out=out)
    return out


def _nearest(a: FloatArray, b: FloatArray) -> tuple[FloatArray, IntArray]:
    """For each row of ``a``, the Chebyshev distance on the torus to its nearest row of ``b``, and that row."""
    distance = np.empty(a.shape[0])
    index = np.empty(a.shape[0], dtype=np.intp)
    for start in range(0, a.shape[0], CHUNK):
        block = _chebyshev(a[start : start + CHUNK], b)
        index[start : start + CHUNK] = np.argmin(block, axis=1)
        distance[start : start + CHUNK] = block[np.arange(block.shape[0]), index[start : start + CHUNK]]
    return distance, index


def _graph(nodes: FloatArray, step: float) -> Roadmap:
    """The neighbour graph of ``nodes``: every pair within ``step`` rad in every component (on the
    torus), both ways, and every node with itself; rows padded with the node itself."""
    size = nodes.shape[0]
    own = np.arange(size)
    reach = step * (1 + 1e-9) + 1e-12
    order = np.argsort(nodes[:, 0], kind="stable")  # by the first component: a block's neighbours are a band
    first = nodes[order, 0]
    rows_list, columns_list = [], []
    for start in range(0, size, CHUNK):
        low, high = first[start] - reach, first[min(start + CHUNK, size) - 1] + reach
        bands = [(low, high), (low + 2 * math.pi, math.inf), (-math.inf, high - 2 * math.pi)]  # and across the seam
        band = np.unique(
            np.concatenate([np.arange(np.searchsorted(first, a, "left"), np.searchsorted(first, b, "right")) for a, b in bands])
        )
        block = order[start : start + CHUNK]
        near = np.nonzero(_chebyshev(nodes[block], nodes[order[band]]) <= reach)
        rows_list.append(block[near[0]])
        columns_list.append(order[band[near[1]]])
    rows, columns = np.concatenate(rows_list), np.concatenate(columns_list)
    by_row = np.argsort(rows, kind="stable")
    rows, columns = rows[by_row], columns[by_row]  # itself included
    degree = np.bincount(rows, minlength=size)
    starts = np.concatenate([[0], np.cumsum(degree)[:-1]])
    neighbours = np.repeat(own[:, None], int(degree.max()), axis=1)
    neighbours[rows, np.arange(rows.size) - starts[rows]] = columns
    change = wrap(nodes[neighbours] - nodes[:, None, :])
    return Roadmap(nodes, neighbours, np.sum(change * change, axis=-1))


def components(road: Roadmap) -> IntArray:
    """``(K,)`` the connected component of each node of ``road`` (its smallest node index), by
    propagating the smallest label along the edges until nothing changes."""
    labels = np.arange(road.neighbours.shape[0])
    while True:
        new = labels[road.neighbours].min(axis=1)
        np.minimum.at(new, road.neighbours.ravel(), np.repeat(new, road.neighbours.shape[1]))  # both ways
        new = new[new]
        if np.array_equal(new, labels):
            return labels
        labels = new


def _bridged(nodes: FloatArray, step: float) -> Roadmap:
    """The graph of ``nodes`` made connected: each component but the largest is joined to the
    nodes gathered so far by a straight chain on the torus (nodes at most ``GROW_STEP`` x ``step``
    apart per component) from its node nearest them (Chebyshev)."""
    labels = np.unique(components(_graph(nodes, step)), return_inverse=True)[1]
    count = np.bincount(labels)
    if count.size == 1:
        return _graph(nodes, step)
    main = int(np.argmax(count))
    gathered = [nodes[labels == main]]
    for label in np.argsort(-count, kind="stable")[1:]:
        part = nodes[labels == label]
        joined = np.concatenate(gathered)
        distance, index = _nearest(part, joined)
        k = int(np.argmin(distance))
        change = wrap(joined[index[k]] - part[k])
        pieces = max(1, math.ceil(float(np.max(np.abs(change))) / (GROW_STEP * step)))
        chain = part[k] + change * (np.arange(1, pieces) / pieces)[:, None]
        gathered += [part, wrap(chain)]
    return _graph(np.concatenate(gathered), step)


@functools.cache
def torus_roadmap(cells: int = TORUS_CELLS, step: int = TORUS_STEP) -> Roadmap:
    """N = 4: the lattice (a_3, a_4) = -pi + (i, j) 2 pi / ``cells``, edges ``step`` cells apart at
    most per component (``(2 step + 1)^2`` neighbours each)."""
    values = -math.pi + np.arange(cells) * (2 * math.pi / cells)
    nodes = np.stack(np.meshgrid(values, values, indexing="ij"), axis=-1).reshape(-1, 2)
    road = _graph(nodes, step * 2 * math.pi / cells)
    for array in road:  # shared by every plan (cached): nobody may write to it
        array.setflags(write=False)
    return road


def _reachable(planar: Planar, points: FloatArray, free: FloatArray) -> NDArray[np.bool_]:
    """``(layers, n)`` where links 1 and 2 reach the wrist of each tip ``points`` (layers, 2) and
    free directions ``free`` (layers, n, N - 2), with |sin(a_2 - a_1)| at least the loosest rule's."""
    layers, n, count = free.shape
    w = planar.wrist(np.repeat(points, n, axis=0), free.reshape(-1, count))
    l1, l2 = planar.lengths[0], planar.lengths[1]
    cosine = (np.sum((w - planar.axes[0]) ** 2, axis=1) - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    out: NDArray[np.bool_] = (1.0 - cosine * cosine >= min(TRIES)[0] ** 2).reshape(layers, n)
    return out


def _slices(
    planar: Planar, points: FloatArray, offsets: FloatArray, fixed: dict[int, float], cell: float, rng: np.random.Generator
) -> FloatArray:
    """Up to :data:`SLICE` seeded samples per oriented layer, a_N on its orientation's grid line,
    that links 1 and 2 reach at that layer."""
    count = planar.dof - 2
    kept = [np.zeros((0, count))]
    for i, angle in sorted(fixed.items()):
        column = round(float(angle + math.pi - offsets[i]) / cell) % round(2 * math.pi / cell)
        batch = rng.uniform(-math.pi, math.pi, (BATCH, count))
        batch[:, -1] = -math.pi + column * cell
        ok = _reachable(planar, points[i : i + 1], batch[None] + offsets[i])[0]
        kept.append(batch[ok][:SLICE])
    return np.concatenate(kept)


def _grown(planar: Planar, points: FloatArray, offsets: FloatArray, roots: FloatArray, rng: np.random.Generator) -> FloatArray:
    """``roots`` and a tree grown from them (a batched RRT on the torus): each round draws
    :data:`GROW` uniform targets, moves each target's nearest node :data:`GROW_STEP` x
    :data:`SAMPLE_STEP` rad (Chebyshev) towards it, and keeps the new nodes that links 1 and 2
    reach at one of :data:`REACH_LAYERS` layers; until :data:`SAMPLES` nodes or :data:`ROUNDS`."""
    count = planar.dof - 2
    layers = np.unique(np.linspace(0, points.shape[0] - 1, REACH_LAYERS).round().astype(np.intp))
    nodes = roots
    for _ in range(ROUNDS):
        if nodes.shape[0] >= SAMPLES or not nodes.shape[0]:
            break
        targets = rng.uniform(-math.pi, math.pi, (GROW, count))
        _, near = _nearest(targets, nodes)
        change = wrap(targets - nodes[near])
        longest = np.max(np.abs(change), axis=1, keepdims=True)
        moved = nodes[near] + change * np.minimum(1.0, GROW_STEP * SAMPLE_STEP / np.maximum(longest, 1e-300))
        moved = wrap(moved)
        ok = _reachable(planar, points[layers], moved[None] + offsets[layers, None, None]).any(axis=0)
        nodes = np.concatenate([nodes, moved[ok]])
    return nodes


def _roots(planar: Planar, points: FloatArray, offsets: FloatArray, nodes: FloatArray) -> FloatArray:
    """The ``nodes`` that links 1 and 2 reach at one of :data:`REACH_LAYERS` layers."""
    layers = np.unique(np.linspace(0, points.shape[0] - 1, REACH_LAYERS).round().astype(np.intp))
    ok = _reachable(planar, points[layers], nodes[None] + offsets[layers, None, None]).any(axis=0)
    out: FloatArray = nodes[ok]
    return out


def roadmap(planar: Planar, points: FloatArray, offsets: FloatArray, fixed: dict[int, float], cell: float) -> Roadmap:
    """The roadmap of an arm of ``planar.dof`` >= 4 joints for the layers' tips ``points``
    (layers, 2), grid ``offsets`` (layers,) and orientations ``fixed`` (layer -> radians) on grid
    lines ``cell`` rad apart (see the module docstring)."""
    count = planar.dof - 2
    if count == 2:
        return torus_roadmap()
    rng = np.random.default_rng(SEED)
    arc = wrap(grid(count, 0.0).reshape(-1, count))
    uniform = rng.uniform(-math.pi, math.pi, (BATCH, count))
    roots = np.concatenate([_roots(planar, points, offsets, arc), _roots(planar, points, offsets, uniform)[:SEEDS]])
    roots = np.concatenate([roots, _slices(planar, points, offsets, fixed, cell, rng)])
    if not roots.shape[0]:  # nothing reaches: the arc family, scored -inf, says so
        roots = arc
    return _bridged(_grown(planar, points, offsets, roots, rng), SAMPLE_STEP)


def graph_path(
    scores: FloatArray, neighbours: IntArray, costs: FloatArray, margin: float = -math.inf, seams: FloatArray | None = None
) -> tuple[list[int], float, int]:
    """Max-min, then least squared motion among the paths as good, over ``scores`` (layers, K):
    each layer's node, the worst node score, and its layer. A path at layer i may come from
    ``neighbours[j]`` (K, degree) at layer i - 1 at the motion ``costs[j]``; with ``seams``
    (layers, K, k) a step may not change any of them by more than pi. No path (when no path
    reaches a layer above ``margin``): the best score reaching that layer (-inf: none) and the layer.
    """
    layers = scores.shape[0]
    # per layer i >= 1, the steps from layer i - 1 that keep every seam (None: every step)
    masks = [
        None if seams is None else np.all(np.abs(seams[i][:, None, :] - seams[i - 1][neighbours]) <= math.pi, axis=-1)
        for i in range(1, layers)
    ]
    best = scores[0].copy()
    if not best.max() > margin:
        return [], float(best.max()), 0
    for i in range(1, layers):
        reach = best[neighbours]
        keep = masks[i - 1]
        if keep is not None:
            reach = np.where(keep, reach, -np.inf)
        best = np.minimum(reach.max(axis=1), scores[i])
        if not best.max() > margin:
            return [], float(best.max()), i
    bottleneck = float(best.max())
    allowed = scores >= bottleneck
    cost = np.where(allowed[0], 0.0, np.inf)
    back = np.zeros(scores.shape, dtype=np.intp)
    rows = np.arange(scores.shape[1])
    for i in range(1, layers):
        total = cost[neighbours] + costs
        keep = masks[i - 1]
        if keep is not None:
            total = np.where(keep, total, np.inf)
        back[i] = np.argmin(total, axis=1)
        cost = np.where(allowed[i], total[rows, back[i]], np.inf)
    path = [int(np.argmin(cost))]
    for i in range(layers - 1, 0, -1):
        path.append(int(neighbours[path[-1], back[i, path[-1]]]))
    path.reverse()
    worst = int(np.argmin([scores[i, j] for i, j in enumerate(path)]))
    return path, bottleneck, worst


def _crosses(path: list[int], seams: FloatArray | None) -> bool:
    """Whether a step of ``path`` changes a joint limited to one turn by more than pi."""
    if seams is None or len(path) < 2:
        return False
    values = seams[np.arange(len(path)), path]
    return bool(np.any(np.abs(np.diff(values, axis=0)) > math.pi))


def _oriented(grid_nodes: FloatArray, angle: float | None) -> NDArray[np.bool_]:
    """``(K,)`` the nodes ``grid_nodes`` (K, N - 2) whose a_N is ``angle`` (every node: None)."""
    if angle is None:
        return np.ones(grid_nodes.shape[0], dtype=bool)
    out: NDArray[np.bool_] = np.abs(wrap(grid_nodes[:, -1] - angle)) <= 1e-6
    return out


def search_roadmap(
    engine: ClearanceEngine,
    bodies: PlanarBodies,
    points: FloatArray,
    offsets: FloatArray,
    fixed: dict[int, float],
    elbow: ElbowSign,
    margin: float,
    first: int,
    road: Roadmap,
    road_wrists: Callable[[], Wrists],
) -> RoadmapFound:
    """The best path on ``road`` (:func:`roadmap`, built for these layers) for the layers' tips
    ``points`` (layers, 2), grid ``offsets``, orientations ``fixed`` (layer -> radians) and
    ``elbow``; ``road_wrists()`` gives the road's :func:`~.free_grid.wrists` at every layer
    (shared by both elbows, computed only when needed): the
    first rule of :data:`~.free_grid.TRIES` whose path exceeds ``margin`` (else the best try).
    The layers from :data:`WINDOW` before ``first`` (where the grid's paths fail) to 2 after it
    are searched first, alone, under the loosest rule and without the seams: the part of any path
    over them is a path of theirs as good, so when they have none above the margin there is none,
    and the answer is no path (worst -inf)."""
    grids = road.nodes[None, :, :] + offsets[:, None, None]
    low, high = max(0, first - WINDOW), min(points.shape[0], first + 3)
    window = score_nodes(engine, points[low:high], grids[low:high, :, None, :], elbow, bodies).scores(TRIES[-1])[:, :, 0]
    for i, angle in fixed.items():
        if low <= i < high:
            window[i - low, ~_oriented(grids[i], angle)] = -np.inf
    if not graph_path(window, road.neighbours, road.costs, margin)[0]:  # a path's part would be one
        return RoadmapFound(None, -math.inf, first, TRIES[-1])
    nodes = score_nodes(engine, points, grids[:, :, None, :], elbow, bodies, road_wrists())
    seams = None if nodes.seams is None else nodes.seams[:, :, 0, :]
    tries = []
    for rule in TRIES:
        scores = nodes.scores(rule)[:, :, 0]
        for i, angle in fixed.items():  # only the nodes on the orientation
            scores[i, ~_oriented(grids[i], angle)] = -np.inf
        path, worst, layer = graph_path(scores, road.neighbours, road.costs, margin)
        if path and _crosses(path, seams):  # only then the seam-aware pass
            path, worst, layer = graph_path(scores, road.neighbours, road.costs, margin, seams)
        tries.append((path, worst, layer, rule))
        if path:
            break
    path, worst, layer, rule = max(tries, key=lambda t: t[1])
    if not path:
        return RoadmapFound(None, worst, layer, rule)
    return RoadmapFound(grids[np.arange(len(path)), path], worst, layer, rule)
