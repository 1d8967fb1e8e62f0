"""Per-interval bounds for certification: joint rates, body speeds and accelerations, and the
second-order clearance bound of a body shadow. The derivations are in docs/certification.md.

Notation (metres, seconds, radians): base ``b`` (joint 1's axis), elbow ``e`` (joint 2's axis),
tip ``p``; ``u1 = (e - b)/L1``, ``u2 = (p - e)/L2``; ``w1``, ``w2`` the absolute angular speeds
of link 1 and link 2; ``θ`` the angle from ``u1`` to ``u2`` (the elbow angle, sign held).

- Tip: ``S >= |ṗ|``, ``Ap >= |p̈|`` over the interval by the finite Taylor series at its centre.
- ``ṗ · u2 = L1 w1 sin θ`` and ``ṗ · u1 = -L2 w2 sin θ``, so ``|w1| <= S / (L1 s)`` and
  ``|w2| <= S / (L2 s)`` with ``s <= |sin θ|`` on the interval.
- ``p̈ · u2 = L1 ẇ1 sin θ - L1 w1² cos θ - L2 w2²``, so the elbow's acceleration
  ``|ë| <= L1 |ẇ1| + L1 w1² <= (Ap + L1 W1² + L2 W2²) / s + L1 W1²``.
- A point ``x = (1-ξ) e + ξ p + η J (p - e)`` of link 2 (``ξ, η`` fixed, in units of L2) has
  ``|ẋ| <= (|x - p| |ė| + |x - e| |ṗ|) / L2`` and the same with accelerations; a point of link 1
  has ``|ẋ| <= |x - b| |ė| / L1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.tip_bounds import _taylor
from arm_plan.robot.link_shadows import Shadow, nearest, perp, world_ends
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = [
    "Kinematics",
    "State",
    "arm_state",
    "body_bounds",
    "combine",
    "derivative_bounds",
    "interval_kinematics",
    "second_order",
    "velocity_in_segment",
]


def _taylor_at(trajectory: Trajectory, segment: NDArray[np.intp], t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per axis ``(n, P + 1)`` Taylor coefficients :math:`x^{(k)}(t)/k!` in each row's segment."""
    local = t - trajectory.knots[segment]
    return _taylor(trajectory.x.coefficients[segment], local), _taylor(trajectory.y.coefficients[segment], local)


def derivative_bounds(trajectory: Trajectory, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray, derivative: int) -> FloatArray:
    """Upper bounds on ``|d^derivative p / dt^derivative|`` over each interval ``[lo, hi]`` inside
    ``segment`` (m/s for 1, m/s² for 2): per axis, with :math:`T_j = x^{(j)}(t_c)/j!` at the centre
    and half width h, :math:`\\sum_{k \\ge 0} |x^{(d+k)}(t_c)| h^k / k! = \\sum_k \\frac{(d+k)!}{k!} |T_{d+k}| h^k`."""
    return _bounds_from(_taylor_at(trajectory, segment, (lo + hi) / 2), (hi - lo) / 2, trajectory.order, derivative)


def _bounds_from(taylor: tuple[FloatArray, FloatArray], half: FloatArray, order: int, derivative: int) -> FloatArray:
    total = np.zeros((2, half.size))
    for axis, coefficients in enumerate(taylor):
        for k in range(order - derivative + 1):
            total[axis] += math.factorial(derivative + k) / math.factorial(k) * np.abs(coefficients[:, derivative + k]) * half**k
    out: FloatArray = np.hypot(total[0], total[1])
    return out


def velocity_in_segment(trajectory: Trajectory, segment: NDArray[np.intp], t: FloatArray) -> FloatArray:
    """``(n, 2)`` tip velocities in m/s at ``t``, each from its own segment's polynomial."""
    x, y = _taylor_at(trajectory, segment, t)
    return np.stack([x[:, 1], y[:, 1]], axis=-1)


