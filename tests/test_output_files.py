"""Output paths: checked before any work, one-line errors, all or nothing, devices and FIFOs
written through, symlinks followed, '-' for stdout, sample limits."""

from __future__ import annotations

import io
import json
import os
import select
import stat
import threading
from pathlib import Path

import numpy as np
import pytest

from arm_plan.output_files import Output, OutputError, check_outputs, write_outputs

from conftest import assert_one_line_error


def _listing(folder: Path) -> dict[str, bytes | None]:
    """Every entry under ``folder`` with its bytes (None for anything but a regular file)."""
    out: dict[str, bytes | None] = {}
    for path in sorted(folder.rglob("*")):
        out[str(path.relative_to(folder))] = path.read_bytes() if path.is_file() and not path.is_symlink() else None
    return out


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file.txt").write_text("keep me\n")
    (tmp_path / "folder").mkdir()
    return tmp_path


BAD_PATHS = [
    (("plan", "--out", "."), "--out"),
    (("plan", "--out", "folder/"), "--out"),
    (("animate", "--out", "folder"), "--out"),
    (("show", "--html", "folder"), "--html"),
    (("traj", "--out", "folder"), "--out"),
    (("clearance", "--csv", "folder"), "--csv"),
    (("plot", "--out-dir", "a_file.txt"), "--out-dir"),
    (("plot", "--out-dir", "a_file.txt/figures"), "--out-dir"),
    (("plan", "--out", "a_file.txt/plan.json"), "--out"),  # the parent is a file
    (("plan", "--out", "/proc/arm-plan-test.json"), "--out"),  # a folder even root cannot create files in
    (("make-urdf", "--l1", "1", "--l2", "1", "--out", "folder"), "--out"),
    (("plan", "--out", "x.json", "--csv", "x.json"), "same file"),
    (("plan", "--out", "-", "--csv", "-"), "same file"),
    (("plan", "--out", "ok.json", "--csv", "missing/c.csv"), "--csv"),
    (("animate", "--out", "-"), "standard output"),
]


@pytest.mark.parametrize(("args", "fragment"), BAD_PATHS)
def test_bad_output_paths_are_refused_before_any_work(cli, here, args, fragment):
    before = _listing(here)
    result = cli(*args)
    assert_one_line_error(result, fragment)
    assert _listing(here) == before  # nothing written, nothing touched
    assert "frames [" not in result.err and result.out == ""  # failed before planning or rendering


def test_a_symlink_to_the_same_file_is_the_same_output(cli, here):
    (here / "link.json").symlink_to(here / "x.json")
    assert_one_line_error(cli("plan", "--out", "x.json", "--csv", "link.json"), "same file")
    assert not (here / "x.json").exists()


def test_symlinks_are_followed_and_kept(cli, here):
    (here / "target.json").write_text("old\n")
    (here / "link.json").symlink_to("target.json")
    assert cli("traj", "--out", "link.json").code == 0
    assert (here / "link.json").is_symlink()
    assert json.loads((here / "target.json").read_text())["kind"] == "trajectory"


def test_permissions_are_normal_and_kept(cli, here):
    assert cli("traj", "--out", "new.json").code == 0
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE((here / "new.json").stat().st_mode) == 0o666 & ~umask
    (here / "old.json").write_text("{}")
    os.chmod(here / "old.json", 0o640)
    assert cli("traj", "--out", "old.json").code == 0
    assert stat.S_IMODE((here / "old.json").stat().st_mode) == 0o640


def _device(path: Path, rdev: int) -> None:
    """A character device node in a temporary folder; skips where creating one is not allowed
    (not root, or no CAP_MKNOD: a newcomer's machine, many containers)."""
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, rdev)
    except PermissionError:
        pytest.skip("creating a device node needs CAP_MKNOD (run as root to test devices)")


def _null_device(path: Path) -> None:
    _device(path, os.stat("/dev/null").st_rdev)


def test_devices_are_written_through_and_stay_devices(cli, here):
    _null_device(here / "null")
    _null_device(here / "null2")
    result = cli("plan", "--out", "null", "--csv", str(here / "null2"))
    assert result.code == 0, result.err
    for name in ("null", "null2"):
        info = (here / name).lstat()
        assert stat.S_ISCHR(info.st_mode) and info.st_rdev == os.stat("/dev/null").st_rdev, name
    assert sorted(p.name for p in here.iterdir()) == ["a_file.txt", "folder", "null", "null2"]  # no temporary left


