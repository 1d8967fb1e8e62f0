"""The planner as objects: one strategy per ``--shift`` and one judge per ``--check``, chosen once;
retry tactics as refinements that map a failed attempt to a new route; and the planner's house
rules (short functions, ``plan()`` under 60 lines, no module-level state, one ``FloatArray``).
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
from pathlib import Path

import pytest

import arm_plan.planner as planner
from arm_plan import Arm, load_scenario
from arm_plan.clearance.engine import Worst
from arm_plan.planner import CHECKS, SHIFTS, PlanOptions
from arm_plan.planner.context import Context
from arm_plan.planner.judges import JUDGES, CertifiedJudge, SampledJudge
from arm_plan.planner.outcome import Attempt, Rejection
from arm_plan.planner.refinements import Refinement, refine
from arm_plan.planner.routing import Route
from arm_plan.planner.search import plan
from arm_plan.planner.strategies import STRATEGIES, Optimal, make_context

PLANNER = Path(planner.__file__).resolve().parent
#: Another engineer's modules (the descent and its model), held to the same rules elsewhere.
NOT_HERE = {"descent.py", "surrogate.py"}


def test_every_shift_has_one_strategy_and_every_check_one_judge():
    assert set(STRATEGIES) == set(SHIFTS)
    assert isinstance(STRATEGIES["optimal"], Optimal)
    assert STRATEGIES["bisect"].bisect is True and STRATEGIES["seed"].bisect is False  # type: ignore[attr-defined]
    assert set(JUDGES) == set(CHECKS)
    scenario, arm = load_scenario("report-task3"), Arm("two_link")
    for shift in SHIFTS:
        for check in CHECKS:
            context = make_context(scenario, arm, PlanOptions(shift=shift, check=check))
            assert context.placer is STRATEGIES[shift]
            assert isinstance(context.judge, CertifiedJudge if check == "certified" else SampledJudge)
            assert context.judge.check == check
            # The inflation: the margin (0 here) plus the strategy's slack, less near a waypoint.
            assert context.inflation == pytest.approx([STRATEGIES[shift].slack], abs=1e-15)
            assert context.counter.evaluations == 0 and context.engine.queries == 0


def test_the_context_resolves_mode_and_margin_against_the_scenario():
    scenario = load_scenario("report-task3")
    context = make_context(scenario, None, PlanOptions())
    assert (context.mode, context.margin) == (scenario.mode, scenario.margin)
    context = make_context(scenario, None, PlanOptions(mode="straight", margin=0.25))
    assert (context.mode, context.margin) == ("straight", 0.25)
    assert "max_depth" not in {f.name for f in dataclasses.fields(PlanOptions)}


class _Scripted(Refinement):
    """A tactic proposing the routes it is given, one per round."""

    def __init__(self, routes: list[Route | None], *, rounds: int, replaces: bool, chained: bool) -> None:
        self.routes, self.rounds, self.replaces, self.chained = routes, rounds, replaces, chained
        self.asked: list[int] = []

    def propose(self, context: Context, attempt: Attempt, round_: int, limit: float) -> Route | None:
        self.asked.append(round_)
        return self.routes[round_]


class _Context:
    """Places a route as scripted: clear when its polyline length is 1, else blocked."""

    def __init__(self) -> None:
        self.placed: list[tuple[Route, bool]] = []

    def attempt(self, route: Route, elbow: int | None, probe: bool = False) -> Attempt:
        self.placed.append((route, probe))
        if route.polyline == 1.0:
            from arm_plan.planner.outcome import Placement

            return Attempt(route, None, Placement(None, None, 0.0, 0))  # type: ignore[arg-type]
        return Attempt(route, None, Rejection(f"blocked {route.polyline}", Worst(0.0, "tip", 0, -1.0, (0.0, 0.0))))


def _route(length: float) -> Route:
    return Route((), length, length)


def test_refine_replaces_keeps_and_chains_as_each_tactic_says():
    failed = Attempt(_route(0.0), None, Rejection("blocked 0", None))
    # A tactic that keeps failures out: blocked new routes do not replace, the clear one does and ends it.
    context = _Context()
    keep = _Scripted([_route(2.0), _route(1.0), _route(3.0)], rounds=3, replaces=False, chained=False)
    out = refine(context, failed, (keep,))  # type: ignore[arg-type]
    assert out.route.polyline == 1.0 and keep.asked == [0, 1]  # the third round never ran: it is clear
    # A tactic that replaces: each new (blocked) route becomes the attempt; None ends a chained one.
    context = _Context()
    chain = _Scripted([_route(2.0), None, _route(3.0)], rounds=3, replaces=True, chained=True)
    out = refine(context, failed, (chain,))  # type: ignore[arg-type]
    assert out.route.polyline == 2.0 and chain.asked == [0, 1]
    assert [r.polyline for r, _ in context.placed] == [2.0]
    # Not chained: a round without a proposal is skipped, the next one runs.
    context = _Context()
    skip = _Scripted([None, _route(3.0)], rounds=2, replaces=True, chained=False)
    out = refine(context, failed, (skip,))  # type: ignore[arg-type]
    assert out.route.polyline == 3.0 and skip.asked == [0, 1]
    # Nothing applies to a clear attempt: the same object comes back, nothing is placed.
    context = _Context()
    clear = context.attempt(_route(1.0), None)
    untouched = _Scripted([_route(2.0)], rounds=1, replaces=True, chained=True)
    assert refine(context, clear, (untouched,)) is clear and untouched.asked == []  # type: ignore[arg-type]


def _functions(path: Path) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        (node.name, node.end_lineno - node.lineno + 1)  # type: ignore[operator]
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
    ]


def test_the_planners_house_rules():
    lines = inspect.getsource(plan).splitlines()
    assert len(lines) < 60, len(lines)
    files = sorted(p for p in PLANNER.glob("*.py") if p.name not in NOT_HERE)
    assert len(files) >= 15
    long = [f"{p.name}:{name} ({n} lines)" for p in files for name, n in _functions(p) if n > 80]
    assert long == []
    for p in files:
        text = p.read_text(encoding="utf-8")
        assert re.search(r"^FloatArray\b", text, re.MULTILINE) is None, p.name  # FloatArray comes from arm_plan.types
        assert "object.__setattr__" not in text and "threading" not in text and "getattr(" not in text, p.name


def test_the_planners_modules_import_one_way_even_for_type_checking():
    modules = {p.stem: p for p in PLANNER.glob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("arm_plan.planner."):
                found.add(node.module.split(".")[2])
        graph[name] = found & set(modules)
    order: list[str] = []
    state: dict[str, int] = {}

    def visit(name: str, trail: tuple[str, ...]) -> None:
        if state.get(name) == 1:
            raise AssertionError(f"import cycle: {' -> '.join((*trail, name))}")
        if state.get(name) == 2:
            return
        state[name] = 1
        for target in sorted(graph[name]):
            visit(target, (*trail, name))
        state[name] = 2
        order.append(name)

    for name in sorted(graph):
        visit(name, ())
    assert len(order) == len(modules) >= 18
