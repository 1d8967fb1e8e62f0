"""The search grid of an arm's free directions, and the scores of its nodes.

The free directions f = (a_3, ..., a_N) of links 3..N (:mod:`arm_plan.robot.planar`) are searched
on one grid per layer (a time of the tip's trajectory, :mod:`.redundancy`). The last link's
direction a_N takes :data:`DIRECTIONS` angles over a whole turn (5 degrees apart) for N = 3,
:data:`CHAIN_DIRECTIONS` (10 degrees) for N >= 4. For N >= 4 the links 3..N also bend as an arc,
:math:`a_k = a_N - (N - k) \\kappa`, with the bend :math:`\\kappa` on :data:`BENDS` values in
[-:data:`MAX_BEND`, :data:`MAX_BEND`] / (N - 3) rad, so that link 3 turns at most MAX_BEND from
the last link. For N = 4 that covers the pairs (a_3, a_4) with |a_3 - a_4| <= MAX_BEND at the
grid's resolution (not link 4 folded back over link 3). For more joints it is a two-parameter
slice of the N - 2 free directions. So the grid is not complete for N >= 4 (docs/design.md 7).

Each layer has its grid turned by an offset: at a waypoint with an ``orientation`` the offset puts
a grid line exactly on it; between such waypoints the offsets are interpolated linearly in time,
so the columns of one layer continue into the next.

A node (a layer, a grid cell) scores its configuration's smallest clearance, capped at
:data:`COMFORT` m because more room is not wanted beyond it (smoothness is): in closed form for
disc and stadium bodies against circles (:class:`arm_plan.clearance.planar_bodies.PlanarBodies`,
the engine's value to about 1e-15 m), else by the engine. A node scores -inf where the wrist is
out of reach, links 1 and 2 are near straight or folded, or some joint is not inside its limits
with room to spare (:data:`TRIES`: the strict rule first).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.clearance.planar_bodies import PlanarBodies
from arm_plan.robot.arm import Arm
from arm_plan.robot.planar import two_link
from arm_plan.types import ElbowSign, FloatArray

__all__ = [
    "BENDS",
    "CHAIN_DIRECTIONS",
    "COMFORT",
    "DIRECTIONS",
    "MAX_BEND",
    "QUANTUM",
    "TRIES",
    "Nodes",
    "Wrists",
    "grid",
    "grid_offsets",
    "grid_size",
    "joint_room",
    "score_nodes",
    "wrists",
]

#: Grid of a_N: this many directions over a whole turn (5 degrees apart) for N = 3 ...
DIRECTIONS = 72
#: ... and this many (10 degrees apart) for N >= 4, where every one has BENDS bends.
CHAIN_DIRECTIONS = 36
#: Bends kappa (N >= 4) on this many values in [-MAX_BEND, MAX_BEND] / (N - 3) radians.
BENDS = 9
MAX_BEND = 1.2
#: Clearance in metres beyond which a node is as good as any.
COMFORT = 1.0
#: Node clearances are rounded down to a multiple of this (metres), so that rounding noise (about
#: 1e-15 m between equivalent formulas) decides between paths of equal worth only where a node's
#: clearance lies within that noise of a multiple of QUANTUM (then the two formulas round it to
#: neighbouring multiples).
QUANTUM = 1e-6
#: Per try, (|sin(a_2 - a_1)| below which links 1 and 2 count as singular, radians a joint keeps
#: from its limits): the first is tried first (joint speeds stay within about |wrist speed| /
#: (L 0.3), and a joint limited to one turn cannot cross its seam between layers), the second if
#: no path keeps the first.
TRIES = ((0.3, 0.2), (0.1, 0.05))


def grid_size(count: int) -> int:
    """Grid size of a_N for ``count`` = N - 2 free links."""
    return DIRECTIONS if count == 1 else CHAIN_DIRECTIONS


def grid_offsets(times: FloatArray, fixed: dict[int, float], cell: float) -> FloatArray:
    """Per layer, the grid's turn (radians): an orientation on a grid line where one is given,
    linear in time between, constant before the first and after the last."""
    if not fixed:
        return np.zeros(times.size)
    index = sorted(fixed)
    raw = np.array([(fixed[i] + math.pi) % cell for i in index])
    unwrapped = np.concatenate([[raw[0]], raw[0] + np.cumsum((np.diff(raw) + cell / 2) % cell - cell / 2)])
    out: FloatArray = np.interp(times, times[index], unwrapped)
    return out


def grid(count: int, offset: float) -> FloatArray:
    """``(directions, bends, N - 2)`` one layer's free directions (bends = 1 for N = 3)."""
    directions = grid_size(count)
    last = -math.pi + offset + np.arange(directions) * (2 * math.pi / directions)
    bends = np.zeros(1) if count == 1 else np.linspace(-MAX_BEND, MAX_BEND, BENDS) / (count - 1)
    behind = np.arange(count)[::-1]  # links 3..N: N - k bends behind the last
    return np.asarray(last[:, None, None] - bends[None, :, None] * behind[None, None, :], dtype=float)


class Nodes(NamedTuple):
    """Every node of one elbow sign: its capped clearance (-inf where links 1 and 2 cannot reach
    the wrist or some joint cannot be inside its limits), ``|sin(a_2 - a_1)|`` and the joints'
    smallest room to their limits (radians, capped: :func:`joint_room`), each ``(layers, directions, bends)``; ``seams``:
    ``(layers, directions, bends, k)`` the angles of the k joints limited to one turn or less, in
    [lower, lower + 2 pi) (a step between layers may not change one by more than pi: it would cross
    the limit), or None when no joint is so limited."""

    clearance: FloatArray
    sine: FloatArray
    room: FloatArray
    seams: FloatArray | None = None

    def scores(self, rule: tuple[float, float]) -> FloatArray:
        """The clearances of the nodes that keep ``rule`` = (smallest sine, room), -inf elsewhere."""
        keep = (self.sine >= rule[0]) & (self.room >= rule[1])
        return np.where(keep, self.clearance, -np.inf)


