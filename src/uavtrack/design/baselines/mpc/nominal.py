"""The nominal static-gain MPC (thesis Section 2.5; docs/theory/baseline-controllers.md): :func:`design_mpc`,
its tuned defaults, its result and its controller."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ...._types import ComplexArray, FloatArray
from ...._validation import readonly, weight_matrix, whole_number
from ....errors import DimensionError, InvalidValueError
from ....models.linear import LinearSystem
from ...controller import ModelBasedController, StateReconstruction
from ...json_values import GainsJson
from ...result import no_estimator
from .prediction import _closed_loop, prediction_matrices, reference_maps, static_gains

DEFAULT_HORIZON = 2
"""``Hp = Hu = N = 2`` as in the thesis."""

# Default weights (SI units: rad, rad/s; per predicted sample). How they were found: a seeded
# random search (numpy default_rng(seed) per candidate, seeds 8000000..8007999) from the Bryson
# weights (roll rate 60 deg/s, roll error 10 deg, r_bar 3 deg/s -> Q = [0.912, 32.8, 365]; moves
# and levels of 25 deg / 10 deg -> [5.25, 32.8]), which are unstable at Hp = 2: Q = Bryson * 10^U(-4, 3),
# R = Bryson * 10^U(-1, 6), S = R * 10^U(-4, 4), entrywise. A candidate counted when its loop was
# Schur stable on the design model, its complex poles with |z| >= 0.5 had damping >= 0.7, and the
# roll doublet (simulate with INPUT_LIMITS) on truth_plant("design") and truth_plant("thesis")
# did not saturate, overshot each step by <= 5 %, changed the sign of the roll error at most once
# per step and left |e_phi| < 1e-3 deg at 31 s and at the end; the score was the worse plant's
# Ts1 + Ts2. The best of them was refined by a coordinate search (factors 2, 1.25, 1.06 per
# weight) and a grid over q_phi, r_a, s_a (the speed is set by q_phi / s_a; q_p, q_rbar and the
# rudder weights hardly matter), giving Ts1 + Ts2 = 2.80 s at q_phi = 7700. That point is 10 %
# from a cliff (+10 % q_phi overshoots > 5 % on the thesis plant), so q_phi was backed off to
# 7400 (3.00 s) and the numbers rounded; q_rbar was set back to the Bryson value (no loss).
# Separate searches with S = 0 (eigenvalue at 1 always) and a rudder-only S (4000 candidates,
# none feasible) found nothing usable.
DEFAULT_Q = np.array([0.08, 7400.0, 365.0])
"""Diagonal weights on the ``[p, phi, r_bar]`` errors: about 200 deg/s, 0.67 deg and 3 deg/s."""
DEFAULT_R = np.array([840.0, 4700.0])
"""Diagonal weights on the moves ``[d delta_a, d delta_r]`` per sample: about 2.0 deg and 0.84 deg."""
DEFAULT_S = np.array([1230.0, 3400.0])
"""Diagonal weights on the levels ``[delta_a, delta_r]`` over the control horizon: about 1.6 deg and 1.0 deg."""


@dataclass(frozen=True, eq=False)
class MPCDesign(GainsJson):
    """Result of :func:`design_mpc`: static gains (read-only arrays), prediction matrices, diagnostics.

    The law is ``u[k] = -K_x x[k] + K_u u[k-1] + K_r1 r[k+1] - K_r2 r[k]`` with ``r = [phi_ref,
    r_bar_ref]``; ``Psi``, ``Upsilon``, ``Theta`` predict ``[z[k+1]; ...; z[k+Hp]]`` for
    ``z = [p, phi, r_bar]``.
    """

    system: LinearSystem
    horizon_prediction: int
    horizon_control: int
    C_z: FloatArray
    """``(3, n)``: rows ``p``, ``phi``, ``r_bar`` of the design state."""
    Q: FloatArray
    """``(3, 3)`` weight on the ``z - T`` errors per predicted sample."""
    R: FloatArray
    """``(m, m)`` weight on each move ``du``."""
    S: FloatArray
    """``(m, m)`` weight on each input level ``u`` over the control horizon."""
    Psi: FloatArray
    """``(3 Hp, n)``."""
    Upsilon: FloatArray
    """``(3 Hp, m)``."""
    Theta: FloatArray
    """``(3 Hp, m Hu)``."""
    Lambda_1: FloatArray
    """``(3 Hp, 2)``: the target is ``T = Lambda_1 r[k+1] - Lambda_2 r[k]``."""
    Lambda_2: FloatArray
    """``(3 Hp, 2)``."""
    M1: FloatArray
    """``(m, 3 Hp)``: first ``m`` rows of ``H^-1 Theta^T Q``."""
    N1: FloatArray
    """``(m, m)``: first ``m`` rows of ``H^-1 L^T S 1`` (zero for ``S = 0``)."""
    K_x: FloatArray
    K_u: FloatArray
    K_r1: FloatArray
    K_r2: FloatArray
    closed_loop_eigenvalues: ComplexArray
    """Eigenvalues of the design-model loop on the augmented state ``[x, u[k-1]]``."""

    @property
    def dt(self) -> float | None:
        """Sample time of the design model."""
        return self.system.dt

    @property
    def closed_loop_matrix(self) -> FloatArray:
        """``[[A - B K_x, B K_u], [-K_x, K_u]]``: the design-model loop on ``[x, u[k-1]]``."""
        return _closed_loop(self.system.A, self.system.B, self.K_x, self.K_u)

    def control(self, x_hat: FloatArray, u_prev: FloatArray, ref_now: FloatArray,
                ref_next: FloatArray) -> FloatArray:
        """The static-gain law (broadcast over leading axes); ``ref_*`` are ``[phi_ref, r_bar_ref]``."""
        return -x_hat @ self.K_x.T + u_prev @ self.K_u.T + ref_next @ self.K_r1.T - ref_now @ self.K_r2.T

    def gains(self) -> dict[str, FloatArray]:
        """Gains, weights and prediction matrices by name (writable copies, e.g. for JSON)."""
        names = ("K_x", "K_u", "K_r1", "K_r2", "M1", "N1", "Psi", "Upsilon", "Theta", "Lambda_1", "Lambda_2",
                 "C_z", "Q", "R", "S")
        return {name: np.array(getattr(self, name)) for name in names}


    def controller(self, measured: tuple[int, ...] | None = (0, 1, 2), input_limits: ArrayLike | None = None,
                   name: str = "mpc", estimator: None = None) -> MPCController:
        """This design on the controller protocol.

        ``measured`` lists the design states taken from the measurement (default, and for ``None``,
        ``p, r, phi``; no ``estimator``);
        the others (Padé and washout states) are reconstructed with the design model. The extra
        memory is the previous command ``u[k-1]``; with ``input_limits`` the command is saturated
        inside the controller and the saturated value is what it remembers.
        """
        no_estimator(name, estimator)
        limits = None if input_limits is None else np.asarray(input_limits, dtype=float)
        indices = (0, 1, 2) if measured is None else tuple(measured)
        reconstruction = StateReconstruction(self.system.A, self.system.B, indices)
        return MPCController(self, reconstruction, limits, name)


class MPCController(ModelBasedController):
    """An :class:`MPCDesign` on the controller protocol; memory ``[reconstructed states, u[k-1]]``."""

    extra_dim = 2
    """The stored previous command ``u[k-1]`` (``m`` entries; 2 for the Ultrastick)."""
    extra_states = 2
    """``u[k-1]`` counts as controller state."""

    def __init__(self, design: MPCDesign, reconstruction: StateReconstruction,
                 input_limits: FloatArray | None, name: str) -> None:
        super().__init__(reconstruction, input_limits, name)
        self.design = design
        self.extra_dim = self.extra_states = design.system.m

    def law(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """Static-gain MPC on the reconstructed state and the stored previous command."""
        return self.design.control(x_hat, extra, ref_now, ref_next)

    def update_extra(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray,
                     demand: FloatArray, u: FloatArray) -> FloatArray:
        """Remember the command actually sent (after saturation)."""
        return np.array(u, dtype=float)


def _controlled_output_matrix(system: LinearSystem) -> FloatArray:
    """``C_z`` for ``[p, phi, r_bar]``: by name when the system has them, else states 0, 2 and output row 1."""
    n, p = system.n, system.p
    if n < 3:
        raise DimensionError(
            f"system must have n >= 3 states ([p, r, phi, ...]) for z = [p, phi, r_bar]; got n = {n}"
        )
    names = system.state_names
    i_p = names.index("p") if "p" in names else 0
    i_phi = names.index("phi") if "phi" in names else 2
    if "r_bar" in system.output_names:
        i_rbar = system.output_names.index("r_bar")
    elif p >= 2:
        i_rbar = 1
    else:
        raise DimensionError(f"system must have p >= 2 outputs ([phi, r_bar]) to define r_bar; got p = {p}")
    if np.any(system.D[i_rbar] != 0.0):
        raise InvalidValueError("system.D must be zero in the r_bar output row (z = C_z x has no feedthrough)")
    identity = np.eye(n)
    return np.vstack([identity[i_p], identity[i_phi], system.C[i_rbar]])


def design_mpc(
    system: LinearSystem,
    *,
    Q: ArrayLike,
    R: ArrayLike,
    horizon_prediction: int = DEFAULT_HORIZON,
    horizon_control: int = DEFAULT_HORIZON,
    S: ArrayLike = DEFAULT_S,
) -> MPCDesign:
    """Design the static-gain unconstrained MPC (thesis Section 2.5; docs/theory/baseline-controllers.md, MPC).

    Maciejowski's Delta-u formulation (J. M. Maciejowski, *Predictive Control with Constraints*,
    Prentice Hall, 2002, Sections 2.6 and 3.1) solved in closed form and collapsed into
    ``u[k] = -K_x x[k] + K_u u[k-1] + K_r1 r[k+1] - K_r2 r[k]``; see the package docstring for the
    index alignment, the reference extrapolation ``r[k+2] = 2 r[k+1] - r[k]`` and the input-level
    weight ``S``.

    Parameters
    ----------
    system
        Discrete design model (e.g. :func:`uavtrack.models.ultrastick.design_model`). The controlled
        outputs are the states ``p`` and ``phi`` (by name, else states 0 and 2) and the output row
        ``r_bar`` (by name, else row 1), which must have no feedthrough.
    Q
        ``(3, 3)`` PSD weight on the ``[p, phi, r_bar]`` errors per predicted sample; a length-3
        vector is the diagonal (e.g. :data:`DEFAULT_Q`).
    R
        ``(m, m)`` PD weight on each move ``du``; a length-``m`` vector is the diagonal (e.g.
        :data:`DEFAULT_R`).
    horizon_prediction
        ``Hp >= 1``: predicted samples ``z[k+1] .. z[k+Hp]``.
    horizon_control
        ``1 <= Hu <= Hp``: free moves ``du[k] .. du[k+Hu-1]``.
    S
        ``(m, m)`` PSD weight on the input levels ``u[k] .. u[k+Hu-1]``; a length-``m`` vector is the
        diagonal (default :data:`DEFAULT_S`). ``S = 0`` is the thesis' literal cost, which leaves an
        eigenvalue at 1 on the Ultrastick model and is rejected.

    Returns
    -------
    MPCDesign

    Raises
    ------
    DimensionError
        Wrong shapes of ``Q``, ``R`` or ``S``; a system with fewer than 3 states or no ``r_bar`` row.
    InvalidValueError
        Non-finite, non-symmetric or indefinite weights (``Q`` and ``S`` must be PSD, ``R`` PD);
        horizons below 1 or ``horizon_control > horizon_prediction``; a continuous system; a
        design whose loop on the design model is not Schur stable (the message says what to change).
    """
    if not isinstance(system, LinearSystem):
        raise InvalidValueError(f"system must be a LinearSystem; got {type(system).__name__}")
    if not system.is_discrete:
        raise InvalidValueError("system must be discrete (dt set); use system.discretize(dt)")
    Hp = whole_number("horizon_prediction", horizon_prediction, minimum=1)
    Hu = whole_number("horizon_control", horizon_control, minimum=1)
    if Hu > Hp:
        raise InvalidValueError(
            f"horizon_control must not exceed horizon_prediction; got horizon_control = {Hu} > "
            f"horizon_prediction = {Hp}"
        )
    m = system.m
    Q_w = weight_matrix("Q", Q, 3, "(3, 3) for the outputs [p, phi, r_bar]", definite=False)
    R_w = weight_matrix("R", R, m, f"(m, m) = ({m}, {m}) for {m} inputs", definite=True)
    S_w = weight_matrix("S", S, m, f"(m, m) = ({m}, {m}) for {m} inputs", definite=False)
    C_z = _controlled_output_matrix(system)
    A, B = system.A, system.B
    Psi, Upsilon, Theta = prediction_matrices(A, B, C_z, Hp, Hu)

    Q_bar = np.kron(np.eye(Hp), Q_w)
    S_bar = np.kron(np.eye(Hu), S_w)
    moves_to_levels = np.kron(np.tril(np.ones((Hu, Hu))), np.eye(m))  # L
    held = np.kron(np.ones((Hu, 1)), np.eye(m))  # 1
    H = Theta.T @ Q_bar @ Theta + np.kron(np.eye(Hu), R_w) + moves_to_levels.T @ S_bar @ moves_to_levels
    M1 = np.linalg.solve(H, Theta.T @ Q_bar)[:m]
    N1 = np.linalg.solve(H, moves_to_levels.T @ S_bar @ held)[:m]

    # T[k+i] = r[k+1] + c_i (r[k+1] - r[k]) with c = 0, 1, 1, ...
    Lambda_1, Lambda_2 = reference_maps(np.minimum(np.arange(Hp), 1.0))
    K_x, K_u, K_r1, K_r2, eigenvalues = static_gains(
        A, B, M1, N1, Psi, Upsilon, Lambda_1, Lambda_2, S_w,
        "the MPC loop on the design model is not Schur stable (spectral radius {radius:.6g} on "
        f"[x, u[k-1]]) with horizon_prediction = {Hp}, horizon_control = {Hu}")
    arrays = {"C_z": C_z, "Q": Q_w, "R": R_w, "S": S_w, "Psi": Psi, "Upsilon": Upsilon, "Theta": Theta,
              "Lambda_1": Lambda_1, "Lambda_2": Lambda_2, "M1": M1, "N1": N1, "K_x": K_x, "K_u": K_u,
              "K_r1": K_r1, "K_r2": K_r2}
    return MPCDesign(system=system, horizon_prediction=Hp, horizon_control=Hu,
                     **{k: readonly(v) for k, v in arrays.items()},
                     closed_loop_eigenvalues=readonly(eigenvalues))
