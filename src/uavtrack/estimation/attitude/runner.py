"""Whole-log runner of the multi-mode attitude EKF and of the ref. [42] baseline (thesis Sections 4.2-4.5).

See docs/theory/attitude-filters.md (whole-log runner, the ref. [42] preset).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from functools import cache
from types import SimpleNamespace
from typing import Any, Literal, get_args

import numpy as np

from uavtrack.conventions import DEG, quaternion_to_euler
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.logs.types import FlightLog

from . import loop as lp
from .config import AttitudeEKFConfig
from .parameters import FilterParameters, filter_parameters
from .result import AttitudeResult, WindTrack, event_tuple, innovation_array
from .samples import PreparedSamples, prepare_samples
from .state import INIT_REPORT, new_state_buffer

__all__ = [
    "BACKENDS",
    "Backend",
    "assemble_result",
    "available_backends",
    "check_backend",
    "filter_parameters",
    "parameter_vector",
    "run_attitude_ekf",
    "run_prepared",
    "run_ref42",
]

Backend = Literal["auto", "numpy", "numba"]
"""Name of a filter backend: ``"numpy"``, ``"numba"`` (compiled) or ``"auto"`` (chosen by log length)."""

BACKENDS: tuple[Backend, ...] = get_args(Backend)
"""Every :data:`Backend` name, in the order ``("auto", "numpy", "numba")``."""


def check_backend(value: object, name: str = "backend") -> Backend:
    """``value`` as a :data:`Backend`, for a string that comes from outside (an option, a config file).

    Parameters
    ----------
    value : object
        The candidate; must be one of :data:`BACKENDS`.
    name : str
        The argument or option named in the error message (e.g. ``"--backend"``).

    Returns
    -------
    Backend
        ``value`` itself, now typed.

    Raises
    ------
    InvalidValueError
        ``value`` is not a backend name; the message names ``name`` and the allowed values.

    Examples
    --------
    >>> check_backend("numpy")
    'numpy'
    >>> check_backend("gpu", "--backend")
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: --backend: expected 'auto', 'numpy' or 'numba', found 'gpu'
    """
    for backend in BACKENDS:
        if value == backend and isinstance(value, str):
            return backend
    raise InvalidValueError(f"{name}: expected 'auto', 'numpy' or 'numba', found {value!r}")


def _identity(function: Callable[..., Any]) -> Callable[..., Any]:
    return function


@cache
def _numpy_filter() -> SimpleNamespace:
    return lp.build_filter(_identity)


@cache
def _numba_filter() -> SimpleNamespace:
    import numba

    return lp.build_filter(numba.njit(cache=False, nogil=True))


def available_backends() -> dict[str, str | None]:
    """Backends and why one is missing: ``{"numpy": None, "numba": None or reason}``."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return {"numpy": None, "numba": "numba is not installed (pip install 'uavtrack[fast]')"}
    return {"numpy": None, "numba": None}


AUTO_NUMBA_STEPS = 400_000
"""``backend="auto"`` compiles with numba only for logs of more steps than this: compiling the step and the
loop takes 60-90 s on a two-core machine, which the NumPy backend (about 170-200 µs per step) spends on
some 400,000 steps; a process that has compiled once uses numba for every length."""


def select_filter(backend: Backend, steps: int) -> tuple[SimpleNamespace, str]:
    """The built filter (loop and step) of ``backend`` for a run of ``steps`` samples, and the backend used."""
    backend = check_backend(backend)
    missing = available_backends()["numba"]
    if backend == "numba" and missing:
        raise InvalidValueError(f"backend='numba': {missing}")
    compiled = _numba_filter.cache_info().currsize > 0
    if backend == "numba" or (backend == "auto" and missing is None and (steps > AUTO_NUMBA_STEPS or compiled)):
        return _numba_filter(), "numba"
    return _numpy_filter(), "numpy"


