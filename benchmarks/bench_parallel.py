"""One chunk list of the robustness campaign on inline vs a process pool vs a Dask LocalCluster, in one run.

The LQ campaign's levels 0 and 35 %, the first 2048 corners of each (quick: 1024), chunk 256, run
through the campaign driver (``run_campaign``) three times, each into its own temporary folder:
(a) in-process (``InlineExecutor``), (b) a spawn ``ProcessPoolExecutor`` with 2 workers, (c) a Dask
``LocalCluster`` with 2 single-threaded worker processes when ``distributed`` is installed. A fourth
case measures the spawn start-up cost alone: a pool running a trivial task, and a pool running a
one-corner chunk (worker start + ``import uavtrack`` + the per-process campaign setup). The headline
is ``parallel_speedup`` (inline wall time over parallel wall time, start-up included); the check is
that all executors write byte-identical chunk files (SHA-256 of every ``chunks/*.npz``;
docs/theory/robustness-campaign.md, determinism).
One JSON line per case on stdout, logs on stderr; the exit status is non-zero when a check fails.

    python benchmarks/bench_parallel.py [--quick]
"""

from __future__ import annotations

import os

# BLAS pinned to 1 thread in the driver too (as in the executors), before NumPy loads OpenBLAS, so that the
# inline case is not helped or hurt by threaded BLAS; spawned workers inherit the variables.
os.environ.update(dict.fromkeys(("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import hashlib
import json
import multiprocessing
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from support import environment, log
from uavtrack.experiments.robustness.campaign import RobustnessConfig, robustness_chunk
from uavtrack.experiments.robustness.driver import execute_chunk, run_campaign
from uavtrack.experiments.robustness.executors import InlineExecutor, pin_blas_threads
from uavtrack.experiments.robustness.plan import ChunkSpec, campaign_hash, plan_chunks

LEVELS = (0.0, 35.0)
CHUNK = 256
WORKERS = 2











def _distributed_version() -> str | None:
    try:
        import distributed
    except ImportError:
        return None
    return str(distributed.__version__)


def _chunk_hashes(out: Path) -> dict[str, str]:
    return {path.name: hashlib.sha256(path.read_bytes()).hexdigest() for path in sorted((out / "chunks").glob("*.npz"))}


def _run(config: dict, plan: list[ChunkSpec], out: Path, **executor) -> tuple[float, bool, dict[str, str]]:
    start = time.perf_counter()
    outcome = run_campaign(config, plan, robustness_chunk, out, **executor)
    wall_s = time.perf_counter() - start
    ok = outcome.exit_code == 0 and outcome.complete
    return wall_s, ok, _chunk_hashes(out)


def _spawn_startup(config: dict, plan: list[ChunkSpec]) -> dict[str, float]:
    """Seconds for a fresh spawn pool to return (a) a trivial task from each of 2 workers, (b) one 1-corner chunk."""
    context = multiprocessing.get_context("spawn")
    start = time.perf_counter()
    with ProcessPoolExecutor(WORKERS, mp_context=context, initializer=pin_blas_threads) as pool:
        for future in [pool.submit(pin_blas_threads) for _ in range(WORKERS)]:
            future.result()
        trivial_s = time.perf_counter() - start
    tiny = ChunkSpec(campaign_hash(config), plan[-1].level_index, plan[-1].level_pct, 0, 1)
    start = time.perf_counter()
    with ProcessPoolExecutor(1, mp_context=context, initializer=pin_blas_threads) as pool:
        pool.submit(execute_chunk, robustness_chunk, tiny, config).result()
        first_chunk_s = time.perf_counter() - start
    return {"trivial_task_s": trivial_s, "first_chunk_s": first_chunk_s}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1024 corners per level instead of 2048")
    args = parser.parse_args()
    loadavg_start = os.getloadavg()[0]
    corners = 1024 if args.quick else 2048
    config_model = RobustnessConfig(controller="lq-tracker", levels_pct=LEVELS, limit_corners=corners,
                                    chunk_size=CHUNK)
    config = config_model.hashed()
    plan = plan_chunks(LEVELS, config_model.corners_per_level(), CHUNK)
    total = sum(spec.n_corners for spec in plan)
    common = {"bench": "parallel", "quick": args.quick, "controller": "lq-tracker", "levels_pct": list(LEVELS),
              "corners": total, "chunk": CHUNK, "chunks": len(plan)}
    cases: list[dict[str, object]] = []
    ok = True

    with tempfile.TemporaryDirectory(prefix="bench_parallel_") as tmp:
        root = Path(tmp)
        log(f"inline: {len(plan)} chunks, {total} corners")
        inline_s, inline_ok, reference = _run(config, plan, root / "inline", workers=1,
                                              executor_factory=InlineExecutor)
        ok &= inline_ok and len(reference) == len(plan)
        cases.append({**common, "case": "inline", "workers": 1, "wall_s": inline_s, "corners_per_s": total / inline_s,
                      "checks": {"complete": inline_ok, "chunk_files": len(reference),
                                 "ok": inline_ok and len(reference) == len(plan)}})

        log(f"process pool: {WORKERS} spawn workers")
        pool_s, pool_ok, pool_hashes = _run(config, plan, root / "pool", workers=WORKERS)
        identical = pool_hashes == reference
        ok &= pool_ok and identical
        cases.append({**common, "case": "process_pool", "workers": WORKERS, "wall_s": pool_s,
                      "corners_per_s": total / pool_s, "ratios": {"parallel_speedup": inline_s / pool_s},
                      "checks": {"complete": pool_ok, "chunk_files_identical_to_inline": identical,
                                 "ok": pool_ok and identical}})

        try:
            from distributed import LocalCluster
        except ImportError:
            cases.append({**common, "case": "dask_local_cluster", "skipped": "distributed not installed"})
        else:
            log(f"dask: LocalCluster with {WORKERS} worker processes")
            start = time.perf_counter()
            with LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                cluster_start_s = time.perf_counter() - start
                dask_s, dask_ok, dask_hashes = _run(config, plan, root / "dask", scheduler=cluster.scheduler_address)
            identical = dask_hashes == reference
            ok &= dask_ok and identical
            cases.append({**common, "case": "dask_local_cluster", "workers": WORKERS, "wall_s": dask_s,
                          "cluster_start_s": cluster_start_s, "corners_per_s": total / dask_s,
                          "ratios": {"parallel_speedup": inline_s / dask_s,
                                     "dask_over_process_pool": pool_s / dask_s},
                          "checks": {"complete": dask_ok, "chunk_files_identical_to_inline": identical,
                                     "ok": dask_ok and identical}})

    log("spawn start-up")
    startup = _spawn_startup(config, plan)
    net = pool_s - startup["first_chunk_s"]
    cases.append({**common, "case": "spawn_startup", "workers": WORKERS, **startup,
                  "ratios": {"parallel_speedup_net_of_startup": inline_s / net if net > 0 else None},
                  "note": "first_chunk_s: one spawn worker, import uavtrack, campaign setup, 1 corner; "
                          "net speedup subtracts it from the pool's wall time (an estimate)"})

    env = environment(loadavg_start, distributed=_distributed_version())
    for case in cases:
        print(json.dumps({**case, "env": env}))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
