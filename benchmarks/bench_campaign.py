"""End-to-end mini robustness campaign: storage, a forced kill plus resume, the report, and full-campaign estimates.

LQ tracker, levels 0 and 35 %, the first 512 corners of each, chunk 128 (quick: the same), in
temporary folders (docs/theory/robustness-campaign.md: result storage, measured numbers,
benchmarks). Cases:
(a) ``uninterrupted``: ``run_robustness`` with 2 workers into folder A (wall time, figures included);
(b) ``kill_resume``: ``uavtrack robustness run`` in a subprocess with ``UAVTRACK_ROBUST_KILL_AFTER=3``
into folder B (the driver exits with 137 after its third commit), then ``run_robustness(resume=True)``
in-process; checks: exit status 137, every chunk file byte-identical to A, ``done.jsonl`` lists
each planned chunk exactly once;
(c) ``report``: ``report_campaign`` on A (summary, comparison table, figures);
(d) ``extrapolate_lq`` / ``extrapolate_mm``: the full campaigns (LQ 4096 x 19 corners, MM 32768 x 19)
extrapolated from the measured rates: the LQ rate of (a) and an MM rate from a small MM run (256
corners at 0 and 35 %). Printed next to ``measured_full_s``, the full campaigns timed on the 2-core
reference machine with 2 workers. One JSON line per case on stdout, logs on stderr; the exit status
is non-zero when a check fails (there are no timing assertions).

    python benchmarks/bench_campaign.py [--quick]
"""

from __future__ import annotations

import os

