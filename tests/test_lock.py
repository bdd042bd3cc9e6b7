"""The locked install: ``requirements.lock`` agrees with ``pyproject.toml`` and with the environment.

``make demo`` and ``make test`` install every dependency from the lock (exact versions, hashes);
``pyproject.toml`` keeps the ranges for people who install the package into their own environment.
These tests fail when the two drift apart: a dependency added to ``pyproject.toml`` but not locked,
a locked version outside its range, an extra the Makefile does not install, or an environment that
was not installed from the lock.
"""

from __future__ import annotations

import os
import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s\\;]+)")


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _lock_entries() -> dict[str, tuple[str, list[str], list[str]]]:
    """``name -> (version, hashes, via)`` for every pin of the lock file."""
    entries: dict[str, tuple[str, list[str], list[str]]] = {}
    current = None
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        match = PIN.match(line)
        if match:
            current = canonicalize_name(match[1])
            entries[current] = (match[2], [], [])
        elif current and "--hash=sha256:" in line:
            entries[current][1].append(line.split("--hash=sha256:")[1].split()[0])
        elif current and line.strip().startswith("#"):
            entries[current][2].append(line.strip().lstrip("#").strip().removeprefix("via").strip())
    return entries


def _makefile_extras() -> list[str]:
    match = re.search(r"^EXTRAS\s*:=\s*(\S+)", (ROOT / "Makefile").read_text(), re.MULTILINE)
    assert match, "the Makefile defines EXTRAS"
    return match[1].split(",")


def _required() -> list[Requirement]:
    project = _pyproject()["project"]
    requirements = [Requirement(text) for text in project["dependencies"]]
    for extra in _makefile_extras():
        requirements += [Requirement(text) for text in project["optional-dependencies"][extra]]
    requirements += [Requirement(text) for text in _pyproject()["build-system"]["requires"]]
    return requirements


def test_makefile_installs_every_extra():
    extras = set(_pyproject()["project"]["optional-dependencies"])
    assert set(_makefile_extras()) == extras, "every extra goes into the Makefile's EXTRAS and the lock"


def test_every_requirement_is_locked_within_its_range():
    lock = _lock_entries()
    problems = []
    for requirement in _required():
        if requirement.marker is not None and not requirement.marker.evaluate():
            continue
        name = canonicalize_name(requirement.name)
        if name not in lock:
            problems.append(f"{requirement} is not in requirements.lock (run `make lock`)")
        elif not requirement.specifier.contains(lock[name][0], prereleases=True):
            problems.append(f"{requirement}: the lock pins {lock[name][0]} (run `make lock`)")
    assert problems == []


def test_every_pin_has_hashes_and_no_direct_pin_is_stale():
    lock = _lock_entries()
    direct = {canonicalize_name(r.name) for r in _required()}
    assert all(hashes for _, hashes, _ in lock.values()), "hash-checked installs need a hash for every pin"
    stale = [name for name, (_, _, via) in lock.items()
             if any(v.startswith("uavtrack") for v in via) and name not in direct]
    assert stale == [], f"locked as direct dependencies but not in pyproject.toml: {stale}"


@pytest.mark.skipif(os.environ.get("UAVTRACK_UNLOCKED") == "1",
                    reason="`make test-latest` runs the suite on the newest versions, not the lock's")
@pytest.mark.parametrize("name", ["numpy", "scipy", "control", "mypy", "ruff", "pytest"])
def test_environment_was_installed_from_the_lock(name):
    assert metadata.version(name) == _lock_entries()[canonicalize_name(name)][0], (
        f"{name} in this environment differs from requirements.lock: install with `make test`")
