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
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from arm_plan.errors import InfeasibleError, PlanningError
from arm_plan.io.scenario_file import load_scenario
from arm_plan.planner import PlanOptions, plan
from arm_plan.robot.arm import Arm
from arm_plan.robot.urdf_writer import make_two_link_urdf
from arm_plan.sweeps import Axis, Grid, SweepError, SweepResult, csv_text, parse_vary, sweep

from conftest import assert_one_line_error, interactive_cli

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


def _cli_process(*args: str, cwd: Path) -> subprocess.Popen[str]:
    """The CLI in a session of its own, so a signal can go to its whole process group (as Ctrl-C does)."""
    return subprocess.Popen(
        interactive_cli("sweep", *args), cwd=cwd, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )


def _wait_for_rows(journal: Path, process: subprocess.Popen[str], rows: int) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if journal.exists() and journal.read_text().count("\n") > rows:
            return
        time.sleep(0.02)
    raise AssertionError(f"no {rows} journaled rows before the sweep ended ({process.poll()})")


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
    process = _cli_process(*KILL_ARGS[:-1], "2", cwd=tmp_path)  # killed on 2 workers, resumed on 1: the same sweep
    journal = tmp_path / "sweep.csv.journal"
    _wait_for_rows(journal, process, 1)
    children = [psutil.Process(pid) for pid in _children(process.pid)]
    process.send_signal(signal.SIGKILL)
    process.wait()
    _, alive = psutil.wait_procs(children, timeout=20)  # the workers die with their parent
    assert alive == []
    kept = [json.loads(line) for line in journal.read_text().splitlines()[1:] if line.endswith("}")]
    total = 4 * 6  # KILL_GRID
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
    process = _cli_process(*INTERRUPT_ARGS, cwd=tmp_path)
    journal = tmp_path / "sweep.csv.journal"
    _wait_for_rows(journal, process, 1)
    children = _children(process.pid)
    assert len(children) >= 2
    os.killpg(process.pid, signal.SIGINT)  # a terminal's Ctrl-C: the parent and its workers
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert err.strip().splitlines() == [err.strip()] and err.startswith("error: interrupted") and "--resume" in err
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
