"""The two passes of time-optimal retiming (:mod:`arm_plan.retime.optimal`) on the rows of
:mod:`arm_plan.retime.path_constraints`: the path speeds ṡ (path seconds per second) at the grid
points.

**Reachability** (TOPP-RA, Pham and Pham 2018). Backward from the end, the controllable set of
x_i is the x_i for which some u meets stage i's constraints and lands in the next controllable
set; forward from the start, each stage takes the largest such u (greedy). Each stage's 2-D linear
programme is solved exactly in closed form (:class:`Stages`): a row bounds u from above or below
by an affine function of x, so the feasible x are cut by every pair of a lower and an upper bound,
and the landing condition adds bounds affine in the next set's ends. Our own code, not the
``toppra`` library: it is exact where toppra's Seidel solver needs tolerances and fails on paths
that rest with vanishing derivatives (``tests/toppra_reference.py``), and it imposes the
constraints on whole intervals with one-sided knot values, which toppra's grid-point collocation
cannot. ``toppra`` 0.6 is the independent reference of the tests and ``benchmarks/retime.py``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from arm_plan.retime.path_constraints import Rows
from arm_plan.retime.problem import TimeLawError
from arm_plan.types import FloatArray

__all__ = ["STAGE_CHUNK", "TINY_ALPHA", "TINY_ROW", "Stages", "solve"]

#: Stages whose LP tables are built at once (bounds the memory of the pair tables).
STAGE_CHUNK = 64
#: A row's u coefficient this small relative to its x coefficient times the interval counts as 0
#: (it bounds x alone).
TINY_ROW = 1e-13
#: A row's u coefficient at or below this counts as 0 whatever its x coefficient (keeps g = γ/α finite).
TINY_ALPHA = 1e-200


class Stages:
    r"""Each stage's constraints on (u, x) in the form used by both passes (module docstring).

    Row r of stage i reads :math:`\alpha u + \beta x \le \gamma` with :math:`\gamma` the stage's
    bound (1, or less where tightened) minus c. A row with :math:`\alpha > 0` bounds u from above by
    :math:`g - h x` (``g = γ/α``, ``h = β/α``), one with :math:`\alpha < 0` from below, one with
    :math:`\alpha = 0` bounds x alone. A stage's feasible x (some u meets every row) is cut by every
    pair of a lower and an upper row and by the x-only rows.

    **Backward step.** With the next set :math:`[l, h_+]`, :math:`x + u / w \in [l, h_+]`
    (:math:`w = 1 / 2\Delta`) pairs with every row: a lower row needs
    :math:`(w - h) x \le w h_+ - g`, an upper row :math:`(h - w) x \le g - w l`. Each is a bound
    on x affine in :math:`h_+` or :math:`l`, tabulated per stage by its sign (``_Affine``), so a
    step is a few vector operations.
    """

    def __init__(self, rows: Rows, grid: FloatArray):
        alpha = rows.a.copy()
        # a row's u term is dropped only when it is negligible next to its own x term over the
        # interval (u ~ x / delta): near a rest q' vanishes and every row there is small, but its
        # u term is what bounds u (and so x between grid points) where no acceleration limit does
        delta = np.append(np.diff(grid), 0.0)[:, np.newaxis]
        tiny = np.maximum(TINY_ROW * np.abs(rows.b) * delta, TINY_ALPHA)
        alpha[np.abs(alpha) <= tiny] = 0.0
        self.alpha, self.beta, self.c = alpha, rows.b, rows.c
        self.upper, self.lower = alpha > 0, alpha < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            self.h = np.where(alpha != 0, rows.b / alpha, 0.0)
        self.w = 0.5 / np.append(np.diff(grid), np.inf)  # 1 / (2 delta_i); the last stage has none
        self.bound = np.full(grid.size, np.nan)
        self.g = np.zeros_like(alpha)
        self.feasible = np.zeros((grid.size, 2))

    def set_bound(self, bound: FloatArray) -> None:
        """Hold stage i's rows to ``bound[i]``; only stages whose bound changed are recomputed."""
        changed = np.flatnonzero(bound != self.bound)
        if not changed.size:
            return
        alpha, gamma = self.alpha[changed], bound[changed, np.newaxis] - self.c[changed]
        with np.errstate(divide="ignore", invalid="ignore"):
            self.g[changed] = np.where(alpha != 0, gamma / alpha, 0.0)
        flat = alpha == 0
        lo, hi = _x_range(
            np.zeros(changed.size), np.full(changed.size, np.inf), np.where(flat, self.beta[changed], 0.0), np.where(flat, gamma, 0.0)
        )
        for start in range(0, changed.size, STAGE_CHUNK):  # chunks: the pair tables are m^2 per stage
            part = slice(start, start + STAGE_CHUNK)
            rows = changed[part]
            lower, upper, g, h = self.lower[rows], self.upper[rows], self.g[rows], self.h[rows]
            pair = lower[:, :, None] & upper[:, None, :]  # (stages, lower k, upper l)
            p = np.where(pair, h[:, None, :] - h[:, :, None], 0.0).reshape(rows.size, -1)
            r = np.where(pair, g[:, None, :] - g[:, :, None], 0.0).reshape(rows.size, -1)
            self.feasible[rows] = np.stack(_x_range(lo[part], hi[part], p, r), axis=1)
        self.bound = bound.copy()
        w = self.w[:-1, np.newaxis]
        self.by_high = _Affine(self.lower[:-1], w - self.h[:-1], w, -self.g[:-1])  # w h_next - g
        self.by_low = _Affine(self.upper[:-1], self.h[:-1] - w, -w, self.g[:-1])  # g - w l_next

    def controllable(self, end: tuple[float, float]) -> FloatArray:
        """``(N + 1, 2)`` controllable sets of x (backward pass); NaN from the first empty one down."""
        n = self.g.shape[0] - 1
        sets = np.full((n + 1, 2), np.nan)
        lo_next, hi_next = max(end[0], self.feasible[n, 0]), min(end[1], self.feasible[n, 1])
        sets[n] = lo_next, hi_next
        for i in range(n - 1, -1, -1):
            if not lo_next <= hi_next:
                break
            lo_a, hi_a = self.by_high.cut(i, hi_next)
            lo_b, hi_b = self.by_low.cut(i, lo_next)
            lo_next = max(self.feasible[i, 0], lo_a, lo_b)
            hi_next = min(self.feasible[i, 1], hi_a, hi_b)
            sets[i] = lo_next, hi_next
        return sets

    def forward(self, sets: FloatArray, x_start: float) -> FloatArray:
        """Squared path speeds at the grid points: from ``x_start``, the largest u at every stage
        that keeps the next x controllable (forward pass)."""
        n = self.g.shape[0] - 1
        xs = np.empty(n + 1)
        xs[0] = x_start
        caps_g = np.where(self.upper, self.g, np.inf)
        caps_h = np.where(self.upper, self.h, 0.0)
        for i in range(n):
            x, w = xs[i], self.w[i]
            u = min((sets[i + 1, 1] - x) * w, float(np.min(caps_g[i] - caps_h[i] * x)))
            xs[i + 1] = min(max(x + u / w, sets[i + 1, 0], 0.0), sets[i + 1, 1])
        return xs


