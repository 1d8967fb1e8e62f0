"""Where arm_plan stands: against the report's step-sampled beam check and the libraries' floor.

Run: ``python benchmarks/run.py [--quick]``. Prints a table and rewrites benchmarks/RESULTS.md.
Every figure is the median of several repeats, and every comparison is a ratio measured in the
same process. Nothing here is asserted: targets are reported, not tested.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import arm_plan
from arm_plan import Arm, ClearanceEngine, Obstacle, PlanOptions, load_scenario, plan
from arm_plan.clearance.certify import certify
from arm_plan.planner import given_trajectory

HERE = Path(__file__).resolve().parent
LINES: list[str] = []


def say(line: str = "") -> None:
    print(line)
    LINES.append(line)


def median_time(function: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


# ----- the methods compared -------------------------------------------------------------------


def beam_points(l1: float, l2: float, step: float) -> tuple[np.ndarray, np.ndarray]:
    """The report's robot beams: points every ``step`` metres along each link."""
    s1 = np.arange(0.0, l1 + step / 2, step)
    s2 = np.arange(0.0, l2 + step / 2, step)
    return s1, s2


def beam_check_loop(q: np.ndarray, l1: float, l2: float, obstacle: Obstacle) -> np.ndarray:
    """The report's check as its MATLAB loop does it: True where some beam point is within or on R."""
    step = obstacle.radius / 50
    xo, yo, r2 = obstacle.center[0], obstacle.center[1], obstacle.radius**2
    n1, n2 = int(l1 / step) + 1, int(l2 / step) + 1
    out = np.zeros(q.shape[0], dtype=bool)
    for i in range(q.shape[0]):
        c1, s1 = np.cos(q[i, 0]), np.sin(q[i, 0])
        c12, s12 = np.cos(q[i, 0] + q[i, 1]), np.sin(q[i, 0] + q[i, 1])
        ex, ey = l1 * c1, l1 * s1
        hit = False
        for k in range(n1):
            x, y = k * step * c1, k * step * s1
            if (x - xo) ** 2 + (y - yo) ** 2 <= r2:
                hit = True
                break
        if not hit:
            for k in range(n2):
                x, y = ex + k * step * c12, ey + k * step * s12
                if (x - xo) ** 2 + (y - yo) ** 2 <= r2:
                    hit = True
                    break
        out[i] = hit
    return out


def beam_check_vectorised(q: np.ndarray, l1: float, l2: float, obstacle: Obstacle) -> np.ndarray:
    """The same check, vectorised over timesteps and beam points."""
    step = obstacle.radius / 50
    s1, s2 = beam_points(l1, l2, step)
    a1, a12 = q[:, 0:1], q[:, 0:1] + q[:, 1:2]
    x1, y1 = s1 * np.cos(a1), s1 * np.sin(a1)
    x2, y2 = l1 * np.cos(a1) + s2 * np.cos(a12), l1 * np.sin(a1) + s2 * np.sin(a12)
    xo, yo, r2 = obstacle.center[0], obstacle.center[1], obstacle.radius**2
    return np.any((x1 - xo) ** 2 + (y1 - yo) ** 2 <= r2, axis=1) | np.any((x2 - xo) ** 2 + (y2 - yo) ** 2 <= r2, axis=1)


def analytic_clearance(q: np.ndarray, l1: float, l2: float, obstacles: list[Obstacle]) -> np.ndarray:
    """Vectorised planar segment-circle distances: the floor for this geometry, (n, 3, m)."""
    a1, a12 = q[:, 0], q[:, 0] + q[:, 1]
    elbow = np.stack([l1 * np.cos(a1), l1 * np.sin(a1)], axis=1)
    tip = elbow + np.stack([l2 * np.cos(a12), l2 * np.sin(a12)], axis=1)
    out = np.empty((q.shape[0], 3, len(obstacles)))
    for k, o in enumerate(obstacles):
        c = np.asarray(o.center)
        for b, (p0, p1) in enumerate(((np.zeros_like(elbow), elbow), (elbow, tip))):
            d = p1 - p0
            t = np.clip(np.einsum("ij,ij->i", c - p0, d) / np.einsum("ij,ij->i", d, d), 0, 1)
            out[:, b, k] = np.hypot(*(p0 + t[:, None] * d - c).T) - o.radius
        out[:, 2, k] = np.hypot(*(tip - c).T) - o.radius
    return out