def _fifo_reader(fifo: Path) -> tuple[threading.Thread, list[bytes]]:
    """A reader of ``fifo`` that exists before this returns (its end is open, without blocking),
    and reads everything the first writer writes; the joined bytes land in the list."""
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    received: list[bytes] = []

    def read() -> None:
        chunks = []
        try:
            while True:
                select.select([fd], [], [])  # Linux: no end-of-file before a first writer has come
                try:
                    chunk = os.read(fd, 1 << 16)
                except BlockingIOError:
                    continue
                if not chunk:
                    break
                chunks.append(chunk)
        finally:
            os.close(fd)
            received.append(b"".join(chunks))

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    return thread, received


def test_a_fifo_is_written_through_and_stays_a_fifo(cli, here):
    fifo = here / "pipe.json"
    os.mkfifo(fifo)
    reader, received = _fifo_reader(fifo)
    result = cli("traj", "--out", str(fifo))
    reader.join(timeout=60)
    assert result.code == 0, result.err
    assert json.loads(received[0])["kind"] == "trajectory"
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def test_make_urdf_writes_through_a_device_and_a_fifo(cli, here):
    # The URDF is verified before it lands; the summary must not read the target back (a device
    # reads as empty, a FIFO would block or give nothing): exit 0, the target stays what it was.
    fifo = here / "arm.urdf"
    os.mkfifo(fifo)
    reader, received = _fifo_reader(fifo)
    result = cli("make-urdf", "--l1", "7", "--l2", "5", "--out", str(fifo))
    reader.join(timeout=60)
    assert result.code == 0, result.err
    assert b"<robot" in received[0] and stat.S_ISFIFO(fifo.lstat().st_mode)
    assert "L1 = 7 m, L2 = 5 m" in result.out
    _null_device(here / "null")
    result = cli("make-urdf", "--l1", "7", "--l2", "5", "--out", "null")
    assert result.code == 0, result.err
    assert stat.S_ISCHR((here / "null").lstat().st_mode)


def test_a_failing_device_leaves_no_other_output(cli, here):
    # A character device like /dev/full (1, 7): every write fails with ENOSPC. The JSON, staged
    # first, must not be renamed into place when the CSV fails.
    _device(here / "full", os.makedev(1, 7))
    result = cli("plan", "--out", "ok.json", "--csv", "full")
    assert_one_line_error(result, "--csv", "full")
    assert not (here / "ok.json").exists()
    assert stat.S_ISCHR((here / "full").lstat().st_mode)
    assert sorted(p.name for p in here.iterdir()) == ["a_file.txt", "folder", "full"]


def test_a_fifo_without_a_reader_is_refused_without_hanging(cli, here):
    """Issue 18 item 12: a FIFO is opened without blocking; nobody reading is one line, exit 2,
    and no other output is left (the JSON is staged, never renamed into place)."""
    fifo = here / "pipe.csv"
    os.mkfifo(fifo)
    result = cli("plan", "--out", "ok.json", "--csv", str(fifo))
    assert_one_line_error(result, "--csv", "no process is reading", "start the reader first")
    assert sorted(p.name for p in here.iterdir()) == ["a_file.txt", "folder", "pipe.csv"]
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def test_dev_full_is_refused_before_any_work(cli, here):
    """Issue 23 item 9: /dev/full refuses every write; that is known before rendering, so
    ``animate`` says so at once: one line, no progress, nothing rendered or written."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    for args in (("animate", "--out", "/dev/full"), ("plan", "--out", "ok.json", "--csv", "/dev/full")):
        result = cli(*args)
        assert_one_line_error(result, "/dev/full", "refuses every write")
        assert result.out == ""
    assert sorted(p.name for p in here.iterdir()) == ["a_file.txt", "folder"]


@pytest.mark.parametrize(
    ("path", "fragment"),
    [("n" * 300 + ".json", "a file name of 305 bytes is over the limit 255"), ("d/" * 2100 + "p.json", "over the limit 4,095")],
)
def test_too_long_names_and_paths_are_one_line(cli, here, path, fragment):
    """Issue 23 items 7-8: a 300-character file name, a path over 4096 bytes: one line naming the
    limit (os.pathconf's), no traceback, nothing written."""
    assert os.pathconf(here, "PC_NAME_MAX") == 255 and os.pathconf(here, "PC_PATH_MAX") == 4096  # the oracle's limits
    before = _listing(here)
    assert_one_line_error(cli("plan", "--out", path), "--out", fragment)
    assert_one_line_error(cli("make-urdf", "--l1", "1", "--l2", "1", "--out", path), "--out", fragment)
    assert _listing(here) == before


def test_dash_is_stdout_for_json_and_csv(cli, here):
    result = cli("plan", "--out", "-")
    assert result.code == 0, result.err
    data = json.loads(result.out)  # stdout is the JSON alone; the summary went to stderr
    assert data["schema_version"] == 2 and "plan: Report Task 3" in result.err
    result = cli("plan", "report-task2", "--csv", "-")
    assert result.code == 0, result.err
    table = np.loadtxt(io.StringIO(result.out), delimiter=",", skiprows=1)
    # t,x,y,q1,q2,clearance_tip_0,min_clearance,dq1..tau2: a point robot's joint columns are nan
    assert table.shape[1] == 13 and np.all(np.isnan(table[:, 3:5])) and np.all(np.isnan(table[:, 7:]))
    assert not (here / "-").exists()


def test_write_outputs_is_all_or_nothing(tmp_path):
    good = Output("--out", str(tmp_path / "a.json"))
    bad = Output("--csv", str(tmp_path / "gone" / "c.csv"))
    with pytest.raises(OutputError, match="--csv"):
        write_outputs([(good, "{}"), (bad, "x")])
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OutputError, match="is a file, not a folder"):
        (tmp_path / "f").write_text("")
        check_outputs([Output("--plot", str(tmp_path / "f"), "folder")])


