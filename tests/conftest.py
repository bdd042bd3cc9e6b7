"""Shared fixtures: the Ultrastick nominal design and the location of the shared data folder."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from uavtrack.experiments.config import LQTrackerConfig
from uavtrack.models.ultrastick import design_model


def shared_data_dir() -> Path | None:
    """``$UAVTRACK_DATA`` or the ``shared/data`` folder beside the repository, when present."""
    env = os.environ.get("UAVTRACK_DATA")
    candidates = [Path(env)] if env else []
    root = Path(__file__).resolve().parents[1]
    candidates += [root.parent / "shared" / "data", root / "shared" / "data"]
    return next((c for c in candidates if c.is_dir()), None)


@pytest.fixture(scope="session")
def data_dir() -> Path:
    found = shared_data_dir()
    if found is None:
        pytest.skip("shared data folder not found: set UAVTRACK_DATA or place ../shared/data beside the repo")
    return found


@pytest.fixture(scope="session")
def model():
    return design_model()


@pytest.fixture(scope="session")
def tracker():
    return LQTrackerConfig().design()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20131212)


@pytest.fixture
def random_system():
    """Factory of random discrete systems with one integrator (eigenvalue 1) and full-rank C_r."""
    return _random_system


def _random_system(rng: np.random.Generator, n: int = 4, m: int = 2, r: int = 2):
    """A random discrete system with one integrator (eigenvalue 1), full-rank C_r."""
    from uavtrack.models import LinearSystem

    A = rng.normal(size=(n, n)) * 0.3
    A[0, :] = 0.0
    A[0, 0] = 1.0
    A[0, 1] = 0.1
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(r, n))
    return LinearSystem(A=A, B=B, C=C, dt=0.1)
