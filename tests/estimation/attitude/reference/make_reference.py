"""Write ``filter_log_reference.npz``: the whole-log filter's results on the two real logs, kept as the reference
that the step-by-step filter must reproduce (docs/theory/attitude-filters.md, the step API).

The stored file was written by the single-function loop of commit 593ef2e, before the filter became a loop over
its step; rerunning this script now would only copy the current code's output, so do it only where a result
changes on purpose, and say why in that commit. Run from the repository root with the shared data beside it::

    .venv/bin/python tests/estimation/attitude/reference/make_reference.py

Each case keeps every ``STRIDE``-th IMU step of the attitude quaternion, bias, wind track and σ, every
``STRIDE``-th innovation row, and the whole mode, submode and flag sequences and accept column.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from conftest import shared_data_dir  # noqa: E402
from uavtrack.estimation.attitude import AttitudeEKFConfig, run_attitude_ekf  # noqa: E402
from uavtrack.estimation.logs import prepare_thor, read_log, read_umn_thor  # noqa: E402

THOR = "flightlogs/umn_thor_flt75/thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"
STRIDE = 50
CASES = {
    "thor_additive": (THOR, AttitudeEKFConfig()),
    "thor_mekf": (THOR, AttitudeEKFConfig(variant="mekf")),
    "thor_ref42": (THOR, AttitudeEKFConfig(preset="ref42")),
    "swiss_additive": (SWISS, AttitudeEKFConfig()),
}


def load(data: Path, name: str):
    """The log of one case, prepared as ``uavtrack estimate`` prepares it."""
    if name == THOR:
        return prepare_thor(read_umn_thor(data / THOR))
    return read_log(data / name)


def arrays(result) -> dict[str, np.ndarray]:
    """The kept arrays of one result."""
    wind = result.wind
    track = (np.column_stack([wind.speed, wind.direction_to, wind.scale, wind.sigma, wind.ready])
             if wind is not None else np.zeros((result.t.size, 0)))
    innovations = np.column_stack([result.innovations[name] for name in result.innovations.dtype.names])
    return {
        "t": result.t[::STRIDE], "q": result.q_wxyz[::STRIDE], "bias": result.bias[::STRIDE],
        "sigma": result.sigma[::STRIDE], "wind": track[::STRIDE],
        "mode": result.mode.astype(np.int8), "submode": result.submode.astype(np.int8),
        "flags": result.flags.astype(np.int32), "innovations": innovations[::STRIDE],
        "accepted": innovations[:, 13].astype(np.int8), "n_innovations": np.array(innovations.shape[0]),
    }


def main() -> None:
    data = shared_data_dir()
    if data is None:
        raise SystemExit("shared data not found")
    out = {}
    logs = {}
    for case, (name, cfg) in CASES.items():
        log = logs.setdefault(name, load(data, name))
        for key, value in arrays(run_attitude_ekf(log, cfg, backend="numpy")).items():
            out[f"{case}/{key}"] = value
    np.savez_compressed(HERE / "filter_log_reference.npz", **out)


if __name__ == "__main__":
    main()
