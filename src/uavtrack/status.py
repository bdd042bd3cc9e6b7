"""How a run ended: the one status vocabulary of simulations, flights and quadrotor runs.

:class:`RunStatus` is a :class:`enum.StrEnum`, so every member *is* its string: it compares equal
to it, formats as it, and :mod:`json` and :mod:`csv` write it unchanged. Arrays built from members
(``np.array([RunStatus.OK, ...])``) are plain ``<U`` string arrays, so ``.npz`` files hold no pickles.
"""

from __future__ import annotations

import enum

__all__ = ["RunStatus"]


class RunStatus(enum.StrEnum):
    """Terminal status of a run; each value is exactly the string written to the outputs.

    Which runs use which values:

    * linear closed-loop simulations and doublet runs (:class:`uavtrack.sim.linear.result.SimulationResult`):
      ``OK`` or ``DIVERGED``;
    * nonlinear fixed-wing flights (:class:`uavtrack.sim.fixed_wing.record.FlightSummary`,
      ``flight.json``): ``COMPLETED``, ``CRASHED`` or ``TIMEOUT``;
    * quadrotor runs (:mod:`uavtrack.models.quadrotor.simulation`, :mod:`uavtrack.experiments.quadrotor`,
      ``metrics.json``): ``OK``, ``SINGULAR_ATTITUDE`` or ``DIVERGED``.

    Attributes
    ----------
    OK : ``"ok"``
        The run reached its final time.
    DIVERGED : ``"diverged"``
        The state left its bound (or the integrator failed); the run stopped there.
    SINGULAR_ATTITUDE : ``"SingularAttitude"``
        The quadrotor's pitch reached the Euler-angle singularity guard (gimbal lock); the run stopped.
    COMPLETED : ``"completed"``
        The flight ran its plan to the end (landed and stopped, or no more legs).
    CRASHED : ``"crashed"``
        An airframe part other than the wheels touched the ground.
    TIMEOUT : ``"timeout"``
        The flight reached the plan's maximum duration.

    Examples
    --------
    >>> import json
    >>> from uavtrack.status import RunStatus
    >>> RunStatus.OK == "ok", f"{RunStatus.SINGULAR_ATTITUDE}", json.dumps({"status": RunStatus.CRASHED})
    (True, 'SingularAttitude', '{"status": "crashed"}')
    >>> RunStatus("diverged") is RunStatus.DIVERGED
    True
    """

    OK = "ok"
    DIVERGED = "diverged"
    SINGULAR_ATTITUDE = "SingularAttitude"
    COMPLETED = "completed"
    CRASHED = "crashed"
    TIMEOUT = "timeout"
