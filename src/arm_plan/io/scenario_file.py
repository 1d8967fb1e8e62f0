"""Scenario files: TOML in, a validated :class:`arm_plan.scenario.Scenario` out (design.md 4.1).

Unknown keys are errors, with a did-you-mean hint: a typo must never be silently ignored.
Bundled scenarios are read through :mod:`importlib.resources`, so they work from a wheel.
"""

from __future__ import annotations

import errno
import math
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from arm_plan.errors import ScenarioError
from arm_plan.geometry.obstacles import Obstacle, Polygon, Rectangle, Shape
from arm_plan.robot.urdf_files import MAX_REVOLUTE, bundled_urdfs
from arm_plan.scenario import (
    DEFAULT_GRAVITY,
    DERIVATIVE_NAMES,
    LIMIT_KEYS,
    LIMIT_UNITS,
    TIP_LIMIT_KEYS,
    TIP_LIMIT_UNITS,
    Limits,
    Scenario,
    Waypoint,
)
from arm_plan.types import Vec2

__all__ = ["DEFAULT_SCENARIO", "MAX_INPUT_BYTES", "bundled_scenarios", "load_scenario", "parse_scenario", "resolve_robot_reference"]

DEFAULT_SCENARIO = "report-task3"

#: Largest input file read (scenario or plan file), bytes: ``/dev/zero`` or a runaway pipe is
#: refused at this size instead of filling the memory (a scenario with 10,000 obstacles is ~0.5 MB).
MAX_INPUT_BYTES = 64 * 2**20


def read_input_text(path: Path, limit: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of an input file, a pipe or a device, reading at most ``limit`` bytes.

    Raises:
        OSError: it cannot be read, or holds more than ``limit`` bytes (``errno.EFBIG``).
        UnicodeDecodeError: it is not UTF-8.
    """
    with open(path, "rb") as stream:
        data = stream.read(limit + 1)
    if len(data) > limit:
        raise OSError(errno.EFBIG, f"more than {limit:,} bytes (the limit for an input file)")
    return data.decode("utf-8")


_TOP_KEYS = ("name", "description", "order", "mode", "margin", "robot", "durations", "gravity", "limits", "waypoints", "obstacles")
_WAYPOINT_KEYS = ("position", *DERIVATIVE_NAMES, "orientation")
_OBSTACLE_KEYS = ("center", "radius", "size", "angle", "vertices")
_KIND_KEYS = ("radius", "size", "vertices")


def _suggest(key: str, allowed: tuple[str, ...]) -> str:
    import difflib  # only for an error message

    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"{hint} (allowed: {', '.join(allowed)})"


def _check_keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str) -> None:
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"unknown key {where}{key!r}{_suggest(key, allowed)}")


def _number(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{field} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ScenarioError(f"{field} must be finite, got {value!r}")
    return number


def _vec2(value: Any, field: str) -> Vec2:
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(f"{field} must be a list of two numbers [x, y], got {value!r}")
    return (_number(value[0], f"{field}[0]"), _number(value[1], f"{field}[1]"))


def _obstacle(raw: Any, where: str) -> Shape:
    """One ``[[obstacles]]`` table: a circle (center, radius), a rectangle (center, size, angle)
    or a convex polygon (vertices); exactly one of radius, size, vertices says which."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a table: center and radius, center and size, or vertices")
    _check_keys(raw, _OBSTACLE_KEYS, f"in {where}: ")
    kinds = [key for key in _KIND_KEYS if key in raw]
    if len(kinds) != 1:
        given = f"it gives {' and '.join(kinds)}" if kinds else "it gives none"
        raise ScenarioError(f"{where} needs exactly one of radius (a circle), size (a rectangle) or vertices (a polygon); {given}")
    kind = kinds[0]
    allowed = {"radius": ("center", "radius"), "size": ("center", "size", "angle"), "vertices": ("vertices",)}[kind]
    extra = [key for key in raw if key not in allowed]
    if extra:
        raise ScenarioError(f"{where}.{extra[0]} does not apply to a {_KIND_NAMES[kind]} (its keys: {', '.join(allowed)})")
    if kind != "vertices" and "center" not in raw:
        raise ScenarioError(f"{where}.center is required")
    try:
        if kind == "radius":
            radius = _number(raw["radius"], f"{where}.radius")
            if radius <= 0:
                raise ScenarioError(f"{where}.radius must be > 0 metres, got {radius!r}")
            return Obstacle(_vec2(raw["center"], f"{where}.center"), radius)
        if kind == "size":
            size = _vec2(raw["size"], f"{where}.size")
            if not all(v > 0 for v in size):
                raise ScenarioError(f"{where}.size must be [w, h] with both > 0 metres, got {list(size)!r}")
            angle = _number(raw.get("angle", 0.0), f"{where}.angle")
            return Rectangle(_vec2(raw["center"], f"{where}.center"), size, angle)
        vertices = raw["vertices"]
        if not isinstance(vertices, list) or len(vertices) < 3:
            raise ScenarioError(f"{where}.vertices must be a list of 3 or more [x, y], got {vertices!r}")
        return Polygon(tuple(_vec2(v, f"{where}.vertices[{i}]") for i, v in enumerate(vertices)))
    except ScenarioError as exc:
        text = str(exc)
        raise ScenarioError(text if text.startswith(where) else f"{where}: {text}") from None


