"""Attitude EKF speed on the real logs: ours (NumPy, numba) against the ``ahrs`` EKF
(docs/theory/attitude-filters.md, performance).

Each log is read and prepared once (``prepare_samples`` + ``filter_parameters``); then the filter alone is
timed: ``run_prepared(..., backend="numpy")``, ``run_prepared(..., backend="numba")`` warm (its first
call, which compiles, is reported separately) and the ``ahrs`` EKF batch API with magnetometer on the
same prepared data (started at the end of our mode 1, as in the ``ahrs`` comparison), in the same process.
The step API is timed too: one ``AttitudeFilter.update(StepSample)`` call per IMU sample from Python, as an
autopilot loop or the flight simulation calls it (numba: every sample of the log after a warm-up object;
NumPy: the first ``STEP_SAMPLES_NUMPY`` samples), with its ratio to the whole-log loop's cost per sample.
Per-sample µs, ratios ``ahrs_us / ours_us`` (> 1 means ours is faster), real-time factors (the span of the log each
filter ran over / its wall time) and the numba-NumPy agreement (max |Δ Euler| in rad; target 1e-9) go
into one JSON line, one entry per log. A backend whose extra is missing is null, with the reason.

    python benchmarks/attitude_ekf.py [--quick]

``--quick`` runs UMN Thor flight 75 once; without it Thor and PX4 SwissLog1 run with 3 repeats (the best
wall time is reported). The data folder is ``$UAVTRACK_DATA`` or ``../shared/data`` beside the repository.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from uavtrack.conventions import wrap_angle
from uavtrack.estimation.attitude.ahrs_adapter import ahrs_inputs, ahrs_missing_reason, run_ahrs_quaternions
from uavtrack.estimation.attitude.config import AttitudeEKFConfig
from uavtrack.estimation.attitude.runner import available_backends, filter_parameters, run_prepared
from uavtrack.estimation.attitude.samples import PreparedSamples, prepare_samples
from uavtrack.estimation.attitude.streaming import AttitudeFilter, StepSample
from uavtrack.estimation.logs import read_log

LOGS = {
    "umn_thor_flt75": ("flightlogs/umn_thor_flt75", "thor_flight75_*.mat"),
    "px4_swisslog1": ("flightlogs/px4_fixedwing_swisslog1", "SwissLog1.mat"),
}
AHRS_NOISES = (0.005, 0.5, 0.1)
"""The tuned point of the ``ahrs`` comparison (docs/theory/attitude-filters.md); the cost of the ``ahrs`` EKF
does not depend on it."""


def data_dir() -> Path | None:
    """``$UAVTRACK_DATA`` or the ``shared/data`` folder beside the repository (as ``tests/conftest.py``)."""
    env = os.environ.get("UAVTRACK_DATA")
    candidates = [Path(env)] if env else []
    root = Path(__file__).resolve().parents[1]
    candidates += [root.parent / "shared" / "data", root / "shared" / "data"]
    return next((c for c in candidates if c.is_dir()), None)


def find_log(root: Path, name: str) -> Path | None:
    folder, pattern = LOGS[name]
    found = sorted((root / folder).glob(pattern))
    return found[0] if found else None


def best_of(repeats: int, call: Callable[[], Any]) -> tuple[float, Any]:
    """Best wall time of ``repeats`` calls, and the last call's value."""
    best, value = math.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        value = call()
        best = min(best, time.perf_counter() - start)
    return best, value


def timing(wall_s: float, samples: int, span_s: float) -> dict[str, Any]:
    return {
        "wall_s": round(wall_s, 4),
        "samples": samples,
        "us_per_sample": round(wall_s / samples * 1e6, 3),
        "realtime_factor": round(span_s / wall_s, 1),
    }


def ratio(a: dict[str, Any] | None, b: dict[str, Any] | None) -> float | None:
    if a is None or b is None:
        return None
    return round(a["us_per_sample"] / b["us_per_sample"], 2)


STEP_SAMPLES_NUMPY = 5000
"""Samples of the NumPy step-API timing (the whole log would take minutes)."""


def step_samples(samples: PreparedSamples, count: int | None = None) -> list[StepSample]:
    """The log's IMU steps as the step API receives them (what arrived at each instant)."""
    out = []
    for k in range(samples.t.size if count is None else min(count, samples.t.size)):
        code = int(samples.gps_code[k])
        out.append(StepSample(
            float(samples.t[k]), samples.gyro[k], samples.accel[k], samples.mag[k] if samples.mag_new[k] else None,
            samples.gps_vel[k] if code else None, code or 1, float(samples.ias[k]), float(samples.throttle[k]),
            float(samples.sideslip[k])))
    return out


