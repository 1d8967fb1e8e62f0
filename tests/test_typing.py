"""The public API is visible to type checkers, and `import arm_plan` stays cheap."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import arm_plan

GOOD = """
from __future__ import annotations

import arm_plan
from arm_plan import ElbowSign, Trajectory, load_scenario, plan, traj_gen
from arm_plan.types import FloatArray


def run() -> float:
    coefficients: FloatArray = traj_gen([[0.0, 1.0]], [[1.0, 2.0]], [1.0, 2.0])
    trajectory = Trajectory.through([[0.0, 0.0], [1.0, 1.0]], [2.0])
    elbow: ElbowSign = -1
    result = plan(load_scenario("report-task3"))
    error: arm_plan.ArmPlanError = arm_plan.ScenarioError("x")
    return trajectory.duration + float(coefficients[0, 0]) + result.path_length + elbow + len(str(error))
"""

# line number -> what mypy must say there
BAD = """
from __future__ import annotations

import arm_plan
from arm_plan import ElbowSign, Trajectory, load_scenario


def run() -> None:
    result = arm_plan.plan(load_scenario("report-task3"))
    print(result.no_such_attribute)
    print(Trajectory.through([[0.0, 0.0], [1.0, 1.0]], [2.0]).no_such_attribute)
    elbow: ElbowSign = 2
    print(elbow, arm_plan.no_such_name)
