"""Exact tip peaks (``arm_plan.dynamics.tip_peaks``) against a brute-force oracle: every piece sampled
at 20,001 points, both one-sided ends included, the best sample then polished by scipy's bounded
Brent search on its neighbourhood; on random piecewise polynomials of orders 1-9 (discontinuous at
the knots, so one-sided values matter) and under random time laws."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from arm_plan.dynamics.tip_peaks import TipLimits, tip_profile
from arm_plan.scenario import Limits
from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory
from arm_plan.trajectory.time_law import TimedPath, TimeLaw

ORACLE_SAMPLES = 20_000


def _random_trajectory(rng: np.random.Generator, order: int, segments: int) -> Trajectory:
    durations = rng.uniform(0.5, 3.0, size=segments)
    scale = rng.uniform(0.2, 2.0, size=(segments, order + 1)) / np.arange(1, order + 2) ** 1.5
    x = rng.normal(size=(segments, order + 1)) * scale
    y = rng.normal(size=(segments, order + 1)) * scale
    return Trajectory(PiecewisePolynomial(durations, x), PiecewisePolynomial(durations, y))


def _oracle(value_in_piece, starts: np.ndarray, ends: np.ndarray, first: int = 0) -> tuple[float, float]:
    """Largest value over every closed piece (``first``, ``first + 1``, ...: sampled, one-sided ends,
    polished) and where."""
    best, where = -math.inf, math.nan
    for k, (a, b) in enumerate(zip(starts, ends, strict=True), start=first):
        t = np.linspace(a, b, ORACLE_SAMPLES + 1)
        v = value_in_piece(k, t)
        i = int(np.argmax(v))
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
        polished = minimize_scalar(
            lambda s, k=k: -value_in_piece(k, np.array([s]))[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-13}
        )
        candidate, at = (float(-polished.fun), float(polished.x)) if -polished.fun > v[i] else (float(v[i]), float(t[i]))
        if candidate > best:
            best, where = candidate, at
    return best, where


def _trajectory_magnitudes(trajectory: Trajectory, derivative: int):
    def value(k: int, t: np.ndarray) -> np.ndarray:
        segment = np.full(t.size, k)
        return np.hypot(trajectory.x.in_segment(segment, t, derivative), trajectory.y.in_segment(segment, t, derivative))

    return value


def test_trajectory_peaks_match_the_oracle_orders_1_to_9():
    rng = np.random.default_rng(7)
    checked = 0
    for order in range(1, 10):
        for _ in range(3):
            trajectory = _random_trajectory(rng, order, 3)
            profile = tip_profile(trajectory, TipLimits(1.0, 1.0))
            for q, derivative in enumerate((1, 2)):
                if order == 1 and derivative == 2:
                    assert profile.peaks[1] == math.inf and profile.jump_time == 0.0  # it starts moving at once
                    continue
                expected, at = _oracle(_trajectory_magnitudes(trajectory, derivative), trajectory.knots[:-1], trajectory.knots[1:])
                assert profile.peaks[q] >= expected * (1 - 1e-12), (order, q, profile.peaks[q], expected)
                assert profile.peaks[q] <= expected * (1 + 1e-12), (order, q, profile.peaks[q], expected)
                value_at = _trajectory_magnitudes(trajectory, derivative)(
                    int(trajectory.x.segment_index(profile.peak_times[q])), profile.peak_times[q : q + 1]
                )[0]
                assert value_at == pytest.approx(profile.peaks[q], rel=1e-9) or abs(profile.peak_times[q] - at) < 1e-6
                checked += 1
    assert checked == 9 * 3 * 2 - 3


def test_per_piece_peaks_and_subsets():
    trajectory = _random_trajectory(np.random.default_rng(3), 5, 4)
    whole = tip_profile(trajectory, TipLimits(2.0))
    for k in range(4):
        part = tip_profile(trajectory, TipLimits(2.0), np.array([k]))
        assert part.piece_peaks[k, 0] == whole.piece_peaks[k, 0]
        assert np.all(np.delete(part.piece_peaks, k, axis=0) == 0.0)
        expected, _ = _oracle(_trajectory_magnitudes(trajectory, 1), trajectory.knots[k : k + 1], trajectory.knots[k + 1 : k + 2], k)
        assert part.peaks[0] == pytest.approx(expected, rel=1e-12)
    assert whole.peaks[0] == whole.piece_peaks[:, 0].max()


def test_timed_path_peaks_match_the_oracle():
    """Under random time laws (piecewise-constant path acceleration) the executed |xdot| and |xddot|
    per law interval, one-sided at the grid points, by the law's own evaluation of the motion."""
    rng = np.random.default_rng(11)
    checked = 0
    for order in (3, 5, 7, 9):
        trajectory = _random_trajectory(rng, order, 2)
        grid = np.unique(np.concatenate([np.linspace(0.0, trajectory.duration, 13), trajectory.knots]))
        law = TimeLaw.from_grid(grid, rng.uniform(0.2, 2.0, size=grid.size))
        motion = TimedPath.of(trajectory, law)
        profile = tip_profile(motion, TipLimits(1.0, 1.0))
        for q in (0, 1):

            def value(i: int, t: np.ndarray, q: int = q, motion: TimedPath = motion) -> np.ndarray:
                return np.linalg.norm(motion.tip(np.full(t.size, i), t)[q + 1], axis=-1)

            expected, _ = _oracle(value, law.times[:-1], law.times[1:])
            assert profile.peaks[q] == pytest.approx(expected, rel=1e-10), (order, q)
            assert profile.peaks[q] >= expected * (1 - 1e-11)
            for i in range(law.s.size - 1):  # every interval's own peak too
                own, _ = _oracle(value, law.times[i : i + 1], law.times[i + 1 : i + 2], i)
                assert profile.piece_peaks[i, q] == pytest.approx(own, rel=1e-9, abs=1e-12)
            checked += 1
    assert checked == 8


def test_ratios_and_verdict():
    trajectory = _random_trajectory(np.random.default_rng(5), 3, 2)
    peaks = tip_profile(trajectory, TipLimits()).peaks
    at_limit = tip_profile(trajectory, TipLimits(peaks[0], math.nan))
    assert at_limit.within_limits and at_limit.worst == ("speed", 1.0, at_limit.peak_times[0])
    assert math.isnan(at_limit.ratios[1])
    beyond = tip_profile(trajectory, TipLimits(math.nan, peaks[1] * (1 - 1e-6)))
    assert not beyond.within_limits and beyond.worst is not None and beyond.worst[0] == "acceleration"
    none = tip_profile(trajectory, TipLimits())
    assert none.worst is None and math.isnan(none.worst_ratio) and none.within_limits


def test_tip_limits_from_the_scenario():
    assert not TipLimits.of(None).any
    assert not TipLimits.of(Limits(velocity=(1.0, 1.0))).any
    limits = TipLimits.of(Limits(tip_speed=1.5))
    assert limits.speed == 1.5 and math.isnan(limits.acceleration) and limits.any
    assert np.array_equal(TipLimits.of(Limits(tip_speed=1.0, tip_acceleration=2.0)).vector(), [1.0, 2.0])
