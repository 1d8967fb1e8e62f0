"""Certification near tangency: the new bounds against the old Lipschitz-only bound, same process.

Run: ``python benchmarks/certify.py``. Prints distance queries and wall time for
1. a near miss at +1e-7 m of link 1 (mid-link) and of a point end-effector;
2. the report's Task 3 planned in straight mode with the bisect shift (its answer is certified).
The old bound (``old_certify`` below, the pre-issue-12 algorithm: first order only, every link
point assumed on the segments base -> elbow -> tip) lives here only, as the baseline.
"""

from __future__ import annotations

import itertools
import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

import arm_plan.planner.judges as judges
from arm_plan import Arm, ClearanceEngine, Obstacle, PlanOptions, Trajectory, load_scenario, plan
from arm_plan.clearance.certify import Certification, certify, speed_bounds
from arm_plan.clearance.engine import Worst


def old_certify(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: int | None = None,
    margin: float = 0.0,
    intervals_per_segment: int = 20,
    min_interval: float = 1e-9,
    max_rounds: int = 200,
    tightness: float | None = None,
) -> Certification:
    """The old bound: c >= (c_i + c_{i+1} - V dt) / 2, V = S / min|sin θ2| for every link."""
    knots = trajectory.knots
    before = engine.queries
    k_count = len(engine.obstacles)
    edges = [np.linspace(a, b, intervals_per_segment + 1) for a, b in itertools.pairwise(knots)]
    lo, hi = np.concatenate([e[:-1] for e in edges]), np.concatenate([e[1:] for e in edges])
    segment = np.repeat(np.arange(len(edges)), intervals_per_segment)
    sampled: list[tuple[float, float, int]] = []

    def evaluate(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        points = trajectory.position(times)
        values = engine.at_points(points, elbow, times)[1].reshape(times.size, -1)
        i, pair = np.unravel_index(int(np.argmin(values)), values.shape)
        sampled.append((float(values[i, pair]), float(times[i]), int(pair)))
        return points, values

    def speeds(p_lo: np.ndarray, p_hi: np.ndarray) -> np.ndarray:
        s = speed_bounds(trajectory, segment, lo, hi)
        if engine.arm is None:
            return s[:, np.newaxis]
        l1, l2 = engine.arm.link_lengths
        r_lo, r_hi = np.hypot(*(p_lo - engine.arm.base).T), np.hypot(*(p_hi - engine.arm.base).T)
        r_min, r_max = np.maximum((r_lo + r_hi - s * (hi - lo)) / 2, 0), (r_lo + r_hi + s * (hi - lo)) / 2
        cos_min, cos_max = ((r**2 - l1**2 - l2**2) / (2 * l1 * l2) for r in (r_min, r_max))
        inside = (cos_min > -1) & (cos_max < 1)
        sin_min = np.sqrt(np.clip(1 - np.maximum(cos_min**2, cos_max**2), 0, 1))
        link = np.where(inside & (sin_min > 0), s / np.where(sin_min > 0, sin_min, 1), np.inf)
        out = np.repeat(link[:, np.newaxis], len(engine.bodies), axis=1)
        out[:, -1] = s
        return out

    unique = np.unique(np.concatenate([lo, hi]))
    points, values = evaluate(unique)
    i_lo, i_hi = np.searchsorted(unique, lo), np.searchsorted(unique, hi)
    p_lo, p_hi, c_lo, c_hi = points[i_lo], points[i_hi], values[i_lo], values[i_hi]
    body_of_pair = np.repeat(np.arange(len(engine.bodies)), k_count)
    done, status = [], "clear"
    for _ in range(max_rounds):
        bound = ((c_lo + c_hi - speeds(p_lo, p_hi)[:, body_of_pair] * (hi - lo)[:, np.newaxis]) / 2).min(axis=1)
        certified = bound > margin
        if tightness is not None:
            certified &= (bound >= min(x[0] for x in sampled) - tightness) | ((hi - lo) < min_interval)
        if np.any(np.minimum(c_lo, c_hi).min(axis=1) <= margin):
            status = "collision"
            done.append((lo, hi, bound))
            break
        done.append((lo[certified], hi[certified], bound[certified]))
        todo = ~certified
        if not np.any(todo):
            break
        if np.any(todo & ((hi - lo) < min_interval)):
            status = "uncertain"
            done.append((lo[todo], hi[todo], bound[todo]))
            break
        lo, hi, segment, p_lo, p_hi, c_lo, c_hi = (x[todo] for x in (lo, hi, segment, p_lo, p_hi, c_lo, c_hi))
        mid = (lo + hi) / 2
        p_mid, c_mid = evaluate(mid)
        lo, hi, segment = np.concatenate([lo, mid]), np.concatenate([mid, hi]), np.concatenate([segment, segment])
        p_lo, p_hi = np.concatenate([p_lo, p_mid]), np.concatenate([p_mid, p_hi])
        c_lo, c_hi = np.concatenate([c_lo, c_mid]), np.concatenate([c_mid, c_hi])
    all_lo, all_hi, all_bound = (np.concatenate([d[k] for d in done]) for k in range(3))
    worst = int(np.argmin(all_bound))
    clearance, t, pair = min(sampled)
    point = trajectory.position(np.array([t]))[0]
    return Certification(
        status,
        float(all_bound[worst]),  # type: ignore[arg-type]
        Worst(t, engine.bodies[pair // k_count], pair % k_count, clearance, (float(point[0]), float(point[1]))),
        engine.queries - before,
        all_lo,
        all_hi,
        all_bound,
        (float(all_lo[worst]), float(all_hi[worst])),
    )


def median_time(function: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def graze_radius(trajectory: Trajectory, distance: Callable[[np.ndarray], np.ndarray], gap: float) -> float:
    t = np.linspace(0, trajectory.duration, 200_001)
    d = distance(t)
    i = int(np.argmin(d))
    found = minimize_scalar(
        lambda s: float(distance(np.array([s]))[0]),
        bounds=(t[max(i - 2, 0)], t[min(i + 2, t.size - 1)]),
        method="bounded",
        options={"xatol": 1e-13},
    )
    return float(min(found.fun, d.min())) - gap


def near_miss_arm(arm: Arm, gap: float) -> tuple[Trajectory, list[Obstacle]]:
    """Link 1 swings to its largest angle and back; a disc sits ``gap`` metres past it."""
    trajectory = Trajectory.through([[12.0, -6.0], [3.0, 14.0], [12.0, -2.0]], [2.0, 2.0], np.array([[[0, 0], [-3.0, 1.0], [0, 0]]]))
    centre = np.array([4.5 * math.cos(0.8176), 4.5 * math.sin(0.8176)])

    def distance(t: np.ndarray) -> np.ndarray:
        q = arm.inverse_kinematics(trajectory.position(t), 1)
        elbow_point, _ = arm.positions(q)
        lam = np.clip(elbow_point @ centre / 81.0, 0, 1)
        return np.hypot(*(lam[:, np.newaxis] * elbow_point - centre).T)

    return trajectory, [Obstacle((float(centre[0]), float(centre[1])), graze_radius(trajectory, distance, gap)), Obstacle((14.0, 6.0), 1.0)]


def near_miss_point(gap: float) -> tuple[Trajectory, list[Obstacle]]:
    trajectory = Trajectory.through([[2.0, 5.0], [10.0, 9.0], [14.0, 7.0]], [3.0, 5.0], np.array([[[0, 0], [1.0, 0.2], [0, 0]]]))
    centre = np.array([9.0, 7.0])
    radius = graze_radius(trajectory, lambda t: np.hypot(*(trajectory.position(t) - centre).T), gap)
    return trajectory, [Obstacle((9.0, 7.0), radius)]


def main() -> None:
    arm = Arm("two_link")
    print("# Certification: new bounds vs the old Lipschitz bound (same process)\n")
    print("| case | old queries | new queries | ratio | old ms | new ms | ratio | new status |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (trajectory, obstacles), model, elbow in (
        ("near miss +1e-7 m, link 1", near_miss_arm(arm, 1e-7), arm, 1),
        ("near miss +1e-7 m, point", near_miss_point(1e-7), None, None),
    ):
        engine = ClearanceEngine(obstacles, model)
        old = old_certify(engine, trajectory, elbow)
        new = certify(engine, trajectory, elbow)
        t_old = median_time(lambda: old_certify(engine, trajectory, elbow), 3)  # noqa: B023
        t_new = median_time(lambda: certify(engine, trajectory, elbow), 3)  # noqa: B023
        print(
            f"| {name} | {old.queries} | {new.queries} | {new.queries / old.queries:.4f} | {t_old * 1e3:.1f} | "
            f"{t_new * 1e3:.1f} | {t_new / t_old:.3f} | {new.status} (old {old.status}) |"
        )
    scenario = load_scenario("report-task3")
    options = PlanOptions(mode="straight", shift="bisect")
    results = {}
    for label, function in (("old", old_certify), ("new", certify)):
        judges.certify = function  # the planner's judges certify through this name
        result = plan(scenario, arm, options)
        results[label] = (result.queries, median_time(lambda: plan(scenario, arm, options), 3), result.certified_min_clearance)
    judges.certify = certify
    (q_old, t_old, b_old), (q_new, t_new, b_new) = results["old"], results["new"]
    print(
        f"| Task 3 straight + bisect (plan) | {q_old} | {q_new} | {q_new / q_old:.4f} | {t_old * 1e3:.1f} | {t_new * 1e3:.1f} | "
        f"{t_new / t_old:.3f} | certified >= {b_new:.3e} m (old {b_old:.3e}) |"
    )
    print("\nTargets (issue 12): near miss <= 8,000 queries; Task 3 straight + bisect <= 50 ms.")


if __name__ == "__main__":
    main()
