"""Finding, checking and loading URDF files.

:func:`check_urdf` reads the XML itself before Pinocchio sees it, to refuse with one line naming the
element what Pinocchio would load silently wrong or what the planar arm model cannot handle:
a ``<capsule>`` tag inside ``<geometry>`` (parsers drop it), a ``<collision_checking>`` capsule
naming no collision of its link (the cylinder would load flat-ended), mesh collision geometry,
prismatic, floating, planar and continuous joints, and fewer than 2 or more than 8 revolute joints;
and values no arm can have (:func:`check_values`): a joint ``<origin>`` beyond 1e6 m or not
finite, a joint ``<axis>`` of zero length or with
non-finite numbers (Pinocchio would build a joint that does not rotate), a ``<mass>`` that is
negative, not finite or above :data:`MAX_MASS`, an inertial ``<origin>`` beyond 1e6 m, an
``<inertia>`` with non-finite (or above :data:`MAX_INERTIA`) entries or that is not positive
semi-definite (a negative moment of inertia).
:func:`load_models` runs Pinocchio's parser with the process's C-level stderr (file descriptor 2)
sent to a temporary file, so urdfdom's own messages never reach the terminal: the one ``error:``
line says what is wrong, with urdfdom's first error.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from arm_plan.errors import RobotError

__all__ = ["UrdfSummary", "bundled_urdfs", "captured_stderr", "check_urdf", "check_values", "load_models", "resolve_urdf"]


def _urdf_dir() -> Any:
    return resources.files("arm_plan") / "data" / "urdf"


def bundled_urdfs() -> tuple[str, ...]:
    """Names of the URDFs shipped with the package (file stems), sorted."""
    return tuple(sorted(e.name[: -len(".urdf")] for e in _urdf_dir().iterdir() if e.name.endswith(".urdf")))


def resolve_urdf(reference: str | Path) -> Path:
    """Path of a bundled URDF by name (with or without ``.urdf``), or the given path if it is a file.

    Raises:
        RobotError: neither a file nor a bundled name; the message lists the bundled names.
    """
    text = str(reference)
    path = Path(text).expanduser()
    if path.is_file():
        return path
    stem = text[: -len(".urdf")] if text.endswith(".urdf") else text
    bundled = _urdf_dir() / f"{stem}.urdf"
    if "/" not in text and stem and bundled.is_file():
        return Path(str(bundled))
    raise RobotError(f"URDF {text!r} not found: not a file, nor a bundled URDF ({', '.join(bundled_urdfs())})")


@dataclass(frozen=True)
class UrdfSummary:
    """What :func:`check_urdf` read.

    Attributes:
        collision_names: per link, the ``name`` attribute of each ``<collision>`` in file order
            (None where it has none).
        revolute: names of the revolute joints, in file order.
    """

    collision_names: dict[str, tuple[str | None, ...]]
    revolute: tuple[str, ...]


#: The most revolute joints an arm may have (:data:`arm_plan.robot.arm.MAX_JOINTS`).
MAX_REVOLUTE = 8

_REFUSED_JOINTS = {
    "prismatic": "a prismatic joint (the arm must be a chain of 2 to 8 revolute joints about z, with no sliding joint)",
    "floating": "a floating joint (the arm's base must be fixed to the world)",
    "planar": "a planar joint (the arm's base must be fixed to the world)",
    "continuous": 'a continuous joint (give it type="revolute" and <limit lower upper>: the joint limits choose the IK branch)',
}


def check_urdf(path: Path) -> UrdfSummary:
    """Check the XML of a URDF for what the planar arm cannot use; see the module docstring.

    Raises:
        RobotError: one line naming the file and the element.
    """
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise RobotError(f"{path} is not XML: {exc}") from None
    except OSError as exc:
        raise RobotError(f"cannot read URDF {path}: {exc}") from None
    if root.tag != "robot":
        raise RobotError(f"{path}: the root element is <{root.tag}>, a URDF's is <robot>")
    names: dict[str, tuple[str | None, ...]] = {}
    for link in root.findall("link"):
        link_name = link.get("name", "")
        collisions = link.findall("collision")
        names[link_name] = tuple(c.get("name") for c in collisions)
        for k, collision in enumerate(collisions):
            label = collision.get("name") or f"#{k}"
            geometry = collision.find("geometry")
            if geometry is None:
                continue
            if geometry.find("capsule") is not None:
                raise RobotError(
                    f"{path}: link {link_name!r} collision {label!r} has a <capsule> inside <geometry>, which URDF parsers "
                    'drop; use a <cylinder> and name its collision in <collision_checking><capsule name="..."/>'
                )
            mesh = geometry.find("mesh")
            if mesh is not None:
                raise RobotError(
                    f"{path}: link {link_name!r} collision {label!r} is a mesh ({mesh.get('filename')}): mesh collisions are "
                    "not supported (their shadow is not measured exactly); use spheres, boxes, cylinders or capsules"
                )
        for capsule in link.findall("collision_checking/capsule"):
            wanted = capsule.get("name")
            if wanted not in names[link_name]:
                given = ", ".join(repr(n) for n in names[link_name] if n) or "none named"
                raise RobotError(
                    f"{path}: link {link_name!r}: <collision_checking><capsule name={wanted!r}/> names no <collision> of the "
                    f"link (its collisions: {given}); the cylinder would load flat-ended"
                )
    check_values(root, path)
    revolute = []
    for joint in root.findall("joint"):
        kind = joint.get("type", "")
        if kind in _REFUSED_JOINTS:
            raise RobotError(f"{path}: joint {joint.get('name')!r} is {_REFUSED_JOINTS[kind]}")
        if kind == "revolute":
            revolute.append(joint.get("name", ""))
    if not 2 <= len(revolute) <= MAX_REVOLUTE:
        found = ", ".join(repr(n) for n in revolute) or "none"
        raise RobotError(f"{path}: need a chain of 2 to {MAX_REVOLUTE} revolute joints about z; found {len(revolute)} ({found})")
    return UrdfSummary(names, tuple(revolute))


def _numbers(element: ElementTree.Element, attribute: str, count: int, where: str) -> tuple[float, ...]:
    """The ``count`` numbers of an attribute (``xyz="0 0 1"``, ``value="2.5"``).

    Raises:
        RobotError: the attribute is missing, has another count of numbers, or a word that is not one.
    """
    text = element.get(attribute)
    if text is None:
        raise RobotError(f"{where} has no {attribute} attribute")
    words = text.split()
    try:
        values = tuple(float(w) for w in words)
    except ValueError:
        raise RobotError(f"{where}: {attribute}={text!r} is not {count} number(s)") from None
    if len(values) != count:
        raise RobotError(f"{where}: {attribute}={text!r} must hold {count} number(s), got {len(values)}")
    return values


#: Largest joint origin coordinate accepted, metres (make-urdf's longest link).
MAX_COORDINATE = 1e6
#: Largest link mass accepted, kg (the Sun's is 2e30), and the largest inertia entry, kg m^2 (that
#: mass at :data:`MAX_COORDINATE`): beyond, joint torques overflow to inf and NaN, which the limits
#: check read as "within limits".
MAX_MASS = 1e30
MAX_INERTIA = MAX_MASS * MAX_COORDINATE**2
#: Smallest eigenvalue accepted for an inertia matrix, relative to its largest entry (rounding).
_INERTIA_TOLERANCE = 1e-12


def _check_inertial(link: ElementTree.Element, path: Path) -> None:
    name = link.get("name", "")
    inertial = link.find("inertial")
    if inertial is None:
        return
    origin = inertial.find("origin")
    if origin is not None and origin.get("xyz") is not None:
        where = f"{path}: link {name!r} <inertial><origin>"
        if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in _numbers(origin, "xyz", 3, where)):
            raise RobotError(f"{where}: xyz={origin.get('xyz')!r} must be finite and within {MAX_COORDINATE:g} m")
    mass = inertial.find("mass")
    if mass is not None:
        where = f"{path}: link {name!r} <mass>"
        (value,) = _numbers(mass, "value", 1, where)
        if not (math.isfinite(value) and 0 <= value <= MAX_MASS):
            raise RobotError(f"{where}: value={mass.get('value')!r} must be a finite mass >= 0 kg and at most {MAX_MASS:g} kg")
    inertia = inertial.find("inertia")
    if inertia is None:
        return
    where = f"{path}: link {name!r} <inertia>"
    entries = {}
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        (entries[key],) = _numbers(inertia, key, 1, where) if inertia.get(key) is not None else (0.0,)
        if not (math.isfinite(entries[key]) and abs(entries[key]) <= MAX_INERTIA):
            raise RobotError(f"{where}: {key}={inertia.get(key)!r} must be a finite number of kg m^2, at most {MAX_INERTIA:g} in size")
    import numpy as np

    matrix = np.array(
        [
            [entries["ixx"], entries["ixy"], entries["ixz"]],
            [entries["ixy"], entries["iyy"], entries["iyz"]],
            [entries["ixz"], entries["iyz"], entries["izz"]],
        ]
    )
    scale = float(np.max(np.abs(matrix)))
    smallest = float(np.linalg.eigvalsh(matrix).min()) if scale > 0 else 0.0
    if smallest < -_INERTIA_TOLERANCE * scale:
        negative = [k for k in ("ixx", "iyy", "izz") if entries[k] < 0]
        what = f"{negative[0]}={inertia.get(negative[0])!r} is negative" if negative else f"its smallest principal moment is {smallest:g}"
        raise RobotError(f"{where}: {what}: an inertia must be positive semi-definite (kg m^2)")


def check_values(root: ElementTree.Element, path: Path) -> None:
    """Refuse numbers no arm can have: joint origins that are not finite or farther than
    :data:`MAX_COORDINATE`, zero or non-finite joint axes, negative or non-finite masses,
    non-finite or not positive semi-definite inertias.

    Raises:
        RobotError: one line naming the file, the joint or link and the element.
    """
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        if origin is not None and origin.get("xyz") is not None:
            where = f"{path}: joint {joint.get('name')!r} <origin>"
            xyz = _numbers(origin, "xyz", 3, where)
            if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in xyz):
                raise RobotError(
                    f"{where}: xyz={origin.get('xyz')!r} must be finite and within {MAX_COORDINATE:g} m (farther, the "
                    "tip's position loses the links to rounding)"
                )
        axis = joint.find("axis")
        if axis is None or joint.get("type") == "fixed":
            continue
        where = f"{path}: joint {joint.get('name')!r} <axis>"
        xyz = _numbers(axis, "xyz", 3, where)
        if not all(math.isfinite(v) for v in xyz) or math.hypot(*xyz) == 0.0:
            raise RobotError(f"{where}: xyz={axis.get('xyz')!r} must be a finite, non-zero direction (the joint would not rotate)")
    for link in root.findall("link"):
        _check_inertial(link, path)


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Send the process's file descriptor 2 (C and C++ output too) to a temporary file inside the
    block; the list it yields receives that output's text when the block ends."""
    sys.stderr.flush()
    saved = os.dup(2)
    text: list[str] = []
    with tempfile.TemporaryFile() as sink:
        try:
            os.dup2(sink.fileno(), 2)
            yield text
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text.append(sink.read().decode("utf-8", "replace"))


