"""The static-gain MPC of the disturbance run (thesis Section 3.4; docs/theory/baseline-controllers.md, MPC): the
prediction model with the exact delay line, :func:`design_mpc_disturbance`, its tuned defaults, its
result and its controller with the inversion UDE."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ...._types import ComplexArray, FloatArray
from ...._validation import as_vector, positive_scalar, readonly, weight_matrix, whole_number
from ....errors import DimensionError, InvalidValueError
from ....estimation.inversion_ude import LOWPASS_TIME_CONSTANT, InversionUDE, design_inversion_ude
from ....linalg import matrix_rank
from ....models.linear import LinearSystem
from ....models.ultrastick import INPUT_DELAY_STEPS, SAMPLE_TIME, WASHOUT_CORNER
from ...controller import ModelBasedController, StateReconstruction
from ...json_values import GainsJson
from ...result import fixed_measurement, no_estimator
from .prediction import (
    CONTROLLED_OUTPUTS,
    _closed_loop,
    _disturbance_prediction,
    prediction_matrices,
    reference_maps,
    static_gains,
)

DISTURBANCE_HORIZON = 2
"""``Hp = Hu = 2`` of the disturbance variant, counted after the delay (see :func:`design_mpc_disturbance`)."""
DISTURBANCE_WASHOUT_CORNER = WASHOUT_CORNER
"""Corner [rad/s] of the controller's digital washout ``s / (s + 15)``."""

# Default weights of the disturbance variant (SI units: rad, rad/s; per predicted sample). How they
# were found (scripts not kept; everything on lateral_model() at 25 Hz, delay 5): the nominal
# DEFAULT_Q/R/S are stable on the prediction model but not with the UDE on truth_plant("thesis")
# (spectral radius 1.011 of the linear truth loop; the UDE sees the unmodelled actuators) and leave a
# slow yaw-rate trim mode (0.977); a scan of q_phi, R and S by decades found S x 10 stable and about
# right. A seeded random search (numpy default_rng(seed) per candidate, seeds 2000000..2000399 and
# 2001000..2001399) around [DEFAULT_Q, DEFAULT_R, 10 DEFAULT_S] times 10^U(-1, 1) entrywise, then
# seeds 3000000..3000399 and 3001000..3001399 times 10^U(-0.5, 0.5) around the best, kept a candidate
# when its prediction-model loop was Schur stable; the linear loops (no saturation) with
# truth_plant("thesis") and truth_plant("design") had spectral radius < 0.995; the plain roll doublet
# on the thesis plant (INPUT_LIMITS) did not saturate, overshot each step by <= 5 %, changed the sign
# of the roll error at most once per step (ignoring |e| < 1e-3 deg) and settled; the disturbed doublet
# on the thesis plant ran, did not saturate, peaked at <= 85.5 % of each limit and left
# |e_phi| < 0.05 deg at 31 s and at the end. Score: Ts1 + Ts2 of both runs (the disturbed ones are
# set by the torque steps at 20 s and 45 s, 15.8 s and 14.3 s for nearly every candidate). The best
# (seed 3000073, 31.84 s) was not improved by a coordinate search (factors 2, 1.25, 1.06 per weight);
# it sat 25 % from a cliff in q_phi (7 % overshoot at 1.25 q_phi), so q_phi was backed off by 0.8
# (32.64 s) and the numbers rounded. At this point +-50 % on q_p, q_rbar, r_a, r_r and 0.67..1.25 q_phi
# keep every criterion; s_a at 0.8 or 1.25 and s_r at 0.67 or 0.8 add one or two small extra sign
# changes of the roll error (tenths of a degree) and fail only that criterion.
DISTURBANCE_DEFAULT_Q = np.array([0.18, 44000.0, 264.0])
"""Diagonal weights on the ``[p, phi, r_bar]`` errors: about 135 deg/s, 0.27 deg and 3.5 deg/s."""
DISTURBANCE_DEFAULT_R = np.array([1400.0, 8300.0])
"""Diagonal weights on the moves ``[d delta_a, d delta_r]`` per sample: about 1.5 deg and 0.63 deg."""
DISTURBANCE_DEFAULT_S = np.array([82000.0, 9400.0])
"""Diagonal weights on ``u - u_ss(d^)`` over the control horizon: about 0.20 deg and 0.59 deg."""


