"""The descent's SQP solver (planner/sqp.py) against scipy's SLSQP, which it replaces.

1. Random strictly convex problems (a convex objective, a convex feasible set: inside balls and
   half-spaces, a box): the optimum is unique, so both solvers, run to convergence, must reach the
   same point. Tolerance: both stop when f changes by less than 1e-12 between iterations; with a
   superlinear method that leaves f within about 1e-10 of the optimum, and x within
   sqrt(2 * 1e-10 / mu) of it (mu >= 1e-2, the objective's curvature floor): 1e-8 (relative) on f
   (plus what SLSQP gains by ending outside a constraint, up to 2e-7 here) and 2e-4 on x.
2. The descent's own problems (every bundled scenario's first proposal, 6 iterations as in
   planning): at least 97% of SLSQP's improvement of the objective (seen: 99.3% to 101.7%).
   Neither has converged after 6 iterations (SLSQP's own result moves by 2.4% of its improvement
   when only inactive constraints change); run to convergence (40 iterations) the two agree
   within 1e-5 relative.
3. Constraints that are never violated change no float of the result (the broad phase relies on it).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from arm_plan.planner import sqp
from arm_plan.planner.sqp import SQPResult, minimize


def _slsqp(values, gradients, x0, lower, upper, iterations, tolerance=1e-10, callback=None):
    """scipy's SLSQP with the same interface, on one BLAS thread (its floats depend on the count)."""
    from scipy.optimize import minimize as scipy_minimize
    from threadpoolctl import threadpool_limits

    def stop(z):
        if callback is not None and callback(z):
            raise StopIteration

    with warnings.catch_warnings(), threadpool_limits(1):
        warnings.simplefilter("ignore")
        try:
            r = scipy_minimize(
                lambda z: values(z)[0],
                x0,
                jac=lambda z: gradients(z)[0],
                method="SLSQP",
                bounds=list(zip(lower, upper, strict=True)),
                constraints=[{"type": "ineq", "fun": lambda z: values(z)[1], "jac": lambda z: gradients(z)[1]}],
                options={"maxiter": iterations, "ftol": tolerance},
                callback=stop,
            )
        except StopIteration:
            return None
    return SQPResult(r.x, float(r.fun), int(r.nit), "converged")


def _convex_problem(rng: np.random.Generator):
    """f = |M (x - a)|^2 / 2 + 0.1 sum sqrt(1 + x_i^2) (curvature >= 0.01 I from M), inside balls
    around points near 0 that contain 0, below half-spaces that contain 0, in a box."""
    n = int(rng.integers(2, 13))
    m = rng.normal(size=(n, n)) + 0.5 * np.eye(n)
    m = m @ m.T + 1e-2 * np.eye(n)
    target = rng.normal(scale=3.0, size=n)
    balls = int(rng.integers(1, 6))
    centres = rng.normal(scale=0.5, size=(balls, n))
    radii = np.linalg.norm(centres, axis=1) + rng.uniform(0.2, 2.0, size=balls)
    planes = int(rng.integers(0, 6))
    normals = rng.normal(size=(planes, n))
    offsets = rng.uniform(0.1, 1.5, size=planes)
    lower, upper = -rng.uniform(0.5, 3.0, size=n), rng.uniform(0.5, 3.0, size=n)

    def values(x):
        d = x - target
        f = 0.5 * float(d @ m @ d) + 0.1 * float(np.sum(np.sqrt(1 + x**2)))
        c = np.concatenate([radii**2 - np.sum((x - centres) ** 2, axis=1), offsets - normals @ x])
        return f, c

    def gradients(x):
        g = m @ (x - target) + 0.1 * x / np.sqrt(1 + x**2)
        a = np.vstack([-2 * (x - centres), -normals]).reshape(-1, n)
        return g, a

    return values, gradients, np.zeros(n), lower, upper


def test_random_convex_problems_reach_slsqps_optimum():
    rng = np.random.default_rng(20261219)
    active = 0
    for _ in range(60):
        values, gradients, x0, lower, upper = _convex_problem(rng)
        ours = minimize(values, gradients, x0, lower, upper, iterations=200, tolerance=1e-12)
        theirs = _slsqp(values, gradients, x0, lower, upper, iterations=200, tolerance=1e-12)
        assert theirs is not None
        assert ours.status == "converged", ours
        f, c = values(ours.x)
        assert float(np.min(c)) >= -1e-9
        assert np.all(ours.x >= lower) and np.all(ours.x <= upper)
        # SLSQP may end slightly outside (its constraint tolerance is loose): it may then be lower
        # by about multiplier x violation (multipliers here are below 100).
        outside = max(0.0, -float(np.min(values(theirs.x)[1])))
        assert abs(f - theirs.value) <= 1e-8 * (1 + abs(f)) + 100 * outside
        np.testing.assert_allclose(ours.x, theirs.x, atol=2e-4)
        on_box = np.any(np.isclose(ours.x, lower, atol=1e-9) | np.isclose(ours.x, upper, atol=1e-9))
        active += bool(float(np.min(c)) < 1e-6 or on_box)
    assert active >= 40  # most optima lie on a constraint or the box: the QP's active set is exercised


