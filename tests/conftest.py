"""Shared test helpers: independent oracles that do not use coal or arm_plan's geometry.

Hypothesis runs deterministically by default: the profile ``deterministic`` (loaded here, before
any test module is imported) derandomizes every property test, keeps no example database and has
no deadline, so the README's test command gives the same result on every run and every machine.
``HYPOTHESIS_PROFILE=explore python -m pytest tests`` opts in to random examples, ten times as
many for tests that size their runs with :func:`max_examples`.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from arm_plan.cli.commands import main

#: Factor by which the ``explore`` profile multiplies :func:`max_examples`.
EXPLORE_FACTOR = 10

settings.register_profile("deterministic", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "deterministic")
if PROFILE not in ("deterministic", "explore"):
    raise pytest.UsageError(f"HYPOTHESIS_PROFILE={PROFILE!r}: use 'deterministic' (the default) or 'explore'")
settings.load_profile(PROFILE)


def _without_local_constants() -> None:
    """Hypothesis (6.13x and later) also draws "local" constants, harvested from the literals of
    every non-library module imported so far (``providers._get_local_constants``): derandomized
    examples then depend on test order and on the package's own code, and a threshold test can
    pass alone and fail in the full run. The deterministic profile draws from none of them."""
    try:
        from hypothesis.internal.conjecture import providers
    except ImportError:  # pragma: no cover - a Hypothesis without the harvest
        return
    if callable(getattr(providers, "_get_local_constants", None)) and hasattr(providers, "Constants"):
        empty = providers.Constants()
        providers._get_local_constants = lambda: empty  # type: ignore[attr-defined]


if PROFILE == "deterministic":
    _without_local_constants()


def max_examples(count: int) -> int:
    """``count`` examples by default, ``EXPLORE_FACTOR`` times as many under ``explore``.

    Use it in ``@settings(max_examples=max_examples(40), deadline=None)``: an explicit
    ``max_examples`` in ``@settings`` takes precedence over any profile's.
    """
    return count * EXPLORE_FACTOR if PROFILE == "explore" else count


def oracle_point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (n, 2) to segments a->b (n, 2), written independently of the package."""
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.sqrt(np.einsum("ij,ij->i", p - closest, p - closest))


