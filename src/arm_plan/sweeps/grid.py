"""Sweep grids: ``--vary KEY=START:STOP:COUNT`` axes, their product, and the scenario at a grid point.

A key names one number of a scenario (metres, seconds) or of the arm:

- ``obstacles[i].center.x``, ``obstacles[i].center.y`` (a circle or a rectangle),
  ``obstacles[i].radius`` (a circle), ``obstacles[i].angle`` (radians), ``obstacles[i].size[0]``,
  ``obstacles[i].size[1]`` (a rectangle), ``obstacles[i].offset.x``, ``obstacles[i].offset.y``
  (metres: any obstacle translated, polygons included; 0 is the scenario's place)
- ``waypoints[i].position.x``, ``waypoints[i].position.y``
- ``durations[i]``, ``margin``
- ``robot.lengths[i]`` (link i + 1's length, i from 0), ``robot.radius``: an arm of any number
  of joints made like ``arm-plan make-urdf`` for every value; the keys not varied keep the
  scenario arm's lengths and capsule radius (and everything else: masses, inertia, limits).
  ``robot.l1`` and ``robot.l2`` are ``robot.lengths[0]`` and ``robot.lengths[1]`` (the names of
  two-joint arms; one number may not be varied under both names).

An axis takes ``numpy.linspace(START, STOP, COUNT)`` (START > STOP runs downwards). The grid is the
product of the axes in the order given, the last one varying fastest (C order): grid point ``i``
has the values ``axis_k.values[j_k]`` with ``(j_0, j_1, ...) = numpy.unravel_index(i, shape)``.

A key the scenario lacks (``obstacles[3]`` with one obstacle, ``robot.l1`` for a point
end-effector, ``robot.lengths[3]`` for an arm of 3 joints), a malformed range, or a grid of more than :data:`MAX_POINTS` points is a
:class:`SweepError` (bad input, exit code 2), refused before anything is computed or written.
A grid point is judged as ``arm-plan plan`` judges the same scenario: one that breaks a rule of
the scenario file (a radius or size <= 0) makes :func:`variant` raise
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
from arm_plan.scenario import Obstacle, Polygon, Rectangle, Scenario, Shape

__all__ = [
    "ARM_KEYS",
    "MAX_POINTS",
    "Axis",
    "Grid",
    "SweepError",
    "arm_values",
    "base_values",
    "check_grid",
    "is_arm_key",
    "parse_vary",
    "variant",
]

#: Most points a sweep grid may have (each is a plan: at about 0.1 s a plan, a day on 2 cores).
MAX_POINTS = 1_000_000

#: The two-joint names of the keys that make an arm per value (``robot.lengths[i]`` for any link:
#: :func:`is_arm_key`), in the order of :func:`make_two_link_urdf`'s parameters.
ARM_KEYS: tuple[str, ...] = ("robot.l1", "robot.l2", "robot.radius")

_KEY = re.compile(
    r"^(?:(?P<obstacle>obstacles)\[(?P<oi>0|[1-9]\d*)\]\.(?P<of>center\.x|center\.y|radius|angle|size\[[01]\]|offset\.x|offset\.y)"
    r"|(?P<waypoint>waypoints)\[(?P<wi>0|[1-9]\d*)\]\.position\.(?P<wf>[xy])"
    r"|(?P<duration>durations)\[(?P<di>0|[1-9]\d*)\]"
    r"|(?P<margin>margin)"
    r"|(?P<robot>robot)\.(?P<rf>l1|l2|radius|lengths\[(?P<li>0|[1-9]\d*)\]))\Z",
    # ASCII: \d is 0-9 only (int() reads other scripts' digits: "durations[1\u0660]" was durations[10]
    # under another name); \Z, not $, which matches before a final newline too ("margin\n")
    re.ASCII,
)
_TEMPLATES = (
    "obstacles[i].center.x",
    "obstacles[i].center.y",
    "obstacles[i].radius",
    "obstacles[i].angle",
    "obstacles[i].size[0]",
    "obstacles[i].size[1]",
    "obstacles[i].offset.x",
    "obstacles[i].offset.y",
    "waypoints[i].position.x",
    "waypoints[i].position.y",
    "durations[i]",
    "margin",
    "robot.lengths[i]",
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
    if match["rf"] == "radius":
        return _Key("robot", 0, "radius")
    return _Key("robot", int(match["li"]) if match["li"] is not None else int(match["rf"][1]) - 1, "length")


def is_arm_key(key: str) -> bool:
    """True for the keys that make an arm per value: ``robot.lengths[i]``, ``robot.l1``, ``robot.l2``, ``robot.radius``."""
    parsed = _parse_key(key)
    return parsed is not None and parsed.kind == "robot"


def _canonical(key: str) -> str:
    """The key in one spelling: ``robot.l1`` is ``robot.lengths[0]``, ``robot.l2`` ``robot.lengths[1]``."""
    parsed = _parse_key(key)
    if parsed is not None and parsed.kind == "robot" and parsed.field == "length":
        return f"robot.lengths[{parsed.index}]"
    return key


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
        canonical = [_canonical(k) for k in keys]
        for n, key in enumerate(keys):
            if canonical.index(canonical[n]) != n:
                first = keys[canonical.index(canonical[n])]
                raise SweepError(f"--vary {key}: the same number as --vary {first} ({canonical[n]}), given twice")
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
    keys = [f"obstacles[{i}].{f}" for i, o in enumerate(scenario.obstacles) for f in _obstacle_fields(o)]
    keys += [f"waypoints[{i}].position.{f}" for i in range(len(scenario.waypoints)) for f in "xy"]
    keys += [f"durations[{i}]" for i in range(len(scenario.durations))]
    return [*keys, "margin", *(ARM_KEYS if has_arm else ())]


def _obstacle_fields(obstacle: Shape) -> tuple[str, ...]:
    """The sweep fields an obstacle of this kind has."""
    if isinstance(obstacle, Rectangle):
        return ("center.x", "center.y", "angle", "size[0]", "size[1]", "offset.x", "offset.y")
    if isinstance(obstacle, Polygon):
        return ("offset.x", "offset.y")
    return ("center.x", "center.y", "radius", "offset.x", "offset.y")


def check_grid(grid: Grid, scenario: Scenario, has_arm: bool, joints: int | None = None) -> None:
    """Every key of ``grid`` names a number this scenario (and arm, of ``joints`` joints when
    given) has.

    Raises:
        SweepError: an index past the scenario's obstacles, waypoints or durations, a ``robot.*``
            key for a point end-effector, or ``robot.lengths[i]`` past the arm's links; the
            message names the key (and the arm's joint count).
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
        if parsed.kind == "robot" and parsed.field == "length" and joints is not None and parsed.index >= joints:
            raise SweepError(f"--vary {key}: the arm has {joints} joints: its links are robot.lengths[0] to robot.lengths[{joints - 1}]")
        if parsed.kind in counts:
            name, count = counts[parsed.kind]
            if parsed.index >= count:
                have = {0: f"no {name}", 1: f"only {name}[0]"}.get(count, f"{name}[0] to {name}[{count - 1}]")
                raise SweepError(f"--vary {key}: the scenario has {have}{_suggest(key, _scenario_keys(scenario, has_arm))}")
            if parsed.kind == "obstacle" and parsed.field not in _obstacle_fields(o := scenario.obstacles[parsed.index]):
                raise SweepError(
                    f"--vary {key}: obstacles[{parsed.index}] is a {o.kind}, which has no {parsed.field} "
                    f"(its keys: {', '.join(_obstacle_fields(o))})"
                )


def base_values(grid: Grid, scenario: Scenario, arm: tuple[float, ...] | None) -> tuple[float, ...]:
    """The original scenario's values of the varied keys (``arm``: its link lengths then its
    capsule radius, metres: ``(L1, ..., LN, radius)``)."""
    out = []
    for key in grid.keys:
        parsed = _parse_key(key)
        assert parsed is not None
        if parsed.kind == "obstacle":
            out.append(_obstacle_value(scenario.obstacles[parsed.index], parsed.field))
        elif parsed.kind == "waypoint":
            out.append(scenario.waypoints[parsed.index].position["xy".index(parsed.field)])
        elif parsed.kind == "duration":
            out.append(scenario.durations[parsed.index])
        elif parsed.kind == "margin":
            out.append(scenario.margin)
        else:
            if arm is None:
                raise SweepError(f"--vary {key}: no arm to vary")
            out.append(arm[-1] if parsed.field == "radius" else arm[parsed.index])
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
    offsets: dict[int, list[float]] = {}  # per obstacle, the offset applied so far (metres)
    for key, value in zip(keys, values, strict=True):
        parsed = _parse_key(key)
        assert parsed is not None
        if parsed.kind == "obstacle":
            obstacles[parsed.index] = _varied(
                obstacles[parsed.index], key, parsed.field, value, offsets.setdefault(parsed.index, [0.0, 0.0])
            )
        elif parsed.kind == "waypoint":
            w = waypoints[parsed.index]
            position = (value, w.position[1]) if parsed.field == "x" else (w.position[0], value)
            waypoints[parsed.index] = dataclasses.replace(w, position=position)
        elif parsed.kind == "duration":
            durations[parsed.index] = value
        elif parsed.kind == "margin":
            margin = value
    return dataclasses.replace(scenario, obstacles=tuple(obstacles), waypoints=tuple(waypoints), durations=tuple(durations), margin=margin)


def _obstacle_value(obstacle: Shape, field: str) -> float:
    """The scenario's value of an obstacle's sweep field (offsets are 0 there)."""
    if field.startswith("offset."):
        return 0.0
    if field == "radius" and isinstance(obstacle, Obstacle):
        return obstacle.radius
    if isinstance(obstacle, Rectangle) and field in ("angle", "size[0]", "size[1]"):
        return obstacle.angle if field == "angle" else obstacle.size[int(field[5])]
    return obstacle.center["xy".index(field[-1])]


def _varied(obstacle: Shape, key: str, field: str, value: float, offset: list[float]) -> Shape:
    """``obstacle`` with ``field`` set to ``value``; ``offset`` (metres, updated) is the
    translation already applied to it by other ``offset.*`` keys."""
    try:
        if field.startswith("offset."):
            axis = "xy".index(field[-1])
            step = value - offset[axis]
            offset[axis] = value
            return obstacle.translated(step if axis == 0 else 0.0, step if axis == 1 else 0.0)
        if field in ("center.x", "center.y"):
            center = (value, obstacle.center[1]) if field == "center.x" else (obstacle.center[0], value)
            return dataclasses.replace(obstacle, center=center)  # a circle or rectangle (check_grid)
        if isinstance(obstacle, Rectangle):
            if field == "angle":
                return dataclasses.replace(obstacle, angle=value)
            size = (value, obstacle.size[1]) if field == "size[0]" else (obstacle.size[0], value)
            return dataclasses.replace(obstacle, size=size)
        assert isinstance(obstacle, Obstacle)  # radius: a circle (check_grid)
        return dataclasses.replace(obstacle, radius=value)
    except ScenarioError as exc:
        raise ScenarioError(f"{key}: {exc}") from None


def arm_values(keys: Sequence[str], values: Sequence[float], base: tuple[float, ...] | None) -> tuple[float, ...] | None:
    """``(L1, ..., LN, radius)`` in metres of the arm at this grid point (``base``: the scenario
    arm's, same layout), or None when no ``robot.*`` key is varied."""
    if base is None or not any(is_arm_key(k) for k in keys):
        return None
    arm = list(base)
    for key, value in zip(keys, values, strict=True):
        parsed = _parse_key(key)
        if parsed is not None and parsed.kind == "robot":
            arm[-1 if parsed.field == "radius" else parsed.index] = value
    return tuple(arm)
