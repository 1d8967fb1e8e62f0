"""traj_gen and piecewise trajectories against the report's Task 1, scipy's BPoly and exact arithmetic."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BPoly

from arm_plan import TrajectoryError, traj_gen
from arm_plan.trajectory.polynomial import MAX_ORDER, MAX_SAMPLES, PiecewisePolynomial, Trajectory

from conftest import max_examples

ORDERS = list(range(1, MAX_ORDER + 1, 2))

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
    interior = np.concatenate([rng.uniform(a, b, 7) for a, b in itertools.pairwise(knots)])
    values, expected = ours(interior), oracle(interior)
    np.testing.assert_allclose(values, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("duration_scale", [1e-3, 1.0, 1e3])
def test_against_bpoly_from_derivatives(order, duration_scale):
    rng = np.random.default_rng(order * 1000 + int(math.log10(duration_scale)) + 7)
    for _ in range(5):
        durations = duration_scale * rng.uniform(0.5, 2.0, size=rng.integers(1, 5))
        _bpoly_check(order, durations, rng)


@settings(max_examples=max_examples(60), deadline=None)
@given(order=st.sampled_from(ORDERS), seed=st.integers(0, 2**32 - 1), log_t=st.floats(-3, 3), segments=st.integers(1, 4))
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


# --- Orders: every accepted order is accurate, larger ones are refused --------------------------


def _chebyshev_integral(order: int, times: int) -> list[Fraction]:
    """Ascending coefficients in tau of the ``times``-fold integral (zero constants) of the shifted
    Chebyshev polynomial T_m(2 tau - 1), m = order - times: exact, from the three-term recurrence.

    The shifted Chebyshev polynomial has the largest monomial coefficients of any polynomial of its
    degree bounded by 1 on [0, 1]: the worst case for monomial coefficients.
    """
    m = order - times
    previous, current = [1], [0, 1]  # T_0, T_1 in x
    chebyshev = previous if m == 0 else current
    for _ in range(m - 1):
        nxt = [0, *(2 * c for c in current)]
        for i, c in enumerate(previous):
            nxt[i] -= c
        previous, current = current, nxt
        chebyshev = current
    tau = [Fraction(0)] * (m + 1)
    for k, c in enumerate(chebyshev):  # x = 2 tau - 1
        for i in range(k + 1):
            tau[i] += c * math.comb(k, i) * 2**i * (-1) ** (k - i)
    for _ in range(times):
        tau = [Fraction(0)] + [c / (i + 1) for i, c in enumerate(tau)]
    return tau


def _exact_end_data(tau_coefficients: list[Fraction], n: int, duration: Fraction) -> list[list[Fraction]]:
    """Derivatives 0 .. n-1 in seconds at tau = 0 and tau = 1 of a polynomial given in tau."""
    start = [math.factorial(j) * tau_coefficients[j] / duration**j for j in range(n)]
    end = [sum((c * math.perm(i, j) for i, c in enumerate(tau_coefficients) if i >= j), Fraction(0)) / duration**j for j in range(n)]
    return [start, end]


def _worst_relative_end_error(order: int, data: np.ndarray, durations: np.ndarray) -> float:
    """Worst relative error of derivatives 0 .. n-1 at both ends of every segment (data: segments x 2 x n).

    Each segment is independent. The stored coefficients are evaluated twice: exactly (rational
    arithmetic on the floats, so only the coefficients' own error counts) and as the package
    evaluates them (Horner in local time). Relative means relative to the size of the derivative
    over the segment, taken from scipy's BPoly (a Bernstein-basis solve, independent of ours).
    """
    n = (order + 1) // 2
    coefficients = traj_gen(data[:, 0, :].T, data[:, 1, :].T, durations)
    assert coefficients.shape == (order + 1, durations.size)
    worst = 0.0
    for k, duration in enumerate(durations):
        a = [Fraction(float(c)) for c in coefficients[:, k]]
        segment = PiecewisePolynomial(np.array([duration]), coefficients[:, k][np.newaxis, :])
        oracle = BPoly.from_derivatives([0.0, duration], [list(data[k, 0]), list(data[k, 1])])
        dense = np.linspace(0.0, duration, 2001)
        t_end = Fraction(float(duration))
        for j in range(n):
            size = max(float(np.max(np.abs(oracle(dense, j)))), float(np.max(np.abs(data[k, :, j]))))
            exact_end = sum((c * math.perm(i, j) * t_end ** (i - j) for i, c in enumerate(a) if i >= j), Fraction(0))
            exact_start = a[j] * math.factorial(j)
            evaluated = segment.in_segment(np.array([0, 0]), np.array([0.0, duration]), j)
            errors = [
                abs(float(exact_start - Fraction(float(data[k, 0, j])))),
                abs(float(exact_end - Fraction(float(data[k, 1, j])))),
                *np.abs(evaluated - data[k, :, j]),
            ]
            worst = max(worst, max(errors) / size)
        interior = np.linspace(0.0, duration, 9)[1:-1]
        expected = oracle(interior)
        worst = max(worst, float(np.max(np.abs(segment(interior) - expected))) / float(np.max(np.abs(oracle(dense)))))
    return worst


DURATIONS = np.logspace(-3, 3, 13)  # 1 ms .. 1000 s


def _adversarial_data(order: int) -> list[np.ndarray]:
    """For each j < n, on every duration: the j-fold integral of a shifted Chebyshev polynomial,
    with zero integration constants, and with constants of 100 (large low derivatives on top of
    a small high one: the float inverse of the old solve lost the high derivative there)."""
    n = (order + 1) // 2
    out = []
    for times in range(n):
        for constant in (0, 100):
            tau = _chebyshev_integral(order, times)
            for i in range(times):
                tau[i] += Fraction(constant, math.factorial(i))
            ends = [_exact_end_data(tau, n, Fraction(float(t))) for t in DURATIONS]
            out.append(np.array([[[float(v) for v in row] for row in end] for end in ends]))
    return out


def _random_data(order: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = (order + 1) // 2
    return rng.normal(size=(DURATIONS.size, 2, n)) / DURATIONS[:, None, None] ** np.arange(n)


@pytest.mark.parametrize("order", ORDERS)
def test_every_accepted_order_reproduces_its_derivatives_to_1e9(order):
    data_sets = [_random_data(order, seed) for seed in (order, order + 100)] + _adversarial_data(order)
    worst = max(_worst_relative_end_error(order, data, DURATIONS) for data in data_sets)
    assert worst <= 1e-9, f"order {order}: worst relative error {worst:.2e}"


def test_the_largest_accepted_order_is_max_order_and_hits_its_waypoints():
    """P = MAX_ORDER through three waypoints with prescribed derivatives, 1 ms and 1000 s segments."""
    assert MAX_ORDER == 9
    n = (MAX_ORDER + 1) // 2
    rng = np.random.default_rng(11)
    durations = np.array([1e-3, 1e3])
    positions = rng.uniform(-10, 10, size=(3, 2))
    # derivative j of size (1 m / shortest duration^j) at the inner knot, 0 at the ends
    derivatives = rng.normal(size=(n - 1, 3, 2)) / durations[0] ** np.arange(1, n)[:, None, None]
    derivatives[:, [0, 2]] = 0.0
    trajectory = Trajectory.through(positions, durations, derivatives)
    assert trajectory.order == MAX_ORDER
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    for k in range(2):  # both ends of each segment, from the segment's own coefficients
        segment = np.array([k, k])
        times = knots[[k, k + 1]]
        for j in range(n):
            expected = positions[[k, k + 1]] if j == 0 else derivatives[j - 1, [k, k + 1]]
            got = np.stack([trajectory.x.in_segment(segment, times, j), trajectory.y.in_segment(segment, times, j)], axis=-1)
            oracle = BPoly.from_derivatives(times, [[positions[i, 0], *derivatives[:, i, 0]] for i in (k, k + 1)])
            size = max(float(np.max(np.abs(oracle(np.linspace(*times, 2001), j)))), float(np.max(np.abs(expected))))
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * size)


@pytest.mark.parametrize("order", [MAX_ORDER + 2, 21, 31, 51, 101])
def test_orders_above_the_limit_are_refused_with_one_line(order):
    n = (order + 1) // 2
    with pytest.raises(TrajectoryError) as info:
        traj_gen(np.zeros((n, 1)), np.ones((n, 1)), [1.0])
    message = str(info.value)
    assert "\n" not in message
    assert f"P = {order}" in message and f"MAX_ORDER = {MAX_ORDER}" in message
    with pytest.raises(TrajectoryError, match=f"MAX_ORDER = {MAX_ORDER}"):
        Trajectory.through([[0, 0], [1, 1]], [2.0], np.zeros((n - 1, 2, 2)))


# --- Sample counts are bounded ------------------------------------------------------------------


def test_sample_times_refuses_more_than_max_samples():
    trajectory = Trajectory.through([[0, 0], [1, 0]], [8.0])
    with pytest.raises(TrajectoryError) as info:
        trajectory.sample_times(1e-7)  # 80,000,001 samples
    message = str(info.value)
    assert "\n" not in message
    assert "1e-07" in message and str(MAX_SAMPLES) in message and "80000001 samples" in message
    # The dt the message suggests is accepted, within a few parts per million of the limit.
    suggested = float(message.rsplit("dt >= ", 1)[1].split()[0])
    assert MAX_SAMPLES * (1 - 1e-5) <= trajectory.sample_times(suggested).size <= MAX_SAMPLES
    with pytest.raises(TrajectoryError, match="MAX_SAMPLES"):
        trajectory.sample_times(5e-324)  # duration / dt overflows to inf


def test_sample_times_at_the_limit():
    trajectory = Trajectory.through([[0, 0], [1, 0]], [1.0])
    exact = trajectory.sample_times(1.0 / (MAX_SAMPLES - 1))
    assert exact.size == MAX_SAMPLES and exact[0] == 0.0 and exact[-1] == 1.0
    with pytest.raises(TrajectoryError, match=f"{MAX_SAMPLES + 1} samples"):
        trajectory.sample_times(1.0 / MAX_SAMPLES)
    for bad in (0.0, -1.0, float("nan"), float("inf"), "fast"):
        with pytest.raises(TrajectoryError, match="dt must be"):
            trajectory.sample_times(bad)  # type: ignore[arg-type]


def test_coefficients_that_overflow_a_float_are_refused():
    # a_2 = 3 (x1 - x0) / T^2 = 3e300 / 1e-6 for a 1 ms segment: not a float.
    with pytest.raises(TrajectoryError, match=r"segment 0: the coefficients overflow a float \(tfinal\[0\] = 0.001 s\)"):
        traj_gen([[0.0], [0.0]], [[1e300], [0.0]], [1e-3])
