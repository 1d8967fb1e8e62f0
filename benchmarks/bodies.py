"""Clearance cost per timestep with every URDF body, as ratios to the bare coal loop.

Run: ``python benchmarks/bodies.py [--quick]`` (about 20 s; prints, asserts nothing).

Two arms, each on a trajectory sampled every 1 ms:

- the bundled ``two_link`` (link1, link2, tip) on report-task3 as given (1 obstacle: 3 pairs);
- a gripper arm with a base body: a base cylinder, link1 and link2 capsules, a gripper sphere off
  the plane at z = 0.2 and the tip (5 bodies) against 3 obstacles (15 pairs).

The baseline is the **bare loop**: ``pin.computeDistances`` once per timestep over a geometry model
holding every collision geometry of the URDF as Pinocchio loads it plus the tip, each paired with
every obstacle, reading nothing back: the least a coal engine answering every pair can cost. Every
ratio divides a CPU time by the baseline's, measured interleaved in the same process (the smallest
of many short rounds of each, as the machine is shared: :func:`timings`).

Measured against it: ``ClearanceEngine.profile`` (IK and every (body, obstacle) clearance, the
full profile), ``ClearanceEngine.distances`` (the same, without IK) and
``ClearanceEngine.minimum`` (only the per-timestep minimum and its pair).

A last section measures what ``tests/clearance/test_engine.py`` used to assert: a tall ``coal.Cylinder``
obstacle's penetration depths go through EPA and are not exact, which is why obstacles are spheres
in z = 0 (a note on coal 3.0.3, not a test: no test pins a dependency's defect).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from arm_plan import Arm, ClearanceEngine, Obstacle, Trajectory, load_scenario
from arm_plan.planner import given_trajectory

GRIPPER_URDF = """<?xml version="1.0"?>
<robot name="gripper_arm">
  <link name="base_link">
    <collision name="pedestal"><geometry><cylinder radius="0.6" length="0.4"/></geometry></collision>
  </link>
  <link name="link1">
    <collision name="link1_capsule"><origin xyz="4.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.1" length="9"/></geometry></collision>
    <collision_checking><capsule name="link1_capsule"/></collision_checking>
  </link>
  <link name="link2">
    <collision name="link2_capsule"><origin xyz="4.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.1" length="9"/></geometry></collision>
    <collision_checking><capsule name="link2_capsule"/></collision_checking>
  </link>
  <link name="gripper">
    <collision name="palm"><geometry><sphere radius="0.4"/></geometry></collision>
  </link>
  <link name="tip"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="10"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="9 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/></joint>
  <joint name="gripper_joint" type="fixed"><parent link="link2"/><child link="gripper"/><origin xyz="9 0 0.2"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/><origin xyz="9 0 0"/></joint>
