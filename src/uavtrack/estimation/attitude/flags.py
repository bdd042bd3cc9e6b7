"""Status flags, modes, sensors and event reasons of the attitude EKF (thesis Section 4.2).

See docs/theory/attitude-filters.md (modes, bad input).

The status word of each IMU step is one :class:`StatusFlag` value. The kernels work on plain integers
(the ``int(flag)`` values below), so these enumerations are the single source of the numbering.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

__all__ = ["EventReason", "Mode", "Sensor", "StatusFlag", "Submode"]


class StatusFlag(IntFlag):
    """Per-step status bits (docs/theory/attitude-filters.md, bad input).

    The state never holds NaN: see ``NUMERIC_FAULT``.

    Examples
    --------
    ``AttitudeResult.flags`` holds one word per step; a word decodes into its bits:

    >>> from uavtrack.estimation.attitude import StatusFlag
    >>> word = int(StatusFlag.ACC_INVALID | StatusFlag.MAG_DISTURBED)
    >>> word, StatusFlag(word).name
    (144, 'ACC_INVALID|MAG_DISTURBED')
    >>> bool(word & StatusFlag.MAG_DISTURBED)
    True
    """

    NONE = 0
    INIT_RESTART = 1 << 0
    INIT_DEGRADED = 1 << 1
    GYRO_INVALID = 1 << 2
    DEGRADED = 1 << 3
    ACC_INVALID = 1 << 4
    MAG_INVALID = 1 << 5
    ACC_DYNAMIC = 1 << 6
    MAG_DISTURBED = 1 << 7
    TIME_NONMONOTONIC = 1 << 8
    TIME_GAP = 1 << 9
    GPS_INVALID = 1 << 10
    GPS_STALE = 1 << 11
    GPS_LOW_SPEED = 1 << 12
    SATURATED_GYRO = 1 << 13
    SATURATED_ACC = 1 << 14
    REJECTED_MAG = 1 << 15
    REJECTED_ACC = 1 << 16
    REJECTED_COURSE = 1 << 17
    REJECTED_WIND = 1 << 18
    RECOVERY = 1 << 19
    NUMERIC_FAULT = 1 << 20


class Mode(IntEnum):
    """Filter modes of thesis Section 4.2 (MODE 1-5)."""

    INIT = 1
    GROUND = 2
    AIR_GPS = 3
    AIR_NO_GPS = 4
    LANDED = 5


class Submode(IntEnum):
    """Mode-3 submodes: 3A at a fused course update, 3B otherwise (0 outside mode 3)."""

    NONE = 0
    A = 1
    B = 2


class Sensor(IntEnum):
    """The update that an innovation row belongs to (thesis eq. 4.15; docs/theory/attitude-filters.md, update order)."""

    MAG_VECTOR = 1
    MAG_HEADING = 2
    GRAVITY = 3
    AIRSPEED_GRAVITY = 4
    COURSE = 5
    WIND = 6


class EventReason(IntEnum):
    """Why a mode switch happened (thesis Section 4.2, switching conditions)."""

    INIT_COMPLETE = 1
    INIT_DEGRADED = 2
    TAKEOFF = 3
    GPS_LOST = 4
    GPS_REGAINED = 5
    LANDING = 6
    FORCED = 7