def covariance_sigmas(q_wxyz: np.ndarray, covariance: np.ndarray, *, mekf: bool) -> np.ndarray:
    """Attitude σ in body axes and bias σ ``(N, 6)`` from the loop's stored covariance blocks ``(N, 19)``.

    Additive variant: ``P_θ = 4 Ξ(q)ᵀ P_qq Ξ(q)`` (``δq = ½Ξ(q) δθ``); MEKF: the error-state diagonal.
    """
    n = q_wxyz.shape[0]
    if mekf:
        attitude = np.einsum("nii->ni", covariance[:, :9].reshape(n, 3, 3))
    else:
        q0, q1, q2, q3 = (q_wxyz[:, i] for i in range(4))
        xi = np.stack([
            np.stack([-q1, -q2, -q3], axis=-1), np.stack([q0, -q3, q2], axis=-1),
            np.stack([q3, q0, -q1], axis=-1), np.stack([-q2, q1, q0], axis=-1),
        ], axis=1)
        p_qq = covariance[:, :16].reshape(n, 4, 4)
        attitude = 4.0 * np.einsum("nai,nab,nbi->ni", xi, p_qq, xi)
    variances = np.concatenate([attitude, covariance[:, 16:19]], axis=1)
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.maximum(variances, 0.0))


def run_prepared(
    samples: PreparedSamples,
    cfg: AttitudeEKFConfig,
    par: FilterParameters,
    *,
    backend: Backend = "auto",
    label: str = "uavtrack",
) -> AttitudeResult:
    """Run the loop on prepared samples (used by the benchmark to time the filter alone)."""
    filt, used = select_filter(backend, samples.t.size)
    state = new_state_buffer(estimate_yaw_bias=par.estimate_yaw_bias, declination=cfg.declination_deg * DEG)
    # the step detects and reverts a sample that turns non-finite (NUMERIC_FAULT): the floating-point
    # warnings of such a step are expected on the NumPy backend, as the compiled one raises none
    with np.errstate(all="ignore"), warnings.catch_warnings():
        # numba's advice on small non-contiguous products, printed while it compiles, is not for the user
        warnings.filterwarnings("ignore", message=".*is faster on contiguous arrays.*")
        out = filt.filter_log(
            samples.t, samples.gyro, samples.accel, samples.mag, samples.mag_new, samples.ias, samples.throttle,
            samples.sideslip, samples.gps_code, samples.gps_vel, samples.force_mode, par, state,
        )
    return assemble_result(samples.t, out, state, cfg, backend=used, label=label)


def init_report_of(init: np.ndarray) -> dict[str, Any]:
    """The mode-1 report (``AttitudeResult.init``) from the state's 16 report slots."""
    return {
        "window_start_s": float(init[0]),
        "t_end_s": float(init[1]),
        "degraded": bool(init[2] > 0.5) if np.isfinite(init[2]) else None,
        "euler0_deg": [float(v / DEG) for v in init[3:6]],
        "bias0": [float(v) for v in init[6:9]],
        "field_ned": [float(v) for v in init[9:12]],
        "field_norm": float(init[12]),
        "dip_deg": float(np.degrees(np.arcsin(np.clip(init[11], -1, 1)))) if np.isfinite(init[11]) else None,
        "quietest_score": float(init[13]),
    }


def assemble_result(
    t: np.ndarray, arrays: tuple[Any, ...], state: np.ndarray, cfg: AttitudeEKFConfig, *, backend: str, label: str,
) -> AttitudeResult:
    """The :class:`AttitudeResult` of a run from the per-step arrays the loop (or a replay of the step) gathered.

    ``arrays`` is ``(q, bias, covariance, mode, submode, flags, wind, wind_ready, events, innovations)`` as
    ``filter_log`` returns them; ``state`` is the state buffer after the last step (its mode-1 report).
    """
    q, bias, covariance, mode, submode, flags, wind, ready, events, innovations = arrays
    sigma = covariance_sigmas(q, covariance, mekf=cfg.variant == "mekf")
    return AttitudeResult(
        label=label,
        t=t,
        q_wxyz=q,
        euler=quaternion_to_euler(q),
        bias=bias,
        sigma=sigma,
        mode=mode,
        submode=submode,
        flags=flags,
        wind=WindTrack(wind[:, 0], wind[:, 1], wind[:, 2], wind[:, 3:6], ready) if cfg.preset != "ref42" else None,
        events=event_tuple(events),
        innovations=innovation_array(innovations),
        init=init_report_of(state[INIT_REPORT:INIT_REPORT + 16]),
        backend=backend,
        config=cfg.model_dump(),
    )


