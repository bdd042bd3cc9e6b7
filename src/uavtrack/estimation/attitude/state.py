"""The attitude filter's state between two IMU samples, as one flat buffer (thesis Sections 4.2-4.5).

See docs/theory/attitude-filters.md (the step API).

Everything the filter keeps from one sample to the next lives in one ``float64`` vector of
:data:`STATE_SIZE` slots: the estimate ``x = (q, b)`` and its covariance, the wind / pitot-scale state and its
covariance, the mode, the mode-1 accumulators, the lockout timers and the clock. The compiled step updates it
in place (no allocation per sample, and the layout C export writes out as a struct); :class:`FilterState`
is the read-only record a person looks at, a view on a copy of the buffer. Integers (the mode, the counters)
are held exactly as floats.

The slot offsets below are the layout; :data:`STATE_FIELDS` lists them with their sizes, in order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.errors import InvalidValueError

from .flags import Mode

__all__ = ["OUTPUT_FIELDS", "OUTPUT_SIZE", "STATE_FIELDS", "STATE_SIZE", "FilterState", "new_state_buffer"]

STATE_FIELDS: tuple[tuple[str, int], ...] = (
    ("x", 7),                   # q (scalar first) and the gyro bias b, rad/s
    ("covariance", 49),         # P: 7x7 (additive) or the leading 6x6 (MEKF error state), row-major
    ("wind", 3),                # wind speed m/s, direction-to rad, pitot scale
    ("wind_covariance", 9),     # 3x3, row-major
    ("last_gyro", 3),           # the previous gyro sample used by the Heun step, rad/s
    ("field_ned", 3),           # unit magnetic field in NED (from mode 1)
    ("hard_iron", 3),           # calibration: offset subtracted from every magnetometer reading
    ("declination", 1),         # calibration: magnetic declination, rad, positive east
    ("mean_gyro", 3), ("m2_gyro", 3), ("mean_acc", 3), ("m2_acc", 3), ("mean_mag", 3),  # mode-1 Welford sums
    ("best_gyro", 3), ("best_acc", 3), ("best_mag", 3),  # means of the quietest mode-1 window
    ("init_report", 16),        # the mode-1 report (see run_prepared)
    ("mode", 1), ("step", 1), ("t_prev", 1), ("t_first", 1), ("t_takeoff", 1), ("t_last_gps", 1),
    ("regain_count", 1), ("reject_mag", 1), ("reject_acc", 1), ("reject_course", 1), ("reject_wind", 1),
    ("wind_updates", 1), ("spread_c", 1), ("spread_s", 1), ("wind_ready", 1), ("t_wind", 1),
    ("field_norm", 1), ("have_gyro", 1), ("gyro_invalid_since", 1), ("ias_filtered", 1),
    ("t_window", 1), ("count", 1), ("best_score", 1), ("all_count", 1), ("all_dip_sine", 1), ("all_norm", 1),
    ("estimate_yaw_bias", 1),
)
"""``(name, size)`` of every slot group of the state buffer, in order."""


def _offsets(fields: tuple[tuple[str, int], ...]) -> dict[str, int]:
    out, at = {}, 0
    for name, size in fields:
        out[name] = at
        at += size
    out["__size__"] = at
    return out


_AT = _offsets(STATE_FIELDS)
STATE_SIZE = _AT["__size__"]
"""Length of the state buffer."""

X = _AT["x"]
P = _AT["covariance"]
XW = _AT["wind"]
PW = _AT["wind_covariance"]
LAST_GYRO = _AT["last_gyro"]
H_N = _AT["field_ned"]
HARD_IRON = _AT["hard_iron"]
DECLINATION = _AT["declination"]
MEAN_G = _AT["mean_gyro"]
M2_G = _AT["m2_gyro"]
MEAN_A = _AT["mean_acc"]
M2_A = _AT["m2_acc"]
MEAN_M = _AT["mean_mag"]
BEST_G = _AT["best_gyro"]
BEST_A = _AT["best_acc"]
BEST_M = _AT["best_mag"]
INIT_REPORT = _AT["init_report"]
MODE = _AT["mode"]
STEP = _AT["step"]
T_PREV = _AT["t_prev"]
T_FIRST = _AT["t_first"]
T_TAKEOFF = _AT["t_takeoff"]
T_LAST_GPS = _AT["t_last_gps"]
REGAIN_COUNT = _AT["regain_count"]
REJECT_MAG = _AT["reject_mag"]
REJECT_ACC = _AT["reject_acc"]
REJECT_COURSE = _AT["reject_course"]
REJECT_WIND = _AT["reject_wind"]
WIND_UPDATES = _AT["wind_updates"]
SPREAD_C = _AT["spread_c"]
SPREAD_S = _AT["spread_s"]
WIND_READY = _AT["wind_ready"]
T_WIND = _AT["t_wind"]
M_REF_NORM = _AT["field_norm"]
HAVE_GYRO = _AT["have_gyro"]
GYRO_INVALID_SINCE = _AT["gyro_invalid_since"]
IAS_F = _AT["ias_filtered"]
T_WINDOW = _AT["t_window"]
COUNT = _AT["count"]
BEST_SCORE = _AT["best_score"]
ALL_COUNT = _AT["all_count"]
ALL_DIP_SINE = _AT["all_dip_sine"]
ALL_NORM = _AT["all_norm"]
ESTIMATE_YAW_BIAS = _AT["estimate_yaw_bias"]

OUTPUT_FIELDS: tuple[tuple[str, int], ...] = (
    ("q", 4), ("bias", 3), ("covariance", 19), ("mode", 1), ("submode", 1), ("flags", 1), ("wind", 6),
    ("wind_ready", 1), ("event", 4), ("n_innovations", 1),
)
"""``(name, size)`` of the step's output vector: the estimate (NaN during mode 1), the stored covariance blocks
(4x4 or 3x3 attitude block and the bias variances, see ``store_covariance``), mode, submode, status word, wind
track (speed, direction, scale and their σ; NaN before the first wind update), readiness, the mode event of
the step (``t, from, to, reason``; NaN when none) and how many innovation rows the step wrote."""

_OUT = _offsets(OUTPUT_FIELDS)
OUTPUT_SIZE = _OUT["__size__"]
"""Length of the output vector."""
O_Q = _OUT["q"]
O_BIAS = _OUT["bias"]
O_COV = _OUT["covariance"]
O_MODE = _OUT["mode"]
O_SUBMODE = _OUT["submode"]
O_FLAGS = _OUT["flags"]
O_WIND = _OUT["wind"]
O_READY = _OUT["wind_ready"]
O_EVENT = _OUT["event"]
O_N_INNOV = _OUT["n_innovations"]

MAX_INNOVATIONS_PER_STEP = 4
"""Update attempts one step can make: magnetometer, gravity, course, wind."""


def new_state_buffer(
    *, estimate_yaw_bias: bool, declination: float = 0.0, hard_iron: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> FloatArray:
    """The state before the first sample: identity attitude, wind prior, mode 1, every timer unset.

    Parameters
    ----------
    estimate_yaw_bias : bool
        Whether the yaw-rate bias is estimated (a degraded initialization turns it on later).
    declination : float, default 0.0
        Magnetic declination, rad, positive east (the calibration).
    hard_iron : (float, float, float), default zeros
        Hard-iron offset subtracted from every magnetometer reading, in the reading's unit (the calibration).

    Returns
    -------
    FloatArray
        ``(STATE_SIZE,)`` buffer.

    Examples
    --------
    >>> s = new_state_buffer(estimate_yaw_bias=False)
    >>> s.shape == (STATE_SIZE,), int(s[MODE]), s[X:X + 4].tolist()
    (True, 1, [1.0, 0.0, 0.0, 0.0])
    """
    s = np.zeros(STATE_SIZE)
    s[X] = 1.0
    s[XW], s[XW + 2] = 1.0, 1.0
    s[PW], s[PW + 4], s[PW + 8] = 25.0, math.pi * math.pi, 0.01
    s[M_REF_NORM] = 1.0
    s[MODE] = int(Mode.INIT)
    s[INIT_REPORT:INIT_REPORT + 16] = np.nan
    for slot in (T_PREV, T_FIRST, T_TAKEOFF, REJECT_MAG, REJECT_ACC, REJECT_COURSE, REJECT_WIND, T_WIND,
                 GYRO_INVALID_SINCE, IAS_F, T_WINDOW):
        s[slot] = np.nan
    s[T_LAST_GPS] = -np.inf
    s[BEST_SCORE] = np.inf
    s[ESTIMATE_YAW_BIAS] = 1.0 if estimate_yaw_bias else 0.0
    s[DECLINATION] = declination
    s[HARD_IRON:HARD_IRON + 3] = hard_iron
    return s


@dataclass(frozen=True)
class FilterState:
    """Read-only record of one filter state (a copy of the buffer; docs/theory/attitude-filters.md).

    Attributes
    ----------
    buffer : FloatArray
        ``(STATE_SIZE,)`` slots in the :data:`STATE_FIELDS` layout (read-only).
    mekf : bool
        Whether the covariance is the 6x6 MEKF error state (else the 7x7 additive one).
    """

    buffer: FloatArray
    mekf: bool = False

    def __post_init__(self) -> None:
        frozen = np.array(self.buffer, dtype=float)
        if frozen.shape != (STATE_SIZE,):
            raise InvalidValueError(f"buffer: expected shape ({STATE_SIZE},), found {frozen.shape}")
        frozen.flags.writeable = False
        object.__setattr__(self, "buffer", frozen)

    def slot(self, name: str) -> FloatArray:
        """The slots of one :data:`STATE_FIELDS` group, e.g. ``"wind"``."""
        size = dict(STATE_FIELDS)[name]
        return self.buffer[_AT[name]:_AT[name] + size]

    @property
    def mode(self) -> Mode:
        """The current mode (thesis Section 4.2)."""
        return Mode(int(self.buffer[MODE]))

    @property
    def initialized(self) -> bool:
        """Whether mode 1 has ended (the filter reports an attitude)."""
        return self.mode != Mode.INIT

    @property
    def q_wxyz(self) -> FloatArray:
        """Attitude quaternion, scalar first (identity until mode 1 ends)."""
        return self.buffer[X:X + 4]

    @property
    def bias(self) -> FloatArray:
        """Gyro-bias estimate, rad/s."""
        return self.buffer[X + 4:X + 7]

    @property
    def covariance(self) -> FloatArray:
        """``P``: ``(7, 7)`` additive or ``(6, 6)`` MEKF."""
        n = 6 if self.mekf else 7
        return self.buffer[P:P + n * n].reshape(n, n)

    @property
    def wind(self) -> FloatArray:
        """Wind speed (m/s), direction the air moves toward (rad), pitot scale."""
        return self.buffer[XW:XW + 3]

    @property
    def wind_covariance(self) -> FloatArray:
        """``(3, 3)`` covariance of :attr:`wind`."""
        return self.buffer[PW:PW + 9].reshape(3, 3)

    @property
    def steps(self) -> int:
        """IMU samples seen so far (those skipped for their time stamp included)."""
        return int(self.buffer[STEP])
