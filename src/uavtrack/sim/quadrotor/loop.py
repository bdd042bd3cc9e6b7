"""Closed loops of the quadrotor on the linear and the nonlinear plant.

Pure numerics: the functions return frozen :class:`Run` objects and never touch files. The scenarios, their
configurations and output files are experiment-specific and live in :mod:`uavtrack.experiments.quadrotor`.

- Linear plant: ``x_{k+1} = A x_k + B du_k (+ w_k)``.
- Nonlinear plant: RK45 (rtol 1e-9, atol 1e-11) of the model over one sample with the input held,
  restarted at every sample, then ``+ w_k``; the pitch and divergence guards end the run with status
  ``SingularAttitude`` or ``diverged``.
- Each step draws the sensor noise ``v_k`` (when there are sensors) before the process noise ``w_k``.

The loop takes its own control-law type, :data:`Law` (``law(k, x) -> du_k``), rather than the
:class:`~uavtrack.design.controller.Controller` protocol of :func:`uavtrack.sim.simulate`: the preview
tracker of docs/theory/quadrotor-experiments.md needs the reference ahead of the current sample (its
feedforward is solved backward over the whole horizon), and the finite-horizon LQR applies gains ``K_k`` that
change with ``k``; a controller that only sees ``ref[k]`` and ``ref[k+1]`` can express neither. A law is
therefore a closure over its own reference and gains, indexed by the step ``k``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..._types import FloatArray
from ..._validation import readonly
from ...estimation.kalman import SteadyKalman, kalman_predict, kalman_update
from ...models.linear import LinearSystem
from ...models.quadrotor import QuadrotorParams, hover_input, rotor_speed_squares, simulate_nonlinear
from ...models.quadrotor.rotors import saturate_rotors
from ...status import RunStatus

PlantName = Literal["linear", "nonlinear"]
"""The plants a quadrotor loop runs on."""
OUTPUTS_KF = (0, 1, 2, 3, 4, 5)
"""Measured states of the Kalman filter: positions and Euler angles."""

Law = Callable[[int, FloatArray], FloatArray]
"""A control law ``law(k, x) -> du_k`` on the (estimated) state."""


@dataclass(frozen=True, eq=False)
class Run:
    """One closed-loop run (frozen; arrays are read-only).

    Attributes
    ----------
    label : str
        Name of the run (e.g. ``"preview"``, ``"causal"``).
    plant : {"linear", "nonlinear"}
        Plant it ran on.
    t : ndarray, shape (K + 1,)
        Sample times [s].
    x : ndarray, shape (K + 1, 12)
        States.
    du : ndarray, shape (K, 4)
        Commanded input deviations ``du_k`` from hover.
    u : ndarray, shape (K, 4)
        Applied absolute inputs (after rotor clipping when enabled).
    w_command : ndarray, shape (K, 4)
        Commanded rotor speed squares ``M^-1 (u* + du_k)`` [rad^2/s^2] (may be negative).
    omega : ndarray, shape (K, 4)
        Applied rotor speeds [rad/s].
    saturated : ndarray of bool, shape (K,)
        Whether a rotor was clipped at step ``k``.
    reference : ndarray, shape (K + 1, 12)
        Full-state reference (NaN where a state is not referenced).
    outputs : tuple of int
        Tracked states (rows of ``C``).
    status : RunStatus
        Terminal status: ``OK`` (``"ok"``), ``SINGULAR_ATTITUDE`` (``"SingularAttitude"``) or ``DIVERGED``
        (``"diverged"``).
    reason : str
        Explanation of the status.
    x_hat : ndarray or None, shape (K + 1, 12)
        Posterior state estimates (LQG runs; the last row is the final prior).
    clipping : bool
        Whether rotor clipping was enabled.
    """

    label: str
    plant: PlantName
    t: FloatArray
    x: FloatArray
    du: FloatArray
    u: FloatArray
    w_command: FloatArray
    omega: FloatArray
    saturated: FloatArray
    reference: FloatArray
    outputs: tuple[int, ...]
    status: RunStatus
    reason: str
    x_hat: FloatArray | None = None
    clipping: bool = False

    @property
    def ok(self) -> bool:
        """True when the run completed with status ``ok``."""
        return self.status == RunStatus.OK

    @property
    def steps(self) -> int:
        """Number of completed control steps ``K``."""
        return int(self.du.shape[0])


def full_reference(steps: int, outputs: Sequence[int], values: FloatArray) -> FloatArray:
    """A ``(steps + 1, 12)`` full-state reference with ``values[:, j]`` on state ``outputs[j]``, NaN elsewhere.

    Examples
    --------
    >>> import numpy as np
    >>> ref = full_reference(2, (0, 5), np.ones((3, 2)))
    >>> ref.shape, ref[0, 0], bool(np.isnan(ref[0, 1]))
    ((3, 12), np.float64(1.0), True)
    """
    ref = np.full((steps + 1, 12), np.nan)
    ref[:, list(outputs)] = np.asarray(values, dtype=float)[: steps + 1]
    return ref


def closed_loop(
    plant: PlantName,
    x0: FloatArray,
    law: Law,
    steps: int,
    *,
    model: LinearSystem,
    params: QuadrotorParams,
    reference: FloatArray,
    outputs: Sequence[int],
    label: str = "",
    gyro: bool = True,
    rng: np.random.Generator | None = None,
    sigma_w: FloatArray | None = None,
    sigma_v: FloatArray | None = None,
    kalman: SteadyKalman | None = None,
    omega_max: float | None = None,
) -> Run:
    """Simulate ``steps`` samples of ``law`` on ``plant`` (see the module docstring).

    Parameters
    ----------
    plant : {"linear", "nonlinear"}
        The plant.
    x0 : ndarray, shape (12,)
        Initial state (also the filter's initial prior).
    law : callable
        ``law(k, x) -> du_k``; ``x`` is the true state, or the posterior estimate with ``kalman``.
    steps : int
        Number of samples ``N``.
    model : LinearSystem
        Discrete hover model ``(A, B)`` (the linear plant and the filter's predictor).
    params : QuadrotorParams
        Parameters of the nonlinear plant and the mixer.
    reference : ndarray, shape (steps + 1, 12)
        Full-state reference (stored with the run for the metrics).
    outputs : sequence of int
        Tracked states.
    label : str
        Name of the run.
    gyro : bool
        Gyroscopic term of the nonlinear model.
    rng : numpy.random.Generator, optional
        Source of the noise draws (required with ``sigma_w`` or ``sigma_v``).
    sigma_w : ndarray, shape (12,), optional
        Per-step process-noise standard deviations.
    sigma_v : ndarray, shape (6,), optional
        Sensor-noise standard deviations of the measured positions and angles.
    kalman : SteadyKalman, optional
        Steady filter; the law then acts on its posterior estimate.
    omega_max : float, optional
        Rotor limit [rad/s]; enables rotor clipping (docs/theory/quadrotor-experiments.md, rotor saturation).

    Returns
    -------
    Run
    """
    A, B = model.A, model.B
    u_star = hover_input(params)
    x = np.array(x0, dtype=float)
    x_prior = x.copy()
    states, estimates = [x.copy()], []
    dus, us, ws, sats = [], [], [], []
    status, reason = RunStatus.OK, ""
    for k in range(steps):
        x_used = x
        if kalman is not None:
            v = rng.standard_normal(len(OUTPUTS_KF)) * sigma_v if (rng is not None and sigma_v is not None) else 0.0
            x_used = kalman_update(kalman, x_prior, x[list(OUTPUTS_KF)] + v)
            estimates.append(x_used)
        du = np.asarray(law(k, x_used), dtype=float)
        u_cmd = u_star + du
        saturated = False
        u_applied = u_cmd
        if omega_max is not None:
            u_applied, saturated = saturate_rotors(u_cmd, params, omega_max)
        du_applied = u_applied - u_star
        if plant == "linear":
            x_next = A @ x + B @ du_applied
        else:
            result = simulate_nonlinear(x, u_applied[None, :], 1, params=params, dt=model.dt or 0.1, gyro=gyro)
            x_next = np.array(result.x[-1])
            status, reason = result.status, result.reason.replace("step 0", f"step {k}")
        if status == RunStatus.OK and sigma_w is not None and rng is not None:
            x_next = x_next + rng.standard_normal(12) * sigma_w
        if kalman is not None:
            x_prior = kalman_predict(A, B, x_used, du_applied)
        dus.append(du)
        us.append(u_applied)
        ws.append(rotor_speed_squares(u_cmd, params))
        sats.append(saturated)
        states.append(x_next)
        x = x_next
        if status != RunStatus.OK:
            break
    count = len(dus)
    dt = float(model.dt or 0.1)
    t = np.arange(count + 1) * dt
    u_arr = np.array(us).reshape(count, 4)
    omega = np.array([np.sqrt(np.maximum(rotor_speed_squares(u, params), 0.0)) for u in u_arr]).reshape(count, 4)
    x_hat = None
    if kalman is not None:
        estimates.append(x_prior)
        x_hat = readonly(np.array(estimates))
    return Run(label=label, plant=plant, t=readonly(t), x=readonly(np.array(states)),
               du=readonly(np.array(dus).reshape(count, 4)), u=readonly(u_arr),
               w_command=readonly(np.array(ws).reshape(count, 4)), omega=readonly(omega),
               saturated=readonly(np.array(sats, dtype=bool)), reference=readonly(reference[: count + 1]),
               outputs=tuple(outputs), status=status, reason=reason, x_hat=x_hat, clipping=omega_max is not None)


def monte_carlo_linear(
    model: LinearSystem,
    x0: FloatArray,
    K: FloatArray,
    feedforward: FloatArray,
    sigma_w: FloatArray,
    seed: int,
    runs: int,
) -> FloatArray:
    """Batched linear-plant Monte Carlo of a time-varying law ``du_k = -K_k x_k + ff_k`` under process noise.

    Run ``i`` draws its noise from ``default_rng(SeedSequence(seed).spawn(runs)[i])`` with
    ``standard_normal`` in step order, exactly as a single noisy run would.

    Returns
    -------
    ndarray, shape (runs, N + 1, 12)
        State trajectories.
    """
    steps = K.shape[0]
    noise = np.stack([np.random.default_rng(child).standard_normal((steps, 12))
                      for child in np.random.SeedSequence(seed).spawn(runs)]) * sigma_w
    X = np.empty((runs, steps + 1, 12))
    X[:, 0] = x0
    A, B = model.A, model.B
    for k in range(steps):
        du = -X[:, k] @ K[k].T + feedforward[k]
        X[:, k + 1] = X[:, k] @ A.T + du @ B.T + noise[:, k]
    return X
