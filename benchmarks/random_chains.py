"""Seeded random planar arms of 4 to 8 joints with a disc, planned one by one (issue 19, Task S).

Run ``PYTHONPATH=src python benchmarks/random_chains.py [--count 40] [--seed 19] [--no-search] [--only K ...]``
from the repository root: one line per problem (joints, CPU seconds, planned (its clearance, the
largest joint move in any 0.15 s) or the start of the
failure), then the totals per N. ``--no-search`` stops after the tip routes (the joint-space
search of ``planner/chain_search.py`` is replaced by an immediate "not found"), which measures
the free-direction search alone and fast. (The planner tries every route and elbow on the grid
before any roadmap: ``--two-pass``, which emulated that, is gone.) The family is that of
``tests/planner/test_chain_plan.py``'s random test (lengths 1 to 3 m, radii 0.02 to 0.15 m, base
moved and turned, axes mixed, three waypoints in a sector, a disc beside the first segment).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from arm_plan import PlanningError, plan
from chain_problems import random_problem


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=40)
    parser.add_argument("--seed", type=int, default=19)
    parser.add_argument("--no-search", action="store_true")
    parser.add_argument("--only", type=int, nargs="*", help="plan only these problems (the others are drawn and skipped)")
    args = parser.parse_args()
    if args.no_search:
        import arm_plan.planner.chain_plan as chain_plan

        chain_plan.search_chain = lambda *a, **k: "joint-space search skipped"  # type: ignore[assignment]
    rng = np.random.default_rng(args.seed)
    folder = tempfile.mkdtemp()
    totals: dict[int, list[float]] = {}
    for k in range(args.count):
        dof = 4 + k % 5
        _, arm, scenario = random_problem(rng, dof, folder, f"random{k}")
        if args.only and k not in args.only:
            continue
        start = time.process_time()
        try:
            result = plan(scenario, arm)
            t = np.linspace(0.0, result.duration, max(2, round(result.duration / 0.01) + 1))
            q = result.joint_motion.configurations(t)
            lag = max(1, round(0.15 / (t[1] - t[0])))
            move = float(np.degrees(np.abs(q[lag:] - q[:-lag]).max())) if q.shape[0] > lag else 0.0
            line = f"planned {result.min_clearance:.4f} m, largest joint move per 0.15 s {move:.1f} deg"
            ok = 1.0
        except PlanningError as exc:
            text = str(exc)
            line = "FAIL " + ("grid-unreachable " if "reachable and within" in text else "") + text[text.find("]:") : text.find("]:") + 90]
            ok = 0.0
        seconds = time.process_time() - start
        totals.setdefault(dof, []).extend([ok, seconds])
        print(f"{k:3d} N={dof} {seconds:7.2f} s {line}", flush=True)
    for dof, values in sorted(totals.items()):
        oks, secs = values[0::2], values[1::2]
        print(f"N={dof}: planned {int(sum(oks))}/{len(oks)}, median {np.median(secs):.2f} s, max {max(secs):.2f} s")


if __name__ == "__main__":
    main()
