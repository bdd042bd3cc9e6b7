"""Campaign driver: invariance, kill + resume, worker death, config changes, write errors.

Executors, determinism, storage and resume, failure behaviour (docs/theory/robustness-campaign.md), with the
chunk-invariance and kill-and-resume tests, on the driver's self-test workload
(:mod:`uavtrack.experiments.robustness.selftest`), whose values come from
``SeedSequence(seed, spawn_key=(i, c))``.
"""

from __future__ import annotations

import errno
import hashlib
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
import pytest

from uavtrack.experiments.robustness import (
    EXIT_FAILED_CHUNKS,
    EXIT_INTERRUPTED,
    EXIT_WRITE_ERROR,
    KILL_AFTER_ENV,
    CampaignExistsError,
    CampaignStore,
    ConfigMismatchError,
    InlineExecutor,
    run_campaign,
)
from uavtrack.experiments.robustness import store as store_module
from uavtrack.experiments.robustness.selftest import fake_chunk, selftest_config, selftest_plan

PER_CORNER = ("corner", "level", "value", "positive")
CLI = [sys.executable, "-m", "uavtrack.experiments.robustness.selftest"]


def _hashes(out: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((out / "chunks").glob("*"))}


def _assembled(out: Path) -> dict[str, np.ndarray]:
    store = CampaignStore(out)
    return {key: store.assemble(key) for key in PER_CORNER}


def _run(config, out, **kwargs):
    outcome = run_campaign(config, selftest_plan(config), fake_chunk, out, **kwargs)
    return outcome


_REFERENCE: dict[str, dict[str, str]] = {}


def _reference(config, tmp_path_factory) -> dict[str, str]:
    """Chunk-file sha256 of an uninterrupted in-process run (cached per config)."""
    key = repr(sorted(config.items()))
    if key not in _REFERENCE:
        out = tmp_path_factory.mktemp("reference")
        assert _run(config, out, workers=1).exit_code == 0
        _REFERENCE[key] = _hashes(out)
    return _REFERENCE[key]


def test_chunk_size_and_worker_count_invariance(tmp_path):
    """Chunk invariance: chunk sizes 1, 7, 1000 and 1 vs 2 worker processes give identical per-corner arrays."""
    results = {}
    for chunk in (1, 7, 1000):
        out = tmp_path / f"chunk{chunk}"
        outcome = _run(selftest_config(corners_per_level=40, chunk_size=chunk), out, workers=1)
        assert outcome.exit_code == 0 and outcome.complete
        results[chunk] = _assembled(out)
        store = CampaignStore(out)
        chunks = store.load_chunks()
        level_min = [
            np.min([a["env_min"] for cid, a in chunks.items() if cid.startswith(f"L{i:02d}")], axis=0) for i in (0, 1)
        ]
        results[chunk]["level_min"] = np.array(level_min)  # exact aggregate (min) across chunks
    config = selftest_config(corners_per_level=40, chunk_size=7)
    pool = _run(config, tmp_path / "pool", workers=2)
    assert pool.exit_code == 0
    for chunk in (7, 1000):
        for key, value in results[1].items():
            np.testing.assert_array_equal(results[chunk][key], value, err_msg=f"{key}, chunk {chunk}")
            assert results[chunk][key].tobytes() == value.tobytes()
    assert results[1]["corner"].tolist() == list(range(40)) * 2
    assert _hashes(tmp_path / "pool") == _hashes(tmp_path / "chunk7")  # executor-invariant bytes


def test_in_flight_limit_is_twice_the_workers(tmp_path):
    outstanding: list[int] = []
    live: set[Future] = set()

    class Counting(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):
            future = super().submit(fn, *args, **kwargs)
            live.add(future)
            future.add_done_callback(live.discard)
            outstanding.append(len(live))
            return future

    config = selftest_config(corners_per_level=16, chunk_size=2, sleep_s=0.01)
    outcome = _run(config, tmp_path, executor_factory=lambda: Counting(max_workers=1))
    assert outcome.exit_code == 0 and max(outstanding) == 2  # executor_slots(ThreadPool) = 1


