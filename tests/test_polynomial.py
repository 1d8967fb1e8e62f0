"""traj_gen and piecewise trajectories against the report's Task 1 and scipy's BPoly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BPoly

from arm_plan import TrajectoryError, traj_gen
from arm_plan.polynomial import PiecewisePolynomial, Trajectory

# The report's published Task 1 coefficients (section 2.1.3, equation 7), with its sign typo
# at ytCoeff row 4 column 2 (printed -0.0260; equation 8's text and the boundary conditions say +).
REPORT_XT = np.array([[2.0, 5.0], [0.0, 0.25], [0.9167, 0.98], [-0.1944, -0.1340]])
REPORT_YT = np.array([[5.0, 8.0], [0.0, 0.25], [0.9167, -0.22], [-0.1944, -0.0260]])


def task1():
    xt = traj_gen([[2, 5], [0, 0.25]], [[5, 14], [0.25, 0]], [3, 5])
    yt = traj_gen([[5, 8], [0, 0.25]], [[8, 7], [0.25, 0]], [3, 5])
    return xt, yt


def test_task1_matches_report_to_4_decimals_except_the_sign_typo():
    xt, yt = task1()
    assert np.all(np.abs(xt - REPORT_XT) < 5e-5)
    typo = np.zeros_like(yt, dtype=bool)
    typo[3, 1] = True
    assert np.all(np.abs(yt - REPORT_YT)[~typo] < 5e-5)
    assert yt[3, 1] == pytest.approx(+0.026, abs=5e-5)  # the report printed -0.026
    # With the report's -0.026 the second segment would end at y = 0.5, not at C's y = 7.
    y_end_report = sum(REPORT_YT[i, 1] * 5.0**i for i in range(4))
    assert y_end_report == pytest.approx(0.5, abs=1e-3)


def test_task1_trajectory_hits_the_waypoints():
    xt, yt = task1()
    trajectory = Trajectory.from_coefficients([3, 5], xt, yt)
    np.testing.assert_allclose(trajectory.position([0, 3, 8]), [[2, 5], [5, 8], [14, 7]], atol=1e-12)
    np.testing.assert_allclose(trajectory.velocity([0, 3, 8]), [[0, 0], [0.25, 0.25], [0, 0]], atol=1e-12)


def _bpoly_check(order: int, durations: np.ndarray, rng: np.random.Generator) -> None:
    n = (order + 1) // 2
    k = durations.size
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    # Derivative j scaled to the segment time so every term matters: d^j ~ 1 / T^j.
    scale = np.min(durations)
    data = rng.normal(size=(k + 1, n)) / scale ** np.arange(n)
    init = data[:-1].T
    final = data[1:].T
    coefficients = traj_gen(init, final, durations)
    assert coefficients.shape == (order + 1, k)
    ours = PiecewisePolynomial(durations, coefficients.T)
    oracle = BPoly.from_derivatives(knots, [list(row) for row in data])
    dense = np.linspace(0.0, knots[-1], 2001)
    for j in range(n):
        # "Relative" means relative to the size of the j-th derivative over the trajectory.
        tolerance = 1e-9 * max(np.max(np.abs(oracle(dense, j))), np.max(np.abs(data[:, j])))
        starts = ours.in_segment(np.arange(k), knots[:-1], j)
        ends = ours.in_segment(np.arange(k), knots[1:], j)
        np.testing.assert_allclose(starts, data[:-1, j], rtol=0, atol=tolerance)
        np.testing.assert_allclose(ends, data[1:, j], rtol=0, atol=tolerance)
        np.testing.assert_allclose(starts, oracle(knots[:-1], j), rtol=0, atol=tolerance)
    interior = np.concatenate([rng.uniform(a, b, 7) for a, b in zip(knots[:-1], knots[1:])])
    values, expected = ours(interior), oracle(interior)
    np.testing.assert_allclose(values, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))


@pytest.mark.parametrize("order", [1, 3, 5, 7, 9])
@pytest.mark.parametrize("duration_scale", [1e-3, 1.0, 1e3])
def test_against_bpoly_from_derivatives(order, duration_scale):
    rng = np.random.default_rng(order * 1000 + int(math.log10(duration_scale)) + 7)
    for _ in range(5):
        durations = duration_scale * rng.uniform(0.5, 2.0, size=rng.integers(1, 5))
        _bpoly_check(order, durations, rng)


@settings(max_examples=60, deadline=None)
@given(order=st.sampled_from([1, 3, 5, 7, 9]), seed=st.integers(0, 2**32 - 1),
       log_t=st.floats(-3, 3), segments=st.integers(1, 4))
def test_against_bpoly_hypothesis(order, seed, log_t, segments):
    rng = np.random.default_rng(seed)
    durations = 10.0**log_t * rng.uniform(0.5, 2.0, size=segments)
    _bpoly_check(order, durations, rng)


def test_arc_length_matches_a_dense_polyline():
    xt, yt = task1()
    trajectory = Trajectory.from_coefficients([3, 5], xt, yt)
    t = np.linspace(0, 8, 400001)
    polyline = np.sum(np.hypot(*np.diff(trajectory.position(t), axis=0).T))
    assert trajectory.arc_length() == pytest.approx(polyline, rel=1e-9)
    assert trajectory.arc_length(3.0) + trajectory.arc_length(0.0, 3.0) == pytest.approx(trajectory.arc_length(), rel=1e-12)


def test_straight_line_arc_length_is_exact():
    trajectory = Trajectory.through([[0, 0], [3, 4]], [2.0])
    assert trajectory.arc_length() == pytest.approx(5.0, rel=1e-12)


def test_velocity_and_acceleration_are_derivatives():
    rng = np.random.default_rng(3)
    trajectory = Trajectory.through(rng.normal(size=(4, 2)), [1.0, 2.0, 0.5], rng.normal(size=(2, 4, 2)))
    t = np.linspace(0.01, 3.49, 50)
    h = 1e-6
    fd = (trajectory.position(t + h) - trajectory.position(t - h)) / (2 * h)
    np.testing.assert_allclose(trajectory.velocity(t), fd, atol=1e-6)
    fd2 = (trajectory.velocity(t + h) - trajectory.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(trajectory.acceleration(t), fd2, atol=1e-5)
    assert trajectory.order == 5
    np.testing.assert_allclose(trajectory.knots, [0, 1, 3, 3.5])


def test_sample_times_include_the_end():
    trajectory = Trajectory.through([[0, 0], [1, 0]], [0.0105])
    t = trajectory.sample_times(1e-3)
    assert t[0] == 0 and t[-1] == 0.0105 and np.all(np.diff(t) > 0)


@pytest.mark.parametrize(
    "init, final, tfinal, fragment",
    [
        ([[0, 1], [0, 0]], [[1, 2]], [1, 1], "shape"),
        ([[0, 1]], [[1, 2]], [1, 0], "tfinal[1]"),
        ([[0, 1]], [[1, 2]], [1, -2], "tfinal[1]"),
        ([[0, 1]], [[1, 2]], [1, float("nan")], "tfinal[1]"),
        ([[0, 1]], [[1, 2]], [float("inf"), 1], "tfinal[0]"),
        ([[0, 1]], [[1, 2]], [1], "2 segments"),
        ([[0, float("nan")]], [[1, 2]], [1, 1], "init"),
    ],
)
def test_traj_gen_rejects_bad_input(init, final, tfinal, fragment):
    with pytest.raises(TrajectoryError, match=None) as info:
        traj_gen(init, final, tfinal)
    assert fragment in str(info.value)
    assert isinstance(info.value, ValueError)
