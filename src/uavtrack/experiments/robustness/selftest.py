"""Self-test workload of the campaign driver (the chunk-invariance and kill-and-resume tests).

:func:`fake_chunk` is a deterministic, physics-free chunk function: every corner's values come from
``SeedSequence(seed, spawn_key=(i, c))``, so results depend only on (config, corner id), exactly like
the real engine (docs/theory/robustness-campaign.md, determinism). It can sleep per chunk and simulate
worker deaths, which makes it the workload of the driver tests and of ``benchmarks/bench_parallel.py``.

Run a self-test campaign from the command line (used by the kill/resume tests)::

    python -m uavtrack.experiments.robustness.selftest OUT [--levels 0,35] [--corners 64] [--chunk 8]
        [--workers N] [--scheduler ADDR] [--sleep S] [--resume] [--quiet]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .plan import ChunkSpec, plan_chunks

__all__ = ["fake_chunk", "main", "selftest_config", "selftest_plan"]


def selftest_config(
    *,
    seed: int = 20131212,
    levels: Sequence[float] = (0.0, 35.0),
    corners_per_level: int = 64,
    chunk_size: int = 8,
    n_values: int = 4,
    sleep_s: float = 0.0,
    die: dict[str, Any] | None = None,
    raise_on: Sequence[str] = (),
) -> dict[str, Any]:
    """Config of a self-test campaign.

    Parameters
    ----------
    seed : int
        Root seed of the per-corner streams.
    levels, corners_per_level, chunk_size
        Grid and chunking (see :func:`~.plan.plan_chunks`).
    n_values : int
        Values per corner.
    sleep_s : float
        Seconds each chunk sleeps (simulated work).
    die : dict, optional
        Simulated worker death: ``{"chunk_ids": [...], "mode": "once" | "always", "marker_dir": str}``.
        ``"once"`` dies on the first execution only (a marker file records it); the worker calls
        ``os._exit(99)``. Never done in the driver process itself: there it raises ``RuntimeError``.
    raise_on : sequence of str
        Chunk ids whose execution raises ``ValueError`` (a deterministic bug).
    """
    return {
        "workload": "uavtrack.robustness.selftest/1",
        "seed": int(seed),
        "levels": [float(level) for level in levels],
        "corners_per_level": int(corners_per_level),
        "chunk_size": int(chunk_size),
        "selftest": {
            "n_values": int(n_values),
            "sleep_s": float(sleep_s),
            "die": die or {},
            "raise_on": list(raise_on),
        },
    }


def selftest_plan(config: dict[str, Any]) -> list[ChunkSpec]:
    """The chunk plan of a self-test config."""
    return plan_chunks(config["levels"], config["corners_per_level"], config["chunk_size"])


def _maybe_die(spec: ChunkSpec, die: dict[str, Any]) -> None:
    if spec.chunk_id not in die.get("chunk_ids", ()):
        return
    if die.get("mode", "once") == "once":
        marker = Path(die["marker_dir"]) / f"{spec.chunk_id}.died"
        if marker.exists():
            return
        marker.touch()
    if multiprocessing.parent_process() is None:
        raise RuntimeError(f"simulated worker death of {spec.chunk_id} refused in the driver process")
    os._exit(99)


def fake_chunk(spec: ChunkSpec, config: dict[str, Any]) -> dict[str, Any]:
    """Deterministic per-corner values of one chunk (the driver's self-test workload).

    Returns
    -------
    dict
        ``corner`` (int64 [N]), ``level`` (int64 [N]), ``value`` (float64 [N, n_values]) drawn from
        ``default_rng(SeedSequence(seed, spawn_key=(i, c)))`` and scaled by ``1 + L/100``,
        ``positive`` (bool [N]), chunk envelopes ``env_min``/``env_max`` ([n_values]) and ``meta``
        with ``counts.positive``.
    """
    options = config["selftest"]
    _maybe_die(spec, options.get("die", {}))
    if spec.chunk_id in options.get("raise_on", ()):
        raise ValueError(f"self-test chunk {spec.chunk_id} raises by request")
    n_values = int(options["n_values"])
    corners = spec.corners()
    value = np.empty((corners.size, n_values))
    for row, c in enumerate(corners):
        stream = np.random.SeedSequence(config["seed"], spawn_key=(spec.level_index, int(c)))
        value[row] = np.random.default_rng(stream).standard_normal(n_values) * (1.0 + spec.level_pct / 100.0)
    if options.get("sleep_s", 0.0):
        time.sleep(float(options["sleep_s"]))
    positive = value[:, 0] > 0.0
    return {
        "corner": corners,
        "level": np.full(corners.size, spec.level_index, dtype=np.int64),
        "value": value,
        "positive": positive,
        "env_min": value.min(axis=0),
        "env_max": value.max(axis=0),
        "meta": {"counts": {"positive": int(positive.sum())}},
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line self-test campaign; returns the driver's exit code."""
    from . import selftest as module  # the importable module, also when run as __main__
    from .driver import ProgressPrinter, run_campaign

    parser = argparse.ArgumentParser(prog="python -m uavtrack.experiments.robustness.selftest")
    parser.add_argument("out", type=Path)
    parser.add_argument("--levels", default="0,35")
    parser.add_argument("--corners", type=int, default=64)
    parser.add_argument("--chunk", type=int, default=8)
    parser.add_argument("--seed", type=int, default=20131212)
    parser.add_argument("--sleep", type=float, default=0.0)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--scheduler", default=None)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    config = module.selftest_config(
        seed=args.seed,
        levels=[float(x) for x in args.levels.split(",")],
        corners_per_level=args.corners,
        chunk_size=args.chunk,
        sleep_s=args.sleep,
    )
    printer = ProgressPrinter("selftest", quiet=args.quiet)
    outcome = run_campaign(
        config,
        module.selftest_plan(config),
        module.fake_chunk,
        args.out,
        resume=args.resume,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=printer,
    )
    printer.summary(outcome)
    return outcome.exit_code


if __name__ == "__main__":
    raise SystemExit(main())