class _Affine:
    """Bounds ``p x <= a y + b`` per stage (``mask`` picks its rows), tabulated by the sign of p:
    ``cut(i, y)`` gives stage i's ``(lowest, highest)`` x for a value y of the next set's end."""

    def __init__(self, mask: NDArray[np.bool_], p: FloatArray, a: FloatArray, b: FloatArray):
        a = np.broadcast_to(a, p.shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope, offset = a / p, b / p
        up, down, flat = mask & (p > 0), mask & (p < 0), mask & (p == 0)
        self.up_slope, self.up_offset = np.where(up, slope, 0.0), np.where(up, offset, np.inf)
        self.down_slope, self.down_offset = np.where(down, slope, 0.0), np.where(down, offset, -np.inf)
        self.flat_a, self.flat_b = np.where(flat, a, 0.0), np.where(flat, b, 0.0)

    def cut(self, i: int, y: float) -> tuple[float, float]:
        highest = float(np.min(self.up_slope[i] * y + self.up_offset[i]))
        lowest = float(np.max(self.down_slope[i] * y + self.down_offset[i]))
        if np.any(self.flat_a[i] * y + self.flat_b[i] < 0):
            return lowest, -math.inf
        return lowest, highest


def _x_range(lo: FloatArray, hi: FloatArray, p: FloatArray, r: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per row i, ``[lo, hi]`` cut by every ``p x <= r`` of that row (empty: lo > hi)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = r / p
    upper = np.where(p > 0, bound, np.inf).min(axis=1, initial=np.inf)
    lower = np.where(p < 0, bound, -np.inf).max(axis=1, initial=-np.inf)
    impossible = np.any((p == 0) & (r < 0), axis=1)
    new_lo = np.maximum(lo, lower)
    new_hi = np.where(impossible, -np.inf, np.minimum(hi, upper))
    return new_lo, new_hi


def solve(stages: Stages, grid: FloatArray, sd_start: float, sd_end: float, bound: FloatArray) -> FloatArray:
    """Path speeds at the grid points from TOPP-RA's two passes (module docstring); stage i's rows
    are held to ``bound[i]`` (1, or less where an interval is tightened)."""
    stages.set_bound(bound)
    sets = stages.controllable((sd_end**2, sd_end**2))
    x_start = sd_start**2
    if not (sets[0, 0] <= x_start <= sets[0, 1] * (1 + 1e-12) + 1e-300):
        bad = np.flatnonzero(~(sets[:, 0] <= sets[:, 1]))
        where = f" near path time s = {float(grid[bad[-1]]):.6g} s" if bad.size else " at the start"
        raise TimeLawError(f"no time law along the path meets the limits{where}")
    xs = stages.forward(sets, min(x_start, sets[0, 1]))
    speeds: FloatArray = np.sqrt(np.maximum(xs, 0.0))
    return speeds
