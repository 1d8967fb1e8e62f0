"""The command line: help texts, usage errors, and the main job as a separate process."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import assert_one_line_error, run_process

COMMANDS = {
    "plan": ["--mode", "--robot", "--margin", "--shift", "--check", "--dt", "--out", "--csv"],
    "traj": ["--out"],
    "clearance": ["--robot", "--elbow", "--dt", "--csv", "--plan"],
    "plot": ["--out-dir", "--mode", "--robot", "--plan"],
    "animate": ["--out", "--fps", "--plan"],
    "show": ["--html", "--plan"],
    "make-urdf": ["--lengths", "--l1", "--l2", "--radius", "--out", "--mass", "--density", "--velocity-limit", "--effort-limit"],
    "sweep": ["--vary", "--robot", "--mode", "--workers", "--scheduler", "--out", "--plot", "--resume"],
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


WALLED_IN = """
name = "Goal walled in"
durations = [10.0]

[[waypoints]]
position = [0.0, 0.0]

[[waypoints]]
position = [10.0, 0.0]
"""


def _walled_in(path):
    """The goal C = (10, 0) inside a ring of eight discs of radius 1.2 m centred 2 m from it:
    neighbouring centres are 2 * 2 sin(22.5 deg) = 1.53 m apart < 2.4 m, so the discs overlap
    and close the ring, yet C itself is 0.8 m clear of every disc: a valid scenario, no plan."""
    ring = "".join(
        f"\n[[obstacles]]\ncenter = [{10.0 + 2.0 * math.cos(k * math.pi / 4)!r}, {2.0 * math.sin(k * math.pi / 4)!r}]\nradius = 1.2\n"
        for k in range(8)
    )
    path.write_text(WALLED_IN + ring)
    for k in range(8):  # the oracle: the ring is closed and C is outside every disc
        a = (2.0 * math.cos(k * math.pi / 4), 2.0 * math.sin(k * math.pi / 4))
        b = (2.0 * math.cos((k + 1) * math.pi / 4), 2.0 * math.sin((k + 1) * math.pi / 4))
        assert math.dist(a, b) < 2 * 1.2 and math.hypot(*a) > 1.2
    return path


def test_exit_3_for_a_goal_walled_in_and_2_for_a_typo(cli, tmp_path):
    result = cli("plan", str(_walled_in(tmp_path / "walled.toml")))
    assert result.code == 3, (result.code, result.out, result.err)
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "obstacle" in lines[0]
    typo = tmp_path / "typo.toml"
    typo.write_text((tmp_path / "walled.toml").read_text().replace("[[obstacles]]", "[[obstacle]]"))
    assert_one_line_error(cli("plan", str(typo)), "obstacle", "did you mean")


def test_help_documents_exit_codes_and_outputs(cli):
    text = " ".join(cli("--help").out.split())
    assert "3 a valid problem with no plan found" in text and "2 bad input" in text
    assert "'-' is stdout" in text
    for command in ("plot", "animate", "show", "clearance"):
        assert "--plan" in cli(command, "--help").out, command


def test_library_warnings_never_reach_stderr(tmp_path):
    code = (
        "import warnings, numpy as np, arm_plan.cli.commands as cli\n"
        "def noisy(args):\n"
        "    np.log(np.zeros(1)); np.ones(1) / np.zeros(1)\n"
        "    warnings.warn('from a library', UserWarning); warnings.warn('old', DeprecationWarning)\n"
        "    return 0\n"
        "cli._cmd_scenarios = noisy\n"
        "raise SystemExit(cli.main(['scenarios']))\n"
    )
    quiet = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    loud = subprocess.run([sys.executable, "-W", "always", "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert "from a library" in loud.stderr  # the filter is what silences them, and -W still shows them


def test_plot_without_obstacles_is_quiet_and_skips_the_clearance_figure(tmp_path):
    result = run_process("plot", "report-task1", "--out-dir", "f", cwd=tmp_path)
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == ["path.png", "positions.png", "velocities.png"]


def test_sampled_results_say_so(cli):
    result = cli("plan", "report-case3", "--mode", "straight", "--check", "sampled", "--dt", "2")
    assert result.code == 0, result.err
    assert "clear at samples every 2 s (local minima refined), not certified" in result.out
    assert "certified  clearance" not in result.out
    result = cli("clearance", "--dt", "4")
    assert result.code == 3, result.err  # not clear: the exit status says it
    out = result.out
    assert "clear at samples every 4 s, not certified" in out
    # The certification sees what the 4 s samples miss: elbow +1 passes 1.25 m inside the obstacle.
    assert out.count("certified  NOT clear") == 2, out


@pytest.mark.parametrize("script", ["swap_urdf.py", "clearance_report.py"])
def test_scripts_give_one_line_errors(script, tmp_path):
    path = Path(__file__).resolve().parents[2] / "scripts" / script
    result = subprocess.run([sys.executable, str(path), "nosuch"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith("error: ")


def _task3_text(**replace: str) -> str:
    from importlib import resources

    text = (resources.files("arm_plan") / "data" / "scenarios" / "report-task3.toml").read_text(encoding="utf-8")
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def test_messages_blame_what_the_user_gave(cli, tmp_path):
    """Issue 23's warnings: 1e12 s of durations with the default --dt blames the durations (and
    says which --dt would do); with --dt given, --dt; viewers, whose sampling is fixed, the durations."""
    long = tmp_path / "long.toml"
    long.write_text(_task3_text(**{"durations = [3.0, 5.0]": "durations = [3.0, 1e12]"}))
    samples = f"{math.ceil((3.0 + 1e12) / 1e-3 - 1e-9) + 1:,}"  # the oracle's count
    assert_one_line_error(cli("plan", str(long)), "scenario's durations (total 1e+12 s) at the default --dt 0.001 s", samples)
    assert_one_line_error(cli("plan", str(long), "--dt", "0.001"), "--dt 0.001 s over 1e+12 s", samples)
    assert_one_line_error(cli("animate", str(long), "--out", str(tmp_path / "a.gif")), "scenario's durations", "2000 s in total")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]


def test_scenario_robot_none_order_and_pipes(cli, tmp_path):
    """``robot = "none"`` in a file is what ``--robot none`` is; ``order = 3.0`` is refused like
    3.5 (integers only); a scenario read from a pipe (``<(...)``) plans."""
    none = tmp_path / "none.toml"
    none.write_text(_task3_text(**{'robot = "two_link"': 'robot = "none"'}))
    by_file, by_option = cli("plan", str(none)), cli("plan", "report-task3", "--robot", "none")
    assert by_file.code == by_option.code == 0 and "point end-effector" in by_file.out
    assert by_file.out.splitlines()[1:] == by_option.out.splitlines()[1:]
    for order in ("3.0", "3.5"):
        path = tmp_path / "order.toml"
        path.write_text(_task3_text(**{"order = 3": f"order = {order}"}))
        assert_one_line_error(cli("plan", str(path)), "order must be an odd integer", "integers only", order)
    read, write = os.pipe()
    os.write(write, _task3_text().encode())
    os.close(write)
    try:
        piped = cli("plan", f"/dev/fd/{read}")
    finally:
        os.close(read)
    assert piped.code == 0, piped.err
    assert piped.out.splitlines()[1:] == cli("plan", "report-task3").out.splitlines()[1:]


README = Path(__file__).resolve().parents[2] / "README.md"


def _fenced_blocks(text: str) -> list[str]:
    return text.split("```")[1::2]


def test_readme_examples_write_only_where_they_are_run(tmp_path):
    """Issue 23: no README command writes into the package (urdf/ is the package's data) or the
    repository's pictures; the make-urdf example run from another folder writes there."""
    text = README.read_text(encoding="utf-8")
    commands = [line for block in _fenced_blocks(text) for line in block.splitlines() if "arm-plan" in line]
    blocks = [block for block in _fenced_blocks(text) if "arm-plan " in block]  # continuation lines included
    words = [block.replace("[", " ").replace("]", " ").split() for block in blocks]
    options = ("--out", "--plot", "--csv", "--html", "--out-dir")
    outputs = [word for line in words for option, word in itertools.pairwise(line) if option in options]
    assert len(outputs) >= 8, outputs
    assert [o for o in outputs if o.startswith(("urdf/", "docs/", "src/")) or "/img/" in o] == []
    line = next(line for line in commands if line.startswith("arm-plan make-urdf"))
    args = [word for word in line.split("#")[0].split()[1:] if not word.startswith("[") and not word.endswith("]")]
    result = run_process(*args, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm_7_5.urdf"]


def _signal_after_import(argv: list[str], module: str, signum: int, folder: Path) -> None:
    """Run ``argv`` with ``-X importtime`` in its own process group in ``folder``, send ``signum``
    to the group once ``module`` has loaded (synchronised on Python's own line, never on time),
    then: exit 130, the one line ``error: interrupted`` (import-time lines left out), no stdout,
    nothing left in ``folder``."""
    process = subprocess.Popen(
        [argv[0], "-X", "importtime", *argv[1:]],
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        lines: list[str] = []
        while not lines or lines[-1].rsplit("|", 1)[-1].strip() != module:
            line = process.stderr.readline()
            assert line, ("the process ended first", lines[-5:])
            lines.append(line)
        os.killpg(process.pid, signum)
        out, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    rest = [line for line in err.splitlines() if not line.startswith("import time:")]
    assert process.returncode == 130, (process.returncode, rest)
    assert rest == ["error: interrupted"] and out == ""
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("after", ["arm_plan.cli.parser", "arm_plan.cli.commands", "numpy", "pinocchio", "arm_plan.planner"])
def test_ctrl_c_while_modules_load_is_one_line_exit_130(after, signal_name, tmp_path):
    """Issue 18 item 12: a Ctrl-C in the first fraction of a second (the modules still loading)
    is 'error: interrupted', exit 130, not a traceback. Synchronised on Python's own -X importtime
    lines (the module named has loaded), never on time; those lines are left out of the check."""
    import signal

    from conftest import interactive_cli

    _signal_after_import(interactive_cli("plan", "--out", str(tmp_path / "p.json")), after, getattr(signal, signal_name), tmp_path)


def test_a_huge_sample_count_is_written_short(cli):
    """``--dt 1e-300`` wrote the count in full: a 502-character line of 301 digits with commas."""
    result = cli("plan", "--dt", "1e-300")
    assert_one_line_error(result, "--dt 1e-300 s over 8 s makes 8e+300 samples", "more than the limit 2,000,000")
    assert len(result.err) < 160, result.err
    assert_one_line_error(cli("plan", "--dt", "1e-10"), "makes 80,000,000,001 samples")  # exact below 1e21


def test_a_closed_stdout_is_not_a_traceback(tmp_path):
    """``arm-plan plan --out p.json >&-``: sys.stdout was None, the summary an AttributeError
    traceback (exit 1). Now the closed descriptors are opened on /dev/null first: exit 0, the
    plan file written, and nothing of the summary lands in it (descriptor 1 is not reused)."""
    out = tmp_path / "p.json"
    result = subprocess.run(
        [sys.executable, "-m", "arm_plan.cli", "plan", "--out", str(out)],
        capture_output=False,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        timeout=300,
        preexec_fn=lambda: os.close(1),
    )
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    assert out.read_text().startswith("{") and "plan: Report Task 3" not in out.read_text()
    bad = subprocess.run(
        [sys.executable, "-m", "arm_plan.cli", "plan", "no-such-scenario"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=tmp_path,
        timeout=300,
        preexec_fn=lambda: os.close(2),
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]


def test_sigterm_while_animate_renders_is_one_line_exit_130(tmp_path):
    """README: exit 130 for Ctrl-C or SIGTERM. SIGTERM during ``animate``'s rendering killed it
    (exit 143, no line). Synchronised on the -X importtime line of tqdm, which render_gif imports
    just before its frame loop; nothing is left (the GIF is rendered in memory)."""
    import signal

    from conftest import interactive_cli

    _signal_after_import(interactive_cli("animate", "--out", str(tmp_path / "a.gif"), "--fps", "25"), "tqdm", signal.SIGTERM, tmp_path)


# ---------------------------------------------------------------------------------------------
# make-urdf --lengths (issue 19)


def test_make_urdf_lengths_writes_the_serial_writers_file(tmp_path, cli):
    from arm_plan.robot.urdf_writer import serial_urdf_xml

    out = tmp_path / "snake-arm.urdf"
    options = ("--radius", "0.05", "--mass", "2", "--inertia", "cylinder", "--velocity-limit", "3", "--effort-limit", "50")
    result = cli("make-urdf", "--lengths", "7,6,5,0.25", *options, "--out", str(out))
    assert result.code == 0, result.err
    expected = serial_urdf_xml(
        (7.0, 6.0, 5.0, 0.25), 0.05, name="snake_arm", mass=2.0, inertia="cylinder", velocity_limit=3.0, effort_limit=50.0
    )
    assert out.read_bytes() == expected
    assert (
        result.out
        == f"wrote {out}: 4 links of 7, 6, 5, 0.25 m, capsule radii (0.05, 0.05, 0.05, 0.05) m, masses 2, 2, 2, 2 kg (cylinder inertia)\n"
    )
    two = tmp_path / "two.urdf"
    assert cli("make-urdf", "--lengths", " 7, 5", "--out", str(two)).code == 0  # spaces around the numbers are fine
    assert two.read_bytes() == serial_urdf_xml((7.0, 5.0), name="two")
    pair = tmp_path / "pair.urdf"
    result = cli("make-urdf", "--l1", "7", "--l2", "5", "--out", str(pair))
    assert (
        result.code == 0 and result.out == f"wrote {pair}: L1 = 7 m, L2 = 5 m, capsule radii (0.0, 0.0) m, masses 1, 1 kg (rod inertia)\n"
    )
    assert pair.read_bytes() == serial_urdf_xml((7.0, 5.0), name="pair")


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (("--lengths", "7,6,5", "--l1", "7"), ("--lengths excludes --l1",)),
        (("--lengths", "7,6", "--l1", "7", "--l2", "6"), ("--lengths excludes --l1 and --l2",)),
        (("--l2", "7"), ("--l2 needs --l1",)),
        ((), ("needs the link lengths", "--lengths", "--l1 and --l2")),
        (("--lengths", "7"), ("--lengths gives 1 link length:", "2 to 8 links")),
        (("--lengths", "1,1,1,1,1,1,1,1,1"), ("--lengths gives 9 link lengths", "2 to 8 links")),
        (("--lengths", "7,0,5"), ("--lengths value 2 (link2)", "[1e-06, 1e+06] metres", "got 0.0")),
        (("--lengths=-7,6",), ("--lengths value 1 (link1)", "got -7.0")),
        (("--lengths", "7,6,nan"), ("--lengths value 3 (link3)", "nan")),
        (("--lengths", "7,inf"), ("--lengths value 2 (link2)", "inf")),
        (("--lengths", "7,6,1e7"), ("--lengths value 3 (link3)", "10000000.0")),
        (("--lengths", "7,6,1e-7"), ("--lengths value 3 (link3)", "1e-07")),
        (("--lengths", "7,six,5"), ("--lengths", "'six'", "separated by commas")),
        (
            ("--lengths", "7,,5"),
            (
                "--lengths",
                "''",
            ),
        ),
        (("--lengths", "1e6,1,1", "--mass", "1e300"), ("--mass and --lengths", "link1", "infinite inertia")),
        (("--lengths", "1,1,1", "--radius", "1", "--density", "1e308"), ("--density", "mass of inf kg")),
        (("--lengths", "1,1,1", "--density", "2700"), ("--density", "--radius > 0")),
        (("--lengths", "1,1,1", "--radius", "-0.1"), ("--radius", "-0.1")),
        (("--lengths", "1,1,1", "--velocity-limit", "0"), ("--velocity-limit",)),
        (("--lengths", "1,1,1", "--effort-limit", "nan"), ("--effort-limit",)),
        (("--lengths", "1,1,1", "--mass", "1", "--density", "2"), ("--density",)),
    ],
)
def test_make_urdf_lengths_refusals(tmp_path, cli, args, fragments):
    """Each bad call: exit 2, one line naming the option and value, nothing written."""
    assert_one_line_error(cli("make-urdf", *args, "--out", str(tmp_path / "arm.urdf")), *fragments)
    assert list(tmp_path.iterdir()) == []


def test_clearance_of_a_scenario_for_a_chain_says_to_plan_it(cli, tmp_path):
    """Review 19: ``clearance SCENARIO --robot three_link`` said "an arm of 3 joints needs the free
    directions of links 3..3 (radians)", an API argument no command line can give."""
    out = tmp_path / "c.csv"
    result = cli("clearance", "report-task3", "--robot", "three_link", "--csv", str(out))
    assert_one_line_error(result, "clearance of the waypoints as given", "3-joint arm", "clearance --plan")
    assert not out.exists()