def oracle_ik(points: np.ndarray, l1: float, l2: float, elbow: int) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip of a planar arm based at the origin (law of cosines, no arm_plan code)."""
    x, y = points[:, 0], points[:, 1]
    c2 = (x**2 + y**2 - l1**2 - l2**2) / (2 * l1 * l2)
    assert np.all(np.abs(c2) <= 1.0), "oracle: point out of reach"
    q2 = elbow * np.arccos(c2)
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    elbow_point = np.stack([l1 * np.cos(q1), l1 * np.sin(q1)], axis=1)
    return elbow_point, points


def oracle_arm_clearance(points, obstacles, l1, l2, elbow, radius=0.0) -> np.ndarray:
    """Smallest planar clearance of link1, link2 and the tip to every obstacle, per point."""
    points = np.asarray(points, dtype=float)
    base = np.zeros_like(points)
    elbow_point, tip = oracle_ik(points, l1, l2, elbow)
    out = np.full(points.shape[0], np.inf)
    for o in obstacles:
        c = np.broadcast_to(np.asarray(o.center, dtype=float), points.shape)
        d1 = oracle_point_segment(c, base, elbow_point) - o.radius - radius
        d2 = oracle_point_segment(c, elbow_point, tip) - o.radius - radius
        d3 = np.hypot(*(tip - c).T) - o.radius
        out = np.minimum(out, np.minimum(np.minimum(d1, d2), d3))
    return out


def oracle_point_clearance(points, obstacles) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    out = np.full(points.shape[0], np.inf)
    for o in obstacles:
        out = np.minimum(out, np.hypot(points[:, 0] - o.center[0], points[:, 1] - o.center[1]) - o.radius)
    return out


def dense_times(trajectory, dt: float = 1e-4) -> np.ndarray:
    return np.linspace(0.0, trajectory.duration, math.ceil(trajectory.duration / dt) + 1)


class CliResult:
    def __init__(self, code: int, out: str, err: str):
        self.code, self.out, self.err = code, out, err


@pytest.fixture
def cli(capsys):
    """Run arm-plan in-process: returns CliResult(code, stdout, stderr)."""

    def run(*args: str) -> CliResult:
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse --help / usage errors
            code = int(exc.code or 0)
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return run


def interactive_cli(*args: str) -> list[str]:
    """argv running ``arm-plan ARGS`` in a new Python as a terminal's foreground job would: with
    Ctrl-C (SIGINT) raising KeyboardInterrupt. A shell's background job - as a test run or CI may
    be - starts with SIGINT ignored, Python then keeps it ignored, and a Ctrl-C test would test
    nothing (or hang)."""
    code = (
        "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "sys.argv = ['arm-plan', *sys.argv[1:]]; runpy.run_module('arm_plan.cli', run_name='__main__')"
    )
    return [sys.executable, "-c", code, *args]


def run_process(*args: str, cwd: str | Path | None = None) -> subprocess.CompletedProcess:
    """Run arm-plan as a separate process (as a user would)."""
    return subprocess.run([sys.executable, "-m", "arm_plan.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def assert_one_line_error(result, *fragments: str, code: int = 2) -> None:
    """One line ``error: ...`` on stderr holding every fragment, no traceback, exit ``code``.

    ``code`` is 2 for bad input (the default) and 3 for a valid problem without a feasible plan.
    """
    assert result.code == code, (result.code, result.out, result.err)
    lines = result.err.strip().splitlines()
    assert len(lines) == 1, result.err
    assert lines[0].startswith("error: "), lines[0]
    assert "Traceback" not in result.err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


class TerminalProcess:
    """``arm-plan ARGS`` (as :func:`interactive_cli`) with stderr on a pseudo-terminal 100 columns
    wide, so that progress bars show; in a session of its own, so that a signal can go to its whole
    process group (as a terminal's Ctrl-C does). Tests synchronise on what it prints, never on time."""

    def __init__(self, *args: str, cwd: str | Path):
        import fcntl
        import pty
        import struct
        import termios

        self._leader, follower = pty.openpty()
        fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
        self.process = subprocess.Popen(
            interactive_cli(*args),
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=follower,
            start_new_session=True,
        )
        os.close(follower)
        self.seen = b""

    def wait_for(self, done) -> bytes:
        """Read stderr until ``done(bytes so far)`` holds; fails if the process ends first."""
        while not done(self.seen):
            try:
                chunk = os.read(self._leader, 4096)
            except OSError:  # EIO: the process closed the terminal
                chunk = b""
            assert chunk, f"the process ended first: {self.seen[-400:]!r}"
            self.seen += chunk
        return self.seen

    def finish(self, timeout: float = 120) -> tuple[int, str, list[str]]:
        """Wait for the end: (exit code, stdout, the lines a terminal shows of stderr)."""
        out, _ = self.process.communicate(timeout=timeout)
        while True:
            try:
                chunk = os.read(self._leader, 4096)
            except OSError:
                break
            if not chunk:
                break
            self.seen += chunk
        os.close(self._leader)
        return self.process.returncode, out.decode(), terminal_lines(self.seen)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


def terminal_lines(raw: bytes) -> list[str]:
    """What a terminal shows of ``raw``: per line, the text after its last carriage return, trailing
    blanks dropped, blank lines left out (a tqdm bar cleared by ``leave=False`` is blank)."""
    text = raw.decode("utf-8", "replace").replace("\r\n", "\n")
    shown = [line.rsplit("\r", 1)[-1].rstrip() for line in text.split("\n")]
    return [line for line in shown if line]
