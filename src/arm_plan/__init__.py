"""arm_plan: trajectories for a planar two-link arm around circular and polygonal obstacles.

Odd-order piecewise polynomials through via points (the report's ``TrajGen01``), via points at
true tangent intersections around circular obstacles and at the (margin-rounded) corners of
convex polygons and rectangles (:class:`Obstacle`, :class:`Polygon`, :class:`Rectangle`), an arm described in URDF and loaded into
Pinocchio, and exact signed clearances from coal. SI units throughout: metres, seconds, radians.

The public names below are imported lazily at run time, so ``import arm_plan`` stays cheap and
heavy libraries (Pinocchio, coal, matplotlib) load only when used. Type checkers see the same
names through explicit imports under ``TYPE_CHECKING``: every public name has its real type.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> the submodule that defines it (the lazy imports below read this). A name never
#: equals a submodule's name (arm_plan.planner is a package; arm_plan.plan the function).
_EXPORTS = {
    "traj_gen": "trajectory.polynomial",
    "PiecewisePolynomial": "trajectory.polynomial",
    "Trajectory": "trajectory.polynomial",
    "Scenario": "scenario",
    "Waypoint": "scenario",
    "Obstacle": "geometry.obstacles",
    "Polygon": "geometry.obstacles",
    "Rectangle": "geometry.obstacles",
    "Shape": "geometry.obstacles",
    "load_scenario": "io.scenario_file",
    "bundled_scenarios": "io.scenario_file",
    "Arm": "robot.arm",
    "bundled_urdfs": "robot.arm",
    "make_serial_urdf": "robot.urdf_writer",
    "make_two_link_urdf": "robot.urdf_writer",
    "ClearanceEngine": "clearance.engine",
    "ClearanceProfile": "clearance.profile",
    "Worst": "clearance.profile",
    "assert_clear": "clearance.profile",
    "plan": "planner",
    "Plan": "planner",
    "PlanOptions": "planner",
    "ViaPoint": "planner",
    "given_trajectory": "planner",
    "plan_to_dict": "io.plan_outputs",
    "ArmPlanError": "errors",
    "InfeasibleError": "errors",
    "TrajectoryError": "errors",
    "ScenarioError": "errors",
    "RobotError": "errors",
    "UnreachableError": "errors",
    "PlanningError": "errors",
    "ElbowSign": "types",
    "load_plan": "io.plan_file",
    "PlanFileError": "io.plan_file",
    "Retimed": "retime.scaling",
    "RetimeError": "retime.scaling",
    "joint_profile": "dynamics",
    "JointProfile": "dynamics",
    "JointLimits": "dynamics",
    "sweep": "sweeps",
    "SweepResult": "sweeps",
    "SweepRow": "sweeps",
    "SweepError": "sweeps",
    "Grid": "sweeps",
    "Axis": "sweeps",
    "parse_vary": "sweeps",
}

# A literal list (not computed) so that type checkers know exactly what is exported; a test keeps
# it, _EXPORTS and the TYPE_CHECKING imports in step.
__all__ = [
    "Arm",
    "ArmPlanError",
    "Axis",
    "ClearanceEngine",
    "ClearanceProfile",
    "ElbowSign",
    "Grid",
    "InfeasibleError",
    "JointLimits",
    "JointProfile",
    "Obstacle",
    "PiecewisePolynomial",
    "Plan",
    "PlanFileError",
    "PlanOptions",
    "PlanningError",
    "Polygon",
    "Rectangle",
    "RetimeError",
    "Retimed",
    "RobotError",
    "Scenario",
    "ScenarioError",
    "Shape",
    "SweepError",
    "SweepResult",
    "SweepRow",
    "Trajectory",
    "TrajectoryError",
    "UnreachableError",
    "ViaPoint",
    "Waypoint",
    "Worst",
    "__version__",
    "assert_clear",
    "bundled_scenarios",
    "bundled_urdfs",
    "given_trajectory",
    "joint_profile",
    "load_plan",
    "load_scenario",
    "make_serial_urdf",
    "make_two_link_urdf",
    "parse_vary",
    "plan",
    "plan_to_dict",
    "sweep",
    "traj_gen",
]

if TYPE_CHECKING:
    from arm_plan.clearance.engine import ClearanceEngine
    from arm_plan.clearance.profile import ClearanceProfile, Worst, assert_clear
    from arm_plan.dynamics import JointLimits, JointProfile, joint_profile
    from arm_plan.errors import (
        ArmPlanError,
        InfeasibleError,
        PlanningError,
        RobotError,
        ScenarioError,
        TrajectoryError,
        UnreachableError,
    )
    from arm_plan.geometry.obstacles import Obstacle, Polygon, Rectangle, Shape
    from arm_plan.io.plan_file import PlanFileError, load_plan
    from arm_plan.io.plan_outputs import plan_to_dict
    from arm_plan.io.scenario_file import bundled_scenarios, load_scenario
    from arm_plan.planner import Plan, PlanOptions, ViaPoint, given_trajectory, plan
    from arm_plan.retime.scaling import Retimed, RetimeError
    from arm_plan.robot.arm import Arm, bundled_urdfs
    from arm_plan.robot.urdf_writer import make_serial_urdf, make_two_link_urdf
    from arm_plan.scenario import Scenario, Waypoint
    from arm_plan.sweeps import Axis, Grid, SweepError, SweepResult, SweepRow, parse_vary, sweep
    from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory, traj_gen
    from arm_plan.types import ElbowSign
else:
    # Not seen by type checkers: an unknown attribute of arm_plan stays an error for them.

    def __getattr__(name: str) -> Any:
        module = _EXPORTS.get(name)
        if module is None:
            raise AttributeError(f"module 'arm_plan' has no attribute {name!r}; public names: {', '.join(sorted(_EXPORTS))}")
        value = getattr(import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return __all__
