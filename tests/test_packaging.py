"""Every third-party module the package imports is declared in pyproject.toml.

The test environment has the ``test`` extra, so a runtime import of a test-only dependency (scipy
was one) would pass every other test and break ``pip install .`` (the README's first command).
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Import names whose distribution metadata does not name them (installed through cmeel .pth files).
CMEEL = {"pinocchio": "pin", "coal": "coal"}
#: Imports provided by a declared dependency's own requirement, and which one.
TRANSITIVE = {"PIL": "matplotlib", "lxml": "yourdfpy"}
#: Imports allowed from an optional extra: (the extra, the requirement there that brings them).
EXTRAS = {"dask": ("cluster", "dask"), "distributed": ("cluster", "dask")}  # dask[distributed]


def _requirement_names(requirements: list[str]) -> set[str]:
    return {re.split(r"[\s<>=!~;\[]", r.strip(), maxsplit=1)[0].lower().replace("_", "-") for r in requirements}


def _imports() -> dict[str, set[str]]:
    """Top-level third-party module -> the package files importing it."""
    found: dict[str, set[str]] = {}
    for path in sorted((ROOT / "src" / "arm_plan").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module.split(".")[0]]
            for name in names:
                if name not in sys.stdlib_module_names and name != "arm_plan":
                    found.setdefault(name, set()).add(str(path.relative_to(ROOT)))
    return found


def test_every_imported_distribution_is_declared():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    runtime = _requirement_names(project["dependencies"])
    extras = {k: _requirement_names(v) for k, v in project["optional-dependencies"].items()}
    distributions = packages_distributions()
    imports = _imports()
    assert {"numpy", "pinocchio", "coal", "jsonschema"} <= imports.keys()  # the scan sees real imports
    problems = []
    for name, files in sorted(imports.items()):
        if name in TRANSITIVE:
            ok = TRANSITIVE[name] in runtime
        elif name in EXTRAS:
            extra, requirement = EXTRAS[name]
            ok = requirement in extras[extra]
        else:
            dists = [CMEEL[name]] if name in CMEEL else [d.lower() for d in distributions.get(name) or ()]
            ok = bool(dists) and any(d.replace("_", "-") in runtime for d in dists)
        if not ok:
            problems.append(f"{name} (imported by {', '.join(sorted(files))})")
    assert not problems, "not a runtime dependency in pyproject.toml: " + "; ".join(problems)


def test_the_scripts_and_benchmarks_import_what_arm_plan_has():
    """Every ``arm_plan`` import of scripts/ and benchmarks/ (anywhere in the file) names a module
    or attribute that exists: scripts/order_accuracy.py still imported ``arm_plan.polynomial`` after
    the restructure moved it to ``arm_plan.trajectory.polynomial`` (no test runs that script)."""
    import importlib

    checked, problems = 0, []
    for path in sorted([*(ROOT / "scripts").glob("*.py"), *(ROOT / "benchmarks").glob("*.py")]):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            wanted: list[tuple[str, str | None]] = []
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "arm_plan":
                wanted = [(str(node.module), alias.name) for alias in node.names]
            elif isinstance(node, ast.Import):
                wanted = [(alias.name, None) for alias in node.names if alias.name.split(".")[0] == "arm_plan"]
            for module, name in wanted:
                checked += 1
                try:
                    found = importlib.import_module(module)
                    if name is not None and name != "*" and not hasattr(found, name):
                        importlib.import_module(f"{module}.{name}")  # a submodule
                except ImportError as exc:
                    problems.append(f"{path.relative_to(ROOT)}:{node.lineno}: {exc}")
    assert checked >= 50 and not problems, problems
