"""Architecture rules: one-way imports and no matplotlib below reporting."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

LAYERS = ["linalg", "models", "design", "estimation", "sim", "analysis", "reporting", "experiments", "cli"]
"""Packages from the bottom up; ``design`` and ``estimation`` share a level."""
SOURCE = Path(__file__).resolve().parents[1] / "src" / "uavtrack"


def _level(package: str) -> int:
    return 2 if package == "estimation" else LAYERS.index(package) if package in LAYERS else -1


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            relative = path.relative_to(SOURCE).parts
            base = list(relative[:-1])[: len(relative) - node.level] if node.level > 1 else list(relative[:-1])
            target = [*base, *(node.module.split(".") if node.module else [])]
            found.append(target[0] if target else "")
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("uavtrack."):
            found.append(node.module.split(".")[1])
    return found


def test_imports_flow_one_way():
    violations = []
    for path in SOURCE.rglob("*.py"):
        package = path.relative_to(SOURCE).parts[0].removesuffix(".py")
        own = _level(package)
        if own < 0:
            continue
        for target in _imports(path):
            level = _level(target)
            if level > own and target != package:
                violations.append(f"{path.relative_to(SOURCE)} imports {target}")
    # the result object's plot() convenience forwards to reporting lazily (allowed by docs/architecture.md)
    violations = [v for v in violations if v != "sim/result.py imports reporting"]
    assert violations == []


def test_numerics_do_not_import_matplotlib():
    code = "import uavtrack.sim, uavtrack.analysis, uavtrack.design, sys; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
