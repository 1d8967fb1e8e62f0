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
from arm_plan.viz.meshcat_view import OBSTACLE_RGB

from conftest import assert_one_line_error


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
    assert "33/33" in result.err  # the progress bar reached the end
    gif.seek(0)
    first = np.asarray(gif.convert("RGB"), dtype=float)
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB"), dtype=float)
    assert first.std() > 10 and np.abs(last - first).mean() > 0.5  # the arm moved
    assert oct(out.stat().st_mode & 0o777) != oct(0o600)


def test_animate_rejects_bad_fps(cli, tmp_path):
    assert_one_line_error(cli("animate", "--out", str(tmp_path / "a.gif"), "--fps", "0"), "--fps")
    assert not (tmp_path / "a.gif").exists()


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_html_page_renders_in_headless_chromium(cli, tmp_path):
    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing under CI: .ci/run should install it")
        pytest.skip("chromium is not installed")
    before = set(_meshcat_servers())
    html = tmp_path / "scene.html"
    result = cli("show", "--html", str(html))
    assert result.code == 0, result.err
    assert set(_meshcat_servers()) - before == set()  # the server was stopped
    text = html.read_text()
    assert "<html" in text.lower() and "src=\"http" not in text  # self-contained: no external scripts
    shot = tmp_path / "shot.png"
    command = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               "--enable-unsafe-swiftshader", f"--user-data-dir={tempfile.mkdtemp()}", f"--screenshot={shot}",
               "--window-size=800,600", "--virtual-time-budget=5000", html.resolve().as_uri()]
    subprocess.run(command, capture_output=True, timeout=120)
    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=int)
    assert pixels.std() > 10  # not blank
    r, g, b = (pixels[..., k] for k in range(3))
    red = (r > 90) & (r > 2.5 * g) & (r > 2.5 * b)  # the obstacles' colour, under Lambert shading
    assert red.sum() > 500, red.sum()
    assert OBSTACLE_RGB[0] > 2.5 * OBSTACLE_RGB[1]


def test_no_meshcat_server_is_left_behind():
    assert _meshcat_servers() == []


def test_plan_imports_neither_matplotlib_nor_meshcat(tmp_path):
    code = ("import sys; from arm_plan.cli import main; code = main(['plan']); "
            "print(code, 'matplotlib' in sys.modules, 'meshcat' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "0 False False", out.stdout + out.stderr


def test_plot_never_loads_pyplot_or_a_gui_backend(tmp_path):
    code = ("import sys; from arm_plan.cli import main; main(['plot', '--out-dir', 'f']); "
            "print('matplotlib.pyplot' in sys.modules)")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120, env=env)
    assert out.stdout.strip().splitlines()[-1] == "False", out.stdout + out.stderr
