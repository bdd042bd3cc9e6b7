"""Campaign driver on a real Dask cluster on loopback (docs/theory/robustness-campaign.md, executors and determinism).

A scheduler and two single-threaded workers run as separate processes; the chunk files must be
byte-identical to a local process-pool run.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import pytest

from uavtrack.experiments.robustness import CampaignStore, run_campaign
from uavtrack.experiments.robustness.selftest import fake_chunk, selftest_config, selftest_plan

distributed = pytest.importorskip("distributed")

def _hashes(out: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((out / "chunks").glob("*"))}




def test_dask_cluster_gives_identical_chunk_files(cluster, tmp_path, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    config = selftest_config(corners_per_level=24, chunk_size=4, sleep_s=0.02)
    plan = selftest_plan(config)
    started = time.monotonic()
    dask_run = run_campaign(config, plan, fake_chunk, tmp_path / "dask", scheduler=cluster, workers=1)
    assert dask_run.exit_code == 0 and dask_run.complete, CampaignStore(tmp_path / "dask").failed_records()
    assert time.monotonic() - started < 30
    pool_run = run_campaign(config, plan, fake_chunk, tmp_path / "pool", workers=2)
    assert pool_run.exit_code == 0
    assert _hashes(tmp_path / "dask") == _hashes(tmp_path / "pool")
    assert len(_hashes(tmp_path / "dask")) == 12
    # DASK_SCHEDULER_ADDRESS selects the cluster too (over workers): resume recomputes a lost chunk there
    lost = tmp_path / "dask" / "chunks" / "L01_C000008-000012.npz"
    lost.unlink()
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster)
    again = run_campaign(config, plan, fake_chunk, tmp_path / "dask", resume=True, workers=2)
    assert again.exit_code == 0 and again.committed == [lost.stem] and len(again.resumed) == 11
    assert _hashes(tmp_path / "dask") == _hashes(tmp_path / "pool")
