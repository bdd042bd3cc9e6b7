"""The commands whose outputs must not change under a refactor, and how they are run.

A short but complete run of each job a user runs: the Chapter 2 comparison, a tune with a small
budget, one quadrotor scenario on both plants, a small robustness campaign and an estimate on the
PX4 log. Each runs as ``python -m uavtrack.cli`` in a subprocess, into its own folder.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SWISSLOG = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"

COMMANDS: dict[str, list[str]] = {
    "compare": ["compare", "--out", "{out}", "--quiet"],
    "tune": ["tune", "lq-tracker", "--budget", "6", "--out", "{out}", "--quiet"],
    "quadrotor": ["quadrotor", "track-waypoint", "--out", "{out}", "--quiet"],
    "robustness": ["robustness", "run", "--levels", "0:20:10", "--limit-corners", "16", "--workers", "1",
                   "--out", "{out}", "--quiet"],
    "estimate": ["estimate", "{data}/" + SWISSLOG, "--out", "{out}", "--quiet"],
}
"""Name -> arguments, with ``{out}`` (the command's folder) and ``{data}`` (the shared data folder)."""


def run(name: str, root: Path, data: Path) -> tuple[int, Path]:
    """Run command ``name`` into ``root / name``; returns its exit code and the folder."""
    out = root / name
    args = [arg.format(out=out, data=data) for arg in COMMANDS[name]]
    env = {**os.environ, "COLUMNS": "200", "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1"}
    completed = subprocess.run([sys.executable, "-m", "uavtrack.cli", *args], capture_output=True, text=True,
                               env=env, timeout=900, check=False)
    if completed.returncode not in (0, 1):
        raise RuntimeError(f"uavtrack {' '.join(args)} exited {completed.returncode}: {completed.stderr.strip()}")
    return completed.returncode, out
