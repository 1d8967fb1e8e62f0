"""Sweeps (design.md 6.2): grids, rows against plan(), executors, journal and resume, the CLI.

Oracles: plan() on scenarios built here by hand, itertools.product for the grid order, the
circle/point geometry for invalid points and the arm's reach for unreachable ones.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import json
import math
import os
import re
import signal
import tempfile
from pathlib import Path

import numpy as np
import pytest

from arm_plan.errors import ArmPlanError, InfeasibleError, PlanningError
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import PlanOptions, plan
from arm_plan.robot.arm import Arm
from arm_plan.robot.urdf_writer import make_two_link_urdf
from arm_plan.sweeps import Axis, Grid, SweepError, SweepResult, csv_text, parse_vary, sweep

from conftest import TerminalProcess, assert_one_line_error

TASK3 = load_scenario("report-task3")
# The report's shift strategy: quick, and the one whose Task 3 clearance the report and README quote.
FAST = PlanOptions(shift="bisect")
# Obstacle positions planned and infeasible: (8, 6) blocks, (13, y) swallows C = (14, 7) (infeasible, as plan says).
POSITIONS = ("obstacles[0].center.x=8:13:3", "obstacles[0].center.y=6:8:3")  # x: 8, 10.5, 13; y: 6, 7, 8


def _outcomes(result):
    return [row.outcome() for row in result.rows]


@pytest.fixture(scope="module")
def serial():
    return sweep(TASK3, POSITIONS, workers=1, chunk_size=2, options=FAST)


def test_grid_order_is_the_product_of_the_axes_last_fastest():
    grid = Grid((parse_vary("margin=0.2:0:3"), parse_vary("obstacles[0].radius=1:2:2")))
    assert grid.axes[0].values == pytest.approx((0.2, 0.1, 0.0), abs=1e-15)  # START > STOP runs downwards
    expected = list(itertools.product((0.2, 0.1, 0.0), (1.0, 2.0)))
    np.testing.assert_allclose([grid.point(i) for i in range(grid.size)], expected, rtol=0, atol=1e-15)


def test_rows_are_in_grid_order_with_every_status(serial):
    assert [row.index for row in serial.rows] == list(range(9))
    xs, ys = (8.0, 10.5, 13.0), (6.0, 7.0, 8.0)
    assert [row.values for row in serial.rows] == list(itertools.product(xs, ys))
    for row in serial.rows:
        inside = any(math.hypot(w.position[0] - row.values[0], w.position[1] - row.values[1]) <= 1.5 for w in TASK3.waypoints)
        if inside:  # as `arm-plan plan` says for this scenario: exit 3, not 2 (issue 18 item 11)
            assert row.status == "infeasible" and "is inside or on obstacle 0" in row.error, row
        assert (row.error == "") == (row.status == "planned")
    counts = serial.counts()
    assert counts["planned"] > 0 and counts["infeasible"] > 3 and counts["invalid"] == 0, counts
    assert serial.evaluated == 9
    assert serial.base == (10.0, 7.0)


def test_a_point_that_breaks_a_scenario_rule_is_an_invalid_row():
    result = sweep(TASK3, ["obstacles[0].radius=-1:0:2", "durations[0]=-3:3:2"], workers=1, options=FAST)
    assert [row.status for row in result.rows] == ["invalid"] * 4  # no radius > 0 here, so no plan is tried
    assert all("obstacles[0].radius" in row.error and "> 0" in row.error for row in result.rows)
    assert all(row.min_clearance is None and row.elbow is None for row in result.rows)
    durations = sweep(TASK3, ["durations[1]=-1:0:2"], workers=1, options=FAST)
    assert [row.status for row in durations.rows] == ["invalid"] * 2
    assert all("durations[1]" in row.error for row in durations.rows)


def test_rows_equal_individual_plans(serial):
    arm = Arm("two_link")
    for row in serial.rows:
        if row.status == "invalid":
            continue
        obstacle = dataclasses.replace(TASK3.obstacles[0], center=row.values)
        scenario = dataclasses.replace(TASK3, obstacles=(obstacle,))
        try:
            expected = plan(scenario, arm, FAST)
        except InfeasibleError as exc:
            assert row.status == "infeasible"
            assert isinstance(exc, PlanningError)
            assert row.error == " ".join(str(exc).split())
            assert row.min_clearance is None
            continue
        assert row.status == "planned"
        assert row.min_clearance == expected.min_clearance
        assert row.certified_min_clearance == expected.certified_min_clearance
        assert row.path_length == expected.path_length
        assert row.duration == expected.trajectory.duration == pytest.approx(8.0)
        assert row.elbow == expected.elbow
        assert row.shift == expected.shift
        assert row.min_clearance > row.certified_min_clearance > 0


def test_two_local_workers_give_the_serial_rows(serial):
    parallel = sweep(TASK3, POSITIONS, workers=2, chunk_size=2, options=FAST)
    assert _outcomes(parallel) == _outcomes(serial)


def test_a_dask_local_cluster_gives_the_serial_rows(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = sweep(TASK3, POSITIONS, scheduler=cluster.scheduler_address, chunk_size=2, options=FAST)
    assert _outcomes(result) == _outcomes(serial)


def test_link_lengths_reproduce_task3_and_leave_no_temporary_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    result = sweep(TASK3, ["robot.l1=2:9:2", "robot.l2=9:10:2"], workers=1, options=FAST)
    assert list(tmp_path.iterdir()) == []
    by_values = {row.values: row for row in result.rows}
    task3 = by_values[(9.0, 9.0)]
    assert task3.min_clearance == pytest.approx(0.157595, abs=1e-6)
    assert task3.min_clearance == pytest.approx(plan(TASK3, Arm("two_link"), FAST).min_clearance, abs=1e-12)
    far = math.hypot(*TASK3.waypoints[-1].position)
    for (l1, l2), row in by_values.items():
        assert (row.status == "infeasible") == (l1 + l2 < far), row  # C out of reach of a 2 m link 1
    assert result.base == (9.0, 9.0)


def test_arm_keys_not_varied_keep_the_urdf_values(tmp_path):
    urdf = tmp_path / "thick.urdf"
    make_two_link_urdf(urdf, 9.0, 9.0, 0.05)
    result = sweep(TASK3, ["robot.l2=9:9:1"], arm=str(urdf), workers=1, options=FAST)
    assert result.base == (9.0,)
    expected = plan(TASK3, Arm(urdf), FAST).min_clearance
    assert result.rows[0].min_clearance == pytest.approx(expected, abs=1e-12)
    assert result.rows[0].min_clearance == pytest.approx(0.157595 - 0.05, abs=1e-6)  # link 2 is closest, 5 cm fatter


def test_peak_velocity_ratio_with_the_real_dynamics_matches_finite_differences():
    import xml.etree.ElementTree as ElementTree

    from arm_plan.robot.arm import resolve_urdf

    row = sweep(TASK3, ["durations[1]=5:5:1"], workers=1, options=FAST).rows[0]
    limits = [
        float(j.find("limit").get("velocity"))
        for j in ElementTree.parse(resolve_urdf("two_link")).getroot().iter("joint")
        if j.get("type") == "revolute"
    ]
    expected = plan(TASK3, Arm("two_link"), FAST)
    t = np.linspace(0.0, expected.trajectory.duration, 80001)
    x, y = expected.trajectory.position(t).T
    l1, l2 = 9.0, 9.0  # the bundled arm, base at the origin: law of cosines, angles unwrapped
    q2 = expected.elbow * np.arccos(np.clip((x**2 + y**2 - l1**2 - l2**2) / (2 * l1 * l2), -1, 1))
    q1 = np.unwrap(np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
    oracle = max(np.abs(np.gradient(q, t)).max() / limit for q, limit in zip((q1, q2), limits, strict=True))
    assert row.peak_velocity_ratio == pytest.approx(oracle, rel=1e-3)


def test_a_journal_is_reused_and_a_torn_line_dropped(tmp_path):
    journal = tmp_path / "j"
    first = sweep(TASK3, ["obstacles[0].radius=1:1.5:4"], workers=1, journal=journal, chunk_size=1, options=FAST)
    lines = journal.read_text().splitlines()
    assert len(lines) == 5 and json.loads(lines[0])["points"] == 4
    journal.write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])  # two rows kept, the third cut short
    again = sweep(TASK3, ["obstacles[0].radius=1:1.5:4"], workers=1, journal=journal, chunk_size=1, options=FAST)
    assert again.evaluated == 2
    assert [r.seconds for r in again.rows[:2]] == [r.seconds for r in first.rows[:2]]  # not recomputed
    assert _outcomes(again) == _outcomes(first)
    assert len(journal.read_text().splitlines()) == 5  # the torn line is gone
    with pytest.raises(SweepError, match="another sweep"):
        sweep(TASK3, ["obstacles[0].radius=1:1.5:5"], workers=1, journal=journal, options=FAST)


def test_a_row_cut_just_before_its_newline_is_kept_and_the_journal_stays_valid(tmp_path):
    """A kill between a row's closing brace and its newline: the row is intact, so it is reused, and
    the rows appended after it must not be glued onto its line."""
    journal = tmp_path / "j"
    axis = ["obstacles[0].radius=1:1.5:4"]
    first = sweep(TASK3, axis, workers=1, journal=journal, chunk_size=1, options=FAST)
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:3]))  # header and two rows, the second without its newline
    again = sweep(TASK3, axis, workers=1, journal=journal, chunk_size=1, options=FAST)
    assert again.evaluated == 2 and _outcomes(again) == _outcomes(first)
    kept = journal.read_text().splitlines()
    assert len(kept) == 5 and all(json.loads(line) for line in kept)  # every line one JSON object
    third = sweep(TASK3, axis, workers=1, journal=journal, chunk_size=1, options=FAST)
    assert third.evaluated == 0  # nothing finished is computed again


@pytest.mark.parametrize("torn", ["", '{"journal": "arm-plan sw'])
def test_a_journal_killed_before_its_header_was_written_starts_afresh(tmp_path, torn):
    """No complete header line means no row was ever journaled: resuming starts from the beginning."""
    journal = tmp_path / "j"
    journal.write_text(torn)
    result = sweep(TASK3, ["obstacles[0].radius=1:1.5:2"], workers=1, journal=journal, options=FAST)
    assert result.evaluated == 2
    lines = journal.read_text().splitlines()
    assert len(lines) == 3 and json.loads(lines[0])["points"] == 2


@pytest.mark.parametrize(
    ("vary", "fragments"),
    [
        ("obstacle[0].radius=1:2:3", ("unknown key", "did you mean", "obstacles[i].radius")),
        ("obstacles[0].radius=1:2:0", ("COUNT", ">= 1")),
        ("obstacles[0].radius=1:2:2.5", ("COUNT", "not an integer")),
        ("obstacles[0].radius=nan:2:3", ("START", "finite")),
        ("obstacles[0].radius=1:inf:3", ("STOP", "finite")),
        ("obstacles[0].radius=1:2", ("KEY=START:STOP:COUNT",)),
        ("obstacles[3].center.x=1:2:3", ("obstacles[3]", "only obstacles[0]")),
        ("waypoints[5].position.y=1:2:3", ("waypoints[5]", "waypoints[0] to waypoints[2]")),
    ],
)
def test_bad_vary_is_one_line_exit_2(cli, vary, fragments):
    assert_one_line_error(cli("sweep", "--vary", vary, "--workers", "1"), "--vary", *fragments)


def test_arm_keys_need_an_arm_and_options_are_checked(cli):
    assert_one_line_error(cli("sweep", "report-task2", "--vary", "robot.l1=1:2:2"), "--vary robot.l1", "point")
    assert_one_line_error(cli("sweep", "--robot", "none", "--vary", "robot.radius=0:1:2"), "--vary robot.radius", "point")
    assert_one_line_error(cli("sweep", "--vary", "margin=0:1:2", "--vary", "margin=0:1:3"), "margin", "twice")
    assert_one_line_error(cli("sweep", "--vary", "margin=0:1:2", "--shift", "wobble"), "shift", "wobble")


def test_outputs_are_checked_before_any_plan(cli, tmp_path):
    three = ["--vary", "margin=0:0.01:2", "--vary", "durations[0]=3:4:2", "--vary", "durations[1]=5:6:2"]
    assert_one_line_error(cli("sweep", *three, "--plot", str(tmp_path / "map.png"), "--out", str(tmp_path / "s.csv")), "--plot", "3 vary")
    assert_one_line_error(cli("sweep", "--vary", "margin=0:1:2", "--out", str(tmp_path / "no" / "s.csv")), "--out", "does not exist")
    assert list(tmp_path.iterdir()) == []


def _rows_shown(total: int):
    """A predicate on a sweep's terminal output: its progress bar shows at least one finished row
    of ``total`` (a row is journaled, flushed and fsync-ed before the bar counts it)."""
    pattern = re.compile(rb"\b([0-9]+)/" + str(total).encode() + rb"\b")
    return lambda seen: any(int(n) >= 1 for n in pattern.findall(seen))


def _csv_rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def _children(pid: int) -> list[int]:
    psutil = pytest.importorskip("psutil")
    return [p.pid for p in psutil.Process(pid).children(recursive=True)]


# Large enough that the sweep cannot finish between the first journaled row and the signal.
KILL_GRID = ("obstacles[0].center.x=9:11:4", "obstacles[0].radius=1:1.5:6")
KILL_ARGS = [arg for key in KILL_GRID for arg in ("--vary", key)] + ["--shift", "bisect", "--workers", "1"]
#: For the Ctrl-C test, which compares with nothing: many more points, so the signal always lands mid-sweep.
INTERRUPT_ARGS = ["--vary", "obstacles[0].center.x=9:11:8", "--vary", "obstacles[0].radius=1:1.5:8", "--shift", "bisect", "--workers", "2"]


def test_sigkill_then_resume_equals_an_uninterrupted_sweep(tmp_path, cli):
    psutil = pytest.importorskip("psutil")
    total = 4 * 6  # KILL_GRID
    terminal = TerminalProcess("sweep", *KILL_ARGS[:-1], "2", cwd=tmp_path)  # killed on 2 workers, resumed on 1: the same sweep
    journal = tmp_path / "sweep.csv.journal"
    try:
        terminal.wait_for(_rows_shown(total))
        children = [psutil.Process(pid) for pid in _children(terminal.process.pid)]
        terminal.process.send_signal(signal.SIGKILL)
        terminal.finish()
    finally:
        terminal.kill()
    _, alive = psutil.wait_procs(children, timeout=20)  # the workers die with their parent
    assert alive == []
    kept = [json.loads(line) for line in journal.read_text().splitlines()[1:] if line.endswith("}")]
    assert 0 < len(kept) < total and not (tmp_path / "sweep.csv").exists()

    out = str(tmp_path / "sweep.csv")
    assert_one_line_error(cli("sweep", "--vary", "margin=0:1:2", "--workers", "1", "--resume", "--out", out), "another sweep")
    assert_one_line_error(cli("sweep", *KILL_ARGS, "--out", out), "--resume")
    resumed = cli("sweep", *KILL_ARGS, "--out", out, "--resume")
    assert resumed.code == 0, resumed.err
    assert f"{total - len(kept)} computed now, {len(kept)} taken from the journal" in resumed.out
    assert not journal.exists()
    rows = _csv_rows((tmp_path / "sweep.csv").read_text())
    for old in kept:  # the finished rows were not recomputed: their seconds are the first run's
        assert float(rows[old["index"]]["seconds"]) == old["seconds"]
    reference = _csv_rows(csv_text(sweep(TASK3, KILL_GRID, workers=1, options=FAST)))
    strip = [{k: v for k, v in row.items() if k != "seconds"} for row in rows]
    assert strip == [{k: v for k, v in row.items() if k != "seconds"} for row in reference]


def test_ctrl_c_stops_the_workers_and_keeps_the_journal(tmp_path):
    psutil = pytest.importorskip("psutil")
    terminal = TerminalProcess("sweep", *INTERRUPT_ARGS, cwd=tmp_path)
    journal = tmp_path / "sweep.csv.journal"
    try:
        terminal.wait_for(_rows_shown(64))
        children = _children(terminal.process.pid)
        assert len(children) >= 2
        os.killpg(terminal.process.pid, signal.SIGINT)  # a terminal's Ctrl-C: the parent and its workers
        code, _, lines = terminal.finish(timeout=60)
    finally:
        terminal.kill()
    assert code == 130, terminal.seen
    assert len(lines) == 1 and lines[0].startswith("error: interrupted") and "--resume" in lines[0], terminal.seen  # the bar is cleared
    _, alive = psutil.wait_procs([psutil.Process(c) for c in children if psutil.pid_exists(c)], timeout=10)
    assert [p for p in alive if p.status() != psutil.STATUS_ZOMBIE] == []
    assert journal.read_text().count("\n") >= 2


def _magenta(image: np.ndarray) -> int:
    return int(((image[..., 0] > 200) & (image[..., 1] < 100) & (image[..., 2] > 200)).sum())


def test_plot_draws_a_heat_map_with_the_original_scenario(tmp_path, serial):
    from PIL import Image

    from arm_plan.viz.sweep_plot import plot_sweep

    image = np.asarray(Image.open(plot_sweep(serial, tmp_path / "map.png")).convert("RGB")).astype(int)
    assert image.shape == (500, 700, 3)
    assert _magenta(image) > 20  # the star at (10, 7)
    line_rows = tuple(dataclasses.replace(row, index=k, values=row.values[:1]) for k, row in enumerate(serial.rows[1::3]))  # y = 7
    line = SweepResult(Grid((Axis("obstacles[0].center.x", tuple(r.values[0] for r in line_rows)),)), line_rows, (10.0,), 0.0, 0)
    image = np.asarray(Image.open(plot_sweep(line, tmp_path / "line.png")).convert("RGB")).astype(int)
    assert _magenta(image) > 20  # the original x = 10 m
    three = Grid(tuple(parse_vary(v) for v in ("margin=0:0.01:2", "durations[0]=3:4:2", "durations[1]=5:6:2")))
    with pytest.raises(SweepError, match="one or two"):
        plot_sweep(SweepResult(three, (), (0.0, 3.0, 5.0), 0.0, 0), tmp_path / "three.png")
    assert not (tmp_path / "three.png").exists()


def test_workers_and_options_are_checked():
    with pytest.raises(SweepError, match="workers"):
        sweep(TASK3, ["margin=0:1:2"], workers=0, options=FAST)
    with pytest.raises(SweepError, match="not both"):
        sweep(TASK3, ["margin=0:1:2"], workers=2, scheduler="tcp://127.0.0.1:1", options=FAST)


def test_a_file_that_is_not_a_journal_is_never_deleted(tmp_path):
    journal = tmp_path / "j"
    journal.write_text("my notes")
    with pytest.raises(SweepError, match="not an arm-plan sweep journal"):
        sweep(TASK3, ["obstacles[0].radius=1:1.5:2"], workers=1, journal=journal, options=FAST)
    assert journal.read_text() == "my notes"


# -- issue 23 / issue 18 items 11, 12: a sweep agrees with plan, refuses up front, trusts no edit --


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:1", "not an address"])
def test_a_sweep_that_never_starts_writes_nothing(cli, tmp_path, address):
    """Issue 23 items 5-6: an unreachable or malformed scheduler leaves no journal, so the next
    run without --resume is not refused because of it."""
    out = str(tmp_path / "s.csv")
    assert_one_line_error(cli("sweep", "--vary", "margin=0:0:1", "--scheduler", address, "--out", out), "--scheduler")
    assert list(tmp_path.iterdir()) == []
    result = cli("sweep", "--vary", "margin=0:0:1", "--workers", "1", "--shift", "bisect", "--out", out)
    assert result.code == 0, result.err


def test_no_journal_goes_beside_a_device(cli, tmp_path, monkeypatch):
    """Issue 23 item 10: --out /dev/null or /dev/full never creates /dev/*.journal: without
    --journal it is refused (one line, naming --journal), /dev/full before any work; with
    --journal the journal goes there and is removed once the rows are written through."""
    monkeypatch.chdir(tmp_path)
    before = sorted(os.listdir("/dev"))
    assert_one_line_error(cli("sweep", "--vary", "margin=0:0:1", "--out", "/dev/null"), "--out /dev/null", "--journal FILE")
    assert_one_line_error(cli("sweep", "--vary", "margin=0:0:1", "--out", "/dev/full"), "--out /dev/full", "refuses every write")
    assert_one_line_error(
        cli("sweep", "--vary", "margin=0:0:1", "--out", "s.csv", "--journal", "/dev/null"), "--journal", "a journal is a regular file"
    )
    result = cli("sweep", "--vary", "margin=0:0:1", "--workers", "1", "--shift", "bisect", "--out", "/dev/null", "--journal", "j")
    assert result.code == 0, result.err
    assert sorted(os.listdir("/dev")) == before and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("vary", "fragments"),
    [
        (["margin=0:1:1000000000000000000000000000000"], ("--vary margin", "COUNT 10000000000000000000...", "limit of 1,000,000")),
        (["margin=0:1:" + "9" * 100_000], ("--vary margin", "limit of 1,000,000")),
        (["margin=0:1:1000001"], ("COUNT 1,000,001 is more than the limit of 1,000,000",)),
        (["margin=0:1:100000", "durations[0]=1:2:100000"], ("10,000,000,000 points (100,000 x 100,000)", "limit 1,000,000")),
    ],
)
def test_grids_over_the_limit_are_refused_before_any_work(cli, tmp_path, vary, fragments):
    """Issue 23 items 15-16: a huge COUNT or a 10^10-point grid: one line naming the limit, at
    once (no memory is taken: the values are never made), nothing written."""
    import resource

    args = [arg for v in vary for arg in ("--vary", v)]
    assert_one_line_error(cli("sweep", *args, "--out", str(tmp_path / "s.csv")), *fragments)
    assert list(tmp_path.iterdir()) == []
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 4 * 1024 * 1024  # KiB: well under 4 GiB


def test_workers_are_capped_at_the_cores_and_the_points(cli, tmp_path):
    from arm_plan.sweeps.executors import capped_workers, cores

    assert cores() == len(os.sched_getaffinity(0))
    assert capped_workers(1000, 40) == min(len(os.sched_getaffinity(0)), 40)
    assert capped_workers(1000, 1) == 1 and capped_workers(None, 3) == min(cores(), 3) and capped_workers(1, 40) == 1
    result = cli("sweep", "--vary", "margin=0:0:1", "--workers", "1000", "--shift", "bisect", "--out", str(tmp_path / "s.csv"))
    assert result.code == 0, result.err
    assert result.err == "note: --workers 1000 capped at 1 (the grid's 1 points)\n"


def test_untrusted_journal_rows_are_computed_again_and_said(cli, tmp_path, monkeypatch):
    """Issue 23's warning: a value edited in a journal row fails the row's SHA-256, and a garbage
    line is no row: both are computed again (never copied into the CSV), and the command says so
    on one line; the CSV equals an uninterrupted sweep's."""
    monkeypatch.chdir(tmp_path)
    axis = ["obstacles[0].radius=1:1.5:3"]
    options = PlanOptions(mode=None, shift="bisect")  # what the command line builds from --shift bisect
    reference = sweep(load_scenario(None), axis, workers=1, journal="sweep.csv.journal", chunk_size=1, options=options)
    lines = Path("sweep.csv.journal").read_text().splitlines()
    edited = json.loads(lines[2])
    edited["min_clearance"] = 123.0
    Path("sweep.csv.journal").write_text("\n".join([lines[0], lines[1], json.dumps(edited), "garbage {", lines[3]]) + "\n")
    result = cli("sweep", "--vary", axis[0], "--shift", "bisect", "--workers", "1", "--resume")
    assert result.code == 0, result.err
    assert result.err == "note: 2 row(s) of sweep.csv.journal were unreadable or failed their checksum (edited?): computed again\n"
    assert "1 computed now, 2 taken from the journal" in result.out
    rows = _csv_rows(Path("sweep.csv").read_text())
    assert "123.0" not in Path("sweep.csv").read_text()
    strip = [{k: v for k, v in row.items() if k != "seconds"} for row in rows]
    assert strip == [{k: v for k, v in row.items() if k != "seconds"} for row in _csv_rows(csv_text(reference))]


def _toml(scenario, **values) -> str:
    """A scenario file (report-task3's shape) with obstacle 0's centre x, its radius and waypoint 1's x replaced."""
    w = [list(p.position) for p in scenario.waypoints]
    w[1][0] = values["x"]
    o = scenario.obstacles[0]
    text = f'order = {scenario.order}\nmode = "{scenario.mode}"\nrobot = "{scenario.robot}"\ndurations = {list(scenario.durations)!r}\n'
    text += "".join(f"[[waypoints]]\nposition = [{p[0]!r}, {p[1]!r}]\n" for p in w)
    return text + f"[[obstacles]]\ncenter = [{values['cx']!r}, {o.center[1]!r}]\nradius = {values['r']!r}\n"


def test_every_row_status_is_what_plan_says_for_that_point(cli, tmp_path):
    """Issue 18 item 11: each row's status is plan's exit code for the same scenario written as a
    file (0 planned, 3 infeasible, 2 invalid): a waypoint inside the obstacle included."""
    grid = ["obstacles[0].center.x=6:10:3", "obstacles[0].radius=-1:1.5:2", "waypoints[1].position.x=5:9:2"]
    result = sweep(TASK3, grid, workers=1, options=FAST)
    code = {"planned": 0, "infeasible": 3, "invalid": 2}
    seen = set()
    for row in result.rows:
        cx, r, x = row.values
        path = tmp_path / f"point{row.index}.toml"
        path.write_text(_toml(TASK3, cx=cx, r=r, x=x))
        planned = cli("plan", str(path), "--shift", "bisect")
        assert planned.code == code[row.status], (row, planned.err)
        seen.add(row.status)
        if row.status == "infeasible":  # the planner's own words
            assert " ".join(planned.err.removeprefix("error: ").split()) == row.error, (row.error, planned.err)
        elif row.status == "invalid":  # both name the field
            assert "obstacles[0].radius" in row.error and "obstacles[0].radius" in planned.err, (row.error, planned.err)
    inside = [row for row in result.rows if math.hypot(row.values[2] - row.values[0], 8.0 - 7.0) < row.values[1]]
    assert inside and all(row.status == "infeasible" for row in inside)  # (6, 7) swallows (5, 8): as plan, exit 3
    assert seen == {"planned", "infeasible", "invalid"}


def test_robot_keys_keep_everything_of_the_arm_not_varied(tmp_path):
    """Issue 18 item 11: varying robot.l1 on an arm with its own masses, inertia and limits keeps
    them: the row equals plan() with that arm made by make-urdf with the new L1 (the oracle)."""
    urdf = make_two_link_urdf(tmp_path / "own.urdf", 9.0, 9.0, 0.1, mass=2.5, inertia="cylinder", velocity_limit=0.7, effort_limit=40.0)
    result = sweep(TASK3, ["robot.l1=8.5:9:2"], arm=str(urdf), workers=1, options=FAST)
    for row in result.rows:
        oracle = tmp_path / f"oracle{row.index}.urdf"
        make_two_link_urdf(oracle, row.values[0], 9.0, 0.1, mass=2.5, inertia="cylinder", velocity_limit=0.7, effort_limit=40.0)
        expected = plan(TASK3, Arm(oracle), FAST)
        assert row.status == "planned" and row.min_clearance == expected.min_clearance, row
        from arm_plan.io.joint_outputs import peak_velocity_ratio

        assert row.peak_velocity_ratio == peak_velocity_ratio(expected)
        default = plan(TASK3, Arm(make_two_link_urdf(tmp_path / "default.urdf", row.values[0], 9.0, 0.1)), FAST)
        assert row.peak_velocity_ratio == pytest.approx(peak_velocity_ratio(default) * 10.0 / 0.7, rel=1e-9)  # 0.7 rad/s kept, not 10


def test_robot_keys_refuse_an_arm_make_urdf_cannot_write_again(cli, tmp_path):
    """An arm not made by make-urdf (an offset base, a capsule longer than its link): one line."""
    from urdf_family import write_family

    paths = write_family(tmp_path)
    for name, fragment in (("moved_base", "placed otherwise"), ("long_capsule", "not a make-urdf link")):
        result = cli("sweep", "--robot", str(paths[name]), "--vary", "robot.l1=9:9:1", "--out", str(tmp_path / "s.csv"))
        assert_one_line_error(result, "--vary robot.l1", "cannot be remade", fragment)
    assert not (tmp_path / "s.csv").exists() and not (tmp_path / "s.csv.journal").exists()


def test_a_csv_that_cannot_be_written_at_the_end_says_where_the_rows_are(tmp_path, cli):
    """A FIFO ``--out`` with no reader is known only when the CSV is written, after the work:
    the line said only 'a FIFO that no process is reading' while the journal silently stayed.
    Now it says the rows are kept and how to get them; --resume with a reader writes them."""
    fifo, journal = tmp_path / "f", tmp_path / "j"
    os.mkfifo(fifo)
    args = ("sweep", "--vary", "margin=0:0.1:2", "--out", str(fifo), "--journal", str(journal), "--workers", "1")
    result = cli(*args)
    assert_one_line_error(result, "a FIFO that no process is reading", f"the 2 rows are kept in {journal}", "--resume")
    assert journal.is_file()
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # a reader before the writer: no race
    try:
        resumed = cli(*args, "--resume")
        text = os.read(reader, 1 << 16).decode()
    finally:
        os.close(reader)
    assert resumed.code == 0, resumed.err
    assert "0 computed now, 2 taken from the journal" in resumed.out
    assert text.splitlines()[0].startswith("margin,status") and len(text.splitlines()) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


# ---------------------------------------------------------------------------------------------
# Arms of 3 or more joints (issue 19 item 6)


@pytest.fixture
def velocity_ratio(monkeypatch):
    """The rows' ``peak_velocity_ratio`` is the dynamics' (the joint profile). Until the dynamics
    for N joints are on this tree (the joint profile of a 3-joint plan raises), it is None here
    for rows and oracle alike; once they are, both are the real ratio."""
    import arm_plan.sweeps.run as run

    try:
        plan(TASK3, Arm("three_link"), FAST).joint_profile  # noqa: B018
    except ValueError:
        monkeypatch.setattr(run, "peak_velocity_ratio", lambda result: None)
    return lambda result: run.peak_velocity_ratio(result)


def _assert_row_is_the_plan(row, scenario, arm, ratio):
    try:
        expected = plan(scenario, arm, FAST)
    except ArmPlanError as exc:  # as evaluate() reports it
        assert row.status == ("infeasible" if isinstance(exc, InfeasibleError) else "invalid"), (row, exc)
        assert row.error == " ".join(str(exc).split()), row
        return
    assert row.status == "planned", row
    assert row.min_clearance == expected.min_clearance
    assert row.certified_min_clearance == expected.certified_min_clearance
    assert row.path_length == expected.path_length
    assert row.duration == expected.duration
    assert row.elbow == expected.elbow
    assert row.shift == expected.shift
    assert row.peak_velocity_ratio == ratio(expected)


def test_a_three_joint_sweep_of_obstacle_centres_gives_plans_rows(velocity_ratio):
    result = sweep(TASK3, ["obstacles[0].center.x=10:11:2", "obstacles[0].center.y=6.5:7:2"], arm="three_link", workers=1, options=FAST)
    assert [row.values for row in result.rows] == list(itertools.product((10.0, 11.0), (6.5, 7.0)))
    assert result.counts()["planned"] >= 2, result.counts()
    arm = Arm("three_link")
    for row in result.rows:
        obstacle = dataclasses.replace(TASK3.obstacles[0], center=row.values)
        _assert_row_is_the_plan(row, dataclasses.replace(TASK3, obstacles=(obstacle,)), arm, velocity_ratio)


def test_link_lengths_of_a_three_joint_arm_remake_it(tmp_path, monkeypatch, velocity_ratio):
    """robot.l1 is link 1 and robot.lengths[2] link 3 of the three-joint arm; every point's row is
    the plan with the arm make-urdf writes for those lengths (the bundled one at 7, 6, 5 m)."""
    from arm_plan.robot.urdf_writer import make_serial_urdf

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    result = sweep(TASK3, ["robot.l1=7:7:1", "robot.lengths[2]=4.5:5:2"], arm="three_link", workers=1, options=FAST)
    assert list(tmp_path.iterdir()) == []
    assert result.base == (7.0, 5.0)
    assert [row.values for row in result.rows] == [(7.0, 4.5), (7.0, 5.0)]
    _assert_row_is_the_plan(result.rows[1], TASK3, Arm("three_link"), velocity_ratio)
    folder = tmp_path / "arms"
    folder.mkdir()
    shorter = Arm(make_serial_urdf(folder / "short.urdf", (7.0, 6.0, 4.5), 0.05))
    assert shorter.link_lengths == (7.0, 6.0, 4.5)
    _assert_row_is_the_plan(result.rows[0], TASK3, shorter, velocity_ratio)
    assert result.rows[0].min_clearance != result.rows[1].min_clearance  # another arm
