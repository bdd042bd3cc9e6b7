"""What the robustness benchmarks share: logging to stderr and the environment block of each JSON line
(docs/theory/robustness-campaign.md, benchmarks)."""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np

from uavtrack.experiments.outputs import git_revision

__all__ = ["environment", "log"]


def log(message: str) -> None:
    """A progress line on stderr (stdout carries only the JSON lines)."""
    print(message, file=sys.stderr, flush=True)


def environment(loadavg_start: float | None = None, **extra: Any) -> dict[str, Any]:
    """Versions, CPUs, BLAS threads, load average and commit; ``loadavg_end`` too when the start is given."""
    import scipy

    revision = git_revision()
    env: dict[str, Any] = {"python": sys.version.split()[0], "numpy": np.__version__, "scipy": scipy.__version__,
                           **extra, "cpus": os.cpu_count(),
                           "blas_threads": int(os.environ.get("OPENBLAS_NUM_THREADS", "0")) or None,
                           "loadavg_start": os.getloadavg()[0] if loadavg_start is None else loadavg_start,
                           "commit": revision[:9] if revision else None}
    if loadavg_start is not None:
        env["loadavg_end"] = os.getloadavg()[0]
    return env
