"""Straight edges in the joint space of an arm of 3 or more joints: the nodes' rules and a
certified edge check, for the joint-space search (:mod:`.chain_search`, its step 2).

**Nodes** (:func:`node_ok`): every joint :data:`KEEP` rad inside its limits and
:math:`e \\sin(a_2 - a_1) \\ge` :data:`MIN_SINE` (links 1 and 2 away from stretched and folded,
e the elbow sign). :math:`a_2 - a_1` is linear in q, so the rule holds along an edge iff it holds
at both ends in one branch (:func:`same_branch`); joint limits: the box is convex, the ends
suffice.

**Edges** (:func:`certify_edge`). Along :math:`q(s) = q_a + s (q_b - q_a)`, :math:`s \\in [0, 1]`,
link k turns at the constant rate :math:`|\\Delta a_k| = |\\sum_{i \\le k} s_i \\Delta q_i|` per unit s
(:math:`s_i` the axis signs), so every point of body b moves at most :math:`V_b = \\sum_k
\\mathrm{lever}_{b,k} |\\Delta a_k|` (:attr:`ClearanceEngine.levers`) and, on an interval of
half-width h about a sample c, every clearance of body b is at least :math:`d_b(c) - h V_b`.
Intervals are split in two until that bound exceeds the margin everywhere (clear), or a sample is
at or below it (blocked), or :math:`h \\max_b V_b` falls below :data:`RESOLUTION` m (blocked:
undecided). Metres and radians.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.clearance.engine import ClearanceEngine
    from arm_plan.robot.arm import Arm

__all__ = ["FIRST_PASS", "KEEP", "MIN_SINE", "RESOLUTION", "EdgeCheck", "certify_edge", "node_ok", "nodes_ok", "same_branch"]

#: |sin(a_2 - a_1)| every node and edge keeps (links 1 and 2 away from stretched and folded).
MIN_SINE = 0.1
#: Radians every node keeps from each joint limit.
KEEP = 0.05
#: First sampling of an edge: intervals whose bound moves a body by at most this fraction of the reach.
FIRST_PASS = 0.04
#: An interval still undecided when its bound moves a body by less than this (metres) counts as blocked.
RESOLUTION = 1e-4


class EdgeCheck(NamedTuple):
    """A straight joint edge judged.

    Attributes:
        clear: every configuration of the edge is above the margin (certified).
        bound: clear: a certified lower bound on every clearance along the edge, metres; blocked:
            the smallest value found (a sample's clearance, or the bound left undecided).
        samples: configurations whose distances were computed.
        where: blocked: the edge parameter s in [0, 1] of the blocking sample; clear: NaN.
        pair: blocked: (body index, obstacle index) of the blocking pair; clear: None.
    """

    clear: bool
    bound: float
    samples: int
    where: float
    pair: tuple[int, int] | None


def certify_edge(engine: ClearanceEngine, qa: FloatArray, qb: FloatArray, margin: float) -> EdgeCheck:
    """Judge the straight edge from ``qa`` to ``qb`` (joint angles, radians) against ``margin``
    metres (see the module docstring, step 2)."""
    arm = engine.arm
    assert arm is not None
    dq = np.asarray(qb, dtype=float) - np.asarray(qa, dtype=float)
    if not engine.obstacles:
        return EdgeCheck(True, math.inf, 0, math.nan, None)
    turns = np.abs(np.cumsum(np.asarray(arm.axis_signs, dtype=float) * dq))
    speed = engine.levers @ turns  # (bodies,) metres per unit s
    top = float(speed.max())
    count = max(1, math.ceil(top / (2 * FIRST_PASS * arm.reach)))
    centres, half = (np.arange(count) + 0.5) / count, 0.5 / count
    bound, samples = math.inf, 0
    while True:
        q = np.asarray(qa, dtype=float) + centres[:, None] * dq
        d = engine.distances(q)
        samples += centres.size
        per_body = d.min(axis=2)  # (n, bodies)
        low = per_body.min(axis=1)
        if np.any(low <= margin):
            i = int(np.flatnonzero(low <= margin)[0])
            b, o = np.unravel_index(int(np.argmin(d[i])), d[i].shape)
            return EdgeCheck(False, float(low[i]), samples, float(centres[i]), (int(b), int(o)))
        lower = (per_body - half * speed).min(axis=1)
        done = lower > margin
        if np.any(done):
            bound = min(bound, float(lower[done].min()))
        if np.all(done):
            return EdgeCheck(True, bound, samples, math.nan, None)
        if half * top <= RESOLUTION:
            i = int(np.flatnonzero(~done)[0])
            b, o = np.unravel_index(int(np.argmin(d[i])), d[i].shape)
            return EdgeCheck(False, float(lower[i]), samples, float(centres[i]), (int(b), int(o)))
        rest = centres[~done]
        half /= 2
        centres = np.sort(np.concatenate([rest - half, rest + half]))


def _elbow_angle(arm: Arm, q: FloatArray, elbow: ElbowSign) -> FloatArray:
    """``elbow (a_2 - a_1) = elbow (phi_2 - phi_1 + s_2 q_2)``, radians, for ``q`` (..., N): linear in q."""
    offsets, signs = arm.link_offsets, arm.axis_signs
    return np.asarray(elbow * (offsets[1] - offsets[0] + signs[1] * np.asarray(q, dtype=float)[..., 1]), dtype=float)


def nodes_ok(arm: Arm, q: FloatArray, elbow: ElbowSign) -> NDArray[np.bool_]:
    """:func:`node_ok` of each row of ``q`` (n, N)."""
    inside = np.all((q >= arm.lower + KEEP) & (q <= arm.upper - KEEP), axis=-1)
    out: NDArray[np.bool_] = inside & (np.sin(_elbow_angle(arm, q, elbow)) >= MIN_SINE)
    return out


def node_ok(arm: Arm, q: FloatArray, elbow: ElbowSign) -> bool:
    """Every joint at least :data:`KEEP` rad inside its limits and ``elbow sin(a_2 - a_1) >= MIN_SINE``."""
    return bool(nodes_ok(arm, np.asarray(q, dtype=float)[np.newaxis], elbow)[0])


def same_branch(arm: Arm, qa: FloatArray, qb: FloatArray, elbow: ElbowSign) -> bool:
    """Both ends (each :func:`node_ok`) in one branch of ``elbow sin(a_2 - a_1) >= MIN_SINE``: then so is the edge."""
    ends = _elbow_angle(arm, np.stack([qa, qb]), elbow)
    return bool(math.floor(ends[0] / (2 * math.pi)) == math.floor(ends[1] / (2 * math.pi)))
