"""Exception hierarchy of uavtrack.

Every error raised for bad input or an impossible design derives from :class:`UavtrackError`,
and also from the standard exception a caller would catch without knowing uavtrack
(``ValueError`` for bad arguments, ``numpy.linalg.LinAlgError`` for failed matrix problems).
Messages name the argument, what was expected in problem terms and what was found.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "DamagedFileError",
    "DimensionError",
    "FolderLockedError",
    "InfeasibleAttenuationError",
    "InvalidValueError",
    "LogFormatError",
    "MissingDependencyError",
    "NotStabilizableError",
    "OutputPathError",
    "RiccatiError",
    "TrimError",
    "UavtrackError",
]


class UavtrackError(Exception):
    """Base class of every uavtrack error."""


class DimensionError(UavtrackError, ValueError):
    """An array has the wrong number of dimensions or the wrong shape."""


class InvalidValueError(UavtrackError, ValueError):
    """An argument has the right shape but a forbidden value.

    Examples: non-finite entries, a weight that is not symmetric or not (semi)definite,
    a tracked-output matrix without full row rank, a sample time that is not positive.
    """


class NotStabilizableError(UavtrackError, np.linalg.LinAlgError):
    """The pair ``(A, B)`` has an unstable or marginal mode that no input reaches."""


class RiccatiError(UavtrackError, np.linalg.LinAlgError):
    """A Riccati equation has no valid stabilizing solution.

    Attributes
    ----------
    report : object or None
        The :class:`uavtrack.linalg.DareDiagnosis` of the failed equation, when available.
    """

    def __init__(self, message: str, report: Any = None) -> None:
        super().__init__(message)
        self.report = report


class InfeasibleAttenuationError(UavtrackError, np.linalg.LinAlgError):
    """The requested disturbance attenuation ``gamma`` is below the achievable level."""


class LogFormatError(UavtrackError, ValueError):
    """A flight log does not have the layout its reader expects."""


class MissingDependencyError(UavtrackError, ImportError):
    """An optional dependency (an extra such as ``[compare]`` or ``[logs]``) is not installed.

    The message names the package and the ``pip install`` command that adds it. It is also an
    :class:`ImportError`, so ``except ImportError`` keeps catching it.

    Examples
    --------
    >>> err = MissingDependencyError("needs pyulog: pip install 'uavtrack[logs]'")
    >>> isinstance(err, ImportError) and isinstance(err, UavtrackError)
    True
    """


class TrimError(UavtrackError, RuntimeError):
    """A flight-dynamics model found no trimmed (steady) flight condition for the requested point."""


class OutputPathError(UavtrackError, OSError):
    """An output path cannot be used: it is a file, lies under a file, or cannot be created or written.

    Raised by the output-folder check that every command runs before any work, and for a failed
    write (the errno text of the operating system is in the message).
    """


class DamagedFileError(UavtrackError, ValueError):
    """A stored result is truncated, corrupt, or does not match its recorded checksum or identity."""


class FolderLockedError(UavtrackError, RuntimeError):
    """Another live process holds the output folder's lock; the message names its pid."""
