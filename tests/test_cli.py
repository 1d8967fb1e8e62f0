"""The command line: help texts, usage errors, and the main job as a separate process."""

from __future__ import annotations

import pytest

from conftest import assert_one_line_error, run_process

COMMANDS = {
    "plan": ["--mode", "--robot", "--margin", "--shift", "--check", "--dt", "--out", "--csv"],
    "traj": ["--out"],
    "clearance": ["--robot", "--elbow", "--dt", "--csv"],
    "plot": ["--out-dir", "--mode", "--robot"],
    "animate": ["--out", "--fps"],
    "show": ["--html"],
    "make-urdf": ["--l1", "--l2", "--radius", "--out"],
    "scenarios": [],
}


def test_top_level_help_lists_every_command(cli):
    result = cli("--help")
    assert result.code == 0
    for command in COMMANDS:
        assert command in result.out


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_each_command_describes_its_options(cli, command):
    result = cli(command, "--help")
    assert result.code == 0
    for option in COMMANDS[command]:
        assert option in result.out, option


def test_usage_errors_are_one_line(cli):
    assert_one_line_error(cli(), "required")
    assert_one_line_error(cli("fly"), "invalid choice")
    assert_one_line_error(cli("clearance", "--elbow", "2"), "--elbow")


def test_main_job_as_a_process_from_another_folder(tmp_path):
    result = run_process("plan", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "elbow +1" in result.stdout and "clear" in result.stdout
    bad = run_process("plan", "no-such-scenario", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("error: ") and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
