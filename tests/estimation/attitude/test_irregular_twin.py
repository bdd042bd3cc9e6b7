"""The SwissLog1 synthetic twin: the generated test flight sampled on SwissLog1's irregular IMU time stamps
matches a regular-dt run at the same mean rate within 10 % error (docs/theory/attitude-filters.md)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from uavtrack.conventions import RAD_TO_DEG, quaternion_to_euler, wrap_angle
from uavtrack.estimation.attitude import run_attitude_ekf
from uavtrack.estimation.logs import read_log
from uavtrack.estimation.logs.types import FlightLog
from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log, thesis_flight

SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"


@cache
def _time_bases(data_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    with pytest.warns(UserWarning, match="radians"):
        steps = np.diff(read_log(data_dir / SWISS).imu.t)
    duration = thesis_flight().t[-1]
    repeats = int(np.ceil(duration / steps.sum())) + 1
    irregular = np.concatenate([[0.0], np.cumsum(np.tile(steps, repeats))])
    return irregular[irregular <= duration], np.arange(0.0, duration, steps.mean())


def _airborne_rms_deg(log: FlightLog) -> np.ndarray:
    result = run_attitude_ekf(log, backend="numpy")
    index = np.clip(np.searchsorted(log.truth.t, result.t), 0, log.truth.t.size - 1)
    error = wrap_angle(result.euler - quaternion_to_euler(log.truth.q_wxyz[index]))
    use = ~log.truth.on_ground[index] & np.isfinite(error).all(axis=1)
    assert [e.reason for e in result.events] == ["init_complete", "takeoff", "landing"]
    return np.sqrt(np.mean(error[use] ** 2, axis=0)) * RAD_TO_DEG


@pytest.mark.parametrize("noisy", [False, True], ids=["noiseless", "noisy"])
def test_irregular_twin_matches_a_regular_run(data_dir: Path, noisy: bool) -> None:
    irregular, regular = _time_bases(data_dir)
    steps = np.diff(irregular)
    assert steps.min() < 0.006 and steps.max() > 0.018  # SwissLog1's 5.5-18 ms spread
    rms = []
    for times in (irregular, regular):
        noise = SensorNoise() if noisy else None
        rng = np.random.default_rng(1) if noisy else None
        rms.append(_airborne_rms_deg(generate_log(thesis_flight(), noise=noise, rng=rng, imu_times=times)))
    irregular_rms, regular_rms = rms
    assert np.all(np.abs(irregular_rms - regular_rms) <= 0.10 * regular_rms), (irregular_rms, regular_rms)