@dataclass(frozen=True, eq=False)
class MPCDisturbanceDesign(GainsJson):
    """Result of :func:`design_mpc_disturbance`: static gains (read-only arrays), model, diagnostics.

    The law is ``u[k] = -K_x xi[k] + K_u u[k-1] + K_r1 r[k+1] - K_r2 r[k] + K_d d^[k]`` on the
    prediction state ``xi = [p, r, phi, x_w, u[k-D], ..., u[k-1]]`` (aircraft, digital washout,
    delay line of the past commands, oldest first) with ``r = [phi_ref, r_bar_ref]``; ``Psi``,
    ``Upsilon``, ``Theta``, ``Omega`` predict the window ``[z[k+D+1]; ...; z[k+D+Hp]]``.
    """

    aircraft: LinearSystem
    """The discrete (ZOH) 3-state aircraft ``[p, r, phi]`` with ``G``."""
    prediction_model: LinearSystem
    """``xi[k+1] = A xi[k] + B u[k] + G d[k]``; outputs ``z = [p, phi, r_bar]``."""
    estimator: InversionUDE
    """The inversion UDE on ``[p, r]`` of :attr:`aircraft` with ``input_delay = delay_steps``."""
    delay_steps: int
    washout_corner: float
    horizon_prediction: int
    horizon_control: int
    C_z: FloatArray
    """``(3, n_xi)``: rows ``p``, ``phi``, ``r_bar = r - a x_w``."""
    Q: FloatArray
    R: FloatArray
    S: FloatArray
    Psi: FloatArray
    """``(3 Hp, n_xi)``."""
    Upsilon: FloatArray
    """``(3 Hp, m)``."""
    Theta: FloatArray
    """``(3 Hp, m Hu)``."""
    Omega: FloatArray
    """``(3 Hp, q)``: the effect of the held estimate ``d^`` (``A_d = I``)."""
    Lambda_1: FloatArray
    Lambda_2: FloatArray
    M1: FloatArray
    """``(m, 3 Hp)``: first ``m`` rows of ``H^-1 Theta^T Q``."""
    N1: FloatArray
    """``(m, m)``: first ``m`` rows of ``H^-1 L^T S 1``."""
    N_d: FloatArray
    """``(m, q)``: the steady input ``u_ss(d) = N_d d`` of the aircraft at rest (``p = r = 0``)."""
    K_x: FloatArray
    K_u: FloatArray
    K_r1: FloatArray
    K_r2: FloatArray
    K_d: FloatArray
    closed_loop_eigenvalues: ComplexArray
    """Eigenvalues of the prediction-model loop on ``[xi, u[k-1]]`` (a perfect, constant ``d^``)."""

    @property
    def dt(self) -> float | None:
        """Sample time."""
        return self.prediction_model.dt

    @property
    def closed_loop_matrix(self) -> FloatArray:
        """``[[A - B K_x, B K_u], [-K_x, K_u]]``: the prediction-model loop on ``[xi, u[k-1]]``."""
        return _closed_loop(self.prediction_model.A, self.prediction_model.B, self.K_x, self.K_u)

    def steady_input(self, d_hat: ArrayLike) -> FloatArray:
        """``u_ss(d^) = N_d d^``: the input that holds the aircraft at rest against ``d^`` (broadcast)."""
        return np.asarray(d_hat, dtype=float) @ self.N_d.T

    def control(self, x_hat: FloatArray, u_prev: FloatArray, ref_now: FloatArray, ref_next: FloatArray,
                d_hat: FloatArray) -> FloatArray:
        """The static-gain law (broadcast over leading axes); ``x_hat`` is the prediction state ``xi``."""
        return (-x_hat @ self.K_x.T + u_prev @ self.K_u.T + ref_next @ self.K_r1.T - ref_now @ self.K_r2.T
                + d_hat @ self.K_d.T)

    def gains(self) -> dict[str, FloatArray]:
        """Gains, weights and prediction matrices by name (writable copies, e.g. for JSON)."""
        names = ("K_x", "K_u", "K_r1", "K_r2", "K_d", "M1", "N1", "N_d", "Psi", "Upsilon", "Theta", "Omega",
                 "Lambda_1", "Lambda_2", "C_z", "Q", "R", "S")
        return {name: np.array(getattr(self, name)) for name in names}


    def controller(self, *, input_limits: ArrayLike | None = None, name: str = "mpc",
                   measured: tuple[int, ...] | None = None, estimator: None = None) -> MPCDisturbanceController:
        """This design with its UDE on the controller protocol (measurement ``[p, r, phi]``).

        ``measured`` must be ``None`` or ``(0, 1, 2)`` (the design states ``p, r, phi``); the UDE is the
        design's own, so ``estimator`` must be ``None``.

        With ``input_limits`` the command is saturated inside the controller; the saturated value is
        what the delay line, ``u[k-1]`` and the UDE's command buffer remember.
        """
        fixed_measurement(name, measured, (0, 1, 2))
        no_estimator(name, estimator)
        limits = None if input_limits is None else as_vector(
            "input_limits", input_limits, self.aircraft.m, "(one limit per input)")
        if limits is not None and np.any(limits <= 0.0):
            raise InvalidValueError(f"input_limits must be positive; got {limits}")
        return MPCDisturbanceController(self, limits, name)


