"""Robustness campaigns: chunk plan, crash-safe storage, executors and the generic driver.

Spec robustness.md §4.3–§4.6 and §6. The driver is independent of the physics: it runs a list of
:class:`ChunkSpec` through a top-level pure chunk function and stores the results crash-safely.
"""

from .driver import (
    EXIT_FAILED_CHUNKS,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_WRITE_ERROR,
    KILL_AFTER_ENV,
    CampaignOutcome,
    ChunkFn,
    ChunkResult,
    Progress,
    ProgressPrinter,
    execute_chunk,
    format_progress,
    run_campaign,
)
from .executors import (
    ClusterUnavailableError,
    DaskExecutor,
    InlineExecutor,
    SchedulerUnreachableError,
    executor_slots,
    make_executor,
    pin_blas_threads,
)
from .plan import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_MEM_BUDGET,
    ChunkSpec,
    campaign_hash,
    canonical_json,
    effective_chunk_size,
    plan_chunks,
)
from .store import (
    CampaignError,
    CampaignExistsError,
    CampaignStore,
    ChunkCheck,
    ChunkRecord,
    ConfigMismatchError,
    DeterminismError,
    NoCampaignError,
    config_diff,
)

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_MEM_BUDGET",
    "EXIT_FAILED_CHUNKS",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_WRITE_ERROR",
    "KILL_AFTER_ENV",
    "CampaignError",
    "CampaignExistsError",
    "CampaignOutcome",
    "CampaignStore",
    "ChunkCheck",
    "ChunkFn",
    "ChunkRecord",
    "ChunkResult",
    "ChunkSpec",
    "ClusterUnavailableError",
    "ConfigMismatchError",
    "DaskExecutor",
    "DeterminismError",
    "InlineExecutor",
    "NoCampaignError",
    "Progress",
    "ProgressPrinter",
    "SchedulerUnreachableError",
    "campaign_hash",
    "canonical_json",
    "config_diff",
    "effective_chunk_size",
    "execute_chunk",
    "executor_slots",
    "format_progress",
    "make_executor",
    "pin_blas_threads",
    "plan_chunks",
    "run_campaign",
]