def test_an_unconstrained_quadratic_is_solved_in_one_step():
    """B starts at the identity: for f = |x - a|^2 / 2 the first QP step lands on a exactly."""
    a = np.array([0.25, -0.5, 1.0])

    def values(x):
        return 0.5 * float(np.sum((x - a) ** 2)), np.array([10.0])

    def gradients(x):
        return x - a, np.zeros((1, 3))

    result = minimize(values, gradients, np.zeros(3), np.full(3, -5.0), np.full(3, 5.0), iterations=5)
    assert result.x.tolist() == a.tolist()
    assert result.status == "converged" and result.iterations == 1  # the next QP predicts no decrease


def test_an_infeasible_qp_is_reported():
    def values(x):
        return float(x[0]), np.array([x[0] - 10.0])  # x >= 10 but the box stops at 1

    def gradients(x):
        return np.array([1.0]), np.array([[1.0]])

    result = minimize(values, gradients, np.zeros(1), np.array([-1.0]), np.array([1.0]), iterations=5)
    assert result.status == "infeasible" and result.iterations == 0 and result.x.tolist() == [0.0]


def _outside_discs(rng: np.random.Generator, extra: int):
    """Nonconvex: the shortest path-like objective |x - a|^2 around discs (stay outside), with
    ``extra`` discs far away appended after each real one."""
    n = 2 * int(rng.integers(1, 5))
    a = rng.normal(scale=2.0, size=n)
    discs = [(rng.normal(scale=1.0, size=n), float(rng.uniform(0.3, 1.0))) for _ in range(3)]
    far = [(np.full(n, 50.0 + k), 0.5) for k in range(extra)]
    listed = []
    for d in discs:
        listed.append(d)
        listed.extend(far)
    centres = np.array([c for c, _ in listed])
    radii = np.array([r for _, r in listed])
    x0 = np.full(n, 3.0)

    def values(x):
        return float(np.sum((x - a) ** 2)), np.sqrt(np.sum((x - centres) ** 2, axis=1)) - radii

    def gradients(x):
        d = x - centres
        return 2 * (x - a), d / np.sqrt(np.sum(d**2, axis=1))[:, None]

    return values, gradients, x0, x0 - 4.0, x0 + 4.0


def test_constraints_never_violated_change_no_float():
    changed = 0
    for seed in range(30):
        plain = minimize(*_outside_discs(np.random.default_rng(seed), 0), iterations=8)
        crowded = minimize(*_outside_discs(np.random.default_rng(seed), 5), iterations=8)
        assert crowded.x.tobytes() == plain.x.tobytes()
        assert crowded.value == plain.value and crowded.iterations == plain.iterations
        changed += plain.iterations > 1
    assert changed >= 25


def test_the_descent_proposes_as_well_as_slsqp(monkeypatch):
    """Every bundled scenario with a descent: the first proposal's objective against SLSQP's on the
    same model, start and iteration budget."""
    from importlib import resources

    from arm_plan.io.scenario_file import load_scenario
    from arm_plan.planner import PlanOptions, descent, placement, plan
    from arm_plan.robot.arm import Arm

    calls = []
    original = descent.propose

    def record(*args, **kwargs):
        calls.append((args, kwargs))
        return original(*args, **kwargs)

    monkeypatch.setattr(placement, "propose", record)
    names = sorted(p.name[:-5] for p in resources.files("arm_plan").joinpath("data/scenarios").iterdir() if p.name.endswith(".toml"))
    compared = better = 0
    for name in names:
        scenario = load_scenario(name)
        arm = Arm(scenario.robot) if scenario.robot else None
        for objective in ("path", "joint-motion") if arm is not None else ("path",):
            calls.clear()
            plan(scenario, arm, PlanOptions(mode="smooth", objective=objective))
            if not calls:
                continue
            args, kwargs = calls[0]
            ours = original(*args, **kwargs)
            monkeypatch.setattr(descent, "minimize", _slsqp)
            theirs = original(*args, **kwargs)
            monkeypatch.setattr(descent, "minimize", sqp.minimize)
            assert (ours is None) == (theirs is None), name
            if ours is None or theirs is None:
                continue
            # at least 97% of SLSQP's improvement: SLSQP's own result moves by 2.4% of its improvement
            # (Task 3 case 3, joint motion) when only the values of inactive constraints change
            assert ours.start_value - ours.value >= 0.97 * (theirs.start_value - theirs.value), (name, objective)
            better += ours.value < theirs.value
            assert ours.value < ours.start_value
            compared += 1
    assert compared >= 8 and 0 < better < compared  # neither solver is always the better one


def test_every_float_is_plain_python_or_elementwise():
    """No BLAS call: no matmul, dot or linalg in the solver (their results depend on the BLAS build and threads)."""
    import inspect

    source = inspect.getsource(sqp)
    code = source[source.index('"""', 3) + 3 :]
    for forbidden in (" @ ", "np.dot", "np.linalg", "np.matmul", "einsum", "np.sum", "scipy"):
        assert forbidden not in code, forbidden
    assert math.isfinite(sqp.ARMIJO)


def test_a_hessian_that_lost_positive_definiteness_falls_back_to_the_identity():
    g, a, c = np.array([1.0, -2.0]), np.array([[1.0, 1.0]]), np.array([0.5])
    low, high = np.full(2, -10.0), np.full(2, 10.0)
    broken = sqp._qp([[1.0, 2.0], [2.0, 1.0]], g, a, c, low, high)  # indefinite
    identity = sqp._qp([[1.0, 0.0], [0.0, 1.0]], g, a, c, low, high)
    assert broken is not None and identity is not None
    assert broken[0] == identity[0] == [-1.0, 2.0]  # the unconstrained step -g satisfies d1 + d2 >= -0.5