_KIND_NAMES = {"radius": "circle", "size": "rectangle", "vertices": "polygon"}


def _limits(value: Any) -> Limits:
    if not isinstance(value, dict):
        raise ScenarioError(
            f"limits must be a table ([limits]) with velocity, acceleration, effort, tip_speed or tip_acceleration, got {value!r}"
        )
    _check_keys(value, LIMIT_KEYS + TIP_LIMIT_KEYS, "in limits: ")
    parsed: dict[str, tuple[float, ...]] = {}
    tip: dict[str, float] = {}
    for key, raw in value.items():
        if key in TIP_LIMIT_KEYS:
            if isinstance(raw, list):
                raise ScenarioError(f"limits.{key} must be one number in {TIP_LIMIT_UNITS[key]} (the tip's), got {raw!r}")
            tip[key] = _number(raw, f"limits.{key}")
            continue
        if not isinstance(raw, list):
            raise ScenarioError(f"limits.{key} must be a list of numbers in {LIMIT_UNITS[key]} (one per joint), got {raw!r}")
        numbers = [_number(v, f"limits.{key}[{j}]") for j, v in enumerate(raw)]
        if not 2 <= len(numbers) <= MAX_REVOLUTE:
            raise ScenarioError(f"limits.{key} must give 2 to {MAX_REVOLUTE} numbers (one per joint), got {len(numbers)}: {raw!r}")
        parsed[key] = tuple(numbers)
    return Limits(
        velocity=parsed.get("velocity"),
        acceleration=parsed.get("acceleration"),
        effort=parsed.get("effort"),
        tip_speed=tip.get("tip_speed"),
        tip_acceleration=tip.get("tip_acceleration"),
    )


def _gravity(value: Any) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise ScenarioError(f"gravity must be a list of 3 numbers [gx, gy, gz] in m/s^2, got {value!r}")
    return (_number(value[0], "gravity[0]"), _number(value[1], "gravity[1]"), _number(value[2], "gravity[2]"))


def _waypoints(raw_waypoints: Any) -> list[Waypoint]:
    """``[[waypoints]]``: each a table with a position, optional derivatives and an optional
    ``orientation`` (radians, the last link's direction: arms of 3 or more joints)."""
    if not isinstance(raw_waypoints, list):
        raise ScenarioError("waypoints must be an array of tables ([[waypoints]])")
    waypoints = []
    for k, raw in enumerate(raw_waypoints):
        if not isinstance(raw, dict):
            raise ScenarioError(f"waypoints[{k}] must be a table with a position")
        _check_keys(raw, _WAYPOINT_KEYS, f"in waypoints[{k}]: ")
        if "position" not in raw:
            raise ScenarioError(f"waypoints[{k}].position is required")
        derivatives: list[Vec2 | None] = [_vec2(raw[name], f"waypoints[{k}].{name}") if name in raw else None for name in DERIVATIVE_NAMES]
        while derivatives and derivatives[-1] is None:
            derivatives.pop()
        orientation = _number(raw["orientation"], f"waypoints[{k}].orientation") if "orientation" in raw else None
        waypoints.append(Waypoint(_vec2(raw["position"], f"waypoints[{k}].position"), tuple(derivatives), orientation))
    return waypoints


def _durations(raw_durations: Any) -> tuple[float, ...]:
    """``durations``: seconds per segment."""
    if not isinstance(raw_durations, list):
        raise ScenarioError(f"durations must be an array of seconds, got {raw_durations!r}")
    return tuple(_number(d, f"durations[{k}]") for k, d in enumerate(raw_durations))


