"""arm_plan: trajectories for a planar two-link arm around circular obstacles.

Odd-order piecewise polynomials through via points (the report's ``TrajGen01``), via points at
true tangent intersections around circular obstacles, an arm described in URDF and loaded into
Pinocchio, and exact signed clearances from coal. SI units throughout: metres, seconds, radians.

The public names below are imported lazily, so ``import arm_plan`` stays cheap and heavy
libraries load only when used.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "traj_gen": "polynomial",
    "PiecewisePolynomial": "polynomial",
    "Trajectory": "polynomial",
    "Scenario": "scenario",
    "Waypoint": "scenario",
    "Obstacle": "scenario",
    "load_scenario": "scenario",
    "bundled_scenarios": "scenario",
    "Arm": "robot",
    "bundled_urdfs": "robot",
    "make_two_link_urdf": "urdf_builder",
    "ClearanceEngine": "clearance",
    "ClearanceProfile": "clearance",
    "assert_clear": "clearance",
    "plan": "planner",
    "Plan": "planner",
    "PlanOptions": "planner",
    "ViaPoint": "planner",
    "given_trajectory": "planner",
    "plan_to_dict": "report",
    "ArmPlanError": "errors",
    "TrajectoryError": "errors",
    "ScenarioError": "errors",
    "RobotError": "errors",
    "UnreachableError": "errors",
    "PlanningError": "errors",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'arm_plan' has no attribute {name!r}; public names: {', '.join(sorted(_EXPORTS))}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
