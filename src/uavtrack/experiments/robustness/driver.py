"""Generic campaign driver: runs a chunk plan through a pure chunk function, stores results crash-safely.

Design: docs/theory/robustness-campaign.md (executors, in-flight limit, worker death; determinism;
storage, resume, progress; failure behaviour). The driver knows nothing of the physics: a
chunk function ``chunk_fn(spec, config) -> dict[str, ndarray]`` is a top-level (picklable) pure
function of the campaign config and the chunk's corner range. Only the driver writes files.

Exit codes of :class:`CampaignOutcome`: 0 complete; 3 some chunks failed (``failed.jsonl``);
74 a write error stopped the run (disk full; resume later); 130 interrupted (Ctrl-C).

The campaign folder is locked (:class:`uavtrack._files.FolderLock`, ``fcntl.flock`` on
``<out>/.uavtrack.lock`` holding the owner's pid) before its manifest is checked or written, so a
second run on the same folder is refused naming the holder; the kernel releases the lock when the
owner exits or dies. A Dask scheduler is connected to before the folder is touched, so an
unreachable one costs at most ``scheduler_timeout`` seconds and leaves no manifest behind.

Test hook: with ``UAVTRACK_ROBUST_KILL_AFTER=n`` in the environment the driver calls
``os._exit(137)`` right after its n-th commit of the run, simulating a crash (the kill-and-resume test).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..._files import LOCK_NAME, FolderLock, prepare_output_dir
from ...errors import InvalidValueError
from .executors import DEFAULT_SCHEDULER_TIMEOUT_S, executor_slots, make_executor, pin_blas_threads, scheduler_address
from .plan import ChunkSpec, campaign_hash
from .store import (
    CampaignError,
    CampaignExistsError,
    CampaignStore,
    ConfigMismatchError,
    config_diff,
)

__all__ = [
    "EXIT_FAILED_CHUNKS",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_WRITE_ERROR",
    "KILL_AFTER_ENV",
    "CampaignOutcome",
    "ChunkFn",
    "ChunkResult",
    "Progress",
    "ProgressPrinter",
    "execute_chunk",
    "format_progress",
    "run_campaign",
]

EXIT_OK = 0
EXIT_FAILED_CHUNKS = 3
EXIT_WRITE_ERROR = 74  # sysexits EX_IOERR
EXIT_INTERRUPTED = 130
KILL_AFTER_ENV = "UAVTRACK_ROBUST_KILL_AFTER"
"""Test hook (kill-and-resume test): ``os._exit(137)`` after this many commits."""
RATE_WINDOW = 20
"""Chunks in the moving average of the corner rate (progress lines)."""
SMALL_JOB_CORNERS = 8192
"""Below this many corners to compute, an unspecified worker count runs in-process."""

ChunkFn = Callable[[ChunkSpec, dict[str, Any]], Mapping[str, Any]]
"""``chunk_fn(spec, config) -> {name: ndarray}``; an optional ``"meta"`` entry (a JSON dict, e.g.
``{"counts": {"stable": 12}}``) is stored in the chunk file and its counts in ``done.jsonl``."""


@dataclass(frozen=True)
class ChunkResult:
    """What a worker returns for one chunk: arrays, metadata and the compute wall time."""

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]
    wall_s: float


def execute_chunk(chunk_fn: ChunkFn, spec: ChunkSpec, config: dict[str, Any]) -> ChunkResult:
    """Run one chunk in a worker: pin BLAS threads, call ``chunk_fn`` and time it.

    Top-level so that every executor can pickle it; ``chunk_fn`` must be top-level too.
    """
    pin_blas_threads()
    start = time.perf_counter()
    produced = dict(chunk_fn(spec, config))
    wall_s = time.perf_counter() - start
    meta = produced.pop("meta", None) or {}
    if not isinstance(meta, Mapping):
        raise TypeError(f"chunk function returned a 'meta' entry of type {type(meta).__name__}; expected a dict")
    arrays = {str(name): np.asarray(value) for name, value in produced.items()}
    return ChunkResult(arrays, dict(meta), wall_s)


@dataclass(frozen=True)
class Progress:
    """State passed to the progress callback after every committed chunk.

    Attributes
    ----------
    done_chunks, total_chunks : int
        Chunks complete (resumed ones included) and planned.
    corners_done, corners_total : int
        The same in corners.
    rate : float or None
        Corners per second, moving average over the last 20 chunks computed in this run (resumed
        chunks excluded); ``None`` before the first.
    eta_s : float or None
        Remaining corners over ``rate``.
    last : ChunkSpec or None
        The chunk just committed (its level is shown).
    resumed_chunks : int
        Chunks that were already complete when the run started.
    """

    done_chunks: int
    total_chunks: int
    corners_done: int
    corners_total: int
    rate: float | None
    eta_s: float | None
    last: ChunkSpec | None = None
    resumed_chunks: int = 0


@dataclass
class CampaignOutcome:
    """Result of :func:`run_campaign`.

    Attributes
    ----------
    exit_code : int
        0, 3 (failed chunks), 74 (write error) or 130 (interrupted); see the module docstring.
    out : Path
        The campaign folder.
    campaign_hash : str
    total_chunks : int
    committed : list of str
        Chunk ids committed in this run.
    resumed : list of str
        Chunk ids that were already complete.
    failed : list of str
        Chunk ids written to ``failed.jsonl``.
    retries : int
        Resubmissions after worker deaths.
    interrupted : bool
    error : str or None
        The write error that stopped the run.
    archived : Path or None
        Where ``force_new`` moved an earlier campaign.
    set_aside : list of Path
        Damaged chunk files a resumed run moved aside (``*.npz.damaged-<k>``) before recomputing them.
    wall_s : float
    """

    exit_code: int
    out: Path
    campaign_hash: str
    total_chunks: int
    committed: list[str] = field(default_factory=list)
    resumed: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    retries: int = 0
    interrupted: bool = False
    error: str | None = None
    archived: Path | None = None
    set_aside: list[Path] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def complete(self) -> bool:
        """Whether every planned chunk has a committed file."""
        return len(self.committed) + len(self.resumed) == self.total_chunks


def _group(n: float) -> str:
    return f"{round(n):,}".replace(",", " ")


def _clock(seconds: float) -> str:
    seconds = round(seconds)
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def format_progress(progress: Progress, label: str = "") -> str:
    """One progress line, e.g. ``LQ L=35% chunks 21/38 43 008/77 824 corners 2 300 corners/s ETA 0:15``."""
    parts = [label] if label else []
    if progress.last is not None:
        parts.append(f"L={progress.last.level_pct:g}%")
    parts.append(f"chunks {progress.done_chunks}/{progress.total_chunks}")
    parts.append(f"{_group(progress.corners_done)}/{_group(progress.corners_total)} corners")
    parts.append(f"{_group(progress.rate)} corners/s" if progress.rate is not None else "– corners/s")
    parts.append(f"ETA {_clock(progress.eta_s)}" if progress.eta_s is not None else "ETA –")
    return " ".join(parts)


class ProgressPrinter:
    """Progress callback printing one line per finished chunk, at most every 2 s.

    Uses ``rich`` on stderr when installed (plain stderr otherwise, or the given ``stream``). The
    last chunk's line is always printed. With ``quiet`` only :meth:`summary` prints.

    Parameters
    ----------
    label : str
        Campaign label at the start of each line (``"LQ"``, ``"MM"``).
    quiet : bool
        Print the final summary only (``--quiet``).
    interval : float
        Minimum seconds between lines.
    stream : text stream, optional
        Write plain lines here instead of the rich stderr console.
    """

    def __init__(
        self,
        label: str = "",
        *,
        quiet: bool = False,
        interval: float = 2.0,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.label = label
        self.quiet = quiet
        self.interval = interval
        self.stream = stream
        self.clock = clock
        self._last: float | None = None
        self._console: Any = None
        if stream is None:
            try:
                from rich.console import Console
            except ImportError:
                self._console = None
            else:
                self._console = Console(stderr=True, highlight=False, emoji=False)

    def _emit(self, line: str) -> None:
        if self.stream is not None:
            self.stream.write(line + "\n")
            self.stream.flush()
        elif self._console is not None:
            self._console.print(line, markup=False, soft_wrap=True)
        else:
            sys.stderr.write(line + "\n")

    def __call__(self, progress: Progress) -> None:
        if self.quiet:
            return
        now = self.clock()
        final = progress.done_chunks >= progress.total_chunks
        if self._last is not None and now - self._last < self.interval and not final:
            return
        self._last = now
        self._emit(format_progress(progress, self.label))

    def summary(self, outcome: CampaignOutcome) -> None:
        """Print the final summary line (also when quiet)."""
        prefix = f"{self.label} " if self.label else ""
        done = len(outcome.committed) + len(outcome.resumed)
        text = (
            f"{prefix}{done}/{outcome.total_chunks} chunks ({len(outcome.resumed)} resumed, "
            f"{len(outcome.failed)} failed, {outcome.retries} retries) in {outcome.wall_s:.1f} s → {outcome.out}"
        )
        if outcome.set_aside:
            names = ", ".join(path.name for path in outcome.set_aside)
            text += f" — {len(outcome.set_aside)} damaged chunk file(s) moved aside and recomputed: {names}"
        if outcome.interrupted:
            text += " — interrupted; complete it with --resume"
        if outcome.error:
            text += " — stopped by a write error; the chunks done are kept: complete it with --resume"
        self._emit(text + f" [exit {outcome.exit_code}]")
        if outcome.error:
            self._emit(f"error: {outcome.error}")


def _archive(out: Path) -> Path:
    """Move the contents of an existing campaign folder aside to ``<out>.old-<k>`` (``force_new``).

    The folder itself stays, with its lock file, so the lock this run holds keeps guarding it.
    """
    k = 1
    while (target := out.with_name(f"{out.name}.old-{k}")).exists():
        k += 1
    target.mkdir()
    for entry in sorted(out.iterdir()):
        if entry.name != LOCK_NAME:
            os.replace(entry, target / entry.name)
    return target


def _foreign_entries(out: Path) -> list[str]:
    """Names in ``out`` that no campaign run leaves before its manifest (lock, empty ``chunks/``, tmp files)."""
    if not out.is_dir():
        return []
    names = []
    for entry in sorted(out.iterdir()):
        if entry.name == LOCK_NAME or ".tmp-" in entry.name:
            continue
        if entry.name == "chunks" and entry.is_dir() and not any(entry.iterdir()):
            continue
        names.append(entry.name)
    return names


def _stamp_plan(plan: Sequence[ChunkSpec], digest: str) -> list[ChunkSpec]:
    stamped = []
    seen: set[str] = set()
    for spec in plan:
        if spec.campaign_hash not in ("", digest):
            raise InvalidValueError(
                f"chunk {spec.chunk_id} carries campaign hash {spec.campaign_hash[:12]}…, not {digest[:12]}…"
            )
        if spec.stop <= spec.start or spec.start < 0:
            raise InvalidValueError(f"chunk {spec.chunk_id} has an empty or negative corner range")
        if spec.chunk_id in seen:
            raise InvalidValueError(f"chunk {spec.chunk_id} appears twice in the plan")
        seen.add(spec.chunk_id)
        stamped.append(spec.with_hash(digest).with_attempt(1))
    if not stamped:
        raise InvalidValueError("the chunk plan is empty")
    return stamped


class _WriteError(Exception):
    """A commit failed with an OSError (disk full...): stop cleanly, the chunk is not done (exit code 74)."""


def _is_retryable(exc: BaseException) -> bool:
    """Lost-worker errors that count as an attempt; other exceptions are deterministic bugs."""
    return isinstance(exc, MemoryError | CancelledError) or type(exc).__name__ == "KilledWorker"


def _open_store(
    config: dict[str, Any], plan: list[ChunkSpec], digest: str, out: Path, resume: bool, force_new: bool
) -> tuple[CampaignStore, Path | None]:
    store = CampaignStore(out)
    archived = None
    if resume and not store.has_manifest() and (foreign := _foreign_entries(out)):
        shown = ", ".join(foreign[:4]) + (", ..." if len(foreign) > 4 else "")
        raise CampaignError(f"cannot resume {out}: it holds no robustness campaign (no manifest.json; it holds "
                            f"{shown}); choose the --out folder of the campaign, or a new folder without --resume")
    if store.has_manifest():
        if force_new:
            archived = _archive(out)
            store = CampaignStore(out)
        else:
            manifest = store.load_manifest()
            same = manifest.get("campaign_hash") == digest
            changed = [] if same else config_diff(manifest.get("config", {}), config)
            if not resume:
                keys = ", ".join(changed) or "?"
                what = (
                    "this campaign; pass resume=True (--resume) to complete it"
                    if same
                    else f"another campaign (changed keys: {keys}); pass force_new=True (--force-new)"
                )
                raise CampaignExistsError(f"{out} already holds {what}")
            if not same:
                raise ConfigMismatchError(
                    f"cannot resume {out}: the config changed in {', '.join(changed) or 'unknown keys'} "
                    "(campaign hash differs); use --force-new to start a new campaign",
                    changed,
                )
            stored_plan = [(e["level_index"], e["start"], e["stop"]) for e in manifest.get("plan", [])]
            if stored_plan != [(s.level_index, s.start, s.stop) for s in plan]:
                raise ConfigMismatchError(
                    f"cannot resume {out}: the chunk plan differs from the stored one; use --force-new", ["plan"]
                )
    if not store.has_manifest():
        store.write_manifest(config, digest, plan)
    return store, archived


def run_campaign(
    config: dict[str, Any],
    plan: Sequence[ChunkSpec],
    chunk_fn: ChunkFn,
    out: str | os.PathLike[str],
    *,
    resume: bool = False,
    force_new: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[Progress], None] | None = None,
    max_attempts: int = 3,
    executor_factory: Callable[[], Executor] | None = None,
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT_S,
    lock: bool = True,
) -> CampaignOutcome:
    """Run every missing chunk of ``plan`` through ``chunk_fn`` and commit the results.

    Parameters
    ----------
    config : dict
        Campaign config (JSON data); its :func:`~.plan.campaign_hash` identifies the campaign and is
        passed unchanged to ``chunk_fn``.
    plan : sequence of ChunkSpec
        Chunks, e.g. from :func:`~.plan.plan_chunks`; chunks without a hash are stamped with it.
    chunk_fn : callable
        Top-level pure function ``chunk_fn(spec, config) -> {name: ndarray}`` (see :data:`ChunkFn`).
    out : path
        Campaign folder (manifest, chunk files, ``done.jsonl``).
    resume : bool
        Complete an existing campaign: require an equal hash and plan, delete stray tmp files, accept
        every valid chunk file, repair ``done.jsonl`` and submit only the missing chunks.
    force_new : bool
        Move an existing campaign folder to ``<out>.old-<k>`` and start afresh (``--force-new``).
    workers, scheduler : optional
        Executor selection of :func:`~.executors.make_executor`; an unspecified worker count runs
        in-process below 8192 corners to compute.
    progress : callable, optional
        Called with a :class:`Progress` after every commit (e.g. a :class:`ProgressPrinter`).
    max_attempts : int
        Attempts per chunk before it goes to ``failed.jsonl``.
    executor_factory : callable, optional
        Builds the executor instead of ``make_executor`` (benchmarks, tests); called again after a
        broken process pool.
    scheduler_timeout : float
        Seconds to wait for a Dask scheduler to answer (``--scheduler-timeout``).
    lock : bool
        Hold the folder lock while the run lasts; pass False when the caller already holds it.

    Returns
    -------
    CampaignOutcome
        With ``exit_code`` 0, 3, 74 or 130.

    Raises
    ------
    CampaignExistsError
        ``out`` holds a campaign and neither ``resume`` nor ``force_new`` is set.
    ConfigMismatchError
        ``resume`` with a changed config (the message and ``changed_keys`` list the keys) or plan.
    DeterminismError
        A re-executed chunk does not reproduce its committed bytes.
    ClusterUnavailableError
        A scheduler is requested without ``distributed`` installed.
    SchedulerUnreachableError
        No scheduler answered within ``scheduler_timeout``.
    FolderLockedError
        Another process holds the folder's lock (the message names its pid).
    OutputPathError
        ``out`` is a file, lies under a file or cannot be written.
    InvalidValueError
        ``max_attempts`` below 1, ``resume`` together with ``force_new``, an invalid ``scheduler_timeout``,
        or a malformed ``plan`` (empty, a repeated chunk id, an empty corner range, a foreign campaign hash).
    """
    started = time.monotonic()
    if max_attempts < 1:
        raise InvalidValueError(f"max_attempts must be at least 1; got {max_attempts!r}")
    if resume and force_new:
        raise InvalidValueError("--resume and --force-new exclude each other: --resume completes the campaign in "
                                "the folder, --force-new moves it aside and starts afresh; give one of them")
    check_scheduler_timeout(scheduler_timeout)
    digest = campaign_hash(config)
    specs = _stamp_plan(plan, digest)
    out_path = prepare_output_dir(Path(out))
    with FolderLock(out_path, "robustness run") if lock else contextlib.nullcontext():
        early = None
        if executor_factory is None and scheduler_address(scheduler) is not None:
            early = make_executor(workers, scheduler, timeout=scheduler_timeout)  # before the folder is touched
        try:
            return _run_locked(config, specs, chunk_fn, out_path, digest, started, resume=resume, force_new=force_new,
                               workers=workers, scheduler=scheduler, scheduler_timeout=scheduler_timeout,
                               progress=progress, max_attempts=max_attempts, executor_factory=executor_factory,
                               early=early)
        finally:
            if early is not None:
                with contextlib.suppress(Exception):
                    early.shutdown(wait=True, cancel_futures=True)


def check_scheduler_timeout(seconds: float) -> float:
    """``seconds`` when it is a valid ``--scheduler-timeout`` (finite and > 0), else :class:`InvalidValueError`."""
    if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not math.isfinite(seconds) \
            or seconds <= 0:
        raise InvalidValueError(f"--scheduler-timeout must be a finite number of seconds > 0; got {seconds!r}")
    return float(seconds)


def _run_locked(
    config: dict[str, Any],
    specs: list[ChunkSpec],
    chunk_fn: ChunkFn,
    out_path: Path,
    digest: str,
    started: float,
    *,
    resume: bool,
    force_new: bool,
    workers: int | None,
    scheduler: str | None,
    scheduler_timeout: float,
    progress: Callable[[Progress], None] | None,
    max_attempts: int,
    executor_factory: Callable[[], Executor] | None,
    early: Executor | None,
) -> CampaignOutcome:
    """:func:`run_campaign` once the folder is locked (and a scheduler connected: ``early``)."""
    store, archived = _open_store(config, specs, digest, out_path, resume, force_new)
    store.remove_stray_tmp()
    check = store.check_chunks(digest, [spec.chunk_id for spec in specs])
    outcome = CampaignOutcome(EXIT_OK, out_path, digest, len(specs), archived=archived)
    outcome.set_aside = [store.set_aside(chunk_id) for chunk_id in check.damaged]
    completed = check.usable  # verified, and unindexed files adopted (the crash window; store docstring)
    store.repair_index(completed)
    store.reset_failed()

    outcome.resumed = [spec.chunk_id for spec in specs if spec.chunk_id in completed]
    todo = [spec for spec in specs if spec.chunk_id not in completed]
    corners_total = sum(spec.n_corners for spec in specs)
    corners_done = corners_total - sum(spec.n_corners for spec in todo)
    kill_after = int(os.environ.get(KILL_AFTER_ENV, "0") or 0)
    order = {spec.chunk_id: k for k, spec in enumerate(specs)}

    if todo:
        small_job = workers is None and sum(spec.n_corners for spec in todo) < SMALL_JOB_CORNERS
        factory = executor_factory or (
            lambda: make_executor(workers, scheduler, small_job, timeout=scheduler_timeout)
        )
        window: deque[tuple[float, int]] = deque([(time.monotonic(), 0)], maxlen=RATE_WINDOW + 1)
        queue: deque[ChunkSpec] = deque(todo)
        suspects: deque[ChunkSpec] = deque()  # chunks in flight when a pool broke: rerun one at a time
        inflight: dict[Future[ChunkResult], ChunkSpec] = {}

        def fail(spec: ChunkSpec, reason: str) -> None:
            try:
                store.record_failure(spec, reason)
            except OSError as exc:
                raise _WriteError(f"writing {store.failed_path}: {exc.strerror or exc}") from exc
            outcome.failed.append(spec.chunk_id)

        def retry(spec: ChunkSpec, reason: str, target: deque[ChunkSpec]) -> None:
            if spec.attempt >= max_attempts:
                fail(spec, f"{reason} (after {spec.attempt} attempts)")
            else:
                outcome.retries += 1
                target.append(spec.with_attempt(spec.attempt + 1))

        def commit(spec: ChunkSpec, result: ChunkResult) -> None:
            nonlocal corners_done
            try:
                store.commit_chunk(spec, result.arrays, result.meta, wall_s=result.wall_s)
            except OSError as exc:
                raise _WriteError(f"writing {store.chunk_path(spec.chunk_id)}: {exc.strerror or exc}") from exc
            outcome.committed.append(spec.chunk_id)
            corners_done += spec.n_corners
            if kill_after and len(outcome.committed) >= kill_after:
                os._exit(137)
            now = time.monotonic()
            window.append((now, spec.n_corners))
            span = now - window[0][0]
            fresh = sum(n for _, n in list(window)[1:])
            rate = fresh / span if span > 0 else None
            eta = (corners_total - corners_done) / rate if rate else None
            if progress is not None:
                done_chunks = len(outcome.committed) + len(outcome.resumed)
                progress(
                    Progress(
                        done_chunks, len(specs), corners_done, corners_total, rate, eta, spec, len(outcome.resumed)
                    )
                )

        def submit(spec: ChunkSpec, source: deque[ChunkSpec]) -> bool:
            try:
                inflight[executor.submit(execute_chunk, chunk_fn, spec, config)] = spec
            except BrokenProcessPool:  # the pool broke after the last collection
                source.appendleft(spec)
                return False
            return True

        executor = early if early is not None else factory()
        limit = 2 * executor_slots(executor)
        try:
            while queue or suspects or inflight:
                pool_ok = True
                if suspects:
                    if not inflight:
                        pool_ok = submit(suspects.popleft(), suspects)
                else:
                    while pool_ok and queue and len(inflight) < limit:
                        pool_ok = submit(queue.popleft(), queue)
                finished = wait(list(inflight), return_when=FIRST_COMPLETED).done if inflight else set()
                if not pool_ok or any(
                    isinstance(f.exception(), BrokenProcessPool) for f in finished if not f.cancelled()
                ):
                    # The pool is dead: every future in flight fails or has already finished.
                    finished, _ = wait(list(inflight))
                    lost = []
                    for fut in sorted(finished, key=lambda f: order[inflight[f].chunk_id]):
                        spec = inflight.pop(fut)
                        if not fut.cancelled() and fut.exception() is None:
                            commit(spec, fut.result())
                        else:
                            lost.append(spec)
                    for spec in lost:
                        retry(spec, "worker process died (BrokenProcessPool)", suspects)
                    executor.shutdown(wait=True)
                    executor = factory()
                    limit = 2 * executor_slots(executor)
                    continue
                for fut in sorted(finished, key=lambda f: order[inflight[f].chunk_id]):
                    spec = inflight.pop(fut)
                    exc = CancelledError() if fut.cancelled() else fut.exception()
                    if exc is None:
                        commit(spec, fut.result())
                    elif isinstance(exc, KeyboardInterrupt):  # Ctrl-C reached a worker first
                        raise KeyboardInterrupt
                    elif _is_retryable(exc):
                        retry(spec, f"{type(exc).__name__}: {exc}", queue)
                        if queue and queue[-1].chunk_id == spec.chunk_id:
                            queue.rotate(1)  # retried chunks go first
                    else:
                        fail(spec, f"{type(exc).__name__}: {exc} (deterministic error, not retried)")
        except KeyboardInterrupt:
            outcome.interrupted = True
        except _WriteError as exc:
            outcome.error = str(exc)
        finally:
            for fut in inflight:
                fut.cancel()
            with contextlib.suppress(Exception):
                executor.shutdown(wait=True, cancel_futures=True)

    outcome.failed.sort(key=order.__getitem__)
    if outcome.interrupted:
        outcome.exit_code = EXIT_INTERRUPTED
    elif outcome.error is not None:
        outcome.exit_code = EXIT_WRITE_ERROR
    elif outcome.failed:
        outcome.exit_code = EXIT_FAILED_CHUNKS
    outcome.wall_s = time.monotonic() - started
    return outcome
