"""Adapter for the ``ahrs`` package's EKF, an external baseline on our prepared data.

See docs/theory/attitude-filters.md (baselines).

The ``ahrs`` EKF (version 0.4.0 checked) is a 4-state quaternion filter without bias states. Its
accelerometer model is **+gravity** (``h = R_bn (0, 0, 1)`` with ``frame='NED'``), whereas uavtrack logs
hold the specific force, which reads ``(0, 0, −g)`` at rest (docs/conventions.md), so the adapter passes ``−f``.
The run starts where our mode 1 ends: the initial quaternion, the gyro bias and the NED field reference
all come from the mode-1 report of a reference run (``AttitudeResult.init``).

``ahrs`` is the ``[compare]`` extra and is imported lazily; without it :class:`AhrsMissingError` (a
:class:`uavtrack.errors.MissingDependencyError`, hence an :class:`ImportError`) is raised with the install hint.

Quirks of ``ahrs`` 0.4.0 handled here:

* the batch API (``EKF(gyr=…, acc=…, mag=…, frequency=…)``) sets ``Q[0] = q0`` and never uses the first
  sample's data; it steps with the constant ``Dt = 1/frequency``;
* ``update(q, gyr, acc, mag, dt)`` picks the 3- or 6-row measurement model from ``self.mag`` (the batch
  data), not from its ``mag`` argument, so a filter built without data needs ``ekf.mag`` set before
  magnetometer updates;
* a zero accelerometer makes ``update`` return ``q`` unchanged (no propagation), a zero magnetometer
  raises, and non-finite input silently turns the state into NaN; such samples are dropped here;
* the magnetometer and ``magnetic_ref`` are normalized by ``ahrs``, so any field unit works.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.conventions import DEG, euler_to_quaternion, quaternion_to_euler
from uavtrack.errors import InvalidValueError, MissingDependencyError
from uavtrack.estimation.logs.types import FlightLog

from .result import AttitudeResult, innovation_array
from .samples import PreparedSamples, prepare_samples
from .updates import INNOVATION_COLUMNS

__all__ = [
    "AHRS_DEFAULT_NOISES",
    "AHRS_GRID",
    "AHRS_TUNED_NOISES",
    "AhrsInputs",
    "AhrsMissingError",
    "ahrs_inputs",
    "ahrs_missing_reason",
    "run_ahrs_ekf",
    "run_ahrs_prepared",
    "run_ahrs_quaternions",
]

AHRS_GRID: tuple[tuple[float, float, float], ...] = tuple(
    itertools.product((0.005, 0.02), (0.05, 0.2, 0.5), (0.03, 0.1, 0.3))
)
"""The tuning grid of the ``ahrs`` baseline: every ``(σ_g, σ_a, σ_m)`` with σ_g ∈ {0.005, 0.02}, σ_a ∈ {0.05, 0.2, 0.5},
σ_m ∈ {0.03, 0.1, 0.3} (standard deviations; 18 points)."""

AHRS_DEFAULT_NOISES: tuple[float, float, float] = (0.3, 0.5, 0.8)
"""The standard deviations behind the ``ahrs`` 0.4.0 default variances ``[0.3², 0.5², 0.8²]``."""

AHRS_TUNED_NOISES: tuple[float, float, float] = (0.005, 0.5, 0.1)
"""σ_g, σ_a, σ_m of the ``ahrs`` EKF: the best point of the ``AHRS_GRID`` tuning grid on Thor."""

_REGULAR_RTOL = 1e-6
_INSTALL_HINT = "pip install 'uavtrack[compare]'"

Method = Literal["auto", "batch", "update"]


class AhrsMissingError(MissingDependencyError):
    """The ``ahrs`` package (the ``[compare]`` extra) is not installed: ``pip install 'uavtrack[compare]'``.

    A :class:`uavtrack.errors.MissingDependencyError`, hence also an :class:`ImportError`.
    """


def ahrs_missing_reason() -> str | None:
    """Why the ``ahrs`` EKF cannot run (None when it can)."""
    try:
        _ekf_class()
    except AhrsMissingError as exc:
        return str(exc)
    return None


def _ekf_class() -> Any:
    try:
        from ahrs.filters import EKF
    except ImportError as exc:
        raise AhrsMissingError(
            f"the ahrs EKF baseline needs the ahrs package, which is not installed: {_INSTALL_HINT}"
        ) from exc
    return EKF


@dataclass(frozen=True)
class AhrsInputs:
    """What the ``ahrs`` EKF consumes, on the kept IMU steps.

    Attributes
    ----------
    index : (K,) int
        The IMU steps used: the start step (the end of our mode 1, where ``q0`` holds) then every kept step.
    t : (K,) step times in s.
    gyr : (K, 3) gyro in rad/s, minus ``bias``.
    acc : (K, 3) ``−f``, the +gravity accelerometer of ``ahrs`` (docs/conventions.md).
    mag : (K, 3) the latest magnetometer sample at or before each step, body FRD.
    q0 : (4,) initial quaternion, scalar first.
    magnetic_ref : (3,) NED field reference (our mode-1 ``h_n``).
    bias : (3,) the gyro bias removed (zero for a raw-gyro run).
    dropped : number of steps after the start left out (non-finite or zero input, or a time stamp that
        does not increase).
    """

    index: np.ndarray
    t: FloatArray
    gyr: FloatArray
    acc: FloatArray
    mag: FloatArray
    q0: FloatArray
    magnetic_ref: FloatArray
    bias: FloatArray
    dropped: int

    def regular_dt(self) -> float | None:
        """The constant step when every kept step is within 1e-6 relative of the median, else None."""
        if self.t.size < 2:
            return None
        dt = np.diff(self.t)
        median = float(np.median(dt))
        if median > 0 and float(np.max(np.abs(dt - median))) <= _REGULAR_RTOL * median:
            return median
        return None


def _held_mag(samples: PreparedSamples) -> FloatArray:
    """Magnetometer held at every IMU step: the latest attached sample (NaN before the first)."""
    n = samples.t.size
    last = np.where(samples.mag_new, np.arange(n), -1)
    last = np.maximum.accumulate(last)
    out = np.full((n, 3), np.nan)
    have = last >= 0
    out[have] = samples.mag[last[have]]
    return out


def _init_value(init: Mapping[str, Any], name: str, size: int) -> FloatArray:
    value = np.asarray(init.get(name, np.nan), dtype=float).reshape(-1)
    if value.size != size or not np.all(np.isfinite(value)):
        raise InvalidValueError(
            f"reference_result.init[{name!r}]: expected {size} finite value(s) from a completed mode 1, "
            f"found {init.get(name)!r}"
        )
    return value


def ahrs_inputs(samples: PreparedSamples, init: Mapping[str, Any], *, raw_gyro: bool = False) -> AhrsInputs:
    """Build the ``ahrs`` EKF inputs from prepared samples and our mode-1 report.

    Parameters
    ----------
    samples : PreparedSamples
        From :func:`~.samples.prepare_samples`, the same data our filter runs on.
    init : mapping
        ``AttitudeResult.init`` of our run: ``t_end_s``, ``euler0_deg``, ``bias0`` and ``field_ned``.
    raw_gyro : bool
        Pass the raw gyro instead of the gyro minus our mode-1 bias.

    Raises
    ------
    InvalidValueError
        A missing or non-finite mode-1 value (mode 1 never ended), a zero field reference, or an init
        end after the last IMU step.
    """
    t_end = float(_init_value(init, "t_end_s", 1)[0])
    euler0 = _init_value(init, "euler0_deg", 3) * DEG
    bias = np.zeros(3) if raw_gyro else _init_value(init, "bias0", 3)
    field = _init_value(init, "field_ned", 3)
    if not np.linalg.norm(field) > 0:
        raise InvalidValueError(f"reference_result.init['field_ned']: expected a non-zero vector, found {field!r}")
    t = samples.t
    start = int(np.searchsorted(t, t_end, side="left"))
    if start >= t.size:
        raise InvalidValueError(
            f"reference_result.init['t_end_s']: expected a time within the IMU record (..{t[-1]:.3f} s), found {t_end}"
        )
    q0 = euler_to_quaternion(*euler0)
    q0 = q0 / np.linalg.norm(q0)

    gyr = samples.gyro - bias
    acc = -samples.accel
    mag = _held_mag(samples)
    finite_acc, finite_mag = np.isfinite(acc), np.isfinite(mag)
    usable = (
        np.isfinite(gyr).all(1)
        & finite_acc.all(1)
        & finite_mag.all(1)
        & (np.abs(np.where(finite_acc, acc, 0.0)).max(1) > 0)
        & (np.abs(np.where(finite_mag, mag, 0.0)).max(1) > 0)
    )
    candidates = np.flatnonzero(usable[start + 1 :]) + start + 1
    # a sequential filter can only step forward: keep the candidates whose time beats every earlier one
    t_c = t[candidates]
    previous = np.maximum.accumulate(np.concatenate([[t[start]], t_c]))[:-1]
    kept = candidates[t_c > previous]
    index = np.concatenate([[start], kept]).astype(np.int64)
    return AhrsInputs(
        index=index,
        t=np.ascontiguousarray(t[index]),
        gyr=np.ascontiguousarray(gyr[index]),
        acc=np.ascontiguousarray(acc[index]),
        mag=np.ascontiguousarray(mag[index]),
        q0=q0,
        magnetic_ref=field,
        bias=bias,
        dropped=int(t.size - start - index.size),
    )


def _noise_kwargs(noises: Sequence[float] | None) -> dict[str, Any]:
    if noises is None:
        return {}
    values = np.asarray(noises, dtype=float).reshape(-1)
    if values.size != 3 or not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise InvalidValueError(
            f"noises: expected three positive standard deviations (σ_g, σ_a, σ_m), found {noises!r}"
        )
    return {"noises": [float(v) ** 2 for v in values]}


def run_ahrs_quaternions(
    inputs: AhrsInputs, *, noises: Sequence[float] | None = None, method: Method = "auto"
) -> tuple[FloatArray, str]:
    """Run the ``ahrs`` EKF on prepared inputs; the quaternions on ``inputs.index`` and the method used.

    Parameters
    ----------
    inputs : AhrsInputs
        From :func:`ahrs_inputs`.
    noises : (σ_g, σ_a, σ_m), optional
        Standard deviations (squared for ``ahrs``); None keeps the ``ahrs`` defaults.
    method : {"auto", "batch", "update"}
        "batch" is the constructor API at the constant step ``1/frequency`` (the median step when the
        steps are not regular); "update" calls ``update(q, gyr, acc, mag, dt)`` with each step's own dt;
        "auto" takes "batch" when the steps are regular to 1e-6 relative, else "update".
    """
    if method not in ("auto", "batch", "update"):
        raise InvalidValueError(f"method: expected 'auto', 'batch' or 'update', found {method!r}")
    ekf_class = _ekf_class()
    options = {
        "frame": "NED", "magnetic_ref": inputs.magnetic_ref.copy(), "q0": inputs.q0.copy(), **_noise_kwargs(noises)
    }
    n = inputs.t.size
    if n == 1:
        return inputs.q0[None, :].copy(), "none"
    regular = inputs.regular_dt()
    used = method if method != "auto" else ("batch" if regular is not None else "update")
    if used == "batch":
        dt = regular if regular is not None else float(np.median(np.diff(inputs.t)))
        ekf = ekf_class(gyr=inputs.gyr, acc=inputs.acc, mag=inputs.mag, frequency=1.0 / dt, **options)
        return np.asarray(ekf.Q, dtype=float), used
    ekf = ekf_class(frequency=1.0 / float(np.median(np.diff(inputs.t))), **options)
    ekf.mag = inputs.mag  # selects the 6-row (acc + mag) measurement model inside update()
    out = np.empty((n, 4))
    q = inputs.q0.copy()
    out[0] = q
    dts = np.diff(inputs.t)
    for k in range(1, n):
        q = ekf.update(q, inputs.gyr[k], inputs.acc[k], inputs.mag[k], dt=float(dts[k - 1]))
        out[k] = q
    return out, used


def run_ahrs_prepared(
    samples: PreparedSamples,
    init: Mapping[str, Any],
    *,
    noises: Sequence[float] | None = None,
    raw_gyro: bool = False,
    label: str = "ahrs",
    method: Method = "auto",
) -> AttitudeResult:
    """The ``ahrs`` EKF on prepared samples, as an :class:`AttitudeResult`.

    See :func:`run_ahrs_ekf`; ``init`` is the reference run's ``AttitudeResult.init`` and ``method`` is that
    of :func:`run_ahrs_quaternions`.
    """
    inputs = ahrs_inputs(samples, init, raw_gyro=raw_gyro)
    q_used, used = run_ahrs_quaternions(inputs, noises=noises, method=method)
    n = samples.t.size
    q = np.full((n, 4), np.nan)
    q[inputs.index] = q_used
    bias = np.full((n, 3), np.nan)
    bias[inputs.index[0] :] = inputs.bias
    zeros = np.zeros(n, dtype=np.int64)
    return AttitudeResult(
        label=label,
        t=samples.t,
        q_wxyz=q,
        euler=quaternion_to_euler(q),
        bias=bias,
        sigma=np.full((n, 6), np.nan),
        mode=zeros,
        submode=zeros,
        flags=zeros,
        wind=None,
        events=(),
        innovations=innovation_array(np.zeros((0, len(INNOVATION_COLUMNS)))),
        init={"t_end_s": float(samples.t[inputs.index[0]])},
        backend="ahrs",
        config={
            "noises": None if noises is None else [float(v) for v in noises],
            "raw_gyro": bool(raw_gyro),
            "method": used,
            "dropped_samples": inputs.dropped,
        },
    )


def run_ahrs_ekf(
    log: FlightLog,
    reference_result: AttitudeResult,
    *,
    noises: Sequence[float] | None = None,
    raw_gyro: bool = False,
    label: str = "ahrs",
) -> AttitudeResult:
    """Run the ``ahrs`` EKF baseline on the same prepared data as our filter (docs/theory/attitude-filters.md).

    The run starts at the end of our mode 1 (``reference_result.init["t_end_s"]``) from our initial
    attitude (``euler0_deg``), with our NED field reference ``field_ned`` as ``magnetic_ref``. It is fed
    ``−f`` (``ahrs`` models the accelerometer as +gravity, docs/conventions.md; given +f the estimate is upside down),
    the gyro minus our mode-1 bias ``bias0`` (or the raw gyro), and the magnetometer held at the IMU steps
    (the latest sample attached by :func:`~.samples.prepare_samples`). Steps with a non-finite gyro, a
    non-finite or zero accelerometer or magnetometer, or a time stamp that does not increase are dropped.
    The batch API is used when the kept steps are regular to 1e-6 relative, else ``update(q, gyr, acc,
    mag, dt)`` with each step's own dt.

    Parameters
    ----------
    log : FlightLog
        The prepared log (for Thor, ``prepare_thor(read_umn_thor(path))``).
    reference_result : AttitudeResult
        Our run on ``log`` (:func:`~.runner.run_attitude_ekf`); its ``t`` fixes the IMU window and its
        ``init`` the start, initial attitude, gyro bias and field reference.
    noises : (σ_g, σ_a, σ_m), optional
        Gyro, accelerometer and magnetometer standard deviations (``ahrs`` gets their squares; the
        accelerometer and magnetometer ones apply to the normalized vectors); None keeps the ``ahrs``
        defaults (:data:`AHRS_DEFAULT_NOISES`). See :data:`AHRS_GRID` for the tuning grid.
    raw_gyro : bool
        Feed the raw gyro (no bias removed), the extra run of the baseline comparison.
    label : str
        The result's label.

    Returns
    -------
    AttitudeResult
        Per IMU step of ``reference_result.t``: ``q_wxyz`` and ``euler`` (NaN before the start and on the
        dropped steps; not held), ``bias`` the constant removed (``bias0``, or zero with ``raw_gyro``; NaN
        before the start), ``sigma`` NaN, ``mode``/``submode``/``flags`` zero (``ahrs`` has no modes), no
        wind, events or innovations; ``init = {"t_end_s": …}``, ``backend = "ahrs"`` and ``config`` with
        ``noises``, ``raw_gyro``, ``method`` ("batch" or "update") and ``dropped_samples``.

    Raises
    ------
    AhrsMissingError
        A :class:`~uavtrack.errors.MissingDependencyError` (an :class:`ImportError`) when ``ahrs`` is not
        installed (``pip install 'uavtrack[compare]'``).
    InvalidValueError
        A reference run whose mode 1 never ended, or invalid ``noises``.
    """
    if not isinstance(log, FlightLog):
        raise InvalidValueError(f"log: expected a FlightLog, found {type(log).__name__}")
    _ekf_class()
    t_ref = reference_result.t
    if t_ref.size == 0:
        raise InvalidValueError("reference_result.t: expected at least one IMU step, found none")
    samples = prepare_samples(log, t_start=float(t_ref[0]), t_end=float(t_ref[-1]))
    return run_ahrs_prepared(samples, reference_result.init, noises=noises, raw_gyro=raw_gyro, label=label)