class MPCDisturbanceController(ModelBasedController):
    """An :class:`MPCDisturbanceDesign` with its inversion UDE on the controller protocol.

    Memory ``[x_w, u[k-D] .. u[k-1] (the reconstructed prediction states), u[k-1], UDE memory]``;
    the UDE memory is ``[y_prev = (p, r)[k-1], its command buffer u[k-1-D] .. u[k-1], d^]``. The
    washout and the delay line are propagated by the prediction model (exact: the washout is a
    digital filter of the measured ``r`` and the delay line holds the commands sent).
    """

    def __init__(self, design: MPCDisturbanceDesign, input_limits: FloatArray | None, name: str) -> None:
        model = design.prediction_model
        super().__init__(StateReconstruction(model.A, model.B, (0, 1, 2), model.G), input_limits, name)
        self.design = design
        self.estimator = design.estimator
        self._m = design.aircraft.m
        self.extra_dim = self._m + self.estimator.memory_size
        self.extra_states = self._m + self.estimator.n + self.estimator.q
        self.extra_description = (f"{self._m} previous command u[k-1] + {self.estimator.n} UDE y_prev + "
                                  f"{self.estimator.q} UDE low-pass")

    @property
    def state_description(self) -> str:
        """What the counted states are, and the UDE command buffer that is not counted."""
        D, m = self.design.delay_steps, self._m
        buffer = self.estimator.input_delay + 1
        return (f"1 washout + {D * m} delay line (u[k-{D}..k-1]) + {self.extra_description} (+ the UDE's "
                f"{buffer}-sample command buffer u[k-{buffer}..k-1], a delay line of the same commands, not counted)")

    def observe(self, x_hat: FloatArray, extra: FloatArray) -> FloatArray:
        """The UDE update with the measured ``p, r``."""
        m = self._m
        return np.concatenate([extra[..., :m], self.estimator.update(extra[..., m:], x_hat[..., :2])], axis=-1)

    def law(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """Static-gain MPC with the current estimate."""
        m = self._m
        return self.design.control(x_hat, extra[..., :m], ref_now, ref_next, self.estimator.estimate(extra[..., m:]))

    def update_extra(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray,
                     demand: FloatArray, u: FloatArray) -> FloatArray:
        """Remember the command sent (after saturation) as ``u[k-1]`` and in the UDE's buffer."""
        m = self._m
        return np.concatenate([u, self.estimator.push(extra[..., m:], u)], axis=-1)

    def disturbance_estimate(self, extra: FloatArray) -> FloatArray:
        """``d^`` for the model update (the washout and delay-line rows do not use it; kept for generality)."""
        return self.estimator.estimate(extra[..., self._m:])


def _discrete_aircraft(aircraft: object, dt: float) -> LinearSystem:
    """The 3-state aircraft ``[p, r, phi]`` with ``G``, ZOH-discretized at ``dt`` (checked)."""
    if not isinstance(aircraft, LinearSystem):
        raise InvalidValueError(f"aircraft must be a LinearSystem; got {type(aircraft).__name__}")
    if aircraft.n != 3:
        raise DimensionError(f"aircraft must have n = 3 states [p, r, phi] (the 3-state lateral model); "
                             f"got n = {aircraft.n}")
    if set(aircraft.state_names) == {"p", "r", "phi"}:
        aircraft = aircraft.reorder_states(("p", "r", "phi"))
    if aircraft.q < 1:
        raise DimensionError("aircraft must have a disturbance input G (q >= 1) for the term Omega d^")
    if aircraft.is_discrete:
        if abs(float(aircraft.dt or 0.0) - dt) > 1e-12 * dt:
            raise InvalidValueError(f"aircraft.dt = {aircraft.dt} differs from dt = {dt}; pass the continuous "
                                    "model or one discretized at dt")
        return aircraft
    return aircraft.discretize(dt)


def _prediction_model(aircraft: LinearSystem, delay: int, corner: float) -> LinearSystem:
    """``xi = [p, r, phi, x_w, u[k-D] .. u[k-1]]``: aircraft, digital washout of ``r``, delay line."""
    A3, B3, G3 = aircraft.A, aircraft.B, aircraft.G
    m, q = aircraft.m, aircraft.q
    dt = float(aircraft.dt or 0.0)
    decay = float(np.exp(-corner * dt))
    n = 4 + delay * m
    A, B, G = np.zeros((n, n)), np.zeros((n, m)), np.zeros((n, q))
    A[:3, :3] = A3
    G[:3] = G3
    if delay:
        A[:3, 4 : 4 + m] = B3  # the oldest slot reaches the aircraft
        A[4 : n - m, 4 + m :] = np.eye((delay - 1) * m)  # shift register
        B[n - m :] = np.eye(m)
    else:
        B[:3] = B3
    A[3, 1] = (1.0 - decay) / corner  # x_w[k+1] = e^(-a dt) x_w[k] + (1 - e^(-a dt)) / a r[k]
    A[3, 3] = decay
    C_z = np.zeros((3, n))
    C_z[0, 0] = C_z[1, 2] = 1.0
    C_z[2, 1], C_z[2, 3] = 1.0, -corner  # r_bar = r - a x_w
    slots = [f"{name}_d{delay - i}" for i in range(delay) for name in aircraft.input_names]
    return LinearSystem(A=A, B=B, C=C_z, G=G, dt=dt, state_names=("p", "r", "phi", "r_washout", *slots),
                        input_names=aircraft.input_names, output_names=CONTROLLED_OUTPUTS,
                        disturbance_names=aircraft.disturbance_names)


def design_mpc_disturbance(
    aircraft: LinearSystem,
    *,
    dt: float = SAMPLE_TIME,
    delay_steps: int = INPUT_DELAY_STEPS,
    Q: ArrayLike = DISTURBANCE_DEFAULT_Q,
    R: ArrayLike = DISTURBANCE_DEFAULT_R,
    S: ArrayLike = DISTURBANCE_DEFAULT_S,
    horizon_prediction: int = DISTURBANCE_HORIZON,
    horizon_control: int = DISTURBANCE_HORIZON,
    washout_corner: float = DISTURBANCE_WASHOUT_CORNER,
    lowpass_time_constant: float = LOWPASS_TIME_CONSTANT,
) -> MPCDisturbanceDesign:
    """Design the static-gain MPC of the disturbance run (thesis Section 3.4; docs/theory/baseline-controllers.md, MPC).

    The prediction model is the ZOH 3-state aircraft, the digital washout of the sampled yaw rate
    and an exact delay line of ``delay_steps`` samples per input (not the Padé model, which made
    this design oscillate in the thesis); the prediction includes ``Omega d^`` with the UDE's
    estimate held over the horizon (``A_d = I``). See the package docstring for the cost, the
    horizon window and the input-level weight relative to ``u_ss(d^)``.

    Parameters
    ----------
    aircraft
        The 3-state lateral model ``[p, r, phi]`` with the disturbance input ``G``
        (:func:`uavtrack.models.ultrastick.lateral_model`), continuous or ZOH-discretized at ``dt``.
        ``G[[p, r]]`` must be square and invertible (the inversion UDE) and ``B[[p, r]]`` of full
        row rank (the steady input ``u_ss(d)``).
    dt
        Sample time [s].
    delay_steps
        Input delay in whole samples ``D >= 0``; the delay line holds ``u[k-D] .. u[k-1]``.
    Q
        ``(3, 3)`` PSD weight on the ``[p, phi, r_bar]`` errors per predicted sample (vector: diagonal).
    R
        ``(m, m)`` PD weight on each move ``du`` (vector: diagonal).
    S
        ``(m, m)`` PSD weight on ``u - u_ss(d^)`` over the control horizon (vector: diagonal).
    horizon_prediction
        ``Hp >= 1``: predicted samples after the delay, ``z[k+D+1] .. z[k+D+Hp]``.
    horizon_control
        ``1 <= Hu <= Hp``: free moves ``du[k] .. du[k+Hu-1]``.
    washout_corner
        ``a`` [rad/s] of the washout ``s / (s + a)`` that defines ``r_bar``.
    lowpass_time_constant
        ``T_f`` [s] of the UDE's low-pass.

    Returns
    -------
    MPCDisturbanceDesign

    Raises
    ------
    DimensionError
        Wrong shapes of ``Q``, ``R`` or ``S``; an ``aircraft`` that is not 3-state or has no ``G``.
    InvalidValueError
        Not a :class:`~uavtrack.models.linear.LinearSystem`; an ``aircraft.dt`` other than ``dt``;
        non-finite, non-symmetric or indefinite weights; bad horizons, ``delay_steps``, ``dt``,
        ``washout_corner`` or ``lowpass_time_constant``; ``G[[p, r]]`` singular or ``B[[p, r]]``
        rank-deficient; a loop on the prediction model that is not Schur stable.
    """
    step = positive_scalar("dt", dt)
    corner = positive_scalar("washout_corner", washout_corner)
    delay = whole_number("delay_steps", delay_steps, minimum=0)
    Hp = whole_number("horizon_prediction", horizon_prediction, minimum=1)
    Hu = whole_number("horizon_control", horizon_control, minimum=1)
    if Hu > Hp:
        raise InvalidValueError(
            f"horizon_control must not exceed horizon_prediction; got horizon_control = {Hu} > "
            f"horizon_prediction = {Hp}"
        )
    plane = _discrete_aircraft(aircraft, step)
    m, q = plane.m, plane.q
    Q_w = weight_matrix("Q", Q, 3, "(3, 3) for the outputs [p, phi, r_bar]", definite=False)
    R_w = weight_matrix("R", R, m, f"(m, m) = ({m}, {m}) for {m} inputs", definite=True)
    S_w = weight_matrix("S", S, m, f"(m, m) = ({m}, {m}) for {m} inputs", definite=False)
    if np.any(plane.A[:2, 2] != 0.0):
        raise InvalidValueError("aircraft's p and r rows must not depend on phi (the UDE models [p, r] alone)")
    if matrix_rank(plane.G[:2]) < 2 or q != 2:
        raise InvalidValueError(f"aircraft.G[[p, r]] must be square and invertible for the inversion UDE; got "
                                f"shape {plane.G[:2].shape}")
    B_pr = plane.B[:2]
    if matrix_rank(B_pr) < 2:
        raise InvalidValueError("aircraft.B[[p, r]] must have full row rank 2 (a steady input u_ss(d) must exist)")
    N_d = -np.linalg.pinv(B_pr) @ plane.G[:2]
    estimator = design_inversion_ude(plane, measured=(0, 1), input_delay=delay,
                                     lowpass_time_constant=positive_scalar("lowpass_time_constant",
                                                                           lowpass_time_constant))
    model = _prediction_model(plane, delay, corner)
    A, B, G, C_z = model.A, model.B, model.G, model.C
    horizon = delay + Hp
    Psi, Upsilon, Theta = (M[3 * delay :] for M in prediction_matrices(A, B, C_z, horizon, Hu))
    Omega = _disturbance_prediction(A, G, C_z, horizon)[3 * delay :]

    Q_bar = np.kron(np.eye(Hp), Q_w)
    S_bar = np.kron(np.eye(Hu), S_w)
    moves_to_levels = np.kron(np.tril(np.ones((Hu, Hu))), np.eye(m))  # L
    held = np.kron(np.ones((Hu, 1)), np.eye(m))  # 1
    H = Theta.T @ Q_bar @ Theta + np.kron(np.eye(Hu), R_w) + moves_to_levels.T @ S_bar @ moves_to_levels
    M1 = np.linalg.solve(H, Theta.T @ Q_bar)[:m]
    N1 = np.linalg.solve(H, moves_to_levels.T @ S_bar @ held)[:m]

    # T[k+i] = r[k+1] + min(i - 1, 1) (r[k+1] - r[k])
    Lambda_1, Lambda_2 = reference_maps(np.minimum(np.arange(delay, horizon), 1.0))
    K_x, K_u, K_r1, K_r2, eigenvalues = static_gains(
        A, B, M1, N1, Psi, Upsilon, Lambda_1, Lambda_2, S_w,
        "the disturbance MPC loop on the prediction model is not Schur stable (spectral radius {radius:.6g} "
        f"on [xi, u[k-1]]) with horizon_prediction = {Hp}, horizon_control = {Hu}, delay_steps = {delay}")
    K_d = -M1 @ Omega + N1 @ N_d
    arrays = {"C_z": C_z, "Q": Q_w, "R": R_w, "S": S_w, "Psi": Psi, "Upsilon": Upsilon, "Theta": Theta,
              "Omega": Omega, "Lambda_1": Lambda_1, "Lambda_2": Lambda_2, "M1": M1, "N1": N1, "N_d": N_d,
              "K_x": K_x, "K_u": K_u, "K_r1": K_r1, "K_r2": K_r2, "K_d": K_d}
    return MPCDisturbanceDesign(aircraft=plane, prediction_model=model, estimator=estimator, delay_steps=delay,
                                washout_corner=corner, horizon_prediction=Hp, horizon_control=Hu,
                                **{k: readonly(v) for k, v in arrays.items()},
                                closed_loop_eigenvalues=readonly(eigenvalues))
