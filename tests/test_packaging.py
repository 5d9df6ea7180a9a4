"""The package's module-level imports are covered by its core dependencies.

A fresh `pip install -e .` (no extras) must run every command; optional
packages (the reference solvers' pyscipopt and gurobipy) are imported inside
functions only.
"""

from __future__ import annotations

import ast
import sys
import tomllib

from drake_dcm.robot.config import REPO_ROOT

# import name -> distribution name, where they differ
DISTRIBUTION = {"pydrake": "drake", "yaml": "pyyaml"}


def module_level_imports(path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in tree.body:  # module level only, including `if`/`try` blocks at the top
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            continue
        for sub in ast.walk(node):
            if isinstance(sub, ast.Import):
                names |= {alias.name.split(".")[0] for alias in sub.names}
            elif isinstance(sub, ast.ImportFrom) and sub.level == 0:
                names.add(sub.module.split(".")[0])
    return names


def core_dependencies() -> set[str]:
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
    names = set()
    for spec in project["dependencies"]:
        name = spec.split(";")[0]
        for sep in "<>=!~[ ":
            name = name.split(sep)[0]
        names.add(name.lower())
    return names


def test_module_level_imports_are_core_dependencies():
    allowed = core_dependencies()
    missing = {}
    for path in sorted((REPO_ROOT / "drake_dcm").rglob("*.py")):
        for name in module_level_imports(path):
            if name in sys.stdlib_module_names or name == "drake_dcm":
                continue
            dist = DISTRIBUTION.get(name, name).lower()
            if dist not in allowed:
                missing.setdefault(dist, []).append(str(path.relative_to(REPO_ROOT)))
    assert not missing, f"imported at module level but not in [project] dependencies: {missing}"
