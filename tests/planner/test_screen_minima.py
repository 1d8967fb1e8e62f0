"""The screen's minima: the ones it must not miss.

Oracles: the analytic point-disc clearance and the test's own two-link IK with segment-disc
distances (conftest), sampled densely and refined by a golden-section search written here.
"""

from __future__ import annotations

import math

import numpy as np

from arm_plan import Arm, ClearanceEngine, Obstacle, Scenario, Waypoint, plan
from arm_plan.planner import PlanOptions
from arm_plan.planner.screen import screen
from arm_plan.trajectory.polynomial import Trajectory

from conftest import dense_times, oracle_arm_clearance, oracle_point_clearance


def _golden(f, lo: float, hi: float) -> float:
    ratio = (math.sqrt(5) - 1) / 2
    for _ in range(100):
        x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if f(x1) <= f(x2):
            hi = x2
        else:
            lo = x1
    return float(f((lo + hi) / 2))


def _true_minimum(trajectory: Trajectory, clearance) -> float:
    """Dense samples every 0.1 ms, the five smallest refined between their neighbours."""
    t = dense_times(trajectory, 1e-4)
    values = clearance(t)
    best = float(values.min())
    for i in np.argsort(values)[:5]:
        lo, hi = float(t[max(i - 1, 0)]), float(t[min(i + 1, t.size - 1)])
        best = min(best, _golden(lambda s: float(clearance(np.array([s]))[0]), lo, hi))
    return best


def _point_clearance(trajectory: Trajectory, obstacles):
    return lambda t: oracle_point_clearance(trajectory.position(np.atleast_1d(t)), obstacles)


def test_a_minimum_in_the_first_sample_interval_is_refined():
    # The tip starts at 5 m/s and passes its closest point to the disc 0.1 s later, inside the
    # screen's first sample interval (10 s / 48): neither end sample is near that minimum.
    disc = Obstacle((0.5, 1.0), 0.5)
    trajectory = Trajectory.through([(0.0, 0.0), (30.0, 0.0)], [10.0], [[(5.0, 0.0), (0.0, 0.0)]])
    truth = _true_minimum(trajectory, _point_clearance(trajectory, (disc,)))
    assert truth < 0.51  # the oracle sees the pass at about 0.5 m
    found = screen(ClearanceEngine((disc,), None), trajectory, None)
    assert found is not None
    assert truth - 1e-12 <= found.clearance <= truth + 1e-9, (found.clearance, truth)


def test_a_minimum_in_the_last_sample_interval_is_refined():
    disc = Obstacle((29.5, 1.0), 0.5)
    trajectory = Trajectory.through([(0.0, 0.0), (30.0, 0.0)], [10.0], [[(0.0, 0.0), (5.0, 0.0)]])
    truth = _true_minimum(trajectory, _point_clearance(trajectory, (disc,)))
    assert truth < 0.51
    found = screen(ClearanceEngine((disc,), None), trajectory, None)
    assert found is not None
    assert truth - 1e-12 <= found.clearance <= truth + 1e-9, (found.clearance, truth)


def test_a_hold_next_to_an_obstacle_does_not_crowd_out_a_deeper_minimum():
    # The tip rests 0.3 m from disc 0 for a whole segment (48 equal samples), then passes disc 1
    # fast, its closest approach (0.2 m) between two samples that are both above 0.3 m.
    near_hold = Obstacle((10.0, 0.8), 0.5)
    passed = Obstacle((19.94, 0.7), 0.5)
    trajectory = Trajectory.through([(0.0, 0.0), (10.0, 0.0), (10.0, 0.0), (40.0, 0.0)], [5.0, 5.0, 10.0])
    obstacles = (near_hold, passed)
    truth = _true_minimum(trajectory, _point_clearance(trajectory, obstacles))
    assert truth < 0.25
    found = screen(ClearanceEngine(obstacles, None), trajectory, None)
    assert found is not None
    assert truth - 1e-12 <= found.clearance <= truth + 1e-9, (found.clearance, truth)
    assert found.obstacle == 1


def test_the_plans_minimum_is_never_above_its_profiles_with_a_moving_end():
    # The arm's last waypoint has a velocity: link 2's closest approach is in the screen's last
    # sample interval, 2 ms before the end.
    scenario = Scenario(
        waypoints=(
            Waypoint((9.675421502684596, 5.488293739229718), ((0.0, 0.0),)),
            Waypoint((11.546952799707574, -0.9366016124700711), ((2.2633470859301372, 2.8982264999926133),)),
        ),
        durations=(6.509305866684251,),
        obstacles=(
            Obstacle((12.420572262424379, -6.903981965252807), 0.5489168571249978),
            Obstacle((-9.367399683830422, -11.546176518695606), 0.5575419375917502),
        ),
    )
    arm = Arm("two_link_r005")
    result = plan(scenario, arm, PlanOptions(mode="straight", shift="seed"))
    l1, l2 = arm.link_lengths

    def clearance(t):
        points = result.trajectory.position(np.atleast_1d(t))
        return oracle_arm_clearance(points, scenario.obstacles, l1, l2, result.elbow, arm.link_radii[0])

    truth = _true_minimum(result.trajectory, clearance)
    assert truth - 1e-12 <= result.min_clearance <= truth + 1e-9, (result.min_clearance, truth)
    assert result.min_clearance <= result.profile.min_clearance


def test_a_verdict_certifies_only_its_own_trajectory_and_tightness():
    from arm_plan.clearance.certify import certify
    from arm_plan.planner.judges import certified_judge, final_check
    from arm_plan.planner.verdict import Verdict

    disc = Obstacle((10.0, 0.0), 1.0)
    engine = ClearanceEngine((disc,), None)
    far = Trajectory.through([(0.0, 3.0), (20.0, 3.0)], [10.0])  # 2 m from the disc
    near = Trajectory.through([(0.0, 1.1), (20.0, 1.1)], [10.0])  # 0.1 m from the disc
    judged = certified_judge(engine, None, 0.0)(far)
    assert judged.clear and judged.certification is not None
    # The far trajectory's certificate must not be reported for the near one.
    worst, bound = final_check(engine, near, None, 0.0, verdict=judged)
    assert worst is not None
    assert bound <= 0.1 + 1e-12 and abs(worst.clearance - 0.1) <= 1e-9
    # A certificate without the final check's tightness is recomputed, never reported as tight.
    loose = certify(engine, far, None, 0.0)
    worst, bound = final_check(engine, far, None, 0.0, verdict=Verdict(True, judged.worst, loose, judged.sampled, far))
    assert 2.0 - 1e-4 - 1e-9 <= bound <= 2.0 + 1e-12
