"""Cost of the joint profile (q̇, q̈, τ) per timestep against ``pin.rnea`` alone, and retiming wall time.

Run: ``PYTHONPATH=src python benchmarks/dynamics.py``. Prints times and ratios measured in this
process; no assertions. A copy of the bundled URDF with heavier uniform rods (10 kg, 9 m; its own
``<inertial>`` elements replaced, one per link as URDF allows) is written to a temporary folder.
"""

from __future__ import annotations

import re
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from arm_plan.dynamics import PlanarModel, joint_motion, joint_motion_pinocchio, joint_profile, torques, torques_rnea
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import plan
from arm_plan.retime.scaling import retime
from arm_plan.robot.arm import Arm, resolve_urdf

ROD = (
    '<inertial><origin xyz="4.5 0 0" rpy="0 0 0"/><mass value="10.0"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="67.5" iyz="0" izz="67.5"/></inertial>'
)


def _urdf_with_rods(folder: Path) -> Path:
    text = re.sub(r"<inertial>.*?</inertial>", "", resolve_urdf("two_link").read_text(), flags=re.S)
    text = re.sub(r'(<link name="link[12]">)', r"\1" + ROD, text)
    path = folder / "two_link_rods.urdf"
    path.write_text(text)
    return path


def _best(function: Callable[[], object], repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        arm = Arm(_urdf_with_rods(Path(folder)))
    planar = PlanarModel.from_arm(arm)
    scenario = load_scenario("report-task3")
    result = plan(scenario, arm)
    trajectory, elbow, gravity = result.trajectory, result.elbow, (0.0, -9.81, 0.0)
    assert elbow is not None
    n = 20_000
    times = np.linspace(0.0, trajectory.duration, n)
    p, v, a = (trajectory.evaluate(times, d) for d in range(3))
    motion = joint_motion(planar, elbow, p, v, a)

    def closed_form() -> None:
        m = joint_motion(planar, elbow, p, v, a)
        torques(planar, m.q, m.qdot, m.qddot, gravity)

    model, data = arm.model, arm.model.createData()
    model.gravity = pin.Motion(np.asarray(gravity), np.zeros(3))
    q, qd, qdd = motion.q, motion.qdot, motion.qddot

    def rnea_alone() -> None:
        for i in range(2000):
            pin.rnea(model, data, q[i], qd[i], qdd[i])

    def reference() -> None:
        qdot, qddot = joint_motion_pinocchio(arm, q[:2000], v[:2000], a[:2000])
        torques_rnea(arm, q[:2000], qdot, qddot, gravity)

    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81]), np.zeros(3))
    t_closed = _best(closed_form) / n
    t_rnea = _best(rnea_alone) / 2000
    t_reference = _best(reference, 2) / 2000
    print(f"per timestep ({n} timesteps, vectorised): closed-form q̇, q̈, τ {t_closed * 1e6:.3f} µs")
    print(f"per timestep: pin.rnea alone {t_rnea * 1e6:.3f} µs  -> closed-form profile / rnea alone = {t_closed / t_rnea:.3f}")
    print(
        f"per timestep: Pinocchio reference (Jacobian, J̇, rnea) {t_reference * 1e6:.3f} µs "
        f"-> reference / rnea alone = {t_reference / t_rnea:.2f}"
    )

    t_peaks = _best(lambda: joint_profile(arm, trajectory, elbow, gravity), 3)
    print(
        f"continuous peaks of Task 3 (512 samples/segment + parabolic refinement): {t_peaks * 1e3:.1f} ms "
        f"= {t_peaks / t_rnea:.0f} rnea calls"
    )

    import dataclasses

    from arm_plan.scenario import Limits

    timed = dataclasses.replace(scenario, gravity=gravity, limits=Limits(acceleration=(1.0, 1.5), effort=(2500.0, 800.0)))
    base = plan(timed, arm)
    for method in ("uniform", "segments"):
        start = time.perf_counter()
        out = retime(base, method)
        elapsed = time.perf_counter() - start
        print(
            f"--retime {method:<8} Task 3 (vertical gravity): {elapsed:.2f} s wall, duration {base.trajectory.duration:g} s "
            f"-> {out.plan.trajectory.duration:.4f} s, worst ratio {out.joints.worst_ratio if out.joints else float('nan'):.9f}"
        )


if __name__ == "__main__":
    main()
