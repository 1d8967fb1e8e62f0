"""Figures, the GIF, the meshcat page in a real browser, and what planning does not import."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from arm_plan import Arm, load_scenario, plan

from conftest import TerminalProcess, assert_one_line_error, interactive_cli


@pytest.fixture(scope="module")
def task3_plan():
    return plan(load_scenario("report-task3"), Arm("two_link"))


def _meshcat_servers() -> list[int]:
    """meshcat server processes started by this test process (its children), by pid."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes()
                status = (entry / "status").read_text()
            except OSError:
                continue
            parent = next((int(line.split()[1]) for line in status.splitlines() if line.startswith("PPid:")), -1)
            if parent == os.getpid() and (b"meshcat-server" in command or b"meshcat.servers" in command):
                pids.append(int(entry.name))
    return pids


def test_plot_writes_non_trivial_pngs(cli, tmp_path):
    result = cli("plot", "--out-dir", str(tmp_path / "fig"))
    assert result.code == 0, result.err
    names = {p.name for p in (tmp_path / "fig").iterdir()}
    assert names == {"positions.png", "velocities.png", "path.png", "clearance.png", "joints.png", "joint_limits.png"}
    for name in names:
        pixels = np.asarray(Image.open(tmp_path / "fig" / name).convert("RGB"), dtype=float)
        assert pixels.shape[0] > 300 and pixels.std() > 10, name
    path = np.asarray(Image.open(tmp_path / "fig" / "path.png").convert("RGB"), dtype=int)
    reddish = (path[..., 0] > 200) & (path[..., 1] < 200) & (path[..., 2] < 200) & (path[..., 0] - path[..., 1] > 40)
    assert reddish.sum() > 2000  # the obstacle is drawn


def test_plot_for_a_point(cli, tmp_path):
    assert cli("plot", "report-task2", "--out-dir", str(tmp_path)).code == 0
    assert not (tmp_path / "joints.png").exists() and (tmp_path / "path.png").exists()


def test_gif_has_the_expected_number_of_frames(cli, tmp_path):
    out = tmp_path / "arm.gif"
    result = cli("animate", "--out", str(out), "--fps", "4")
    assert result.code == 0, result.err
    gif = Image.open(out)
    assert gif.n_frames == 8 * 4 + 1  # 0 s to 8 s every 0.25 s
    assert result.err == ""  # stderr is not a terminal here: no progress bar (tqdm's disable=None)
    gif.seek(0)
    first = np.asarray(gif.convert("RGB"), dtype=float)
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB"), dtype=float)
    assert first.std() > 10 and np.abs(last - first).mean() > 0.5  # the arm moved
    assert oct(out.stat().st_mode & 0o777) != oct(0o600)


@pytest.mark.parametrize("fps", ["0", "1e-9", "0.001", "0.0015258", "100.5", "nan", "inf"])
def test_animate_rejects_bad_fps(cli, tmp_path, fps):
    """Issue 23 item 3: below 100/65535 fps a GIF frame delay (16 bits of 1/100 s) overflows."""
    assert 100 / 65535 > 0.0015258  # the oracle of the limit
    assert_one_line_error(cli("animate", "--out", str(tmp_path / "a.gif"), "--fps", fps), "--fps", "[0.0015259, 100]")
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_in_animate_leaves_one_line_on_a_terminal(tmp_path):
    """Issue 23 item 19: with stderr a terminal the progress bar shows; Ctrl-C while it runs (sent
    once the bar is up: synchronised on what the process prints) leaves exactly
    'error: interrupted' on the screen, exit 130, no GIF."""
    import signal

    terminal = TerminalProcess("animate", "--fps", "50", "--out", str(tmp_path / "a.gif"), cwd=tmp_path)
    try:
        terminal.wait_for(lambda seen: b"frame/s" in seen or b"s/frame" in seen)  # tqdm's bar is up
        os.killpg(terminal.process.pid, signal.SIGINT)
        code, out, lines = terminal.finish()
    finally:
        terminal.kill()
    assert code == 130 and out == "", (code, out, terminal.seen)
    assert lines == ["error: interrupted"], terminal.seen
    assert list(tmp_path.iterdir()) == []


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _screenshot(browser: str, html: Path, shot: Path) -> np.ndarray:
    command = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--enable-unsafe-swiftshader",
        f"--user-data-dir={tempfile.mkdtemp()}",
        f"--screenshot={shot}",
        "--window-size=800,600",
        "--virtual-time-budget=5000",
        html.resolve().as_uri(),
    ]
    subprocess.run(command, capture_output=True, timeout=120)
    return np.asarray(Image.open(shot).convert("RGB"), dtype=int)


