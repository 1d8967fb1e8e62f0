"""The same answer everywhere (issue 18 item 6), and a test suite that draws the same examples
on every run.

- A plan file is bit-identical whatever the BLAS/OpenMP thread counts: the same ``arm-plan plan``
  in fresh processes under ``OPENBLAS_NUM_THREADS``/``OMP_NUM_THREADS`` = 1, 2 and unset (SLSQP
  gave other via points under one BLAS thread; the descent's own solver, planner/sqp.py, computes
  no float through BLAS).
- A default-shift sweep (obstacle-centre grid on Task 3) gives the same rows, ``seconds`` aside,
  on a Dask ``LocalCluster`` (whose workers run one BLAS thread) and on local processes.
- Hypothesis: the same examples twice, whatever modules were imported in between.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arm_plan.io.scenario_file import load_scenario
from arm_plan.sweeps import csv_text, sweep

from conftest import PROFILE

deterministic_profile = pytest.mark.skipif(PROFILE != "deterministic", reason="HYPOTHESIS_PROFILE=explore is random on purpose")

TASK3 = load_scenario("report-task3")
THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@deterministic_profile
def test_two_runs_draw_the_same_examples():
    def record() -> list[tuple[float, int]]:
        seen: list[tuple[float, int]] = []

        @settings(max_examples=30)
        @given(st.floats(-1e6, 1e6), st.integers(0, 2**40))
        def probe(x: float, k: int) -> None:
            seen.append((x, k))

        probe()
        return seen

    first, second = record(), record()
    assert len(first) == 30 and len(set(first)) > 20  # real, varied examples
    assert first == second


@deterministic_profile
def test_the_examples_do_not_depend_on_the_modules_imported(tmp_path, monkeypatch):
    def record() -> list[float]:
        seen: list[float] = []

        @settings(max_examples=300)
        @given(st.floats(0.0, 1.0))
        def probe(x: float) -> None:
            seen.append(x)

        probe()
        return seen

    before = record()
    # A "local" module full of literals in the drawn range, as a new package module would be.
    literals = ", ".join(f"{0.1 + k * 0.0123457:.9f}" for k in range(60))
    (tmp_path / "many_literals.py").write_text(f"VALUES = [{literals}]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import many_literals  # noqa: F401

    after = record()
    assert len(set(before)) > 200  # real, varied examples
    assert after == before


def _scenario_file(tmp_path: Path) -> Path:
    text = (Path(__file__).resolve().parents[1] / "scenarios" / "report-task3.toml").read_text()
    assert "center = [10.0, 7.0]" in text
    path = tmp_path / "task3-at-8-6.5.toml"
    path.write_text(text.replace("center = [10.0, 7.0]", "center = [8.0, 6.5]"))
    return path


def test_a_plan_file_is_bit_identical_whatever_the_thread_counts(tmp_path):
    scenario = _scenario_file(tmp_path)
    settings_ = {"unset": {}, "one": dict.fromkeys(THREADS, "1"), "two": dict.fromkeys(THREADS, "2"), "mixed": {"OMP_NUM_THREADS": "1"}}
    files = {}
    for name, threads in settings_.items():
        env = {k: v for k, v in os.environ.items() if k not in THREADS} | threads
        out = tmp_path / f"{name}.json"
        done = subprocess.run(
            [sys.executable, "-m", "arm_plan.cli", "plan", str(scenario), "--out", str(out)],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stderr
        files[name] = out.read_bytes()
    data = json.loads(files["unset"])
    moved = [math.dist(v, d["tangent"]) for v, d in zip(data["via_points"], data["via_details"], strict=True)]
    assert data["shift_strategy"] == "optimal" and min(moved) > 0.05  # the descent moved every via point off its tangent point
    assert {name: content == files["unset"] for name, content in files.items()} == dict.fromkeys(settings_, True)


def _rows(text: str) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(text)))
    seconds = rows[0].index("seconds")
    return [row[:seconds] + row[seconds + 1 :] for row in rows]


def test_a_default_shift_sweep_is_the_same_on_a_dask_cluster_and_on_local_processes():
    distributed = pytest.importorskip("distributed")
    grid = ("obstacles[0].center.x=8:10:3", "obstacles[0].center.y=6:7:3")  # (8, 6.5) among them
    local = sweep(TASK3, grid, workers=2, chunk_size=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = sweep(TASK3, grid, scheduler=cluster.scheduler_address, chunk_size=2)
    assert _rows(csv_text(remote)) == _rows(csv_text(local))
    statuses = [row.status for row in local.rows]
    assert len(statuses) == 9 and statuses.count("planned") >= 6, statuses