def bare_compute_distances(engine: ClearanceEngine, q: np.ndarray) -> None:
    import pinocchio as pin

    model, data, geometry, geometry_data = engine.model, engine.data, engine.geometry_model, engine.geometry_data
    for i in range(q.shape[0]):
        pin.computeDistances(model, data, geometry, geometry_data, q[i])


# ----- sections -------------------------------------------------------------------------------


def machine() -> None:
    cpu = "unknown"
    try:
        cpu = next(
            line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")
        )
    except (OSError, StopIteration):
        pass
    import coal
    import pinocchio

    say(
        f"- CPU: {cpu}, {os.cpu_count()} cores; Python {platform.python_version()}; "
        f"load average {os.getloadavg()[0]:.1f} at the start (times are wall time on a shared machine)"
    )
    say(f"- arm_plan {arm_plan.__version__}, pin {pinocchio.__version__}, coal {coal.__version__}, numpy {np.__version__}")


def per_timestep(repeats: int) -> None:
    scenario = load_scenario("report-task3")
    arm = Arm("two_link")
    l1, l2 = arm.link_lengths
    trajectory, _ = given_trajectory(scenario)  # the waypoints as given: it crosses the obstacle
    engine = ClearanceEngine(scenario.obstacles, arm)
    times = trajectory.sample_times(1e-3)
    points = trajectory.position(times)
    q = arm.inverse_kinematics(points, 1, times)
    n = times.size
    obstacle = scenario.obstacles[0]

    floor = median_time(lambda: bare_compute_distances(engine, q), repeats)
    ours = median_time(lambda: engine.profile_at(times, points, 1), repeats)
    distances_only = median_time(lambda: engine.distances(q), repeats)
    loop = median_time(lambda: beam_check_loop(q[: n // 8], l1, l2, obstacle), max(repeats // 2, 1)) * 8
    vectorised = median_time(lambda: beam_check_vectorised(q, l1, l2, obstacle), repeats)
    analytic = median_time(lambda: analytic_clearance(q, l1, l2, list(scenario.obstacles)), repeats)

    exact = analytic_clearance(q, l1, l2, list(scenario.obstacles))
    coal_values = engine.distances(q)
    error = float(np.max(np.abs(coal_values - exact)))
    collides = exact.min(axis=(1, 2)) <= 0
    beam = beam_check_vectorised(q, l1, l2, obstacle)
    missed, false_alarms = int(np.sum(collides & ~beam)), int(np.sum(~collides & beam))

    say(f"\n## 1. Clearance per timestep ({n} timesteps of report-task3 as given, elbow +1, 3 pairs)\n")
    say("| method | us / timestep | x bare computeDistances | answer | max error vs analytic | collisions missed |")
    say("|---|---|---|---|---|---|")
    rows = [
        ("bare `pin.computeDistances` loop (floor for coal)", floor, "-", "-", "-"),
        ("arm_plan profile: IK + coal through Pinocchio", ours, "signed distance", f"{error:.1e} m", "0"),
        ("arm_plan distances only (no IK)", distances_only, "signed distance", f"{error:.1e} m", "0"),
        ("report's beam check, Python loop (R/50 steps)", loop, "yes/no", "-", f"{missed} (+{false_alarms} false)"),
        ("report's beam check, vectorised numpy", vectorised, "yes/no", "-", f"{missed} (+{false_alarms} false)"),
        ("analytic numpy, vectorised (floor for planar)", analytic, "signed distance", "0 (oracle)", "0"),
    ]
    for name, seconds, answer, err, miss in rows:
        say(f"| {name} | {seconds / n * 1e6:.2f} | {seconds / floor:.2f}x | {answer} | {err} | {miss} |")
    say(
        f"\nTargets: profile <= 1.5x the floor: **{ours / floor:.2f}x**; >= 3x faster than the vectorised beam check: "
        f"**{vectorised / ours:.1f}x**; >= 40x faster than its Python loop: **{loop / ours:.0f}x**."
    )
    if ours > 1.5 * floor:  # the explanation holds only when the target is missed
        say(
            "\nWhy the profile is not within 1.5x of the floor: the floor loop reads nothing back. Reading the "
            f"{engine.pair_count} `DistanceResult.min_distance` values of a timestep through the Python bindings costs about "
            f"{(distances_only - floor) / n * 1e6:.2f} us, more than the sphere-capsule queries themselves. Reaching 1.5x needs a "
            "batch distance call that fills an array on the C++ side (Pinocchio has computeCollisionsInParallel for booleans, "
            "nothing for distances), or the vectorised analytic distance, which is exact here but is not coal."
        )


def planning(repeats: int) -> None:
    scenario = load_scenario("report-task3")
    arm = Arm("two_link")
    say("\n## 2. Planning report-task3 (in process)\n")
    say("| mode | shift | check | ms | distance queries | trajectories checked | iterations | path m | min clearance m | certified >= m |")
    say("|---|---|---|---|---|---|---|---|---|---|")
    for mode in ("smooth", "straight"):
        for shift in ("bisect", "seed"):
            for check in ("certified", "sampled"):
                options = PlanOptions(mode=mode, shift=shift, check=check)
                result = plan(scenario, arm, options)
                seconds = median_time(lambda o=options: plan(scenario, arm, o), repeats)
                certified = "-" if result.certified_min_clearance is None else f"{result.certified_min_clearance:.3e}"
                say(
                    f"| {mode} | {shift} | {check} | {seconds * 1e3:.1f} | {result.queries} | {result.evaluations} | "
                    f"{result.shift_iterations} | {result.path_length:.6f} | {result.min_clearance:.3e} | {certified} |"
                )
    say("\nTarget: the default (smooth, bisect, certified) at most 50 ms.")


def certification(repeats: int) -> None:
    scenario = load_scenario("report-task3")
    arm = Arm("two_link")
    result = plan(scenario, arm)
    engine = ClearanceEngine(scenario.obstacles, arm)
    times = result.trajectory.sample_times(1e-3)
    q = arm.inverse_kinematics(result.trajectory.position(times), 1, times)
    before = engine.queries
    outcome = certify(engine, result.trajectory, result.elbow, 0.0)
    queries = engine.queries - before
    sampled_queries = times.size * engine.pair_count
    seconds = median_time(lambda: certify(engine, result.trajectory, result.elbow, 0.0), repeats)
    tight = median_time(lambda: certify(engine, result.trajectory, result.elbow, 0.0, tightness=1e-4), repeats)
    profile = median_time(lambda: engine.profile(result.trajectory, 1e-3, result.elbow), repeats)
    beam = median_time(lambda: beam_check_vectorised(q, *arm.link_lengths, scenario.obstacles[0]), repeats)
    say("\n## 3. Certifying the report-task3 plan (the whole continuous trajectory)\n")
    say(
        f"- certified clear with {queries} distance queries against {sampled_queries} for 1 kHz sampling: "
        f"**{queries / sampled_queries:.4f}** of them (target <= 0.1); lower bound {outcome.lower_bound:.3e} m"
    )
    say(
        f"- time {seconds * 1e3:.2f} ms; the report's beam check at 1 kHz (vectorised) {beam * 1e3:.2f} ms: "
        f"**{beam / seconds:.1f}x** faster, and a guarantee between samples instead of yes/no at samples"
    )
    say(
        f"- with the bound tightened to 1e-4 m of the sampled minimum: {tight * 1e3:.2f} ms; the 1 kHz coal profile: {profile * 1e3:.2f} ms"
    )


def scaling(repeats: int, quick: bool) -> None:
    arm = Arm("two_link")
    scenario = load_scenario("report-task3")
    trajectory, _ = given_trajectory(scenario)
    say("\n## 4. Scaling of the clearance profile\n")
    counts = [100, 1000, 10000] + ([] if quick else [100000])
    seconds = []
    engine = ClearanceEngine(scenario.obstacles, arm)
    for n in counts:
        times = np.linspace(0, trajectory.duration, n)
        points = trajectory.position(times)
        seconds.append(median_time(lambda t=times, p=points: engine.profile_at(t, p, 1), max(1, repeats if n <= 10000 else 1)))
    slope = np.polyfit(np.log(counts[1:]), np.log(seconds[1:]), 1)[0]
    say("| timesteps | " + " | ".join(str(n) for n in counts) + " | growth exponent |")
    say("|---|" + "---|" * len(counts) + "---|")
    say("| ms | " + " | ".join(f"{s * 1e3:.1f}" for s in seconds) + f" | {slope:.2f} |")

    rng = np.random.default_rng(0)
    obstacle_counts = [1, 10, 100]
    times = np.linspace(0, trajectory.duration, 2001)
    points = trajectory.position(times)
    seconds = []
    for m in obstacle_counts:
        obstacles = [Obstacle((float(x), float(y)), 0.2) for x, y in zip(rng.uniform(-20, 20, m), rng.uniform(-20, -10, m), strict=True)]
        engine = ClearanceEngine(obstacles, arm)
        seconds.append(median_time(lambda e=engine: e.profile_at(times, points, 1), repeats))
    slope = np.polyfit(np.log(obstacle_counts[1:]), np.log(seconds[1:]), 1)[0]
    say("\n| obstacles (2001 timesteps) | " + " | ".join(str(m) for m in obstacle_counts) + " | growth exponent |")
    say("|---|" + "---|" * len(obstacle_counts) + "---|")
    say("| ms | " + " | ".join(f"{s * 1e3:.1f}" for s in seconds) + f" | {slope:.2f} |")


def command_line(repeats: int) -> None:
    exe = Path(sys.executable).with_name("arm-plan")
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "arm_plan.cli"]
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([*command, "plan"], capture_output=True, check=True, cwd="/tmp")
        walls.append(time.perf_counter() - start)
    python = median_time(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True), repeats)
    probe = (
        "import sys; from arm_plan.cli.commands import main; main(['plan']); "
        "print(int('matplotlib' in sys.modules), int('meshcat' in sys.modules), int('numpy.ma' in sys.modules))"
    )
    flags = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd="/tmp").stdout.split()[-3:]
    importtime = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import arm_plan.cli.commands, arm_plan.planner"], capture_output=True, text=True
    ).stderr.splitlines()
    total = {}
    for line in importtime:
        parts = line.split("|")
        if len(parts) == 3 and parts[1].strip().isdigit():
            total[parts[2].strip()] = int(parts[1].strip())
    top = sorted(((v, k) for k, v in total.items() if not k.startswith(" ")), reverse=True)[:4]
    say("\n## 5. The command line\n")
    say(
        f"- `arm-plan plan` (report-task3), process start to exit: **{statistics.median(walls):.2f} s** median of "
        f"{repeats} (target <= 1.5 s); a bare `python -c pass` takes {python:.2f} s"
    )
    say(
        f"- `plan` imports matplotlib: {'yes' if flags[0] == '1' else 'no'}; meshcat: {'yes' if flags[1] == '1' else 'no'}; "
        f"numpy.ma: {'yes' if flags[2] == '1' else 'no'}"
    )
    say("- heaviest imports (cumulative, `python -X importtime`): " + ", ".join(f"{name} {us / 1e3:.0f} ms" for us, name in top))