def test_html_page_is_a_top_view_framed_on_the_scene(cli, tmp_path):
    """The page's camera looks straight down, x to the right and y up, with every obstacle in view:
    the red blobs' centres must map to the obstacles' centres by one scale and one shift (no
    rotation, no mirror, no stretch), and no blob may touch the image border."""
    from scipy import ndimage

    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing under CI: .ci/run should install it")
        pytest.skip("chromium is not installed")
    before = set(_meshcat_servers())
    html = tmp_path / "scene.html"
    result = cli("show", "three-obstacles-arm", "--html", str(html))
    assert result.code == 0, result.err
    assert set(_meshcat_servers()) - before == set()  # the server was stopped
    text = html.read_text()
    assert "<html" in text.lower() and 'src="http' not in text  # self-contained: no external scripts
    pixels = _screenshot(browser, html, tmp_path / "shot.png")
    assert pixels.std() > 10  # not blank
    r, g, b = (pixels[..., k] for k in range(3))
    red = (r > 90) & (r > 2.5 * g) & (r > 2.5 * b)  # the obstacles' colour, under Lambert shading
    labels, count = ndimage.label(red)
    sizes = ndimage.sum(red, labels, range(1, count + 1))
    blobs = [k + 1 for k in np.argsort(sizes)[::-1][:3] if sizes[k] > 200]
    obstacles = load_scenario("three-obstacles-arm").obstacles
    assert len(blobs) == len(obstacles) == 3, sizes
    centres = np.array([ndimage.center_of_mass(red, labels, k) for k in blobs])  # (row, column)
    for k in blobs:
        rows, cols = np.nonzero(labels == k)
        assert rows.min() > 0 and cols.min() > 0 and rows.max() < red.shape[0] - 1 and cols.max() < red.shape[1] - 1
    world = np.array([o.center for o in obstacles])
    # Match blobs to obstacles by the order of their x then fit column = c0 + sx x, row = r0 - sy y.
    order_px, order_world = np.argsort(centres[:, 1]), np.argsort(world[:, 0])
    cols, rows = centres[order_px, 1], centres[order_px, 0]
    x, y = world[order_world, 0], world[order_world, 1]
    sx, c0 = np.polyfit(x, cols, 1)
    sy, r0 = np.polyfit(y, rows, 1)
    assert sx > 5 and -sy > 5, (sx, sy)  # x to the right, y up (rows grow downwards)
    assert abs(sx + sy) < 0.1 * sx, (sx, sy)  # the same scale on both axes: straight down, not oblique
    np.testing.assert_allclose(cols, c0 + sx * x, atol=0.15 * sx)  # within 0.15 m of the fitted spot
    np.testing.assert_allclose(rows, r0 + sy * y, atol=0.15 * sx)
    # Every waypoint of the path lands inside the picture too.
    waypoints = np.array(load_scenario("three-obstacles-arm").positions)
    u, v = c0 + sx * waypoints[:, 0], r0 + sy * waypoints[:, 1]
    assert np.all((u > 0) & (u < red.shape[1]) & (v > 0) & (v < red.shape[0])), (u, v)


def test_an_html_page_leaves_no_server(task3_plan, tmp_path):
    """``show --html`` starts a meshcat server (a child of this process) and stops it: none is
    left once the page is written (replaces a test that passed whenever it ran first)."""
    from arm_plan.viz.meshcat_view import show_plan

    assert _meshcat_servers() == []
    page = show_plan(task3_plan, html=tmp_path / "scene.html")
    assert page is not None and page.read_bytes().lstrip().startswith(b"<!DOCTYPE html>")
    assert _meshcat_servers() == []


def test_plan_imports_neither_matplotlib_nor_meshcat(tmp_path):
    # numpy.ma (10-30 ms: NumPy 2's np.unique imports it), json and difflib are not needed either.
    code = (
        "import sys; from arm_plan.cli.commands import main; code = main(['plan']); "
        "print(code, *(name in sys.modules for name in ('matplotlib', 'meshcat', 'numpy.ma', 'json', 'difflib')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "0 False False False False False", out.stdout + out.stderr


def test_plot_never_loads_pyplot_or_a_gui_backend(tmp_path):
    code = "import sys; from arm_plan.cli.commands import main; main(['plot', '--out-dir', 'f']); print('matplotlib.pyplot' in sys.modules)"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120, env=env)
    assert out.stdout.strip().splitlines()[-1] == "False", out.stdout + out.stderr


def _gif_delays(data: bytes) -> list[int]:
    """Frame delays in 1/100 s read from the GIF's Graphic Control Extensions (GIF89a spec)."""
    assert data[:6] in (b"GIF87a", b"GIF89a")
    flags = data[10]
    i = 13 + (3 * 2 ** ((flags & 7) + 1) if flags & 0x80 else 0)
    delays = []
    while data[i] != 0x3B:  # trailer
        if data[i] == 0x21:  # extension: label, then sub-blocks
            if data[i + 1] == 0xF9:
                delays.append(data[i + 4] | data[i + 5] << 8)
            i += 2
        elif data[i] == 0x2C:  # image descriptor, optional local colour table, LZW code size
            local = data[i + 9]
            i += 10 + (3 * 2 ** ((local & 7) + 1) if local & 0x80 else 0) + 1
        else:
            raise AssertionError(f"unexpected GIF block 0x{data[i]:02x} at byte {i}")
        while data[i]:  # sub-blocks up to the terminator
            i += data[i] + 1
        i += 1
    return delays