def bench_step_api(samples: PreparedSamples, cfg: AttitudeEKFConfig, log: Any, backend: str, count: int | None,
                   loop_us: float) -> dict[str, Any]:
    """Per-call cost of ``AttitudeFilter.update`` on the log's samples, and its ratio to the whole-log loop."""
    inputs = step_samples(samples, count)
    warm = AttitudeFilter(cfg, log=log, backend=backend)  # resolves the compiled entry point (numba)
    for sample in inputs[:100]:
        warm.update(sample)
    ekf = AttitudeFilter(cfg, log=log, backend=backend)
    update = ekf.update
    start = time.perf_counter()
    for sample in inputs:
        update(sample)
    wall = time.perf_counter() - start
    us = wall / len(inputs) * 1e6
    return {"calls": len(inputs), "us_per_update": round(us, 3), "update_over_loop_per_sample": round(us / loop_us, 2)}


def bench_log(name: str, path: Path, repeats: int, *, compiled: bool) -> dict[str, Any]:
    log = read_log(path)
    cfg = AttitudeEKFConfig()
    samples = prepare_samples(log, gps_delay_s=cfg.gps_delay_s)
    par = filter_parameters(cfg, log)
    n = int(samples.t.size)
    span = float(samples.t[-1] - samples.t[0])
    entry: dict[str, Any] = {"log": name, "file": path.name, "samples": n, "duration_s": round(span, 3)}
    reasons: dict[str, str | None] = {"numpy": None, "numba": available_backends()["numba"], "ahrs": None}

    wall, ours = best_of(repeats, lambda: run_prepared(samples, cfg, par, backend="numpy"))
    entry["numpy"] = timing(wall, n, span)
    entry["numpy"]["step_api"] = bench_step_api(samples, cfg, log, "numpy", STEP_SAMPLES_NUMPY,
                                                entry["numpy"]["us_per_sample"])

    entry["numba"] = None
    agreement = None
    if reasons["numba"] is None:
        start = time.perf_counter()
        run_prepared(samples, cfg, par, backend="numba")
        first = time.perf_counter() - start
        wall, fast = best_of(repeats, lambda: run_prepared(samples, cfg, par, backend="numba"))
        entry["numba"] = {
            **timing(wall, n, span), "first_call_s": round(first, 3),
            # numba compiles once per process: a later log's first call is already warm
            "compile_s": None if compiled else round(first - wall, 3), "compiled_for_an_earlier_log": compiled,
        }
        entry["numba"]["step_api"] = bench_step_api(samples, cfg, log, "numba", None, entry["numba"]["us_per_sample"])
        same_nan = bool(np.array_equal(np.isnan(fast.euler), np.isnan(ours.euler)))
        diff = np.abs(wrap_angle(np.nan_to_num(fast.euler) - np.nan_to_num(ours.euler)))
        agreement = {"max_abs_euler_rad": float(diff.max()), "nan_pattern_equal": same_nan, "target_rad": 1e-9}

    entry["ahrs"] = None
    reasons["ahrs"] = ahrs_missing_reason()
    if reasons["ahrs"] is None:
        inputs = ahrs_inputs(samples, ours.init)
        wall, _ = best_of(repeats, lambda: run_ahrs_quaternions(inputs, noises=AHRS_NOISES, method="batch"))
        entry["ahrs"] = {
            **timing(wall, int(inputs.t.size), float(inputs.t[-1] - inputs.t[0])),
            "api": "batch", "magnetometer": True, "start_s": round(float(inputs.t[0]), 3),
            "regular_dt": inputs.regular_dt() is not None, "dropped": inputs.dropped, "noises": list(AHRS_NOISES),
        }

    entry["ratio_ahrs_over_numpy"] = ratio(entry["ahrs"], entry["numpy"])
    entry["ratio_ahrs_over_numba"] = ratio(entry["ahrs"], entry["numba"])
    entry["numba_vs_numpy"] = agreement
    entry["missing"] = {key: value for key, value in reasons.items() if value is not None}
    return entry


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="UMN Thor only, once")
    args = parser.parse_args()
    names = ["umn_thor_flt75"] if args.quick else list(LOGS)
    repeats = 1 if args.quick else 3
    root = data_dir()
    entries: list[dict[str, Any]] = []
    for name in names:
        path = find_log(root, name) if root is not None else None
        if path is None:
            entries.append({"log": name, "skipped": "log not found: set UAVTRACK_DATA or place ../shared/data"})
            continue
        compiled = any(entry.get("numba") for entry in entries)
        entries.append(bench_log(name, path, repeats, compiled=compiled))
    print(json.dumps({"benchmark": "attitude_ekf", "quick": args.quick, "repeats": repeats, "logs": entries}))


if __name__ == "__main__":
    main()