@dataclass(frozen=True)
class Kinematics:
    """Bounds over each of ``n`` intervals (arrays ``(n,)``).

    Attributes:
        tip_speed: ``S`` m/s. tip_accel: ``Ap`` m/s².
        w1, w2: bounds on ``|w1|``, ``|w2|`` rad/s (inf near a singularity).
        elbow_speed: ``L1 W1`` m/s. elbow_accel: ``Ae`` m/s².
    """

    tip_speed: FloatArray
    tip_accel: FloatArray
    w1: FloatArray
    w2: FloatArray
    elbow_speed: FloatArray
    elbow_accel: FloatArray


def interval_kinematics(
    trajectory: Trajectory,
    segment: NDArray[np.intp],
    lo: FloatArray,
    hi: FloatArray,
    p_lo: FloatArray,
    p_hi: FloatArray,
    link_lengths: tuple[float, float] | None,
    base: FloatArray | None,
) -> Kinematics:
    """Joint-rate and body-motion bounds over each interval (``link_lengths`` None for a point)."""
    taylor, half = _taylor_at(trajectory, segment, (lo + hi) / 2), (hi - lo) / 2
    s = _bounds_from(taylor, half, trajectory.order, 1)
    a = _bounds_from(taylor, half, trajectory.order, 2)
    if link_lengths is None or base is None:
        zero = np.zeros_like(s)
        return Kinematics(s, a, zero, zero, zero, zero)
    l1, l2 = link_lengths
    r_lo, r_hi = np.hypot(*(p_lo - base).T), np.hypot(*(p_hi - base).T)
    dt = hi - lo
    # |p - b| changes at most S m/s, so it stays within these on the interval
    r_min = np.maximum((r_lo + r_hi - s * dt) / 2, 0.0)
    r_max = (r_lo + r_hi + s * dt) / 2
    cos_min = (r_min**2 - l1**2 - l2**2) / (2 * l1 * l2)
    cos_max = (r_max**2 - l1**2 - l2**2) / (2 * l1 * l2)
    inside = (cos_min > -1.0) & (cos_max < 1.0)
    sin_min = np.where(inside, np.sqrt(np.clip(1.0 - np.maximum(cos_min**2, cos_max**2), 0.0, 1.0)), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        w1 = np.where(sin_min > 0, s / (l1 * sin_min), np.inf)
        w2 = np.where(sin_min > 0, s / (l2 * sin_min), np.inf)
        elbow_accel = np.where(sin_min > 0, (a + l1 * w1**2 + l2 * w2**2) / sin_min + l1 * w1**2, np.inf)
    return Kinematics(s, a, w1, w2, l1 * w1, elbow_accel)


def body_bounds(
    kin: Kinematics,
    levers: FloatArray,
    body_joints: tuple[int, ...],
    shadows: list[Shadow],
    link_lengths: tuple[float, float] | None,
) -> tuple[FloatArray, FloatArray]:
    """``(n, bodies)`` speed bounds (m/s) and ``(n, bodies)`` acceleration bounds (m/s², inf where
    not derived) for every body: the levers' rigid-body bound, or the link-frame bound of the
    body's shadow where it is tighter. The last body is the tip (``S`` and ``Ap``)."""
    n, count = kin.tip_speed.size, len(body_joints)
    speed = np.empty((n, count))
    accel = np.full((n, count), np.inf)
    with np.errstate(invalid="ignore"):  # inf - inf near a singularity
        for b, joint in enumerate(body_joints):
            if joint == 0:
                speed[:, b] = 0.0
                accel[:, b] = 0.0
            else:
                speed[:, b] = (levers[b, 0] * kin.w1 if levers[b, 0] else 0.0) + (levers[b, 1] * kin.w2 if levers[b, 1] else 0.0)
        speed[:, -1] = kin.tip_speed
        accel[:, -1] = kin.tip_accel
        if link_lengths is None:
            return speed, accel
        l1, l2 = link_lengths
        tip = np.array([l2, 0.0])  # the tip and joint 2's axis in link 2's frame: (L2, 0) and (0, 0)
        by_body: dict[int, list[Shadow]] = {}
        for shadow in shadows:
            by_body.setdefault(shadow.body, []).append(shadow)
        for b, items in by_body.items():
            v = np.zeros(n)
            acc = np.zeros(n)
            for shadow in items:
                r = shadow.radius
                for end in shadow.ends:
                    if shadow.joint == 1:
                        d = float(np.hypot(*end)) + r
                        v = np.maximum(v, d * kin.elbow_speed / l1)
                        acc = np.maximum(acc, d * kin.elbow_accel / l1)
                    else:
                        to_tip, to_elbow = float(np.hypot(*(end - tip))) + r, float(np.hypot(*end)) + r
                        v = np.maximum(v, (to_tip * kin.elbow_speed + to_elbow * kin.tip_speed) / l2)
                        acc = np.maximum(acc, (to_tip * kin.elbow_accel + to_elbow * kin.tip_accel) / l2)
            speed[:, b] = np.minimum(speed[:, b], np.where(np.isnan(v), np.inf, v))
            accel[:, b] = np.where(np.isnan(acc), np.inf, acc)
    return speed, accel


@dataclass(frozen=True)
class State:
    """Arm state at ``n`` sample times: tip ``p``, its velocity ``v`` (in the interval's segment),
    elbow ``e`` (all (n, 2), metres and m/s) and the absolute angular speeds ``w1``, ``w2`` (n,)."""

    p: FloatArray
    v: FloatArray
    e: FloatArray
    w1: FloatArray
    w2: FloatArray

    def half(self, which: int) -> State:
        """The first (0) or second (1) half of the rows."""
        n = self.w1.size // 2
        rows = slice(0, n) if which == 0 else slice(n, 2 * n)
        return State(self.p[rows], self.v[rows], self.e[rows], self.w1[rows], self.w2[rows])


def arm_state(base: FloatArray, elbow: FloatArray, tip: FloatArray, velocity: FloatArray, link_lengths: tuple[float, float]) -> State:
    """Angular speeds from ``ṗ = L1 w1 J u1 + L2 w2 J u2`` (exact at the samples)."""
    l1, l2 = link_lengths
    u1, u2 = (elbow - base) / l1, (tip - elbow) / l2
    sin_theta = u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0]
    w1 = np.einsum("ij,ij->i", velocity, u2) / (l1 * sin_theta)
    w2 = -np.einsum("ij,ij->i", velocity, u1) / (l2 * sin_theta)
    return State(tip, velocity, elbow, w1, w2)