def load_models(path: Path) -> tuple[Any, Any, Any]:
    """Pinocchio's kinematic, collision and visual models of a URDF, the parser's own messages kept
    off the terminal. ``package://`` meshes are looked for beside the file and one folder up; when a
    visual mesh cannot be loaded, the visual model is the collision model (the planar arm needs no
    visual geometry).

    Raises:
        RobotError: Pinocchio cannot load it; the message adds urdfdom's first error line.
    """
    import pinocchio as pin

    folders = [str(path.resolve().parent), str(path.resolve().parent.parent)]
    try:
        with captured_stderr() as output:
            try:
                model, collision, visual = pin.buildModelsFromUrdf(str(path), package_dirs=folders)
            except ValueError as exc:
                if "could not be found" not in str(exc) and "mesh" not in str(exc).lower():
                    raise
                model = pin.buildModelFromUrdf(str(path))  # a visual mesh is missing: draw the collision shapes
                collision = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=folders)
                visual = collision.copy()
    except (RuntimeError, ValueError) as exc:
        first = " ".join(str(exc).split()) or type(exc).__name__
        errors = [line.split("Error:", 1)[1].strip() for line in "".join(output).splitlines() if "Error:" in line]
        detail = f" (urdfdom: {errors[0]})" if errors and errors[0] else ""
        raise RobotError(f"{path}: Pinocchio cannot load it: {first}{detail}") from None
    return model, collision, visual
