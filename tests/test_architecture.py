"""Architecture rules: one-way imports and no matplotlib below reporting."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

LAYERS = ["linalg", "models", "design", "estimation", "sim", "export", "analysis", "reporting", "experiments", "cli"]
"""Packages from the bottom up; ``design`` and ``estimation`` share a level."""
ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "src" / "uavtrack"
SIM_ROOMS = {"linear": set(), "robust": {"linear"}, "logs": set(), "fixed_wing": {"linear"}, "quadrotor": set()}
"""Sub-packages of ``sim`` (all in the sim layer) and the sibling rooms each may import."""
MOVED = {
    "uavtrack.sim.engine", "uavtrack.sim.batch", "uavtrack.sim.result", "uavtrack.sim.scenario",
    "uavtrack.sim.linear_form", "uavtrack.sim.robust_engine", "uavtrack.sim.robust_kernel",
    "uavtrack.sim.corner_plants", "uavtrack.sim.kinematic_flight", "uavtrack.sim.kinematic_profiles",
    "uavtrack.sim.flight_log", "uavtrack.experiments.quadrotor.simulate",
}
"""Old module paths, kept for one release as re-exports of their new rooms; nothing in the repository uses them."""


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
    violations = [v for v in violations if v != "sim/linear/result.py imports reporting"]
    assert violations == []


def _absolute_imports(path: Path, package: list[str]) -> list[str]:
    """Dotted modules that ``path`` (in the package ``package``) imports, with ``from a import b`` as ``a.b`` too."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *(node.module.split(".") if node.module else [])])
            found += [module, *(f"{module}.{alias.name}" for alias in node.names)]
    return found


def test_sim_rooms_import_only_their_allowed_siblings():
    violations = []
    for room, allowed in SIM_ROOMS.items():
        assert (SOURCE / "sim" / room / "__init__.py").is_file(), room
        for path in (SOURCE / "sim" / room).rglob("*.py"):
            package = ["uavtrack", *path.relative_to(SOURCE).parent.parts]
            for module in _absolute_imports(path, package):
                parts = module.split(".")
                if parts[:2] == ["uavtrack", "sim"] and len(parts) > 2 and parts[2] not in {room, *allowed}:
                    violations.append(f"{path.relative_to(SOURCE)} imports {module}")
    assert violations == []


def test_no_code_in_the_repository_imports_the_old_module_paths():
    shims = {ROOT / "src" / (name.replace(".", "/") + ".py") for name in MOVED}
    assert all(path.is_file() for path in shims)
    violations = []
    for top in ("src", "tests", "benchmarks"):
        for path in (ROOT / top).rglob("*.py"):
            if path in shims:
                continue
            parts = path.relative_to(ROOT / top).parent.parts
            for module in _absolute_imports(path, list(parts)):
                if module in MOVED:
                    violations.append(f"{path.relative_to(ROOT)} imports {module}")
    assert violations == []


def test_old_module_paths_still_import():
    code = "import importlib; [importlib.import_module(m) for m in " + repr(sorted(MOVED)) + "]"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_numerics_do_not_import_matplotlib():
    code = "import uavtrack.sim, uavtrack.analysis, uavtrack.design, sys; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_sim_holds_only_its_rooms_and_the_re_exports():
    flat = {path.stem for path in (SOURCE / "sim").glob("*.py")} - {"__init__"}
    assert flat == {name.rsplit(".", 1)[1] for name in MOVED if name.startswith("uavtrack.sim.")}
    rooms = {path.parent.name for path in (SOURCE / "sim").glob("*/__init__.py")}
    assert rooms == set(SIM_ROOMS)