@pytest.mark.parametrize(("fps", "delay", "frames"), [(60.0, 2, 51), (30.0, 3, 35), (4.0, 25, 5)])
def test_gif_frame_delays_are_whole_hundredths_that_browsers_honour(fps, delay, frames):
    from arm_plan.scenario import Scenario, Waypoint
    from arm_plan.viz.animation import render_gif

    one_second = plan(Scenario(waypoints=(Waypoint((0.0, 0.0)), Waypoint((1.0, 1.0))), durations=(1.0,)))
    delays = _gif_delays(render_gif(one_second, fps, progress=None))
    # 1 s at 100/delay fps: frames at 0, delay/100, 2 delay/100, ... and the end.
    assert len(delays) == frames and set(delays) == {delay}, delays


def test_plot_without_obstacles_makes_no_clearance_figure_and_no_warning():
    import warnings

    from arm_plan.viz.plots import render_figures

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a matplotlib warning would fail here
        figures = render_figures(plan(load_scenario("report-task1")))
    assert sorted(figures) == ["path.png", "positions.png", "velocities.png"]


def _marked(mark: str) -> list:
    """Every live process whose environment carries ``ARM_PLAN_TEST_MARK=mark``: arm-plan and
    whatever it started, wherever it was reparented (a server in its own session included)."""
    psutil = pytest.importorskip("psutil")
    found = []
    for process in psutil.process_iter():
        try:
            if process.environ().get("ARM_PLAN_TEST_MARK") == mark and process.status() != psutil.STATUS_ZOMBIE:
                found.append(process)
        except psutil.Error:
            continue
    return found


#: What ``show`` prints as it goes: the test sends its signal after the n-th line.
SHOW_STAGES = ("starting the meshcat server", "meshcat server at", "meshcat at")


@pytest.mark.parametrize(
    ("stage", "how"),
    [(1, "SIGINT"), (2, "SIGINT"), (3, "SIGINT"), (3, "SIGTERM"), (2, "SIGKILL"), (3, "SIGKILL")],
)
def test_one_signal_at_any_moment_of_show_stops_everything(stage, how, tmp_path):
    """Issue 23 items 17-18: one Ctrl-C (to the process group, as a terminal sends it) as the
    server starts, while the scene is built, or while serving: exit 130, one line
    'error: interrupted', no process left; SIGKILL of arm-plan alone: its server dies with it.
    Synchronised on the lines ``show`` prints (never on time)."""
    import signal
    import uuid

    psutil = pytest.importorskip("psutil")
    mark = uuid.uuid4().hex
    process = subprocess.Popen(
        interactive_cli("show", "report-task2"),
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "ARM_PLAN_TEST_MARK": mark},
    )
    try:
        for expected in SHOW_STAGES[:stage]:
            line = process.stdout.readline()
            assert line.startswith(expected), (line, process.stderr.read() if not line else "")
        family = _marked(mark)
        if stage >= 2:
            assert any(b"meshcat.servers.zmqserver" in " ".join(p.cmdline()).encode() for p in family), family
        if how == "SIGKILL":
            process.kill()  # arm-plan alone, not its group: nothing of it can clean up
        else:
            os.killpg(process.pid, getattr(signal, how))
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        _, alive = psutil.wait_procs(_marked(mark), timeout=20)
        for left in alive:  # never leave one behind, even when the test fails
            left.kill()
    assert alive == [], "a process outlived arm-plan"
    if how == "SIGKILL":
        assert process.returncode == -signal.SIGKILL
        return
    assert process.returncode == 130, (process.returncode, out, err)
    assert err == "error: interrupted\n", err
    assert out == "" and tmp_path.exists() and list(tmp_path.iterdir()) == []


def test_animate_says_when_it_rounds_the_frame_rate(cli, tmp_path):
    short = tmp_path / "short.toml"
    short.write_text("durations = [1.0]\n[[waypoints]]\nposition = [0.0, 0.0]\n[[waypoints]]\nposition = [1.0, 1.0]\n")
    result = cli("animate", str(short), "--out", str(tmp_path / "a.gif"), "--fps", "60")
    assert result.code == 0, result.err
    assert "at 50 fps (--fps 60 -> 50" in result.out
    assert Image.open(tmp_path / "a.gif").n_frames == 51  # 1 s at 50 fps, both ends
    result = cli("animate", str(short), "--out", str(tmp_path / "b.gif"), "--fps", "25")
    assert result.out.strip().endswith("at 25 fps")  # nothing rounded, nothing said
