"""The whole-log filter, now a loop over the step, reproduces the results it gave before the step existed.

``reference/filter_log_reference.npz`` holds the results of the whole-log filter as it was written before
the step API (one function keeping its state in locals), on Thor flight 75 (additive, MEKF, ref. [42]) and on
SwissLog1: every 50th step of the estimate and the whole mode, flag and accept sequences
(``reference/make_reference.py`` wrote it). Both backends must agree with it to 1e-12.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from uavtrack.estimation.attitude import AttitudeEKFConfig, available_backends, run_attitude_ekf
from uavtrack.estimation.logs import prepare_thor, read_log, read_umn_thor

REFERENCE = Path(__file__).resolve().parent / "reference" / "filter_log_reference.npz"
THOR = "flightlogs/umn_thor_flt75/thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"
STRIDE = 50
CASES = {
    "thor_additive": (THOR, {}),
    "thor_mekf": (THOR, {"variant": "mekf"}),
    "thor_ref42": (THOR, {"preset": "ref42"}),
    "swiss_additive": (SWISS, {}),
}
BACKENDS = ["numpy"] + (["numba"] if available_backends()["numba"] is None else [])


@cache
def _log(data: Path, name: str):
    return prepare_thor(read_umn_thor(data / THOR)) if name == THOR else read_log(data / name)


@cache
def _run(data: Path, case: str, backend: str):
    name, options = CASES[case]
    return run_attitude_ekf(_log(data, name), AttitudeEKFConfig(**options), backend=backend)


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", list(CASES))
def test_step_loop_equals_the_former_whole_log_filter(data_dir: Path, reference, case: str, backend: str) -> None:
    result = _run(data_dir, case, backend)
    ref = {key.split("/", 1)[1]: value for key, value in reference.items() if key.startswith(case + "/")}
    np.testing.assert_array_equal(result.t[::STRIDE], ref["t"])
    np.testing.assert_array_equal(result.mode, ref["mode"])
    np.testing.assert_array_equal(result.submode, ref["submode"])
    np.testing.assert_array_equal(result.flags, ref["flags"])
    for name, ours in (("q", result.q_wxyz), ("bias", result.bias)):
        np.testing.assert_allclose(ours[::STRIDE], ref[name], rtol=0.0, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(result.sigma[::STRIDE], ref["sigma"], rtol=1e-12, atol=1e-15)
    if result.wind is not None:
        wind = result.wind
        track = np.column_stack([wind.speed, wind.direction_to, wind.scale, wind.sigma, wind.ready])
        np.testing.assert_allclose(track[::STRIDE], ref["wind"], rtol=0.0, atol=1e-12)
    innovations = np.column_stack([result.innovations[name] for name in result.innovations.dtype.names])
    assert innovations.shape[0] == int(ref["n_innovations"])
    np.testing.assert_array_equal(innovations[:, 13].astype(np.int8), ref["accepted"])
    np.testing.assert_allclose(innovations[::STRIDE], ref["innovations"], rtol=1e-12, atol=1e-14)