# BLAS pinned to 1 thread in the driver too (as in the executors), before NumPy loads OpenBLAS; spawned workers
# and the CLI subprocess inherit the variables.
os.environ.update(dict.fromkeys(("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import contextlib
import hashlib
import json
import multiprocessing
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from support import environment, log
from uavtrack.experiments.robustness.campaign import RobustnessConfig
from uavtrack.experiments.robustness.driver import KILL_AFTER_ENV
from uavtrack.experiments.robustness.executors import pin_blas_threads
from uavtrack.experiments.robustness.job import report_campaign, run_robustness
from uavtrack.experiments.robustness.plan import plan_chunks
from uavtrack.experiments.robustness.store import CampaignStore

LEVELS = (0.0, 35.0)
CORNERS = 512
CHUNK = 128
WORKERS = 2
KILL_AFTER = 3
MM_CORNERS = 256
FULL_LEVELS = 19  # 0:90:5
FULL_CORNERS = {"lq-tracker": 4096, "minimax": 32768}  # 2^12 and 2^15 per level
MEASURED_FULL_S = {"lq-tracker": 24.0, "minimax": 209.0}  # reference machine, 2 workers (3 min 29 s for MM)











def _chunk_hashes(out: Path) -> dict[str, str]:
    return {path.name: hashlib.sha256(path.read_bytes()).hexdigest() for path in sorted((out / "chunks").glob("*.npz"))}


def _compute_s(out: Path) -> float:
    """Sum of the per-chunk compute wall times in ``done.jsonl`` (resumed lines without a time count 0)."""
    return sum(record.get("wall_s") or 0.0 for record in CampaignStore(out).done_records())


def _end_group(pgid: int, grace_s: float = 5.0) -> bool:
    """Whether anything of the process group ``pgid`` outlived ``grace_s`` (it is then ended).

    Pool workers watch their driver and exit within about a second of its death, so nothing should be left.
    """
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return False
        time.sleep(0.05)
    try:
        os.killpg(pgid, signal.SIGTERM)
    except ProcessLookupError:
        return False
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pgid, signal.SIGKILL)
    return True


def _spawn_startup_s() -> float:
    """Seconds for a fresh spawn pool of 2 workers to return a trivial task from each (imports uavtrack)."""
    start = time.perf_counter()
    with ProcessPoolExecutor(WORKERS, mp_context=multiprocessing.get_context("spawn"),
                             initializer=pin_blas_threads) as pool:
        for future in [pool.submit(pin_blas_threads) for _ in range(WORKERS)]:
            future.result()
        return time.perf_counter() - start


def _same(a: object, b: object) -> bool:
    """Equal summaries (compared as JSON, so that NaN entries compare equal)."""
    return a is not None and json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def _timed_run(config: RobustnessConfig, out: Path, **kwargs) -> tuple[float, object, dict | None]:
    start = time.perf_counter()
    outcome, summary = run_robustness(config, out, workers=WORKERS, **kwargs)
    return time.perf_counter() - start, outcome, summary


def _extrapolate(controller: str, corners: int, driver_s: float, compute_s: float, startup_s: float) -> dict:
    """Full-campaign wall time from a mini run: start-up + corners / rate, rate from the chunk compute times."""
    full = FULL_CORNERS[controller] * FULL_LEVELS
    rate_end_to_end = corners / driver_s
    rate_parallel = WORKERS * corners / compute_s  # both workers busy: the chunk times include their contention
    estimate = startup_s + full / rate_parallel
    return {"full_corners": full, "corners_measured": corners, "corners_per_s": rate_end_to_end,
            "corners_per_s_parallel_compute": rate_parallel, "extrapolated_full_s": estimate,
            "extrapolated_full_s_end_to_end_rate": full / rate_end_to_end,
            "measured_full_s": MEASURED_FULL_S[controller],
            "ratios": {"extrapolated_over_measured": estimate / MEASURED_FULL_S[controller]}}


def _clock(seconds: float) -> str:
    minutes, secs = divmod(round(seconds), 60)
    return f"{minutes} min {secs:02d} s" if minutes else f"{secs} s"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the same mini campaign (it already fits)")
    args = parser.parse_args()
    loadavg_start = os.getloadavg()[0]
    config = RobustnessConfig(controller="lq-tracker", levels_pct=LEVELS, limit_corners=CORNERS, chunk_size=CHUNK)
    plan = plan_chunks(LEVELS, config.corners_per_level(), CHUNK)
    planned = [spec.chunk_id for spec in plan]
    total = sum(spec.n_corners for spec in plan)
    common = {"bench": "campaign", "quick": args.quick, "levels_pct": list(LEVELS), "corners": total,
              "chunk": CHUNK, "chunks": len(plan), "workers": WORKERS}
    cases: list[dict[str, object]] = []
    ok = True

    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        root = Path(tmp)
        dir_a, dir_b, dir_mm = root / "A", root / "B", root / "MM"

        log(f"(a) uninterrupted: LQ {len(plan)} chunks, {total} corners, {WORKERS} workers")
        wall_a, outcome_a, summary_a = _timed_run(config, dir_a)
        reference = _chunk_hashes(dir_a)
        good = outcome_a.exit_code == 0 and outcome_a.complete and summary_a is not None and len(reference) == len(plan)
        ok &= good
        cases.append({**common, "case": "uninterrupted", "controller": "lq-tracker", "wall_s": wall_a,
                      "driver_wall_s": outcome_a.wall_s, "corners_per_s": total / wall_a,
                      "checks": {"exit_code": outcome_a.exit_code, "chunk_files": len(reference), "ok": good}})

        log(f"(b) CLI run with {KILL_AFTER_ENV}={KILL_AFTER}, then resume")
        command = [sys.executable, "-m", "uavtrack.cli", "robustness", "run",
                   "--levels", ",".join(f"{v:g}" for v in LEVELS), "--limit-corners", str(CORNERS),
                   "--chunk", str(CHUNK), "--out", str(dir_b), "--workers", str(WORKERS), "--quiet"]
        start = time.perf_counter()
        # Its own session, so that any pool worker outliving the killed driver is found (and ended) through
        # that process group; output to a file, which the workers may hold open.
        with (root / "killed.log").open("w") as sink:
            cli = subprocess.Popen(command, env={**os.environ, KILL_AFTER_ENV: str(KILL_AFTER)}, stdout=sink,
                                   stderr=subprocess.STDOUT, start_new_session=True)
            try:
                returncode = cli.wait(timeout=300)
                killed_s = time.perf_counter() - start
            finally:
                orphans = _end_group(cli.pid)
        survived = sorted(path.name for path in (dir_b / "chunks").glob("*.npz"))
        if returncode != 137:
            log((root / "killed.log").read_text()[-2000:])
        resume_s, outcome_b, summary_b = _timed_run(config, dir_b, resume=True)
        hashes_b = _chunk_hashes(dir_b)
        done_ids = [record.get("chunk_id") for record in CampaignStore(dir_b).done_records()]
        checks = {
            "killed_exit_code": returncode,
            "orphaned_workers_left": orphans,
            "chunks_before_resume": len(survived),
            "resumed_chunks": len(outcome_b.resumed),
            "recomputed_chunks": len(outcome_b.committed),
            "resume_exit_code": outcome_b.exit_code,
            "chunk_files_identical_to_uninterrupted": hashes_b == reference,
            "done_jsonl_each_chunk_once": sorted(done_ids) == sorted(planned) and len(done_ids) == len(set(done_ids)),
            "summary_equal_to_uninterrupted": _same(summary_b, summary_a),
        }
        good = (returncode == 137 and len(survived) >= KILL_AFTER and outcome_b.exit_code == 0
                and outcome_b.complete and checks["chunk_files_identical_to_uninterrupted"]
                and checks["done_jsonl_each_chunk_once"] and checks["summary_equal_to_uninterrupted"])
        checks["ok"] = good
        ok &= good
        cases.append({**common, "case": "kill_resume", "controller": "lq-tracker", "killed_run_s": killed_s,
                      "resume_wall_s": resume_s, "checks": checks})

        log("(c) report")
        start = time.perf_counter()
        summary_r = report_campaign(dir_a, figures=True)
        report_s = time.perf_counter() - start
        good = _same(summary_r, summary_a) and (dir_a / "comparison.md").is_file()
        ok &= good
        cases.append({**common, "case": "report", "controller": "lq-tracker", "wall_s": report_s,
                      "figures": sorted(p.name for p in (dir_a / "report").glob("*") if p.is_file()),
                      "checks": {"summary_equal_to_run": _same(summary_r, summary_a), "ok": good}})

        log(f"(d) MM mini run: {MM_CORNERS} corners at {LEVELS}")
        mm_config = RobustnessConfig(controller="minimax", levels_pct=LEVELS, limit_corners=MM_CORNERS,
                                     chunk_size=CHUNK)
        mm_total = len(LEVELS) * mm_config.corners_per_level()
        mm_wall, outcome_mm, _ = _timed_run(mm_config, dir_mm, figures=False)
        good = outcome_mm.exit_code == 0 and outcome_mm.complete
        ok &= good
        startup_s = _spawn_startup_s()
        rates: dict[str, float] = {}
        for controller, corners, outcome, out in (("lq-tracker", total, outcome_a, dir_a),
                                                   ("minimax", mm_total, outcome_mm, dir_mm)):
            estimate = _extrapolate(controller, corners, outcome.wall_s, _compute_s(out), startup_s)
            log(f"    {controller}: {estimate['full_corners']} corners ~ {_clock(estimate['extrapolated_full_s'])} "
                f"with {WORKERS} workers (measured on the reference machine: "
                f"{_clock(estimate['measured_full_s'])})")
            case = {**common, "case": "extrapolate_" + ("lq" if controller == "lq-tracker" else "mm"),
                    "controller": controller, "corners": corners, "chunks": len(outcome.committed),
                    "spawn_startup_s": startup_s, **estimate,
                    "note": "rates from levels 0 and 35 % with chunk 128; the full campaign has 19 levels, whose "
                            "unstable corners are not simulated, and chunk 2048, so the estimate runs high"}
            rates[controller] = estimate["corners_per_s_parallel_compute"]
            if controller == "minimax":
                case["mm_wall_s"] = mm_wall
                case["ratios"]["mm_over_lq_cost_per_corner"] = rates["lq-tracker"] / rates["minimax"]
                case["checks"] = {"exit_code": outcome_mm.exit_code, "ok": good}
            cases.append(case)

    env = environment(loadavg_start)
    for case in cases:
        print(json.dumps({**case, "env": env}))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
