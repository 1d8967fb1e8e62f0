"""The certificate for arms of N joints (clearance/chain_certify.py) against the test's own oracle.

Arms of 3, 4 and 6 joints written by hand (tests/chain_family.py: base moved and turned, capsule
radii 0.05 to 0.2 m, axis signs mixed), random tip trajectories of orders 3 to 9 and random free
directions on knots of their own, random discs (and polygons) placed so the true minimum clearance
is near the margin. The oracle: q from ``ArmMotion.configurations`` only, then the test's forward
kinematics (chain_family) and its own segment-disc (and SAT segment-polygon) distances every
1e-4 s. A "clear" certificate's bound is at or below the oracle's minimum; a "collision" names a
sample the oracle also finds at or below the margin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from arm_plan import Arm, ClearanceEngine
from arm_plan.clearance.certify import CertificationError, certify
from arm_plan.clearance.chain_bounds import ChainRun
from arm_plan.clearance.chain_certify import certify_motion
from arm_plan.errors import UnreachableError
from arm_plan.geometry.obstacles import Obstacle, Polygon
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory
from arm_plan.trajectory.time_law import TimedPath, TimeLaw
from chain_family import Chain, oracle_clearances, oracle_joint_positions
from polygon_oracle import point_polygon_sd, random_convex, segment_polygon_sd

CHAINS = {
    3: Chain((7.0, 6.0, 5.0), 0.05, (1.0, -2.0, 0.3), 0.4, (1, -1, 1), name="three"),
    4: Chain((5.0, 5.0, 4.0, 4.0), 0.2, (-3.0, 1.5, 0.0), -1.1, (-1, 1, 1, -1), name="four"),
    6: Chain((3.0, 2.5, 2.0, 2.0, 1.5, 1.0), 0.1, (2.0, 2.0, -0.5), 2.5, (1, 1, -1, 1, -1, -1), name="six"),
}
#: Oracle sampling step, seconds.
DT = 1e-4
#: The planner's tightness (planner/options.py CERTIFIED_TIGHTNESS), metres.
TIGHT = 1e-4


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    folder = tmp_path_factory.mktemp("chains")
    return {n: Arm(chain.write(folder)) for n, chain in CHAINS.items()}


def _u(angle):
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def random_motion(rng, arm, chain, order):
    """A motion whose wrist is in links 1-2's annulus at every tip knot: free directions first
    (their own knots, dyadic times so both end at the same float), then the tip from the wrist."""
    n, lengths = chain.dof, np.array(chain.lengths)
    d = (order - 1) // 2
    tip_durations = np.array([rng.integers(12, 25), rng.integers(12, 25)]) / 32.0
    total = float(tip_durations.sum())
    free_times = np.unique(np.concatenate([[0.0, total], rng.integers(1, int(total * 32), 2) / 32.0]))
    free_values = rng.uniform(-math.pi, math.pi, n - 2) + np.cumsum(rng.normal(0, 1.6 / n, (free_times.size, n - 2)), axis=0)
    free_derivs = rng.normal(0, 3.0 / n, (1, free_times.size, n - 2))
    free = FreeDirections.through(free_times, free_values, free_derivs)
    tip_times = np.concatenate([[0.0], np.cumsum(tip_durations)])
    f = free.at(tip_times)
    l1, l2 = lengths[0], lengths[1]
    r = rng.uniform(abs(l1 - l2) + 0.25 * min(l1, l2), l1 + l2 - 0.25 * min(l1, l2), tip_times.size)
    wrist = np.array(chain.base[:2]) + r[:, None] * _u(rng.uniform(-math.pi, math.pi, tip_times.size))
    tip = wrist + np.einsum("k,mkj->mj", lengths[2:], _u(f))
    scales = [1.5, 3.0, 6.0, 12.0][:d]
    derivatives = np.stack([rng.normal(0, s, (tip_times.size, 2)) for s in scales])
    trajectory = Trajectory.through(tip, tip_durations, derivatives)
    assert trajectory.order == order
    return ArmMotion(arm, trajectory, int(rng.choice([-1, 1])), free)


def oracle_minimum(chain, points, shapes):
    """``(samples, N + 1, shapes)`` the test's clearances: each link a capsule around its segment,
    the tip a point; discs ``("disc", centre, radius)`` and polygons ``("polygon", vertices)``."""
    out = np.empty((points.shape[0], chain.dof + 1, len(shapes)))
    for o, shape in enumerate(shapes):
        for k in range(chain.dof):
            a, b = points[:, k], points[:, k + 1]
            if shape[0] == "disc":
                ab = b - a
                t = np.clip(((shape[1] - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
                out[:, k, o] = np.hypot(*(a + t[:, None] * ab - shape[1]).T) - shape[2] - chain.radius
            else:
                out[:, k, o] = segment_polygon_sd(a, b, shape[1]) - chain.radius
        tip = points[:, -1]
        out[:, -1, o] = np.hypot(*(tip - shape[1]).T) - shape[2] if shape[0] == "disc" else point_polygon_sd(tip, shape[1])
    return out


def random_shapes(rng, chain, points, polygons):
    """Discs near a random link at a random time, their radius set so that their own minimum
    clearance (the oracle's, every 1e-3 s) is a random value in [-0.03, 0.3] m; some polygons."""
    shapes = []
    coarse = points[::10]
    wanted = int(rng.integers(1, 4))
    for _ in range(10 * wanted):
        i, k, s = rng.integers(0, coarse.shape[0]), rng.integers(0, chain.dof), rng.uniform()
        x = coarse[i, k] + s * (coarse[i, k + 1] - coarse[i, k]) + rng.normal(0, 1.5, 2)
        radius = oracle_minimum(chain, coarse, [("disc", x, 0.0)]).min() - rng.uniform(-0.03, 0.3)  # c is 0-radius's minus r
        if radius > 0.1:
            shapes.append(("disc", x, radius))
        if len(shapes) == wanted:
            break
    for _ in range(10 * polygons):
        if sum(shape[0] == "polygon" for shape in shapes) == polygons:
            break
        i, k = rng.integers(0, coarse.shape[0]), rng.integers(0, chain.dof)
        centre = coarse[i, k] + rng.normal(0, 1.5, 2)
        goal = rng.uniform(0.01, 0.3)
        if oracle_minimum(chain, coarse, [("disc", centre, 0.0)]).min() < goal + 0.15:
            continue
        corners, small, large = random_convex(rng, centre, 3.0), 0.0, 1.0
        for _ in range(16):  # the polygon shrunk about its centre until its own minimum is near the goal
            middle = (small + large) / 2
            low = oracle_minimum(chain, coarse[::5], [("polygon", centre + middle * (corners - centre))]).min()
            small, large = (middle, large) if low > goal else (small, middle)
        shapes.append(("polygon", centre + small * (corners - centre)))
    return shapes


def _engine(arm, shapes):
    obstacles = [Obstacle(tuple(s[1]), float(s[2])) if s[0] == "disc" else Polygon(tuple(map(tuple, s[1]))) for s in shapes]
    return ClearanceEngine(obstacles, arm)


def _dense(motion):
    return np.linspace(0.0, motion.duration, math.ceil(motion.duration / DT) + 1)


def _check_collision(result, chain, motion, shapes, margin):
    """A collision is a sample at or below the margin that the oracle finds there too."""
    worst = result.sampled
    assert worst is not None and worst.clearance <= margin
    q = motion.configurations(np.array([worst.time]))
    body = int(worst.body[4:]) - 1 if worst.body != "tip" else chain.dof
    value = oracle_minimum(chain, oracle_joint_positions(chain, q), shapes)[0, body, worst.obstacle]
    assert value == pytest.approx(worst.clearance, abs=1e-9)


@pytest.mark.parametrize("dof", [3, 4, 6])
def test_bound_is_below_the_oracle_minimum(arms, dof):
    """Sound on random motions and discs (and a few polygons for the 4-joint arm): the bound of a
    clear certificate, plain and tight, is at or below the oracle's minimum and above the margin;
    the tight one is within 1e-4 m of the certificate's own smallest sample and within 1e-3 m of
    the oracle's minimum; collisions are real."""
    arm, chain = arms[dof], CHAINS[dof]
    rng = np.random.default_rng(190 + dof)
    counts = {"clear": 0, "collision": 0, "uncertain": 0, "unreachable": 0}
    gaps, tight_gaps = [], []
    for trial in range(16):
        order = (3, 5, 7, 9)[trial % 4]
        margin = (0.0, 0.05)[trial % 2]
        motion = random_motion(rng, arm, chain, order)
        times = _dense(motion)
        try:
            q = motion.configurations(times)
        except UnreachableError:
            counts["unreachable"] += 1
            continue
        points = oracle_joint_positions(chain, q)
        shapes = random_shapes(rng, chain, points, polygons=1 if dof == 4 and trial % 3 == 0 else 0)
        if not shapes:
            continue
        truth = float(oracle_minimum(chain, points, shapes).min())
        engine = _engine(arm, shapes)
        for tightness in (None, TIGHT):
            result = certify_motion(engine, motion, margin, tightness=tightness)
            counts[result.status] += 1
            if result.status == "clear":
                assert margin < result.lower_bound <= truth
                (gaps if tightness is None else tight_gaps).append(truth - result.lower_bound)
                if tightness is not None:
                    assert result.sampled_min - result.lower_bound <= TIGHT * (1 + 1e-9)
                    assert truth - result.lower_bound <= 1e-3
            elif result.status == "collision":
                _check_collision(result, chain, motion, shapes, margin)
    assert counts["uncertain"] == 0
    assert counts["clear"] >= 10, counts  # meaningful examples: certified clear, checked against the oracle
    assert counts["collision"] >= 2, counts
    print(f"{dof} joints: {counts}, plain gap median {np.median(gaps):.3g} max {max(gaps):.3g} m, tight gap max {max(tight_gaps):.3g} m")


def test_polygons_near_a_three_joint_arm(arms):
    """Polygons only (the first-order bound holds for any convex shape; the tip's is exact)."""
    arm, chain = arms[3], CHAINS[3]
    rng = np.random.default_rng(7)
    clear = 0
    for trial in range(10):
        motion = random_motion(rng, arm, chain, (3, 5)[trial % 2])
        try:
            q = motion.configurations(_dense(motion))
        except UnreachableError:
            continue
        points = oracle_joint_positions(chain, q)
        shapes = [s for s in random_shapes(rng, chain, points, polygons=2) if s[0] == "polygon"]
        truth = float(oracle_minimum(chain, points, shapes).min())
        result = certify_motion(_engine(arm, shapes), motion, 0.0, tightness=TIGHT)
        if result.status == "clear":
            clear += 1
            assert 0.0 < result.lower_bound <= truth
            assert truth - result.lower_bound <= 1e-3
        else:
            assert result.status == "collision"
            _check_collision(result, chain, motion, shapes, 0.0)
    assert clear >= 3


def test_speed_bounds_hold_between_samples(arms):
    """Rules 1-6 directly: on random intervals, the bounds on every axis's and body's speed and on
    every pair's clearance rate (a disc's; a polygon's while apart) are at or above the oracle's
    finite differences every 1e-5 s (clearances every 2e-4 s)."""
    arm, chain = arms[4], CHAINS[4]
    rng = np.random.default_rng(3)
    checked = polygons = 0
    for _ in range(20):
        motion = random_motion(rng, arm, chain, 5)
        start = rng.uniform(0, motion.duration - 0.05)
        stop = start + rng.uniform(0.002, 0.05)
        knots = np.union1d(motion.tip.knots, motion.free.knots)
        inside = knots[(knots > start) & (knots < stop)]
        if inside.size:
            stop = float(inside[0])
        times = np.linspace(start, stop, 2001)
        try:
            q = motion.configurations(times)
        except UnreachableError:
            continue
        points = oracle_joint_positions(chain, q)
        shape = ("disc", points[1000, 2] + rng.normal(0, 1.0, 2), 0.3)
        polygon = ("polygon", random_convex(rng, points[1000, 1] + rng.normal(0, 1.0, 2), 1.0))
        engine = _engine(arm, [shape, polygon])
        run = ChainRun(engine, motion, motion.tip, motion.free, 0.0)
        lo, hi = np.array([start]), np.array([stop])
        ends = (run.evaluate(lo), run.evaluate(hi))
        segments = (motion.tip.x.segment_index(lo), motion.free.links[0].segment_index(lo))
        speed, axis, rates = run.speeds(lo, hi, segments, ends)
        pair_rate = run.pair_rates(hi - lo, ends, (speed, axis, rates))
        step = times[1] - times[0]
        axis_speed = np.hypot(*np.diff(points, axis=0).transpose(2, 0, 1)) / step  # (samples, N + 1)
        assert np.all(axis_speed.max(axis=0) <= axis[0] * (1 + 1e-6))
        along = np.linspace(0, 1, 11)
        for k in range(chain.dof):  # points along link k's axis (the capsule's core)
            x = points[:, k, None] + along[None, :, None] * (points[:, k + 1] - points[:, k])[:, None]
            moved = np.hypot(*np.diff(x, axis=0).transpose(2, 0, 1)).max() / step
            assert moved <= speed[0, k] * (1 + 1e-6)
        c = oracle_clearances(chain, q[::20], [(tuple(shape[1]), shape[2])])[:, :, 0]
        assert np.all(np.abs(np.diff(c, axis=0)).max(axis=0) / (20 * step) <= pair_rate[0, 0::2] * (1 + 1e-6))
        c = oracle_minimum(chain, points[::20], [polygon])[:, :-1, 0]  # the links against the polygon
        apart = np.all(c > 0, axis=0)  # its rate bound holds while the body is outside
        rate = np.abs(np.diff(c, axis=0)).max(axis=0) / (20 * step)
        assert np.all(rate[apart] <= pair_rate[0, 1:-2:2][apart] * (1 + 1e-6))
        checked += 1
        polygons += int(apart.sum())
    assert checked >= 12 and polygons >= 20


def test_two_joint_motion_and_retimed_motion(arms, tmp_path):
    """A two-joint motion is :func:`certify`'s; a retimed one is its path's, in executed time."""
    two = Chain((7.0, 5.0), 0.05, (0.5, 0.5, 0.0), 0.3, (1, -1), name="two")
    arm2 = Arm(two.write(tmp_path))
    trajectory = Trajectory.through(np.array([[8.0, 4.0], [3.0, 9.0]]) + 0.5, [1.0])
    engine = ClearanceEngine([Obstacle((7.0, 9.0), 0.8)], arm2)
    direct = certify(engine, trajectory, 1, 0.0)
    via = certify_motion(engine, ArmMotion(arm2, trajectory, 1))
    assert (via.status, via.lower_bound, via.sampled) == (direct.status, direct.lower_bound, direct.sampled)

    arm, chain = arms[3], CHAINS[3]
    rng = np.random.default_rng(11)
    motion = random_motion(rng, arm, chain, 5)
    path = motion.tip
    law = TimeLaw.from_grid(np.unique(np.concatenate([path.knots, [0.1, 0.3]])), np.full(path.knots.size + 2, 0.5))
    retimed = ArmMotion(arm, TimedPath.of(path, law), motion.elbow, motion.free)
    engine = _engine(arm, [("disc", np.array(chain.base[:2]) + 3.0, 0.5)])
    on_path, executed = certify_motion(engine, motion), certify_motion(engine, retimed)
    assert executed.lower_bound == on_path.lower_bound and executed.status == on_path.status
    assert np.allclose(executed.lo, law.time_of(on_path.lo))
    assert executed.sampled is not None and on_path.sampled is not None
    assert executed.sampled.time == pytest.approx(float(law.time_of(np.array([on_path.sampled.time]))[0]))


def test_refusals(arms):
    """The engine of another arm, and non-finite free directions, are refused with one line."""
    motion = random_motion(np.random.default_rng(2), arms[3], CHAINS[3], 3)
    with pytest.raises(CertificationError, match="not the motion's arm"):
        certify_motion(ClearanceEngine([Obstacle((0.0, 0.0), 0.5)], arms[4]), motion)
    bad = FreeDirections((PiecewisePolynomial(motion.free.links[0].durations, np.full(motion.free.links[0].coefficients.shape, np.nan)),))
    with pytest.raises(CertificationError, match="free direction 3 coefficients must be finite"):
        certify_motion(ClearanceEngine([Obstacle((0.0, 0.0), 0.5)], arms[3]), ArmMotion(arms[3], motion.tip, motion.elbow, bad))
    empty = certify_motion(ClearanceEngine([], arms[3]), motion)
    assert empty.is_clear and empty.lower_bound == math.inf
