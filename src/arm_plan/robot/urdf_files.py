"""Finding, checking and loading URDF files.

:func:`check_urdf` reads the XML itself before Pinocchio sees it, to refuse with one line naming the
element what Pinocchio would load silently wrong or what the planar two-link model cannot handle:
a ``<capsule>`` tag inside ``<geometry>`` (parsers drop it), a ``<collision_checking>`` capsule
naming no collision of its link (the cylinder would load flat-ended), mesh collision geometry,
prismatic, floating, planar and continuous joints, and any number of revolute joints but two.
:func:`load_models` runs Pinocchio's parser with the process's C-level stderr (file descriptor 2)
sent to a temporary file, so urdfdom's own messages never reach the terminal: the one ``error:``
line says what is wrong, with urdfdom's first error.
"""

from __future__ import annotations

import contextlib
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

__all__ = ["UrdfSummary", "bundled_urdfs", "captured_stderr", "check_urdf", "load_models", "resolve_urdf"]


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


_REFUSED_JOINTS = {
    "prismatic": "a prismatic joint (the arm must have exactly two revolute joints about z and no sliding joint)",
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
    revolute = []
    for joint in root.findall("joint"):
        kind = joint.get("type", "")
        if kind in _REFUSED_JOINTS:
            raise RobotError(f"{path}: joint {joint.get('name')!r} is {_REFUSED_JOINTS[kind]}")
        if kind == "revolute":
            revolute.append(joint.get("name", ""))
    if len(revolute) != 2:
        found = ", ".join(repr(n) for n in revolute) or "none"
        raise RobotError(f"{path}: need exactly two revolute joints about z; found {len(revolute)} ({found})")
    return UrdfSummary(names, tuple(revolute))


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
