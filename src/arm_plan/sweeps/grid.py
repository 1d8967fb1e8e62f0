"""Sweep grids: ``--vary KEY=START:STOP:COUNT`` axes, their product, and the scenario at a grid point.

A key names one number of a scenario (metres, seconds) or of the arm:

- ``obstacles[i].center.x``, ``obstacles[i].center.y``, ``obstacles[i].radius``
- ``waypoints[i].position.x``, ``waypoints[i].position.y``
- ``durations[i]``, ``margin``
- ``robot.l1``, ``robot.l2``, ``robot.radius``: an arm made like ``arm-plan make-urdf`` for every
  value; the keys not varied keep the scenario arm's L1, L2 and capsule radius.

An axis takes ``numpy.linspace(START, STOP, COUNT)`` (START > STOP runs downwards). The grid is the
product of the axes in the order given, the last one varying fastest (C order): grid point ``i``
has the values ``axis_k.values[j_k]`` with ``(j_0, j_1, ...) = numpy.unravel_index(i, shape)``.

A key the scenario lacks (``obstacles[3]`` with one obstacle, ``robot.l1`` for a point
end-effector), a malformed range, or a grid of more than :data:`MAX_POINTS` points is a
:class:`SweepError` (bad input, exit code 2), refused before anything is computed or written.
A grid point is judged as ``arm-plan plan`` judges the same scenario: one that breaks a rule of
the scenario file (a radius <= 0) makes :func:`variant` raise
:class:`~arm_plan.errors.ScenarioError` (the row is ``invalid``, as plan exits 2); a waypoint
inside or on a moved obstacle is the planner's to find (``infeasible``, as plan exits 3).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from arm_plan.errors import ArmPlanError, ScenarioError
from arm_plan.scenario import Obstacle, Scenario

__all__ = ["ARM_KEYS", "MAX_POINTS", "Axis", "Grid", "SweepError", "arm_values", "base_values", "check_grid", "parse_vary", "variant"]

#: Most points a sweep grid may have (each is a plan: at about 0.1 s a plan, a day on 2 cores).
MAX_POINTS = 1_000_000

#: Keys that make an arm per value, in the order of :func:`make_two_link_urdf`'s parameters.
ARM_KEYS: tuple[str, ...] = ("robot.l1", "robot.l2", "robot.radius")

_KEY = re.compile(
    r"^(?:(?P<obstacle>obstacles)\[(?P<oi>\d+)\]\.(?P<of>center\.x|center\.y|radius)"
    r"|(?P<waypoint>waypoints)\[(?P<wi>\d+)\]\.position\.(?P<wf>[xy])"
    r"|(?P<duration>durations)\[(?P<di>\d+)\]"
    r"|(?P<margin>margin)"
    r"|(?P<robot>robot)\.(?P<rf>l1|l2|radius))$"
)
_TEMPLATES = (
    "obstacles[i].center.x",
    "obstacles[i].center.y",
    "obstacles[i].radius",
    "waypoints[i].position.x",
    "waypoints[i].position.y",
    "durations[i]",
    "margin",
    *ARM_KEYS,
)

Kind = Literal["obstacle", "waypoint", "duration", "margin", "robot"]


class SweepError(ArmPlanError, ValueError):
    """A bad sweep request: a malformed ``--vary``, a key the scenario lacks, a journal of another command."""


@dataclass(frozen=True)
class _Key:
    kind: Kind
    index: int
    field: str


def _parse_key(key: str) -> _Key | None:
    match = _KEY.match(key)
    if match is None:
        return None
    if match["obstacle"]:
        return _Key("obstacle", int(match["oi"]), match["of"])
    if match["waypoint"]:
        return _Key("waypoint", int(match["wi"]), match["wf"])
    if match["duration"]:
        return _Key("duration", int(match["di"]), "")
    if match["margin"]:
        return _Key("margin", 0, "")
    return _Key("robot", 0, match["rf"])


@dataclass(frozen=True)
class Axis:
    """One varied key and its values.

    Attributes:
        key: the scenario number varied, e.g. ``"obstacles[0].center.x"``.
        values: the values it takes, in order (metres or seconds, as the key's unit).
    """

    key: str
    values: tuple[float, ...]  # numbers are stored as floats

    def __post_init__(self) -> None:
        if _parse_key(self.key) is None:
            raise SweepError(f"--vary {self.key}: unknown key{_suggest(self.key, _TEMPLATES)}")
        try:
            values = tuple(float(v) for v in self.values)
        except (TypeError, ValueError):
            raise SweepError(f"--vary {self.key}: the values must be numbers, got {self.values!r}") from None
        if not values:
            raise SweepError(f"--vary {self.key}: no values")
        if not all(math.isfinite(v) for v in values):
            raise SweepError(f"--vary {self.key}: every value must be finite, got {self.values!r}")
        object.__setattr__(self, "values", values)


@dataclass(frozen=True)
class Grid:
    """The product of axes; grid point ``i`` is in C order (the last axis varies fastest)."""

    axes: tuple[Axis, ...]

    def __post_init__(self) -> None:
        if not self.axes:
            raise SweepError("a sweep needs at least one --vary KEY=START:STOP:COUNT")
        keys = [a.key for a in self.axes]
        for key in keys:
            if keys.count(key) > 1:
                raise SweepError(f"--vary {key}: the key is given twice")
        if self.size > MAX_POINTS:
            shape = " x ".join(f"{n:,}" for n in self.shape)
            raise SweepError(f"--vary: the grid has {self.size:,} points ({shape}), more than the limit {MAX_POINTS:,}")

    @property
    def keys(self) -> tuple[str, ...]:
        """The varied keys, in axis order."""
        return tuple(a.key for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values per axis."""
        return tuple(len(a.values) for a in self.axes)

    @property
    def size(self) -> int:
        """Number of grid points."""
        return math.prod(self.shape)

    def point(self, index: int) -> tuple[float, ...]:
        """The values of grid point ``index`` (0 <= index < size), one per axis."""
        if not 0 <= index < self.size:
            raise IndexError(f"grid point {index} out of range 0..{self.size - 1}")
        position = np.unravel_index(index, self.shape)
        return tuple(a.values[int(j)] for a, j in zip(self.axes, position, strict=True))


def _suggest(key: str, allowed: Sequence[str]) -> str:
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"{hint} (keys: {', '.join(_TEMPLATES)})"


def parse_vary(text: str) -> Axis:
    """``KEY=START:STOP:COUNT`` -> an :class:`Axis` with ``numpy.linspace(START, STOP, COUNT)``.

    Raises:
        SweepError: not of that form, an unknown key (with a did-you-mean), START or STOP not a
            finite number, COUNT not an integer >= 1.
    """
    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep:
        raise SweepError(f"--vary {text!r}: expected KEY=START:STOP:COUNT")
    if _parse_key(key) is None:
        raise SweepError(f"--vary {text!r}: unknown key {key!r}{_suggest(key, _TEMPLATES)}")
    parts = spec.split(":")
    if len(parts) != 3:
        raise SweepError(f"--vary {text!r}: expected KEY=START:STOP:COUNT, got {len(parts)} field(s) after '='")
    bounds = []
    for name, part in zip(("START", "STOP"), parts[:2], strict=True):
        try:
            value = float(part)
        except ValueError:
            raise SweepError(f"--vary {text!r}: {name} {part.strip()!r} is not a number") from None
        if not math.isfinite(value):
            raise SweepError(f"--vary {text!r}: {name} must be finite, got {part.strip()!r}")
        bounds.append(value)
    digits = parts[2].strip()
    shown = digits if len(digits) <= 20 else digits[:20] + "..."
    if len(digits) > 20 and digits.isdigit():  # beyond any limit; int() of 5,000 digits would refuse
        raise SweepError(f"--vary {key}: COUNT {shown} is more than the limit of {MAX_POINTS:,} points")
    try:
        count = int(digits)
    except ValueError:
        raise SweepError(f"--vary {key}: COUNT {shown!r} is not an integer") from None
    if count < 1:
        raise SweepError(f"--vary {text!r}: COUNT must be >= 1, got {count}")
    if count > MAX_POINTS:
        raise SweepError(f"--vary {key}: COUNT {count:,} is more than the limit of {MAX_POINTS:,} points")
    return Axis(key, tuple(float(v) for v in np.linspace(bounds[0], bounds[1], count)))


def _scenario_keys(scenario: Scenario, has_arm: bool) -> list[str]:
    keys = [f"obstacles[{i}].{f}" for i in range(len(scenario.obstacles)) for f in ("center.x", "center.y", "radius")]
    keys += [f"waypoints[{i}].position.{f}" for i in range(len(scenario.waypoints)) for f in "xy"]
    keys += [f"durations[{i}]" for i in range(len(scenario.durations))]
    return [*keys, "margin", *(ARM_KEYS if has_arm else ())]


def check_grid(grid: Grid, scenario: Scenario, has_arm: bool) -> None:
    """Every key of ``grid`` names a number this scenario (and arm) has.

    Raises:
        SweepError: an index past the scenario's obstacles, waypoints or durations, or a
            ``robot.*`` key for a point end-effector; the message names the key.
    """
    counts = {
        "obstacle": ("obstacles", len(scenario.obstacles)),
        "waypoint": ("waypoints", len(scenario.waypoints)),
        "duration": ("durations", len(scenario.durations)),
    }
    for key in grid.keys:
        parsed = _parse_key(key)
        assert parsed is not None  # Axis checked it
        if parsed.kind == "robot" and not has_arm:
            raise SweepError(f"--vary {key}: the scenario's end-effector is a point (no robot); pass --robot URDF to vary an arm")
        if parsed.kind in counts:
            name, count = counts[parsed.kind]
            if parsed.index >= count:
                have = {0: f"no {name}", 1: f"only {name}[0]"}.get(count, f"{name}[0] to {name}[{count - 1}]")
                raise SweepError(f"--vary {key}: the scenario has {have}{_suggest(key, _scenario_keys(scenario, has_arm))}")


def base_values(grid: Grid, scenario: Scenario, arm: tuple[float, float, float] | None) -> tuple[float, ...]:
    """The original scenario's values of the varied keys (``arm``: its L1, L2, radius in metres)."""
    out = []
    for key in grid.keys:
        parsed = _parse_key(key)
        assert parsed is not None
        if parsed.kind == "obstacle":
            o = scenario.obstacles[parsed.index]
            out.append(o.radius if parsed.field == "radius" else o.center["xy".index(parsed.field[-1])])
        elif parsed.kind == "waypoint":
            out.append(scenario.waypoints[parsed.index].position["xy".index(parsed.field)])
        elif parsed.kind == "duration":
            out.append(scenario.durations[parsed.index])
        elif parsed.kind == "margin":
            out.append(scenario.margin)
        else:
            if arm is None:
                raise SweepError(f"--vary {key}: no arm to vary")
            out.append(arm[ARM_KEYS.index(key)])
    return tuple(float(v) for v in out)


def variant(scenario: Scenario, keys: Sequence[str], values: Sequence[float]) -> Scenario:
    """The scenario with the varied numbers replaced, validated again (``robot.*`` keys are skipped).

    Raises:
        ScenarioError: the new scenario breaks a rule of scenario.py (a radius or duration <= 0, a
            negative margin). A waypoint inside or on an obstacle is not refused here: the
            planner finds it (infeasible, as for ``arm-plan plan``).
    """
    obstacles = list(scenario.obstacles)
    waypoints = list(scenario.waypoints)
    durations = list(scenario.durations)
    margin = scenario.margin
    for key, value in zip(keys, values, strict=True):
        parsed = _parse_key(key)
        assert parsed is not None
        if parsed.kind == "obstacle":
            o = obstacles[parsed.index]
            if parsed.field == "radius":
                obstacles[parsed.index] = _replaced(o, key, radius=value)
            else:
                center = (value, o.center[1]) if parsed.field == "center.x" else (o.center[0], value)
                obstacles[parsed.index] = _replaced(o, key, center=center)
        elif parsed.kind == "waypoint":
            w = waypoints[parsed.index]
            position = (value, w.position[1]) if parsed.field == "x" else (w.position[0], value)
            waypoints[parsed.index] = dataclasses.replace(w, position=position)
        elif parsed.kind == "duration":
            durations[parsed.index] = value
        elif parsed.kind == "margin":
            margin = value
    return dataclasses.replace(scenario, obstacles=tuple(obstacles), waypoints=tuple(waypoints), durations=tuple(durations), margin=margin)


def _replaced(obstacle: Obstacle, key: str, **changes: object) -> Obstacle:
    try:
        return dataclasses.replace(obstacle, **changes)  # type: ignore[arg-type]
    except ScenarioError as exc:
        raise ScenarioError(f"{key}: {exc}") from None


def arm_values(keys: Sequence[str], values: Sequence[float], base: tuple[float, float, float] | None) -> tuple[float, float, float] | None:
    """``(L1, L2, radius)`` in metres of the arm at this grid point, or None when no ``robot.*`` key is varied."""
    if base is None or not any(k in ARM_KEYS for k in keys):
        return None
    arm = list(base)
    for key, value in zip(keys, values, strict=True):
        if key in ARM_KEYS:
            arm[ARM_KEYS.index(key)] = value
    return (arm[0], arm[1], arm[2])
