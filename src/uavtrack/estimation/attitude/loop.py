"""The whole-log loop of the attitude EKF: :func:`~.step.build_step`'s step over every IMU sample.

See docs/theory/attitude-filters.md (whole-log runner, the step API).

``filter_log`` runs a prepared log (the per-IMU-step arrays of :mod:`.samples`) through the step from the
first sample to the last and gathers the outputs into arrays; it is written in the NumPy subset that numba
compiles, and :func:`build_filter` makes the NumPy and the compiled backends from the same source. The tuning
is a :class:`~.parameters.FilterParameters` record.
"""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

from . import state as st
from .step import GPS_INVALID, GPS_NONE, GPS_STALE, GPS_VALID, build_step
from .updates import INNOVATION_COLUMNS, N_INNOVATION_COLUMNS

__all__ = ["GPS_INVALID", "GPS_NONE", "GPS_STALE", "GPS_VALID", "INNOVATION_COLUMNS", "build_filter"]

MAX_EVENTS = 1024
"""Mode events kept per run (a mode machine that chatters more is still run, its later events not logged)."""


def build_filter(jit: Callable[[Callable[..., Any]], Callable[..., Any]]) -> SimpleNamespace:
    """Build the whole-log loop, the step and their helpers with ``jit`` (identity or ``numba.njit``)."""
    stepping = build_step(jit)
    step = stepping.step

    @jit
    def filter_log(
        t: np.ndarray, gyro: np.ndarray, acc: np.ndarray, mag: np.ndarray, mag_new: np.ndarray,
        ias: np.ndarray, throttle: np.ndarray, sideslip: np.ndarray, gps_code: np.ndarray, gps_vel: np.ndarray,
        force_mode: np.ndarray, par: Any, s: np.ndarray,
    ) -> tuple[Any, ...]:
        """Run the step over every IMU sample from the state ``s`` (updated in place; thesis Sections 4.2-4.5).

        Returns ``(q, bias, covariance, mode, submode, flags, wind, wind_ready, events, innovations)``; ``q``,
        ``bias`` and ``covariance`` are NaN until mode 1 ends.
        """
        n = t.shape[0]
        q_out = np.empty((n, 4))
        b_out = np.empty((n, 3))
        cov_out = np.empty((n, 19))
        mode_out = np.empty(n, dtype=np.int64)
        sub_out = np.empty(n, dtype=np.int64)
        flag_out = np.empty(n, dtype=np.int64)
        wind_out = np.empty((n, 6))
        ready_out = np.empty(n, dtype=np.bool_)
        events = np.zeros((MAX_EVENTS, 4))
        n_events = 0
        innov = np.full((st.MAX_INNOVATIONS_PER_STEP * n, N_INNOVATION_COLUMNS), np.nan)
        n_innov = 0
        out = np.full(st.OUTPUT_SIZE, np.nan)
        rows = np.full((st.MAX_INNOVATIONS_PER_STEP, N_INNOVATION_COLUMNS), np.nan)
        for k in range(n):
            step(s, par, t[k], gyro[k], acc[k], mag[k], mag_new[k], ias[k], throttle[k], sideslip[k], gps_code[k],
                 gps_vel[k], force_mode[k], out, rows)
            q_out[k] = out[st.O_Q:st.O_Q + 4]
            b_out[k] = out[st.O_BIAS:st.O_BIAS + 3]
            cov_out[k] = out[st.O_COV:st.O_COV + 19]
            mode_out[k] = int(out[st.O_MODE])
            sub_out[k] = int(out[st.O_SUBMODE])
            flag_out[k] = int(out[st.O_FLAGS])
            wind_out[k] = out[st.O_WIND:st.O_WIND + 6]
            ready_out[k] = out[st.O_READY] != 0.0
            m = int(out[st.O_N_INNOV])
            if m > 0:
                innov[n_innov:n_innov + m] = rows[:m]
                n_innov += m
            if not np.isnan(out[st.O_EVENT]) and n_events < MAX_EVENTS:
                events[n_events] = out[st.O_EVENT:st.O_EVENT + 4]
                n_events += 1
        return (q_out, b_out, cov_out, mode_out, sub_out, flag_out, wind_out, ready_out, events[:n_events],
                innov[:n_innov])

    return SimpleNamespace(
        filter_log=filter_log,
        step=step,
        stepping=stepping,
        gated_update=stepping.updates.gated_update,
        gated_update_mekf=stepping.updates.gated_update_mekf,
        mekf_transition=stepping.updates.mekf_transition,
        kernels=stepping.kernels,
    )
