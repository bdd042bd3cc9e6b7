"""Executor selection, BLAS pinning and progress lines (docs/theory/robustness-campaign.md, executors and progress)."""

from __future__ import annotations

import io
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import pytest

from uavtrack.errors import InvalidValueError, UavtrackError
from uavtrack.experiments.robustness import (
    ChunkSpec,
    ClusterUnavailableError,
    InlineExecutor,
    Progress,
    ProgressPrinter,
    executor_slots,
    format_progress,
    make_executor,
    pin_blas_threads,
)
from uavtrack.experiments.robustness.executors import BLAS_THREAD_VARIABLES


@pytest.fixture
def clean_env(monkeypatch):
    """Let the tests set BLAS variables and DASK_SCHEDULER_ADDRESS without leaking them."""
    for name in (*BLAS_THREAD_VARIABLES, "DASK_SCHEDULER_ADDRESS"):
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


def test_inline_executor_runs_in_process():
    executor = InlineExecutor()
    assert executor.submit(os.getpid).result() == os.getpid()
    failing = executor.submit(int, "not a number")
    assert isinstance(failing.exception(), ValueError)

    def interrupt():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        executor.submit(interrupt)
    executor.shutdown()
    with pytest.raises(RuntimeError):
        executor.submit(os.getpid)


def test_selection_order(clean_env):
    assert isinstance(make_executor(1), InlineExecutor)
    assert isinstance(make_executor(4, small_job=True), InlineExecutor)
    pool = make_executor(2)
    try:
        assert isinstance(pool, ProcessPoolExecutor) and executor_slots(pool) == 2
        assert pool._mp_context.get_start_method() == "spawn"  # type: ignore[attr-defined]
        assert all(os.environ[name] == "1" for name in BLAS_THREAD_VARIABLES)
    finally:
        pool.shutdown()
    with pytest.raises(ValueError, match="workers"):
        make_executor(0)
    with pytest.raises(InvalidValueError, match="workers"):
        make_executor(0)


def test_scheduler_without_distributed_names_the_extra(clean_env):
    clean_env.setitem(sys.modules, "distributed", None)
    with pytest.raises(ClusterUnavailableError, match=r"pip install 'uavtrack\[cluster\]'") as info:
        make_executor(2, scheduler="tcp://10.0.0.1:8786")
    assert isinstance(info.value, UavtrackError) and isinstance(info.value, ImportError)
    clean_env.setenv("DASK_SCHEDULER_ADDRESS", "tcp://10.0.0.2:8786")
    with pytest.raises(ClusterUnavailableError, match=r"10\.0\.0\.2"):  # the environment wins over workers
        make_executor(1)
    with pytest.raises(ClusterUnavailableError, match=r"10\.0\.0\.1"):  # the argument wins over the environment
        make_executor(1, scheduler="tcp://10.0.0.1:8786")


def test_pin_blas_threads_is_idempotent(clean_env):
    pin_blas_threads()
    pin_blas_threads()
    assert all(os.environ[name] == "1" for name in BLAS_THREAD_VARIABLES)


def test_progress_line_format():
    spec = ChunkSpec("", 7, 35.0, 0, 2048)
    line = format_progress(Progress(21, 38, 43008, 77824, 2300.4, 15.2, spec), "LQ")
    assert line == "LQ L=35% chunks 21/38 43 008/77 824 corners 2 300 corners/s ETA 0:15"
    assert format_progress(Progress(0, 38, 0, 77824, None, None)) == "chunks 0/38 0/77 824 corners – corners/s ETA –"
    assert format_progress(Progress(1, 2, 1, 2, 1.0, 3725.0)).endswith("ETA 1:02:05")


def test_progress_printer_throttles_and_quiet():
    now = [0.0]
    stream = io.StringIO()
    printer = ProgressPrinter("MM", stream=stream, clock=lambda: now[0])
    for k in range(1, 11):
        now[0] = 0.5 * k
        printer(Progress(k, 10, 100 * k, 1000, 200.0, (1000 - 100 * k) / 200.0))
    lines = stream.getvalue().splitlines()
    assert [line.split()[2] for line in lines] == ["1/10", "5/10", "9/10", "10/10"]  # every 2 s, and the last
    quiet = io.StringIO()
    silent = ProgressPrinter("MM", quiet=True, stream=quiet)
    silent(Progress(10, 10, 1000, 1000, 1.0, 0.0))
    assert quiet.getvalue() == ""