def joint_room(arm: Arm, q: FloatArray) -> FloatArray:
    """``(n,)`` the smallest room (radians) any joint has to its limits, after the best whole turn
    of each (negative: outside them), capped at the largest room a rule of :data:`TRIES` asks
    (more decides nothing); ``q`` wrapped into [-pi, pi). A joint whose limits leave that much
    room around all of [-pi, pi) is not looked at."""
    cap = max(rule[1] for rule in TRIES)
    room = np.full(q.shape[0], cap)
    for j in range(arm.dof):
        low, high = float(arm.lower[j]), float(arm.upper[j])
        if min(-math.pi - low, high - math.pi) >= cap:
            continue
        best = np.full(q.shape[0], -np.inf)
        for turns in (0, -1, 1, -2, 2):
            value = q[:, j] + 2 * math.pi * turns
            best = np.maximum(best, np.minimum(value - low, high - value))
        room = np.minimum(room, best)
    return room


class Wrists(NamedTuple):
    """What the nodes of a set of layers have in common for both elbow signs, flat ``(n,)`` over
    the nodes: the tips (metres, ``(n, 2)``), the free directions (radians, ``(n, N - 2)``), the
    wrists (joint 3's axis, metres, ``(n, 2)``), ``|sin(a_2 - a_1)|`` (-1 where links 1 and 2
    cannot reach the wrist), and the smallest clearance of links 3..N, the tip and the base
    (metres, capped at :data:`COMFORT`; None when the closed form does not cover the arm)."""

    tips: FloatArray
    free: FloatArray
    wrist: FloatArray
    sine: FloatArray
    beyond: FloatArray | None


def wrists(arm: Arm, points: FloatArray, grids: FloatArray, bodies: PlanarBodies | None = None) -> Wrists:
    """:class:`Wrists` of the layers' tips ``points`` (layers, 2) and free directions ``grids``
    (layers, directions, bends, N - 2), with ``bodies`` for the clearances."""
    _, directions, bends, count = grids.shape
    free = grids.reshape(-1, count)
    tips = np.repeat(points, directions * bends, axis=0)
    planar = arm.planar
    w = planar.wrist(tips, free)
    l1, l2 = planar.lengths[0], planar.lengths[1]
    cosine = ((w[:, 0] - planar.axes[0, 0]) ** 2 + (w[:, 1] - planar.axes[0, 1]) ** 2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    sine = np.where(np.abs(cosine) < 1.0, np.sqrt(np.clip(1.0 - cosine * cosine, 0.0, 1.0)), -1.0)
    beyond = None
    if bodies is not None and bodies.covered:
        beyond = np.full(sine.shape, -np.inf)
        reach = sine >= min(TRIES)[0]
        beyond[reach] = np.minimum(bodies.beyond_wrist(w[reach], free[reach], tips[reach]), COMFORT)
    return Wrists(tips, free, w, sine, beyond)


def score_nodes(
    engine: ClearanceEngine,
    points: FloatArray,
    grids: FloatArray,
    elbow: ElbowSign,
    bodies: PlanarBodies | None = None,
    common: Wrists | None = None,
) -> Nodes:
    """:class:`Nodes` of the layers' tips ``points`` (layers, 2) and free directions ``grids``
    (layers, directions, bends, N - 2): the distances only where the loosest rule of
    :data:`TRIES` holds, in closed form by ``bodies`` when they cover the arm and the obstacles,
    else by ``engine``. ``common``: their :func:`wrists`, when known (shared by both elbows)."""
    arm = engine.arm
    assert arm is not None
    layers, directions, bends, _ = grids.shape
    share = wrists(arm, points, grids, bodies) if common is None else common
    a1, a2 = two_link(arm.planar, share.wrist, elbow)
    angles = np.concatenate([a1[:, None], a2[:, None], share.free], axis=1)
    q = arm.planar.joints_from_angles(angles)
    q = q - 2 * math.pi * np.floor((q + math.pi) / (2 * math.pi))
    room = joint_room(arm, q)
    loose = min(TRIES)
    ok: NDArray[np.bool_] = (share.sine >= loose[0]) & (room >= loose[1])
    clearance = np.where(ok, COMFORT, -np.inf)
    if np.any(ok) and engine.obstacles:  # without obstacles every feasible node is comfortable
        if bodies is not None and share.beyond is not None:
            clearance[ok] = np.minimum(bodies.near_base(angles[ok, :2]), share.beyond[ok])
            clearance[ok] = np.minimum(clearance[ok], COMFORT)
        else:
            distances = engine._distances(q[ok], share.tips[ok], exact_below=COMFORT)
            clearance[ok] = np.minimum(distances.reshape(int(ok.sum()), -1).min(axis=1), COMFORT)
    clearance = np.floor(clearance / QUANTUM) * QUANTUM
    shape = (layers, directions, bends)
    limited = np.flatnonzero(arm.upper - arm.lower < 2 * math.pi + 1e-9)
    seams = None
    if limited.size:
        low = arm.lower[limited]
        seams = (low + np.mod(q[:, limited] - low, 2 * math.pi)).reshape(*shape, limited.size)
    return Nodes(clearance.reshape(shape), share.sine.reshape(shape), room.reshape(shape), seams)
