"""arm_plan.cli.plan_commands: ``clearance --plan`` examines what the saved plan executes."""

from __future__ import annotations

import csv

import pytest


def _rows(path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.reader(handle))


@pytest.mark.parametrize("robot", ["two_link", "three_link"])
def test_clearance_of_a_retimed_plan_is_in_executed_time(cli, tmp_path, robot):
    """A plan retimed by ``--retime optimal`` executes its path under a time law (3.4 s, not the
    8 s of the path): ``clearance --plan`` samples that executed motion, so its CSV is the plan's
    own CSV (its clearance columns) row for row, text for text, and the worst time is the
    plan's. It used to sample the path's own time (the worst at 6.014 s of 8 s)."""
    plan, plan_csv, again = tmp_path / "p.json", tmp_path / "plan.csv", tmp_path / "clearance.csv"
    planned = cli("plan", "--robot", robot, "--retime", "optimal", "--out", str(plan), "--csv", str(plan_csv))
    assert planned.code == 0, planned.err
    checked = cli("clearance", "--plan", str(plan), "--csv", str(again))
    assert checked.code == 0, checked.err
    ours, theirs = _rows(again), _rows(plan_csv)
    width = len(ours[0])
    assert ours[0] == theirs[0][:width] and "min_clearance" in ours[0]
    assert len(ours) == len(theirs) > 1000
    assert [row[:width] for row in theirs] == ours
    duration = float(theirs[-1][0])
    assert duration < 4.0  # executed, well under the path's 8 s: the test can tell the two apart
    column = ours[0].index("min_clearance")
    worst = min(ours[1:], key=lambda row: float(row[column]))
    assert f"t = {float(worst[0]):.3f} s" in checked.out


def test_the_certificate_of_a_retimed_plan_speaks_executed_time(cli, tmp_path):
    """The path is certified (the same configurations), but the certificate's times are the
    path's own: ``--elbow -1`` of a two-joint plan retimed to 2.9 s read 'NOT clear: link2 ... at
    t = 7.090222 s'. Its time is now executed time: where the executed motion is at that time is
    where the path is at the certificate's own (path) time (an oracle through the API)."""
    import re

    import numpy as np

    from arm_plan import ClearanceEngine, load_plan
    from arm_plan.clearance.certify import certify

    plan = tmp_path / "p.json"
    assert cli("plan", "--retime", "optimal", "--out", str(plan)).code == 0
    checked = cli("clearance", "--plan", str(plan), "--elbow", "-1")
    assert checked.code == 3, checked.err
    line = next(line for line in checked.out.splitlines() if line.strip().startswith("certified"))
    found = re.search(r"at t = ([0-9.]+) s", line)
    assert found is not None, line
    executed = float(found.group(1))
    saved = load_plan(plan)
    on_path = certify(ClearanceEngine(saved.scenario.obstacles, saved.arm), saved.trajectory, -1, saved.margin, tightness=1e-4)
    assert on_path.sampled is not None and on_path.sampled.time > saved.motion.duration  # the two times differ
    assert 0.0 <= executed <= saved.motion.duration
    where = saved.motion.position(np.array([executed]))[0]
    np.testing.assert_allclose(where, saved.trajectory.position(np.array([on_path.sampled.time]))[0], atol=1e-4)