def ratios(repeats: int) -> None:
    """The two ratios of issue 18 (items 7 and 8), each by its own script in a child process."""
    say("\n## 6. Far obstacles and the main job (ratios within one run)\n")
    for script, title in (
        ("broad_phase.py", "Task 3 with 64 far discs against Task 3 alone, in process"),
        ("main_job.py", "`arm-plan plan` against the import floor, fresh processes"),
    ):
        out = subprocess.run(
            [sys.executable, str(HERE / script), "--repeats", str(repeats)], capture_output=True, text=True, check=True
        ).stdout.splitlines()
        say(f"- {title} (`benchmarks/{script} --repeats {repeats}`):")
        for line in out:
            say(f"  - {' '.join(line.split())}")
    say(f"\nLoad average at the end: {os.getloadavg()[0]:.1f}. Targets: both under 2x (aim 1.6x).")


def chains(repeats: int) -> None:
    """Arms of N joints (issue 19): benchmarks/chains.py in a child process, its tables pasted."""
    say("\n## 7. Arms of N joints (`benchmarks/chains.py`)\n")
    flags = ["--quick"] if repeats <= 3 else []
    out = subprocess.run([sys.executable, str(HERE / "chains.py"), *flags], capture_output=True, text=True, check=True).stdout
    say(out.rstrip())
    say("\nTargets (issue 19): a median plan under 200 ms; the profile under 1.5x the bare loop.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no 1e5 timesteps")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    say("# Benchmarks\n")
    say(
        f"Measured by `python benchmarks/run.py{' --quick' if args.quick else ''}` on {time.strftime('%Y-%m-%d')}; "
        "medians of repeats, ratios within one run.\n"
    )
    machine()
    per_timestep(repeats)
    planning(repeats)
    certification(repeats)
    scaling(repeats, args.quick)
    command_line(5 if not args.quick else 3)
    chains(repeats)
    ratios(9 if not args.quick else 7)
    (HERE / "RESULTS.md").write_text("\n".join(LINES) + "\n")
    print(f"\nwrote {HERE / 'RESULTS.md'}")


if __name__ == "__main__":
    main()