@pytest.mark.parametrize("args", [("plan", "--dt", "1e-7"), ("clearance", "--dt", "1e-7")])
def test_sample_counts_are_bounded(cli, here, args):
    result = cli(*args)
    assert_one_line_error(result, "--dt", "2,000,000")
    assert _listing(here) == {"a_file.txt": b"keep me\n", "folder": None}


def test_frame_counts_are_bounded(cli, here):
    long = here / "long.toml"
    long.write_text("durations = [1500.0]\n[[waypoints]]\nposition = [0.0, 0.0]\n[[waypoints]]\nposition = [1.0, 0.0]\n")
    assert_one_line_error(cli("animate", str(long), "--out", "a.gif", "--fps", "50"), "--fps", "10,000")
    assert not (here / "a.gif").exists()


def test_dev_stdout_is_written_through_pipe_or_file(tmp_path):
    import subprocess
    import sys

    piped = subprocess.run(
        [sys.executable, "-m", "arm_plan.cli", "traj", "--out", "/dev/stdout"], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert piped.returncode == 0, piped.stderr
    assert json.loads(piped.stdout)["kind"] == "trajectory" and "xtCoeff" in piped.stderr  # people's text on stderr
    target = tmp_path / "redirected.json"
    with open(target, "w") as stream:  # `arm-plan traj --out /dev/stdout > redirected.json`
        done = subprocess.run(
            [sys.executable, "-m", "arm_plan.cli", "traj", "--out", "/dev/stdout"],
            stdout=stream,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            timeout=120,
        )
    assert done.returncode == 0, done.stderr
    assert json.loads(target.read_text())["kind"] == "trajectory"


def test_a_reader_that_goes_away_is_not_an_error(tmp_path):
    import subprocess
    import sys

    # `arm-plan plan --csv - | head -1`: the CSV is larger than a pipe's buffer, the reader stops.
    process = subprocess.Popen(
        [sys.executable, "-m", "arm_plan.cli", "plan", "--csv", "-"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert process.stdout is not None
    assert process.stdout.readline().startswith(b"t,x,y,q1,q2,")
    process.stdout.close()
    _, err = process.communicate(timeout=120)
    assert process.returncode == 0, err
    assert b"Traceback" not in err and b"error:" not in err and b"Broken" not in err, err


def test_an_output_never_overwrites_an_input(cli, here):
    scenario = here / "s.toml"
    scenario.write_text("durations = [1.0]\n[[waypoints]]\nposition = [0.0, 0.0]\n[[waypoints]]\nposition = [1.0, 0.0]\n")
    before = _listing(here)
    assert_one_line_error(cli("plan", "s.toml", "--out", "s.toml"), "--out", "input SCENARIO")
    assert_one_line_error(cli("traj", "s.toml", "--out", str(scenario)), "input SCENARIO")
    assert _listing(here) == before
    assert cli("plan", "s.toml", "--out", "p.json").code == 0
    before = _listing(here)
    assert_one_line_error(cli("clearance", "--plan", "p.json", "--csv", "p.json"), "--csv", "input --plan")
    assert _listing(here) == before
