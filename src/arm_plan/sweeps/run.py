"""Running a sweep: grid points in chunks on an executor, rows journaled as chunks finish.

One code path for every place a sweep runs: a :class:`concurrent.futures.Executor`
(:mod:`.executors`: this process, spawned local processes, or a Dask cluster) runs
:func:`run_chunk`, several grid points per task; every worker builds its own arms.

Each task carries the whole :class:`Job` (the scenario, grid, robot reference and options: a few
kB) and a tuple of grid indices, and returns their rows. Workers cache arms per thread. A point's
row depends only on the job and its index, so the rows are the same whatever ran them, except
``seconds``; they are put back into grid order at the end.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from arm_plan.errors import ArmPlanError, InfeasibleError
from arm_plan.io.joint_outputs import peak_velocity_ratio
from arm_plan.planner import PlanOptions, plan
from arm_plan.robot.arm import Arm, resolve_urdf
from arm_plan.scenario import Scenario
from arm_plan.sweeps.executors import executor
from arm_plan.sweeps.grid import ARM_KEYS, Axis, Grid, SweepError, arm_values, base_values, check_grid, parse_vary, variant
from arm_plan.sweeps.journal import Journal, fingerprint
from arm_plan.sweeps.result import Status, SweepResult, SweepRow

__all__ = ["MAX_CHUNK", "Job", "evaluate", "peak_velocity_ratio", "run_chunk", "sweep"]

#: Most grid points per task: small enough for balance and frequent journaling, large enough that
#: the per-task cost (about 1 ms locally, a few ms on Dask) is well under 1 % of 8 plans.
MAX_CHUNK = 8
#: Arms kept per worker thread.
ARM_CACHE = 64


@dataclass(frozen=True)
class Job:
    """What every task of a sweep needs (pickled once per task).

    Attributes:
        scenario: the original scenario.
        grid: the axes.
        robot: the URDF (a bundled name or an absolute path) for points that do not vary the arm,
            or None for a point end-effector.
        base_arm: ``(L1, L2, radius)`` in metres of the scenario's arm, for ``robot.*`` keys.
        options: plan options.
        retime: ``--retime`` for every planned point (``"none"``: the planned timing).
    """

    scenario: Scenario
    grid: Grid
    robot: str | None
    base_arm: tuple[float, float, float] | None
    options: PlanOptions
    retime: str = "none"


_cache = threading.local()


def _cached_arm(key: tuple[Any, ...], build: Callable[[], Arm]) -> Arm:
    arms: dict[tuple[Any, ...], Arm] = _cache.__dict__.setdefault("arms", {})
    if key not in arms:
        if len(arms) >= ARM_CACHE:
            del arms[next(iter(arms))]
        arms[key] = build()
    return arms[key]


def _made_arm(l1: float, l2: float, radius: float) -> Arm:
    """An arm like ``arm-plan make-urdf --l1 l1 --l2 l2 --radius radius``, from a folder removed at once."""
    from arm_plan.robot.urdf_writer import make_two_link_urdf

    with tempfile.TemporaryDirectory(prefix="arm_plan_sweep_") as folder:
        return Arm(make_two_link_urdf(Path(folder) / "arm.urdf", l1, l2, radius))


def _arm_at(job: Job, values: Sequence[float]) -> Arm | None:
    made = arm_values(job.grid.keys, values, job.base_arm)
    if made is not None:
        return _cached_arm(("made", *made), lambda: _made_arm(*made))
    if job.robot is None:
        return None
    path = resolve_urdf(job.robot)
    stat = path.stat()
    return _cached_arm(("urdf", str(path), stat.st_mtime_ns, stat.st_size), lambda: Arm(path))


def evaluate(job: Job, index: int) -> SweepRow:
    """Plan grid point ``index``; never raises for a bad or infeasible point (its row says why)."""
    start = time.perf_counter()
    values = job.grid.point(index)
    try:
        scenario = variant(job.scenario, job.grid.keys, values)
        result = plan(scenario, _arm_at(job, values), job.options)
        if job.retime != "none":
            from arm_plan.retime.scaling import retime

            result = retime(result, job.retime).plan
    except ArmPlanError as exc:
        status: Status = "infeasible" if isinstance(exc, InfeasibleError) else "invalid"
        return SweepRow(index, values, status, error=" ".join(str(exc).split()), seconds=time.perf_counter() - start)
    return SweepRow(
        index=index,
        values=values,
        status="planned",
        min_clearance=float(result.min_clearance),
        certified_min_clearance=None if result.certified_min_clearance is None else float(result.certified_min_clearance),
        path_length=float(result.path_length),
        duration=float(result.duration),
        elbow=result.elbow,
        shift=float(result.shift),
        peak_velocity_ratio=peak_velocity_ratio(result),
        seconds=time.perf_counter() - start,
    )


def run_chunk(job: Job, indices: tuple[int, ...]) -> tuple[SweepRow, ...]:
    """The rows of several grid points: one task."""
    return tuple(evaluate(job, i) for i in indices)


# ---------------------------------------------------------------------------------------------
# Entry point


def _as_grid(grid: Grid | Sequence[Axis | str]) -> Grid:
    if isinstance(grid, Grid):
        return grid
    if isinstance(grid, str):
        grid = [grid]
    return Grid(tuple(a if isinstance(a, Axis) else parse_vary(a) for a in grid))


def _robot(scenario: Scenario, arm: Arm | str | Path | None) -> str | None:
    if isinstance(arm, Arm):
        return str(Path(arm.urdf_path).resolve())
    reference = scenario.robot if arm is None else str(arm)
    if reference is None or reference == "none":
        return None
    from arm_plan.robot.arm import bundled_urdfs

    return reference if reference in bundled_urdfs() else str(resolve_urdf(reference).resolve())


def _chunks(todo: Sequence[int], size: int) -> Iterator[tuple[int, ...]]:
    for start in range(0, len(todo), size):
        yield tuple(todo[start : start + size])


def _drive(
    executor: cf.Executor, slots: int, job: Job, chunks: Iterator[tuple[int, ...]], finished: Callable[[tuple[SweepRow, ...]], None]
) -> None:
    """Keep ``2 * slots`` chunks in flight; hand each chunk's rows to ``finished`` as it completes.

    On any exception (Ctrl-C included) the chunks not started are cancelled and it propagates.
    """
    pending: set[cf.Future[tuple[SweepRow, ...]]] = set()
    try:
        while True:
            while len(pending) < 2 * slots and (chunk := next(chunks, None)) is not None:
                pending.add(executor.submit(run_chunk, job, chunk))
            if not pending:
                return
            done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for future in done:
                finished(future.result())
    except BaseException:
        for future in pending:
            future.cancel()
        raise


def sweep(
    scenario: Scenario,
    grid: Grid | Sequence[Axis | str],
    arm: Arm | str | Path | None = None,
    options: PlanOptions | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    journal: str | Path | None = None,
    progress: bool | None = False,
    chunk_size: int | None = None,
    retime: str = "none",
) -> SweepResult:
    """Plan every point of a grid of scenario variants (design.md 6.2).

    Args:
        scenario: the original scenario.
        grid: a :class:`Grid`, or axes / ``"KEY=START:STOP:COUNT"`` strings.
        arm: None for the scenario's robot; a URDF (bundled name or path) or an :class:`Arm` (its
            file is read again by every worker); ``"none"`` for a point end-effector.
        options: plan options for every point (default :class:`PlanOptions`).
        retime: ``--retime`` applied to every planned point (``duration`` is then the retimed one).
        workers: local processes; None = ``os.cpu_count()``; 1 runs in this process.
        scheduler: a Dask scheduler address (``tcp://host:8786``) to run on instead.
        journal: a file for finished rows; if it holds rows of the same sweep they are reused,
            not recomputed. It is left in place: delete it once the result is saved.
        progress: a tqdm bar on stderr; None shows it only when stderr is a terminal.
        chunk_size: grid points per task (default: up to 8, about four tasks per worker at least).

    Raises:
        SweepError: a key the scenario lacks, bad workers/chunk size, a journal of another sweep,
            an unreachable scheduler.
        KeyboardInterrupt: the sweep was interrupted; the journal keeps every finished row.
    """
    from tqdm import tqdm

    grid = _as_grid(grid)
    options = options or PlanOptions()
    if scheduler is not None and workers is not None:
        raise SweepError("give workers (local processes) or scheduler (a Dask cluster), not both")
    workers = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SweepError(f"--workers must be an integer >= 1, got {workers!r}")
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise SweepError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    robot = _robot(scenario, arm)
    check_grid(grid, scenario, has_arm=robot is not None)
    base_arm = None
    if robot is not None and any(k in ARM_KEYS for k in grid.keys):
        loaded = Arm(robot)
        base_arm = (*loaded.link_lengths, max(loaded.link_radii))
    base = base_values(grid, scenario, base_arm)
    job = Job(scenario, grid, robot, base_arm, options, retime)
    margin = scenario.margin if options.margin is None else options.margin

    book = None
    done: dict[int, SweepRow] = {}
    if journal is not None:
        urdf = None if robot is None else resolve_urdf(robot).read_bytes()
        book = Journal(
            journal, fingerprint(scenario, grid, robot, urdf, base_arm, options if retime == "none" else (options, retime)), grid
        )
        try:
            done = book.open()
        except OSError as exc:
            raise SweepError(f"cannot write the journal {journal}: {exc.strerror or exc}") from None
    todo = [i for i in range(grid.size) if i not in done]
    rows = dict(done)
    bar = tqdm(
        total=grid.size,
        initial=len(done),
        unit="plan",
        file=sys.stderr,
        disable=None if progress is None else not progress,
        dynamic_ncols=True,
        smoothing=0.1,
    )
    tally = {s: sum(row.status == s for row in done.values()) for s in ("infeasible", "invalid")}

    def finished(new: tuple[SweepRow, ...]) -> None:
        if book is not None:
            book.append(new)  # on disk before the next chunk is looked at
        for row in new:
            rows[row.index] = row
            if row.status in tally:
                tally[row.status] += 1
        bar.update(len(new))
        bar.set_postfix(tally, refresh=False)

    try:
        if todo:
            with executor(workers, scheduler) as (pool, slots):
                size = chunk_size or max(1, min(MAX_CHUNK, math.ceil(len(todo) / (4 * slots))))
                _drive(pool, slots, job, _chunks(todo, size), finished)
    finally:
        bar.close()
        if book is not None:
            book.close()
    return SweepResult(grid=grid, rows=tuple(rows[i] for i in range(grid.size)), base=base, margin=margin, evaluated=len(todo))