"""
BAD_ERRORS = {
    9: '"Plan" has no attribute "no_such_attribute"',
    10: '"Trajectory" has no attribute "no_such_attribute"',
    11: "Incompatible types in assignment",
    12: 'Module has no attribute "no_such_name"',
}


def test_mypy_sees_the_real_types_of_the_public_api(tmp_path):
    pytest.importorskip("mypy")
    (tmp_path / "good.py").write_text(textwrap.dedent(GOOD).lstrip("\n"))
    (tmp_path / "bad.py").write_text(textwrap.dedent(BAD).lstrip("\n"))
    env = dict(os.environ)
    package_root = Path(arm_plan.__file__).resolve().parent.parent
    if package_root.name != "site-packages":  # a source checkout (PYTHONPATH=src): point mypy at it
        env["MYPYPATH"] = str(package_root)
    command = [
        sys.executable,
        "-m",
        "mypy",
        "--strict",
        "--follow-imports=silent",
        "--ignore-missing-imports",
        "--no-error-summary",
        "--cache-dir",
        str(tmp_path / "cache"),
        "good.py",
        "bad.py",
    ]
    result = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    lines = [line for line in result.stdout.splitlines() if ": error:" in line]
    assert result.returncode == 1, result.stdout + result.stderr
    assert not [line for line in lines if line.startswith("good.py")], result.stdout
    found = {int(line.split(":")[1]): line for line in lines if line.startswith("bad.py")}
    assert set(found) == set(BAD_ERRORS), result.stdout
    for number, fragment in BAD_ERRORS.items():
        assert fragment in found[number], (fragment, found[number])


def test_exports_type_checking_imports_and_all_agree():
    tree = ast.parse(Path(arm_plan.__file__).read_text())
    block = next(node for node in tree.body if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING")
    typed = {
        alias.name: node.module.removeprefix("arm_plan.") for node in block.body if isinstance(node, ast.ImportFrom) for alias in node.names
    }
    exports = arm_plan._EXPORTS  # type: ignore[attr-defined]
    assert typed == exports
    assert set(arm_plan.__all__) == set(exports) | {"__version__"}
    for name, module in exports.items():
        assert getattr(arm_plan, name) is getattr(__import__(f"arm_plan.{module}", fromlist=[name]), name)


def test_import_is_cheap_and_lazy():
    code = (
        "import sys, arm_plan; heavy = ('pinocchio', 'coal', 'matplotlib', 'meshcat', 'dask'); "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy)); arm_plan.Trajectory; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert result.stdout.split("\n")[:2] == ["[]", "[]"], result.stdout


def test_no_public_name_is_also_a_submodule_name():
    """Importing a submodule binds it on the package over any export of the same name: with
    ``retime`` exported, ``arm_plan.retime.scaling`` was the function or the module depending on what ran
    first (test_typing's export check failed after any in-process ``arm-plan plan``). Checked in a
    fresh interpreter after importing every submodule, so the result cannot depend on other tests."""
    import pkgutil

    submodules = {info.name for info in pkgutil.iter_modules(arm_plan.__path__)}
    exports = set(arm_plan._EXPORTS)  # type: ignore[attr-defined]
    assert "retime" in submodules and not exports & submodules, exports & submodules
    code = (
        "import importlib, pkgutil, types, arm_plan\n"
        "for info in pkgutil.iter_modules(arm_plan.__path__):\n"
        "    importlib.import_module(f'arm_plan.{info.name}')\n"
        "for name, module in arm_plan._EXPORTS.items():\n"
        "    value = getattr(arm_plan, name)\n"
        "    real = getattr(importlib.import_module(f'arm_plan.{module}'), name)\n"
        "    assert not isinstance(value, types.ModuleType) and value is real, name\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_unique_sorted_is_numpys_unique_without_numpy_ma():
    from arm_plan.types import unique_sorted

    rng = np.random.default_rng(3)
    checked = 0
    for size in (0, 1, 2, 7, 100, 1000):
        floats = np.round(rng.uniform(-5, 5, size), 1)  # many repeats
        ints = rng.integers(0, 6, size)
        for values in (floats, ints, floats.reshape(-1, 1) if size else floats, np.concatenate([floats, [-0.0, 0.0]])):
            got, expected = unique_sorted(values), np.unique(values)
            assert got.dtype == expected.dtype and np.array_equal(got, expected)
            checked += int(expected.size < np.asarray(values).size)  # there were repeats to drop
    assert checked >= 12


def test_every_module_defines_every_name_of_its_all():
    """``from arm_plan.X import *`` works for every module: each name of a module's ``__all__`` is
    bound in it (arm_plan.dynamics listed four functions that had moved to arm_plan.io.joint_outputs,
    so its star import raised AttributeError). Checked in a fresh interpreter, each module star-imported
    into its own namespace."""
    code = (
        "import importlib, pkgutil, arm_plan\n"
        "checked = 0\n"
        "names = ['arm_plan', *(info.name for info in pkgutil.walk_packages(arm_plan.__path__, 'arm_plan.'))]\n"
        "for name in names:\n"
        "    if name.endswith('__main__'):\n"
        "        continue\n"
        "    module = importlib.import_module(name)\n"
        "    missing = [n for n in getattr(module, '__all__', ()) if not hasattr(module, n)]\n"
        "    assert not missing, (name, missing)\n"
        "    exec(f'from {name} import *', {})\n"
        "    checked += bool(getattr(module, '__all__', ()))\n"
        "print(checked)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    package = Path(arm_plan.__file__).resolve().parent
    declared = [f for f in package.rglob("*.py") if f.name != "__main__.py" and "\n__all__ = [" in "\n" + f.read_text()]
    assert len(declared) >= 90 and int(result.stdout) == len(declared)  # every module declaring an __all__ was checked


def test_every_cross_reference_of_a_docstring_names_something_that_exists():
    """Each ``:mod:``/``:func:``/``:class:``/``:meth:``/``:data:``/``:attr:``/``:exc:`` target that is
    written relative (``.module``) or absolute (``arm_plan...``) resolves to a module, an attribute
    or a dataclass/NamedTuple field (arm_plan.dynamics named a ``.output`` module and arm_plan.sweeps
    a ``.command`` module, both gone in the restructure)."""
    import importlib
    import re

    package = Path(arm_plan.__file__).resolve().parent
    checked, missing = 0, []
    for path in sorted(package.rglob("*.py")):
        if path.name == "__main__.py":
            continue
        parts = ("arm_plan", *path.relative_to(package).with_suffix("").parts)
        home = ".".join(parts[:-1])  # the package: of the module, or the package of an __init__
        text = path.read_text(encoding="utf-8")
        for match in re.finditer(r":(?:mod|func|class|meth|data|attr|exc):`~?(\.[\w.]+|arm_plan[\w.]*)`", text):
            target = match.group(1)
            names = (home + target if target.startswith(".") else target).split(".")
            checked += 1
            for split in range(len(names), 0, -1):  # the longest importable module, then attributes
                try:
                    found: object = importlib.import_module(".".join(names[:split]))
                except ImportError:
                    continue
                for name in names[split:]:
                    fields = getattr(found, "__dataclass_fields__", None) or getattr(found, "_fields", ())
                    if hasattr(found, name):
                        found = getattr(found, name)
                    elif name in fields:
                        break
                    else:
                        missing.append(f"{path.relative_to(package)}:{text[: match.start()].count(chr(10)) + 1}: {target}")
                        break
                break
            else:
                missing.append(f"{path.relative_to(package)}: {target}")
    assert checked >= 200 and not missing, missing