def run_attitude_ekf(
    log: FlightLog,
    cfg: AttitudeEKFConfig | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    force_modes: Sequence[tuple[float, int]] | None = None,
    drop_gps: Sequence[tuple[float, float]] | None = None,
    strict: bool = False,
    backend: Backend = "auto",
) -> AttitudeResult:
    """Run the multi-mode attitude EKF over a whole log (thesis Chapter 4; docs/theory/attitude-filters.md).

    Parameters
    ----------
    log : FlightLog
        A log from one of the readers of :mod:`uavtrack.estimation.logs` (or the generators): IMU ``t`` (N,),
        ``gyro`` and ``accel`` (N, 3) in rad/s and m/s² (specific force), magnetometer ``field`` (M, 3), GPS
        ``vel_ned`` (K, 3) one row per epoch, and optional air data and throttle, each on its own time base.
    cfg : AttitudeEKFConfig, optional
        Tuning and options; the defaults of ``AttitudeEKFConfig()`` when omitted.
    t_start, t_end : float, optional
        Window of IMU time stamps to run, in s.
    force_modes : sequence of (float, int) pairs, optional
        ``(t_s, mode)``: replays a mode schedule (test hook; mode 0 returns to automatic switching).
    drop_gps : sequence of (float, float) pairs, optional
        ``(t0, t1)`` in s: removes the GPS epochs in these intervals (target T8).
    strict : bool, default False
        Raise :class:`~uavtrack.errors.LogFormatError` on non-increasing time stamps instead of dropping them.
    backend : {"auto", "numpy", "numba"}
        "auto" uses numba when it is installed and the log is long (see ``AUTO_NUMBA_STEPS``), NumPy otherwise.

    Returns
    -------
    AttitudeResult
        Per kept IMU step (N'): ``t`` (N',), ``q_wxyz`` (N', 4), ``euler`` and ``bias`` (N', 3), ``sigma`` (N', 6),
        ``mode``, ``submode`` and ``flags`` (N',); the wind track, the mode events, one innovation row per
        update attempt and the mode-1 report.

    Raises
    ------
    InvalidValueError
        ``log`` is not a :class:`FlightLog`, or ``backend`` is unknown or not installed.
    LogFormatError
        With ``strict``, an IMU time stamp that does not increase.

    Examples
    --------
    Fifteen seconds standing still at roll 2°, pitch −3°, heading 30°, with seeded sensor noise: mode 1
    averages the first 10 s, then the ground mode tracks the attitude.

    >>> import numpy as np
    >>> from uavtrack.estimation.attitude import run_attitude_ekf
    >>> from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log
    >>> from uavtrack.sim.logs.kinematic_profiles import still
    >>> log = generate_log(still(15.0, np.radians([2.0, -3.0, 30.0])), noise=SensorNoise(),
    ...                    rng=np.random.default_rng(0))
    >>> result = run_attitude_ekf(log, backend="numpy")
    >>> [(event.t, event.from_mode, event.to_mode, event.reason) for event in result.events]
    [(10.0, 1, 2, 'init_complete')]
    >>> np.degrees(result.euler[-1]).round().tolist()  # roll, pitch, yaw at the end, deg
    [2.0, -3.0, 30.0]
    """
    cfg = cfg or AttitudeEKFConfig()
    if not isinstance(log, FlightLog):
        raise InvalidValueError(f"log: expected a FlightLog, found {type(log).__name__}")
    samples = prepare_samples(
        log, gps_delay_s=cfg.gps_delay_s, t_start=t_start, t_end=t_end, drop_gps=drop_gps,
        force_modes=force_modes, strict=strict,
    )
    label = "ref42" if cfg.preset == "ref42" else "uavtrack"
    return run_prepared(samples, cfg, filter_parameters(cfg, log), backend=backend, label=label)


def run_ref42(
    log: FlightLog,
    cfg: AttitudeEKFConfig | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    force_modes: Sequence[tuple[float, int]] | None = None,
    drop_gps: Sequence[tuple[float, float]] | None = None,
    strict: bool = False,
    backend: Backend = "auto",
) -> AttitudeResult:
    """The thesis' ref. [42] gravity-assumption acc/mag EKF on the same engine (thesis Section 4.5).

    The arguments are those of :func:`run_attitude_ekf`; ``cfg`` is run with ``preset="ref42"``.
    """
    base = cfg or AttitudeEKFConfig()
    return run_attitude_ekf(log, base.model_copy(update={"preset": "ref42"}), t_start=t_start, t_end=t_end,
                            force_modes=force_modes, drop_gps=drop_gps, strict=strict, backend=backend)


parameter_vector = filter_parameters
"""Former name of :func:`~.parameters.filter_parameters` (the tuning is now a typed record); kept for one release."""
