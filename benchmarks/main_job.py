"""The main job against its import floor: ``arm-plan plan`` (no arguments: the report's Task 3) and
``python -c "import numpy, pinocchio, coal"``, each a fresh process, wall time, interleaved in one
run so that both see the same machine load. Prints the medians and their ratio (target: under 2),
and the same for CPU time (user + system), steadier on a shared machine.

Run: ``python benchmarks/main_job.py [--repeats 7]``. Bytecode caching is on for the measured
processes (``PYTHONDONTWRITEBYTECODE`` is removed from their environment and one warm-up run of
each writes the caches): an installed package has its bytecode compiled, and compiling the sources
on every start would measure the compiler. Also prints the modules that ``plan`` imports beyond the
floor, heaviest first (``python -X importtime``), and whether any of scipy, matplotlib, meshcat,
jsonschema, tqdm, dask or toppra is among them.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

FLOOR = [sys.executable, "-c", "import numpy, pinocchio, coal"]
PLAN = [sys.executable, "-m", "arm_plan.cli", "plan"]
HEAVY = ("scipy", "matplotlib", "meshcat", "jsonschema", "tqdm", "dask", "distributed", "toppra")


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _wall(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system) of one run, seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _imports(argv: list[str], env: dict[str, str]) -> dict[str, int]:
    """Module -> self import time in microseconds."""
    err = subprocess.run([argv[0], "-X", "importtime", *argv[1:]], env=env, check=True, capture_output=True, text=True).stderr
    out: dict[str, int] = {}
    for line in err.splitlines():
        if line.startswith("import time:") and "self [us]" not in line:
            own, _, name = line.split(":", 1)[1].split("|")
            out[name.strip()] = int(own)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    env = _environment()
    _wall(FLOOR, env), _wall(PLAN, env)  # warm-up: bytecode caches and the OS file cache
    floor_runs, plan_runs = [], []
    for _ in range(args.repeats):
        floor_runs.append(_wall(FLOOR, env))
        plan_runs.append(_wall(PLAN, env))
    floors, plans = [w for w, _ in floor_runs], [w for w, _ in plan_runs]
    floor, plan = statistics.median(floors), statistics.median(plans)
    floor_cpu, plan_cpu = statistics.median(c for _, c in floor_runs), statistics.median(c for _, c in plan_runs)
    ratios = sorted(p / f for p, f in zip(plans, floors, strict=True))
    print(f"import floor (python -c 'import numpy, pinocchio, coal'): median {floor:.3f} s of {args.repeats}")
    print(f"arm-plan plan (report Task 3):                             median {plan:.3f} s of {args.repeats}")
    print(f"ratio of medians: {plan / floor:.2f}x wall (target < 2); per pair: min {ratios[0]:.2f}x, max {ratios[-1]:.2f}x")
    print(f"CPU time (user + system): floor {floor_cpu:.3f} s, plan {plan_cpu:.3f} s, ratio {plan_cpu / floor_cpu:.2f}x")
    extra = {k: v for k, v in _imports(PLAN, env).items() if k not in _imports(FLOOR, env)}
    heavy = sorted({k.split(".")[0] for k in extra if k.split(".")[0] in HEAVY})
    print(f"modules plan imports beyond the floor: {len(extra)}, {sum(extra.values()) / 1e3:.0f} ms of own import time")
    print("heaviest: " + ", ".join(f"{k} {v / 1e3:.1f} ms" for k, v in sorted(extra.items(), key=lambda kv: -kv[1])[:8]))
    print(f"heavy libraries imported: {', '.join(heavy) if heavy else 'none'}")


if __name__ == "__main__":
    main()