def _expansion(
    shadow: Shadow, base: FloatArray, state: State, centres: FloatArray, radii: FloatArray, accel: FloatArray, tau: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(c0, β, K)`` each ``(n, k)``: ``c(t0 + s) >= c0 + β s - K s² / 2`` for ``|s| <= tau``."""
    ends = world_ends(shadow, base, state.e, state.p)  # (n, m, 2)
    o = centres[np.newaxis, :, :]  # (1, k, 2)
    x, rho, _ = nearest(shadow, ends, centres)  # a material point of the hull's boundary (the nearest one)
    d = x - o
    n0 = np.where(rho[..., np.newaxis] > 0, d / np.where(rho > 0, rho, 1.0)[..., np.newaxis], np.array([1.0, 0.0]))
    # the support value of the hull swept by the disc in direction n0: any n0 gives a valid bound
    h0 = np.einsum("nkj,nmj->nkm", n0, ends).min(axis=2) - np.einsum("nkj,nkj->nk", n0, np.broadcast_to(o, n0.shape)) - shadow.radius
    if shadow.joint == 1:
        omega = state.w1[:, np.newaxis]
        origin, v_origin = base[np.newaxis, np.newaxis, :], np.zeros((1, 1, 2))
    else:
        omega = state.w2[:, np.newaxis]
        origin = state.e[:, np.newaxis, :]
        v_origin = (state.w1[:, np.newaxis] * perp(state.e - base))[:, np.newaxis, :]
    vx = v_origin + omega[..., np.newaxis] * perp(x - origin)
    jn = perp(n0)
    rho_n = np.einsum("nkj,nkj->nk", n0, d)
    beta = np.einsum("nkj,nkj->nk", n0, vx) + omega * np.einsum("nkj,nkj->nk", jn, d)
    gamma = np.einsum("nkj,nkj->nk", jn, vx)
    t = tau[:, np.newaxis]
    n_max = np.maximum(rho_n + t * np.abs(beta) + t**2 * np.abs(omega * gamma), 0.0)
    k = accel[:, np.newaxis] + omega**2 * (n_max + np.maximum(rho_n - h0, 0.0)) - 2 * omega * gamma
    c0 = h0 - radii[np.newaxis, :]
    # rounding: every term above is a few operations on coordinates of size `scale`
    scale = 1.0 + np.abs(o).sum(axis=-1) + radii[np.newaxis, :] + rho + shadow.radius
    return c0 - 1e-13 * scale, beta, k


def second_order(
    shadow: Shadow,
    base: FloatArray,
    at_lo: State,
    at_hi: State,
    centres: FloatArray,
    radii: FloatArray,
    accel: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
) -> FloatArray:
    """``(n, k)`` lower bounds on the shadow's clearance to each disc over ``[lo, hi]``:
    ``min_t max(Q_lo(t - lo), Q_hi(t - hi))`` of the two one-sided quadratic models."""
    tau = hi - lo
    n = lo.size
    both = State(*(np.concatenate([getattr(at_lo, f), getattr(at_hi, f)]) for f in ("p", "v", "e", "w1", "w2")))
    c, beta, k = _expansion(shadow, base, both, centres, radii, np.concatenate([accel, accel]), np.concatenate([tau, tau]))
    return combine(c[:n], beta[:n], k[:n], c[n:], beta[n:], k[n:], tau[:, np.newaxis])


def combine(ca: FloatArray, ba: FloatArray, ka: FloatArray, cb: FloatArray, bb: FloatArray, kb: FloatArray, tau: FloatArray) -> FloatArray:
    """``min_{u in [0, tau]} max(qa(u), qb(u))`` with ``qa = ca + ba u - ka u²/2`` and
    ``qb = cb + bb (u - tau) - kb (u - tau)²/2``; at a crossing the smaller of the two is taken,
    so a rounded crossing point can only lower the result."""

    def qa(u: FloatArray) -> FloatArray:
        return ca + ba * u - ka * u**2 / 2

    def qb(u: FloatArray) -> FloatArray:
        return cb + bb * (u - tau) - kb * (u - tau) ** 2 / 2

    def upper(u: FloatArray) -> FloatArray:
        inside = (u >= 0) & (u <= tau)
        return np.where(inside, np.maximum(qa(u), qb(u)), np.inf)

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.minimum(upper(np.zeros_like(ca)), upper(np.broadcast_to(tau, ca.shape)))
        for vertex in (np.where(ka < 0, ba / ka, -1.0), np.where(kb < 0, tau + bb / kb, -1.0)):  # convex: interior minimum
            out = np.minimum(out, upper(vertex))
        # qa - qb = A u² + B u + C
        qa_ = -ka / 2 + kb / 2
        qb_ = ba - bb - kb * tau
        qc_ = ca - cb + bb * tau + kb * tau**2 / 2
        # Roots without cancellation: q = -(B + sign(B) sqrt(disc)) / 2, roots q / A and C / q. The
        # textbook formula loses every digit of the small root when |A| << |B| (nearly equal K at
        # the two ends) and would miss the crossing; C / q is accurate there and covers A = 0.
        disc = qb_**2 - 4 * qa_ * qc_
        sq = np.sqrt(np.maximum(disc, 0.0))
        q = -(qb_ + np.where(qb_ >= 0, sq, -sq)) / 2
        roots = [q / qa_, qc_ / q]
        for u in roots:
            u = np.where(disc >= 0, u, -1.0)
            inside = np.isfinite(u) & (u >= 0) & (u <= tau)
            uu = np.where(inside, u, 0.0)
            out = np.minimum(out, np.where(inside, np.minimum(qa(uu), qb(uu)), np.inf))
    return np.where(np.isfinite(ka) & np.isfinite(kb), out, -np.inf)
