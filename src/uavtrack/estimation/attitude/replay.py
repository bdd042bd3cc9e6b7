"""A log replayed through :class:`~.streaming.AttitudeFilter` one sample at a time (``estimate --streaming``).

See docs/theory/attitude-filters.md (the step API).

The samples are attached to the IMU steps by :func:`~.samples.prepare_samples`, the rule the whole-log run
uses, and handed to the filter object one by one; the outputs are gathered into the same
:class:`~.result.AttitudeResult`, so every file ``uavtrack estimate`` writes is the same as the whole-log
run's. The calibration is the whole-log run's: a prepared log's magnetometer is already corrected.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from uavtrack.errors import InvalidValueError
from uavtrack.estimation.logs.types import FlightLog

from . import state as st
from .config import AttitudeEKFConfig
from .loop import MAX_EVENTS
from .result import AttitudeResult
from .runner import Backend, assemble_result
from .samples import prepare_samples
from .streaming import AttitudeFilter, Calibration
from .updates import N_INNOVATION_COLUMNS

__all__ = ["run_streaming"]


def run_streaming(
    log: FlightLog,
    cfg: AttitudeEKFConfig | None = None,
    *,
    calibration: Calibration | None = None,
    t_start: float | None = None,
    t_end: float | None = None,
    force_modes: Sequence[tuple[float, int]] | None = None,
    drop_gps: Sequence[tuple[float, float]] | None = None,
    strict: bool = False,
    backend: Backend = "auto",
    progress: Callable[[int, int], None] | None = None,
) -> AttitudeResult:
    """Replay ``log`` sample by sample through :class:`~.streaming.AttitudeFilter`.

    The arguments are those of :func:`~.runner.run_attitude_ekf`, plus ``calibration`` (default: none, the
    log's magnetometer as it is) and ``progress(done, total)``, called every 5,000 samples and after the last.

    Returns
    -------
    AttitudeResult
        Equal to the whole-log run's for the same arguments (the same step, the same attachment).

    Examples
    --------
    >>> import numpy as np
    >>> from uavtrack.estimation.attitude import run_attitude_ekf
    >>> from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log
    >>> from uavtrack.sim.logs.kinematic_profiles import still
    >>> log = generate_log(still(12.0, np.radians([2.0, -3.0, 30.0])), noise=SensorNoise(),
    ...                    rng=np.random.default_rng(0))
    >>> streamed = run_streaming(log, backend="numpy")
    >>> bool(np.array_equal(streamed.q_wxyz, run_attitude_ekf(log, backend="numpy").q_wxyz, equal_nan=True))
    True
    """
    cfg = cfg or AttitudeEKFConfig()
    if not isinstance(log, FlightLog):
        raise InvalidValueError(f"log: expected a FlightLog, found {type(log).__name__}")
    samples = prepare_samples(log, gps_delay_s=cfg.gps_delay_s, t_start=t_start, t_end=t_end, drop_gps=drop_gps,
                              force_modes=force_modes, strict=strict)
    ekf = AttitudeFilter(cfg, calibration=calibration, log=log, backend=backend)
    n = samples.t.size
    raw = np.empty((n, st.OUTPUT_SIZE))
    rows: list[np.ndarray] = []
    gyro, accel, mag, gps_vel = (np.array(a) for a in (samples.gyro, samples.accel, samples.mag, samples.gps_vel))
    for k in range(n):
        output = ekf.update_arrays(
            float(samples.t[k]), gyro[k], accel[k], mag[k], bool(samples.mag_new[k]), float(samples.ias[k]),
            float(samples.throttle[k]), float(samples.sideslip[k]), int(samples.gps_code[k]), gps_vel[k],
            int(samples.force_mode[k]))
        raw[k] = output.raw
        if output.rows.shape[0]:
            rows.append(output.rows)
        if progress is not None and ((k + 1) % 5000 == 0 or k + 1 == n):
            progress(k + 1, n)
    events = raw[~np.isnan(raw[:, st.O_EVENT]), st.O_EVENT:st.O_EVENT + 4][:MAX_EVENTS]
    arrays = (
        raw[:, st.O_Q:st.O_Q + 4], raw[:, st.O_BIAS:st.O_BIAS + 3], raw[:, st.O_COV:st.O_COV + 19],
        raw[:, st.O_MODE].astype(np.int64), raw[:, st.O_SUBMODE].astype(np.int64),
        raw[:, st.O_FLAGS].astype(np.int64), raw[:, st.O_WIND:st.O_WIND + 6], raw[:, st.O_READY] != 0.0, events,
        np.concatenate(rows) if rows else np.zeros((0, N_INNOVATION_COLUMNS)),
    )
    label = "ref42" if cfg.preset == "ref42" else "uavtrack"
    return assemble_result(samples.t, arrays, ekf.state.buffer, cfg, backend=ekf.backend, label=label)
