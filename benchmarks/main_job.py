"""The main job against its import floor: ``arm-plan plan`` (no arguments: the report's Task 3) and
``python -c "import numpy, pinocchio, coal"``, each a fresh process, wall time, interleaved in one
run so that both see the same machine load. Prints the medians and their ratio (target: under 2).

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


def _wall(argv: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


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
    floors, plans = [], []
    for _ in range(args.repeats):
        floors.append(_wall(FLOOR, env))
        plans.append(_wall(PLAN, env))
    floor, plan = statistics.median(floors), statistics.median(plans)
    ratios = sorted(p / f for p, f in zip(plans, floors, strict=True))
    print(f"import floor (python -c 'import numpy, pinocchio, coal'): median {floor:.3f} s of {args.repeats}")
    print(f"arm-plan plan (report Task 3):                             median {plan:.3f} s of {args.repeats}")
    print(f"ratio of medians: {plan / floor:.2f}x (target < 2); per pair: min {ratios[0]:.2f}x, max {ratios[-1]:.2f}x")
    extra = {k: v for k, v in _imports(PLAN, env).items() if k not in _imports(FLOOR, env)}
    heavy = sorted({k.split(".")[0] for k in extra if k.split(".")[0] in HEAVY})
    print(f"modules plan imports beyond the floor: {len(extra)}, {sum(extra.values()) / 1e3:.0f} ms of own import time")
    print("heaviest: " + ", ".join(f"{k} {v / 1e3:.1f} ms" for k, v in sorted(extra.items(), key=lambda kv: -kv[1])[:8]))
    print(f"heavy libraries imported: {', '.join(heavy) if heavy else 'none'}")


if __name__ == "__main__":
    main()
