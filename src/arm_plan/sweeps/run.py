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
from arm_plan.robot.made_arm import MadeArm, made_arm
from arm_plan.scenario import Scenario
from arm_plan.sweeps.executors import capped_workers, executor
from arm_plan.sweeps.grid import Axis, Grid, SweepError, arm_values, base_values, check_grid, is_arm_key, parse_vary, variant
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
        base_arm: ``(L1, ..., LN, radius)`` in metres of the scenario's arm, for ``robot.*`` keys.
        options: plan options.
        made: the make-urdf parameters of the scenario's arm, remade at every point that varies a
            ``robot.*`` key (everything not varied is kept: masses, inertia kind, limits).
        retime: ``--retime`` for every planned point (``"none"``: the planned timing).
    """

    scenario: Scenario
    grid: Grid
    robot: str | None
    base_arm: tuple[float, ...] | None
    options: PlanOptions
    made: MadeArm | None = None
    retime: str = "none"


_cache = threading.local()


def _cached_arm(key: tuple[Any, ...], build: Callable[[], Arm]) -> Arm:
    arms: dict[tuple[Any, ...], Arm] = _cache.__dict__.setdefault("arms", {})
    if key not in arms:
        if len(arms) >= ARM_CACHE:
            del arms[next(iter(arms))]
        arms[key] = build()
    return arms[key]


def _made_arm(made: MadeArm) -> Arm:
    """The arm make-urdf writes for ``made``, loaded from a folder removed at once."""
    with tempfile.TemporaryDirectory(prefix="arm_plan_sweep_") as folder:
        path = Path(folder) / "arm.urdf"
        path.write_bytes(made.xml())
        return Arm(path)


def _arm_at(job: Job, values: Sequence[float]) -> Arm | None:
    lengths = arm_values(job.grid.keys, values, job.base_arm)
    if lengths is not None:
        assert job.made is not None  # sweep() refuses robot.* keys for an arm it cannot remake
        made = job.made.with_lengths(lengths[:-1], lengths[-1])
        return _cached_arm(("made", made), lambda: _made_arm(made))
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


def _checked_workers(workers: int | None, scheduler: str | None, chunk_size: int | None, points: int) -> int:
    """The local processes to run (capped at the cores and the points), after checking the options."""
    if scheduler is not None and workers is not None:
        raise SweepError("give workers (local processes) or scheduler (a Dask cluster), not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise SweepError(f"--workers must be an integer >= 1, got {workers!r}")
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise SweepError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    return capped_workers(workers, points)


def _job(scenario: Scenario, grid: Grid, arm: Arm | str | Path | None, options: PlanOptions, retime: str = "none") -> Job:
    """The job of a sweep; ``robot.*`` keys need an arm make-urdf can write again.

    Raises:
        SweepError: a key the scenario lacks (a link the arm does not have), or ``robot.*`` keys
            for an arm that cannot be remade.
    """
    robot = _robot(scenario, arm)
    varied = [k for k in grid.keys if is_arm_key(k)]
    if robot is None or not varied:
        check_grid(grid, scenario, has_arm=robot is not None)
        return Job(scenario, grid, robot, None, options, retime=retime)
    loaded = Arm(robot)
    check_grid(grid, scenario, has_arm=True, joints=loaded.dof)
    made = made_arm(loaded)
    if isinstance(made, str):
        raise SweepError(
            f"--vary {varied[0]}: the arm {robot} cannot be remade with other values: {made} (robot.* keys vary arms written by make-urdf)"
        )
    return Job(scenario, grid, robot, (*made.lengths, made.radius), options, made, retime)


def _open_journal(journal: str | Path | None, job: Job) -> tuple[Journal | None, dict[int, SweepRow]]:
    if journal is None:
        return None, {}
    urdf = None if job.robot is None else resolve_urdf(job.robot).read_bytes()
    book = Journal(
        journal,
        fingerprint(
            job.scenario,
            job.grid,
            job.robot,
            urdf,
            job.made or job.base_arm,
            job.options if job.retime == "none" else (job.options, job.retime),
        ),
        job.grid,
    )
    try:
        return book, book.open()
    except OSError as exc:
        raise SweepError(f"cannot write the journal {journal}: {exc.strerror or exc}") from None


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
        workers: local processes; None = ``os.cpu_count()``; 1 runs in this process; never more
            than the cores nor the grid's points (:func:`~arm_plan.sweeps.executors.capped_workers`).
        retime: ``--retime`` applied to every planned point (``duration`` is then the retimed one).
        scheduler: a Dask scheduler address (``tcp://host:8786``) to run on instead.
        journal: a file for finished rows; if it holds rows of the same sweep they are reused,
            not recomputed. It is left in place: delete it once the result is saved. It is
            opened only once the executor is up (a scheduler that cannot be reached leaves none).
        progress: a tqdm bar on stderr; None shows it only when stderr is a terminal.
        chunk_size: grid points per task (default: up to 8, about four tasks per worker at least).

    Raises:
        SweepError: a key the scenario lacks, bad workers/chunk size, a journal of another sweep,
            an unreachable scheduler, ``robot.*`` keys for an arm make-urdf cannot write again.
        KeyboardInterrupt: the sweep was interrupted; the journal keeps every finished row.
    """
    grid = _as_grid(grid)
    options = options or PlanOptions()
    workers = _checked_workers(workers, scheduler, chunk_size, grid.size)
    job = _job(scenario, grid, arm, options, retime)
    base = base_values(grid, scenario, job.base_arm)
    margin = scenario.margin if options.margin is None else options.margin
    with executor(workers, scheduler) as (pool, slots):
        book, done = _open_journal(journal, job)
        try:
            todo = [i for i in range(grid.size) if i not in done]
            rows = _run(pool, slots, job, todo, done, book, progress, chunk_size)
        finally:
            if book is not None:
                book.close()
    discarded = 0 if book is None else book.discarded
    return SweepResult(grid, tuple(rows[i] for i in range(grid.size)), base, margin, len(todo), discarded)


def _run(
    pool: cf.Executor,
    slots: int,
    job: Job,
    todo: list[int],
    done: dict[int, SweepRow],
    book: Journal | None,
    progress: bool | None,
    chunk_size: int | None,
) -> dict[int, SweepRow]:
    """Run the points ``todo`` on ``pool``, journaling each chunk; returns every row by index."""
    from tqdm import tqdm

    rows = dict(done)
    tally = {s: sum(row.status == s for row in done.values()) for s in ("infeasible", "invalid")}
    bar = tqdm(
        total=job.grid.size,
        initial=len(done),
        unit="plan",
        file=sys.stderr,
        disable=None if progress is None else not progress,
        dynamic_ncols=True,
        smoothing=0.1,
        leave=False,
        delay=0.05,  # the constructor prints nothing: a Ctrl-C cannot leave a bar it did not clear
    )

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
            size = chunk_size or max(1, min(MAX_CHUNK, math.ceil(len(todo) / (4 * slots))))
            _drive(pool, slots, job, _chunks(todo, size), finished)
    except BaseException:
        bar.clear()  # also when the signal came as the bar was drawn, before tqdm knew it had drawn it
        raise
    finally:
        bar.close()
    return rows
