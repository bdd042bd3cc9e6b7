"""Nonlinear simulation with zero-order-hold inputs and terminal guards (docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from ..._types import FloatArray
from ..._validation import as_matrix, positive_scalar, readonly, whole_number
from ...errors import DimensionError, InvalidValueError
from ...status import RunStatus
from .dynamics import _check_state, _dynamics
from .params import (
    DIVERGENCE_POSITION,
    LUUKKONEN_2011,
    PITCH_LIMIT,
    SAMPLE_TIME,
    QuadrotorParams,
    SingularAttitudeError,
)
from .rotors import _check_input


@dataclass(frozen=True, eq=False)
class NonlinearResult:
    """Frozen result of :func:`simulate_nonlinear`.

    Attributes
    ----------
    t : ndarray, shape (K + 1,)
        Sample times ``t_k = k dt``; after an early stop the last entry is the stop time.
    x : ndarray, shape (K + 1, 12)
        States at ``t``.
    u : ndarray, shape (K, 4)
        Absolute inputs held over ``[t_k, t_{k+1})``.
    status : RunStatus
        Terminal status: ``OK`` (``"ok"``), ``SINGULAR_ATTITUDE`` (``"SingularAttitude"``) or ``DIVERGED``
        (``"diverged"``) (docs/theory/quadrotor-experiments.md, metrics and outputs).
    reason : str
        Human-readable explanation of the status (empty when ``ok``).
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    status: RunStatus
    reason: str

    @property
    def ok(self) -> bool:
        """True when the run completed every sample."""
        return self.status == RunStatus.OK


class _Event:
    """A terminal ``solve_ivp`` event ``g(x) = 0`` crossed upwards."""

    terminal = True
    direction = 1.0

    def __init__(self, function: Callable[[FloatArray], float]) -> None:
        self.function = function

    def __call__(self, t: float, x: FloatArray) -> float:
        return self.function(x)


def _guards(pitch_limit: float) -> list[tuple[RunStatus, str, Callable[[FloatArray], float]]]:
    return [
        (RunStatus.SINGULAR_ATTITUDE, f"|theta| reached {np.degrees(pitch_limit):g} deg",
         lambda x: abs(float(x[4])) - pitch_limit),
        (RunStatus.DIVERGED, f"position norm exceeded {DIVERGENCE_POSITION:g} m",
         lambda x: float(np.linalg.norm(x[0:3])) - DIVERGENCE_POSITION),
        (RunStatus.DIVERGED, "|phi| exceeded pi", lambda x: abs(float(x[3])) - np.pi),
    ]


def simulate_nonlinear(
    x0: ArrayLike,
    inputs: Callable[[int, FloatArray], ArrayLike] | ArrayLike,
    steps: int | None = None,
    *,
    params: QuadrotorParams = LUUKKONEN_2011,
    dt: float = SAMPLE_TIME,
    gyro: bool = True,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    pitch_limit: float = PITCH_LIMIT,
) -> NonlinearResult:
    """Integrate :func:`dynamics` with a zero-order-hold input (Luukkonen 2011; docs/theory/quadrotor-experiments.md).

    RK45 (``scipy.integrate.solve_ivp``) is restarted at every sample because the held input jumps
    there. Terminal events stop the run at ``|theta| = pitch_limit``
    (status ``SingularAttitude``) and at ``||xi|| > 1e3 m`` or ``|phi| > pi``
    (status ``diverged``).

    Parameters
    ----------
    x0 : array_like, shape (12,)
        Initial state.
    inputs : callable or array_like
        Either a policy ``policy(k, x_k) -> u_k`` returning the absolute input, or an array of shape
        ``(K, 4)`` of absolute inputs.
    steps : int, optional
        Number of samples ``K``; required with a policy, and when given with an array it must equal ``K``.
    params, gyro
        As for :func:`dynamics`.
    dt : float
        Sample time [s] (default 0.1).
    rtol, atol : float
        Integrator tolerances (defaults 1e-9 and 1e-11).
    pitch_limit : float
        Pitch guard [rad] (default 85 deg).

    Returns
    -------
    NonlinearResult
    """
    state = _check_state(x0, "x0")
    step = positive_scalar("dt", dt)
    limit = positive_scalar("pitch_limit", pitch_limit)
    if limit >= np.pi / 2:
        raise InvalidValueError(f"pitch_limit must be below pi/2 rad; got {pitch_limit!r}")
    tolerances = (positive_scalar("rtol", rtol), positive_scalar("atol", atol))
    if callable(inputs):
        if steps is None:
            raise InvalidValueError("steps must be given (a whole number >= 0) when inputs is a policy")
        count = whole_number("steps", steps)
        table = None
    else:
        table = as_matrix("inputs", inputs, (None, 4), "(K, 4) absolute inputs [T, tau_phi, tau_theta, tau_psi]")
        count = table.shape[0]
        if steps is not None and whole_number("steps", steps) != count:
            raise DimensionError(f"steps must equal the {count} rows of inputs; got {steps!r}")
    guards = _guards(limit)
    events = [_Event(function) for _, _, function in guards]
    times, states, applied = [0.0], [state], []
    status: RunStatus = RunStatus.OK
    reason = ""
    for guard_status, guard_reason, function in guards:
        if function(state) >= 0.0:
            status, reason = guard_status, f"initial state: {guard_reason}"
    k = 0
    while status == RunStatus.OK and k < count:
        if table is None:
            assert callable(inputs)
            u_k = _check_input(inputs(k, states[-1].copy()), "u")
        else:
            u_k = table[k]
        t0 = k * step
        try:
            solution = solve_ivp(lambda t, x, u=u_k: _dynamics(x, u, params, bool(gyro), None), (t0, t0 + step),
                                 states[-1], method="RK45", rtol=tolerances[0], atol=tolerances[1], events=events)
        except SingularAttitudeError as exc:
            status, reason = RunStatus.SINGULAR_ATTITUDE, f"step {k}: {exc}"
            break
        applied.append(u_k)
        times.append(float(solution.t[-1]))
        states.append(np.array(solution.y[:, -1]))
        if solution.status == 1:
            fired = next(i for i, hits in enumerate(solution.t_events) if len(hits))
            status, reason = guards[fired][0], f"step {k}, t = {solution.t[-1]:.6g} s: {guards[fired][1]}"
        elif solution.status != 0:
            status, reason = RunStatus.DIVERGED, f"step {k}: integrator failed: {solution.message}"
        k += 1
    return NonlinearResult(
        t=readonly(np.array(times)), x=readonly(np.array(states)),
        u=readonly(np.array(applied).reshape(len(applied), 4)), status=status, reason=reason,
    )
