"""The house: every module imports only its own layer or the layers below it (imports inside
functions count; ``if TYPE_CHECKING:`` blocks too), so there is no import cycle between layers and
no upward arrow. The layers are those of docs/design.md section 1."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import arm_plan

PACKAGE = Path(arm_plan.__file__).resolve().parent

#: Low to high; a module may import from its own layer or any lower one.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("types", "errors", "output_files"),
    ("trajectory", "geometry"),
    ("robot",),
    ("scenario",),
    ("clearance", "dynamics"),
    ("planner",),
    ("retime",),
    ("io",),
    ("sweeps",),
    ("viz",),
    ("cli",),
)
LEVEL = {name: k for k, names in enumerate(LAYERS) for name in names}


def _imports(path: Path) -> set[str]:
    """Top-level arm_plan units (package or module) that ``path`` imports, anywhere in the file."""
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    package = module.removesuffix(".__init__") if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            found.add(importlib.util.resolve_name("." * node.level + (node.module or ""), package) if node.level else node.module or "")
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {t.split(".")[1] for t in found if t.startswith("arm_plan.")}


def _unit(path: Path) -> str:
    return path.relative_to(PACKAGE).parts[0].removesuffix(".py")


def test_every_unit_has_a_layer():
    units = {_unit(p) for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE}
    assert units - set(LEVEL) == set(), "a new package or module: give it a layer here and in docs/design.md 1"
    assert len(units) >= 12  # the walk found the package


def test_no_module_imports_a_higher_layer():
    checked, upward = 0, []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.parent == PACKAGE and path.name == "__init__.py":
            continue  # the public API re-exports everything, lazily
        unit = _unit(path)
        for target in _imports(path):
            checked += 1
            if LEVEL[target] > LEVEL[unit]:
                upward.append(f"{path.relative_to(PACKAGE)} imports arm_plan.{target}")
    assert checked > 100  # the imports were really read
    assert upward == []


def test_at_most_eight_top_level_modules():
    top = [p.name for p in PACKAGE.glob("*.py") if p.name != "__init__.py"]
    assert len(top) <= 8, top