</robot>
"""


def bare_loop(arm: Arm, obstacles: list[Obstacle]) -> Callable[[np.ndarray], None]:
    """The baseline: computeDistances over every URDF geometry + the tip x every obstacle, nothing read."""
    import coal
    import pinocchio as pin

    geometry = arm.collision_model.copy()
    frame = arm.model.frames[arm.tip_frame_id]
    geometry.addGeometryObject(pin.GeometryObject("tip", frame.parentJoint, frame.placement, coal.Sphere(0.0)))
    bodies = geometry.ngeoms
    ids = [
        geometry.addGeometryObject(
            pin.GeometryObject(f"obstacle_{k}", 0, pin.SE3(np.eye(3), np.array([*o.center, 0.0])), coal.Sphere(o.radius))
        )
        for k, o in enumerate(obstacles)
    ]
    for g in range(bodies):
        for o in ids:
            geometry.addCollisionPair(pin.CollisionPair(g, o))
    data, geometry_data = arm.model.createData(), pin.GeometryData(geometry)
    model, compute = arm.model, pin.computeDistances

    def run(q: np.ndarray) -> None:
        for configuration in q:
            compute(model, data, geometry, geometry_data, configuration)

    run.pairs = geometry.collisionPairs.__len__()  # type: ignore[attr-defined]
    return run


def timings(functions: dict[str, Callable[[], object]], rounds: int) -> dict[str, list[float]]:
    """CPU seconds of each function in each of ``rounds`` interleaved rounds.

    CPU time, as the machine is shared and time spent waiting for a core is not the code's. Each
    function runs once first (a warm-up: lazily built models, caches); then every round runs each
    function once, the order turned by one place every round (none always follows the same one),
    with the garbage collector off.
    """
    import gc

    names = list(functions)
    for function in functions.values():
        function()
    out: dict[str, list[float]] = {name: [] for name in names}
    enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(rounds):
            for name in names[r % len(names) :] + names[: r % len(names)]:
                start = time.process_time()
                functions[name]()
                out[name].append(time.process_time() - start)
    finally:
        if enabled:
            gc.enable()
    return out


def measure(functions: dict[str, Callable[[], object]], rounds: int) -> dict[str, float]:
    """Smallest CPU time of each function over ``rounds`` interleaved rounds (:func:`timings`),
    seconds: what each costs when the other core's load disturbs it least, so a ratio of two minima
    over many short rounds is comparable run to run."""
    return {name: min(values) for name, values in timings(functions, rounds).items()}


def case(label: str, arm: Arm, obstacles: list[Obstacle], trajectory: Trajectory, rounds: int) -> None:
    engine = ClearanceEngine(obstacles, arm)
    times = trajectory.sample_times(1e-3)
    q = arm.inverse_kinematics(trajectory.position(times), 1, times)
    bare = bare_loop(arm, obstacles)
    full = engine.distances(q)
    smallest = engine.minimum(q)
    assert np.array_equal(smallest.clearance, full.reshape(len(q), -1).min(axis=1))  # the fast path is the same minimum
    best = measure(
        {
            "bare": lambda: bare(q),
            "profile": lambda: engine.profile(trajectory, 1e-3, 1),
            "distances": lambda: engine.distances(q),
            "minimum": lambda: engine.minimum(q),
        },
        rounds,
    )
    n = len(q)
    print(f"\n{label}: {n} timesteps, bodies {', '.join(engine.bodies)} x {len(obstacles)} obstacles (bare loop: {bare.pairs} pairs)")  # type: ignore[attr-defined]
    print(f"| {'method':<52} | us / timestep | x bare loop |")
    print(f"|{'-' * 54}|---------------|-------------|")
    rows = (
        ("bare pin.computeDistances loop (baseline)", "bare"),
        ("engine.profile: IK + every (body, obstacle) clearance", "profile"),
        ("engine.distances: every clearance, no IK", "distances"),
        ("engine.minimum: the per-timestep minimum only", "minimum"),
    )
    for text, key in rows:
        print(f"| {text:<52} | {best[key] / n * 1e6:13.3f} | {best[key] / best['bare']:10.2f}x |")


def epa_note() -> None:
    """Capsule versus a tall coal.Cylinder obstacle (EPA) and versus a sphere in z = 0 (closed form)."""
    import coal

    capsule = coal.Capsule(0.0, 9.0)
    along_x = coal.Transform3s(np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]), np.array([4.5, 0.0, 0.0]))
    print("\nPenetration of a segment (capsule of radius 0 along x) into an obstacle of radius 1.5, 57 depths:")
    for tolerance in (1e-6, 1e-10):
        request = coal.DistanceRequest()
        request.gjk_tolerance = 1e-10
        request.epa_tolerance = tolerance
        result = coal.DistanceResult()
        errors: dict[str, float] = {"tall Cylinder (EPA)": 0.0, "Sphere in z = 0": 0.0}
        for y in np.linspace(-1.4, 1.4, 57):
            centre = coal.Transform3s(np.eye(3), np.array([4.0, y, 0.0]))
            for name, shape in (("tall Cylinder (EPA)", coal.Cylinder(1.5, 100.0)), ("Sphere in z = 0", coal.Sphere(1.5))):
                result.clear()
                d = coal.distance(capsule, along_x, shape, centre, request, result)
                errors[name] = max(errors[name], abs(d - (abs(y) - 1.5)))
        print(f"- epa_tolerance {tolerance:g}: largest error " + ", ".join(f"{k} {v:.2e} m" for k, v in errors.items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds")
    args = parser.parse_args()
    rounds = 25 if args.quick else 61
    scenario = load_scenario("report-task3")
    trajectory, _ = given_trajectory(scenario)
    case("bundled two_link, report-task3 as given", Arm("two_link"), list(scenario.obstacles), trajectory, rounds)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "gripper_arm.urdf"
        path.write_text(GRIPPER_URDF)
        gripper = Arm(path)
    obstacles = [Obstacle((10.0, 7.0), 1.5), Obstacle((4.0, 12.0), 1.0), Obstacle((-3.0, 6.0), 2.0)]
    case("gripper arm with a base body, report-task3 as given", gripper, obstacles, trajectory, rounds)
    epa_note()


if __name__ == "__main__":
    main()