def test_resume_after_kill_hook(tmp_path, tmp_path_factory):
    """Kill and resume: a subprocess exits with os._exit(137) after 3 commits; resume completes byte-identically."""
    out = tmp_path / "campaign"
    args = [str(out), "--levels", "0,35", "--corners", "64", "--chunk", "8", "--workers", "1", "--quiet"]
    env = {**os.environ, KILL_AFTER_ENV: "3"}
    proc = subprocess.run(CLI + args, env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 137, proc.stderr
    assert len(_hashes(out)) == 3
    config = selftest_config(levels=(0.0, 35.0), corners_per_level=64, chunk_size=8)
    outcome = _run(config, out, resume=True)
    assert outcome.exit_code == 0 and len(outcome.resumed) == 3 and len(outcome.committed) == 13
    assert _hashes(out) == _reference(config, tmp_path_factory)
    done = [row["chunk_id"] for row in CampaignStore(out).done_records()]
    assert sorted(done) == sorted(set(done)) and len(done) == 16
    assert {row["sha256"] for row in CampaignStore(out).done_records()} == set(_hashes(out).values())


def test_resume_after_sigkill(tmp_path, tmp_path_factory):
    """A real SIGKILL mid-run (plus a stray tmp file) loses only work in flight; resume is byte-identical."""
    out = tmp_path / "campaign"
    args = [str(out), "--corners", "32", "--chunk", "8", "--sleep", "0.05", "--workers", "1", "--quiet"]
    proc = subprocess.Popen(CLI + args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while len(list((out / "chunks").glob("*.npz"))) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    before = _hashes(out)
    assert 2 <= len(before) < 8
    stray = out / "chunks" / "L01_C000024-000032.npz.tmp-99999"
    stray.write_bytes(b"half a chunk")
    config = selftest_config(corners_per_level=32, chunk_size=8, sleep_s=0.05)
    outcome = _run(config, out, resume=True)
    assert outcome.exit_code == 0 and len(outcome.resumed) == len(before)
    assert not stray.exists()
    assert _hashes(out) == _reference(config, tmp_path_factory)
    done = [row["chunk_id"] for row in CampaignStore(out).done_records()]
    assert len(done) == len(set(done)) == 8


def test_existing_campaign_and_changed_config(tmp_path):
    config = selftest_config(corners_per_level=8, chunk_size=4)
    assert _run(config, tmp_path).exit_code == 0
    with pytest.raises(CampaignExistsError, match="resume"):
        _run(config, tmp_path)
    changed = selftest_config(corners_per_level=8, chunk_size=4, seed=7, sleep_s=0.001)
    with pytest.raises(ConfigMismatchError, match=r"seed, selftest\.sleep_s") as info:
        _run(changed, tmp_path, resume=True)
    assert info.value.changed_keys == ["seed", "selftest.sleep_s"]
    with pytest.raises(CampaignExistsError, match="seed"):
        _run(changed, tmp_path)
    again = _run(config, tmp_path, resume=True)  # nothing to do
    assert again.exit_code == 0 and len(again.resumed) == 4 and again.committed == []
    fresh = _run(changed, tmp_path, force_new=True)
    assert fresh.exit_code == 0 and fresh.archived == tmp_path.with_name(f"{tmp_path.name}.old-1")
    assert CampaignStore(fresh.archived).load_manifest()["config"] == config
    assert CampaignStore(tmp_path).load_manifest()["config"] == changed


def test_resume_replaces_corrupt_files_and_repairs_the_index(tmp_path, tmp_path_factory):
    config = selftest_config(corners_per_level=16, chunk_size=4)
    assert _run(config, tmp_path).exit_code == 0
    store = CampaignStore(tmp_path)
    victim = store.chunk_path("L01_C000004-000008")
    victim.write_bytes(victim.read_bytes()[:100])  # a torn file (not via the driver)
    store.done_path.write_text(store.done_path.read_text() + store.done_path.read_text() + '{"chunk_id": "L0')
    (tmp_path / "manifest.json.tmp-123").write_text("{")
    torn = victim.read_bytes()
    outcome = _run(config, tmp_path, resume=True)
    assert outcome.committed == ["L01_C000004-000008"] and len(outcome.resumed) == 7
    aside = victim.with_name(f"{victim.name}.damaged-1")
    assert outcome.set_aside == [aside] and aside.read_bytes() == torn  # moved aside, not destroyed
    assert {k: v for k, v in _hashes(tmp_path).items() if k.endswith(".npz")} == _reference(config, tmp_path_factory)
    assert len(store.done_records()) == 8 and not list(tmp_path.glob("*.tmp-*"))


def test_worker_death_is_retried(tmp_path):
    """A worker that dies (os._exit) on its first attempt: the pool is rebuilt and the run completes."""
    victim = "L00_C000008-000012"
    die = {"chunk_ids": [victim], "mode": "once", "marker_dir": str(tmp_path)}
    config = selftest_config(corners_per_level=16, chunk_size=4, die=die)
    outcome = _run(config, tmp_path / "campaign", workers=2)
    assert outcome.exit_code == 0 and outcome.complete and outcome.retries >= 1
    assert (tmp_path / f"{victim}.died").exists()
    inline = _run(selftest_config(corners_per_level=16, chunk_size=4), tmp_path / "inline")
    for key, value in _assembled(tmp_path / "inline").items():
        assert _assembled(tmp_path / "campaign")[key].tobytes() == value.tobytes()
    assert inline.exit_code == 0
    done = [row["chunk_id"] for row in CampaignStore(tmp_path / "campaign").done_records()]
    assert len(done) == len(set(done)) == 8
    attempts = {row["chunk_id"]: row["attempt"] for row in CampaignStore(tmp_path / "campaign").done_records()}
    assert attempts[victim] == 2


def test_chunk_that_always_dies_goes_to_failed(tmp_path):
    victim = "L01_C000000-000004"
    die = {"chunk_ids": [victim], "mode": "always"}
    config = selftest_config(corners_per_level=8, chunk_size=4, die=die)
    outcome = _run(config, tmp_path, workers=2, max_attempts=3)
    assert outcome.exit_code == EXIT_FAILED_CHUNKS and outcome.failed == [victim]
    store = CampaignStore(tmp_path)
    assert [(r["chunk_id"], r["attempts"]) for r in store.failed_records()] == [(victim, 3)]
    assert "BrokenProcessPool" in store.failed_records()[0]["error"]
    assert sorted(_hashes(tmp_path)) == sorted(
        f"{c}.npz" for c in ["L00_C000000-000004", "L00_C000004-000008", "L01_C000004-000008"]
    )


def test_deterministic_exception_fails_without_retry(tmp_path):
    victim = "L00_C000004-000008"
    config = selftest_config(corners_per_level=8, chunk_size=4, raise_on=[victim])
    outcome = _run(config, tmp_path)
    assert outcome.exit_code == EXIT_FAILED_CHUNKS and outcome.failed == [victim] and outcome.retries == 0
    assert "raises by request" in CampaignStore(tmp_path).failed_records()[0]["error"]
    assert len(outcome.committed) == 3


def test_keyboard_interrupt_exits_130_and_resumes(tmp_path, tmp_path_factory):
    config = selftest_config(corners_per_level=16, chunk_size=4)

    def interrupt_after_three(progress):
        if progress.done_chunks == 3:
            raise KeyboardInterrupt

    outcome = _run(config, tmp_path, progress=interrupt_after_three)
    assert outcome.exit_code == EXIT_INTERRUPTED and outcome.interrupted and len(outcome.committed) == 3
    assert len(_hashes(tmp_path)) == 3
    rates = []
    resumed = _run(config, tmp_path, resume=True, progress=rates.append)
    assert resumed.exit_code == 0 and len(resumed.resumed) == 3
    assert [p.done_chunks for p in rates] == list(range(4, 9)) and rates[-1].corners_done == 32
    assert all(p.rate is not None and p.rate > 0 for p in rates) and rates[-1].eta_s == 0
    assert _hashes(tmp_path) == _reference(config, tmp_path_factory)


def test_write_error_stops_cleanly_and_resumes(tmp_path, monkeypatch, tmp_path_factory):
    config = selftest_config(corners_per_level=16, chunk_size=4)
    original = store_module._atomic_write
    calls = []

    def disk_full_on_third_chunk(path, data):
        if path.parent.name == "chunks":
            calls.append(path)
            if len(calls) == 3:
                tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
                tmp.write_bytes(data[:10])
                tmp.unlink()  # what _atomic_write does on failure
                raise OSError(errno.ENOSPC, "No space left on device")
        original(path, data)

    monkeypatch.setattr(store_module, "_atomic_write", disk_full_on_third_chunk)
    outcome = _run(config, tmp_path)
    assert outcome.exit_code == EXIT_WRITE_ERROR and "No space left" in (outcome.error or "")
    assert len(outcome.committed) == 2 and len(_hashes(tmp_path)) == 2
    assert len(CampaignStore(tmp_path).done_records()) == 2
    monkeypatch.setattr(store_module, "_atomic_write", original)
    resumed = _run(config, tmp_path, resume=True)
    assert resumed.exit_code == 0 and _hashes(tmp_path) == _reference(config, tmp_path_factory)


def test_pool_broken_at_submit_is_rebuilt(tmp_path, tmp_path_factory):
    built = []

    class BreaksOnThirdSubmit(InlineExecutor):
        submitted = 0

        def submit(self, fn, /, *args, **kwargs):
            self.submitted += 1
            if len(built) == 1 and self.submitted == 3:
                raise BrokenProcessPool("simulated")
            return super().submit(fn, *args, **kwargs)

    def factory():
        built.append(BreaksOnThirdSubmit())
        return built[-1]

    config = selftest_config(corners_per_level=16, chunk_size=4)
    outcome = _run(config, tmp_path, executor_factory=factory)
    assert outcome.exit_code == 0 and len(built) == 2 and outcome.retries == 0
    assert _hashes(tmp_path) == _reference(config, tmp_path_factory)


def test_bad_arguments_and_plans_are_invalid_value_errors(tmp_path):
    from dataclasses import replace

    from uavtrack.errors import InvalidValueError, UavtrackError

    config = selftest_config(corners_per_level=16)
    plan = selftest_plan(config)
    cases = [
        ({"max_attempts": 0}, plan, "max_attempts"),
        ({}, [], "plan is empty"),
        ({}, [plan[0], plan[0]], "appears twice"),
        ({}, [replace(plan[0], stop=plan[0].start)], "empty or negative corner range"),
        ({}, [replace(plan[0], campaign_hash="f" * 64)], "carries campaign hash"),
    ]
    for kwargs, bad_plan, match in cases:
        for expected in (InvalidValueError, ValueError, UavtrackError):
            with pytest.raises(expected, match=match):
                run_campaign(config, bad_plan, fake_chunk, tmp_path / "out", **kwargs)