def _order(value: Any) -> int:
    """``order``: an integer (3.0 is refused like 3.5: integers only; the model checks it is odd)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"order must be an odd integer such as 3 (integers only, no decimal point), got {value!r}")
    return value


def parse_scenario(data: Mapping[str, Any], base_dir: Path | None = None, source: str | None = None) -> Scenario:
    """Validate a parsed TOML table and build a :class:`Scenario`.

    Args:
        data: the TOML document as a mapping.
        base_dir: folder a relative ``robot`` path is resolved against.
        source: where the data came from, kept for messages.
    """
    _check_keys(data, _TOP_KEYS, "")
    for key in ("waypoints", "durations"):
        if key not in data:
            raise ScenarioError(f"missing required key {key!r}")
    waypoints = _waypoints(data["waypoints"])
    durations = _durations(data["durations"])

    obstacles = []
    raw_obstacles = data.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise ScenarioError("obstacles must be an array of tables ([[obstacles]])")
    for k, raw in enumerate(raw_obstacles):
        obstacles.append(_obstacle(raw, f"obstacles[{k}]"))

    robot = data.get("robot")
    if robot is not None:
        if not isinstance(robot, str) or not robot:
            raise ScenarioError(f"robot must be a bundled URDF name, a path or 'none', got {robot!r}")
        robot = None if robot == "none" else resolve_robot_reference(robot, base_dir)  # 'none': a point, as --robot none

    order = _order(data.get("order", 3))
    mode = data.get("mode", "straight")
    margin = _number(data.get("margin", 0.0), "margin")
    name = data.get("name", "")
    description = data.get("description", "")
    for field, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise ScenarioError(f"{field} must be a string, got {value!r}")
    gravity = _gravity(data["gravity"]) if "gravity" in data else DEFAULT_GRAVITY
    limits = _limits(data["limits"]) if "limits" in data else None
    return Scenario(
        gravity=gravity,
        limits=limits,
        waypoints=tuple(waypoints),
        durations=durations,
        obstacles=tuple(obstacles),
        order=order,
        mode=mode,
        margin=margin,
        robot=robot,
        name=name,
        description=description,
        source=source,
    )


def resolve_robot_reference(robot: str, base_dir: Path | None) -> str:
    """A bundled URDF name stays as it is; a path becomes absolute, relative to ``base_dir``."""
    if robot in bundled_urdfs():
        return robot
    path = Path(robot).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return str(path)


def _bundled_dir() -> Any:
    return resources.files("arm_plan") / "data" / "scenarios"


def bundled_scenarios() -> dict[str, Scenario]:
    """The scenarios shipped with the package, by name (file stem), sorted."""
    out = {}
    for entry in sorted(_bundled_dir().iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            name = entry.name[: -len(".toml")]
            out[name] = _parse_text(entry.read_text(encoding="utf-8"), None, f"bundled scenario {name}")
    return out


def _parse_text(text: str, base_dir: Path | None, source: str) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: TOML syntax error: {exc}") from None
    try:
        return parse_scenario(data, base_dir=base_dir, source=source)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def load_scenario(reference: str | Path | None = None) -> Scenario:
    """Load a scenario from a path or a bundled scenario's name; ``None`` gives the report's Task 3.

    Raises:
        ScenarioError: the file is missing (the message lists the bundled names), is not valid TOML
            (the message has the line number) or breaks a rule of the contract (it names the field).
    """
    reference = DEFAULT_SCENARIO if reference is None else reference
    text_reference = str(reference)
    stem = text_reference[: -len(".toml")] if text_reference.endswith(".toml") else text_reference
    bundled = _bundled_dir() / f"{stem}.toml"
    path = Path(text_reference).expanduser()
    if path.is_file() or (path.exists() and not path.is_dir()):  # a file, or a pipe: <(...), /dev/stdin
        try:
            text = read_input_text(path)
        except (OSError, UnicodeDecodeError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise ScenarioError(f"cannot read scenario {text_reference}: {reason}") from None
        folder = path.resolve().parent if path.is_file() else Path.cwd()  # a pipe's robot path: from here
        return _parse_text(text, folder, text_reference)
    if "/" not in text_reference and bundled.is_file():
        return _parse_text(bundled.read_text(encoding="utf-8"), None, f"bundled scenario {stem}")
    names = ", ".join(sorted(e.name[:-5] for e in _bundled_dir().iterdir() if e.name.endswith(".toml")))
    raise ScenarioError(f"scenario {text_reference!r} not found: not a file, nor a bundled scenario ({names})")
